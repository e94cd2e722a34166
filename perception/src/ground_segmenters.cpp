// SPDX-License-Identifier: Apache-2.0
#include "aonav/perception/ground_segmenters.hpp"

#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <vector>

#include <pcl/ModelCoefficients.h>
#include <pcl/console/print.h>
#include <pcl/point_types.h>
#include <pcl/sample_consensus/method_types.h>
#include <pcl/sample_consensus/model_types.h>
#include <pcl/segmentation/sac_segmentation.h>

#include "aonav/common/errors.hpp"

namespace aonav::perception {

void GeometricGroundParams::validate() const {
  requireParam(height_tolerance > 0 && height_tolerance <= 1, "affordance.height_tolerance", height_tolerance, "must be in (0, 1] m");
  requireParam(floor_search > 0 && floor_search <= 1, "affordance.floor_search", floor_search, "must be in (0, 1] m");
  requireParam(max_slope_deg > 0 && max_slope_deg <= 60, "affordance.max_slope_deg", max_slope_deg, "must be in (0, 60] deg");
  requireParam(max_range > 0, "affordance.max_range", max_range, "must be > 0 m");
  requireParam(raised_surface_rate >= 0 && raised_surface_rate <= 1, "affordance.raised_surface_rate", raised_surface_rate, "must be in [0, 1]");
  requireParam(normal_step_px >= 1 && normal_step_px <= 16, "affordance.normal_step_px", normal_step_px, "must be in [1, 16]");
}

GeometricGroundSegmenter::GeometricGroundSegmenter(const GeometricGroundParams& params) : params_(params) {
  params_.validate();
  // A view with too few floor points is handled (the plane defaults to the foot height); PCL's
  // own messages about it would only be noise.
  pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS);
}

namespace {

// The world point of every pixel with a return (finite positive depth within max_range), row-major,
// and whether it is usable (finite): a point is read only where its flag is set (elsewhere it is
// not even written).
struct ViewPoints {
  int width = 0, height = 0;
  std::vector<Eigen::Vector3d> p_W;
  std::vector<std::uint8_t> usable;
  const Eigen::Vector3d& at(int u, int v) const { return p_W[static_cast<size_t>(v) * width + u]; }
  bool usableAt(int u, int v) const { return usable[static_cast<size_t>(v) * width + u] != 0; }
};

ViewPoints worldPoints(const ObservationView& view, double max_range) {
  const DepthImage& depth = view.depth;
  const CameraModel camera(view.intrinsics);
  ViewPoints out;
  out.width = depth.width;
  out.height = depth.height;
  const size_t n = static_cast<size_t>(out.width) * out.height;
  out.p_W.resize(n);
  out.usable.assign(n, 0);
  // The depths read in order: the loops' bounds are the image's (DepthImage::at checks each pixel).
  const float* pixel = depth.data.data();
  for (int v = 0; v < out.height; ++v) {
    for (int u = 0; u < out.width; ++u, pixel += depth.channels) {
      const float d = *pixel;
      if (!std::isfinite(d) || d <= 0.0f) continue;
      const Eigen::Vector3d p_C = camera.unproject(u, v, d);
      if (p_C.norm() > max_range) continue;
      const size_t i = static_cast<size_t>(v) * out.width + u;
      out.p_W[i] = view.X_WC * p_C;
      out.usable[i] = out.p_W[i].allFinite() ? 1 : 0;
    }
  }
  return out;
}

// The floor plane (unit normal up, offset) fitted by RANSAC to every third point near the foot
// height; z = floor_z when too few points or inliers.
Eigen::Vector4d fitFloorPlane(const ViewPoints& points, double floor_z, const GeometricGroundParams& params) {
  pcl::PointCloud<pcl::PointXYZ>::Ptr cloud(new pcl::PointCloud<pcl::PointXYZ>);
  for (size_t i = 0; i < points.p_W.size(); i += 3) {
    const Eigen::Vector3d& p = points.p_W[i];
    if (points.usable[i] != 0 && std::fabs(p.z() - floor_z) < params.floor_search) {
      cloud->push_back(pcl::PointXYZ(static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z())));
    }
  }
  Eigen::Vector4d plane(0, 0, 1, -floor_z);  // z = floor_z unless the fit says otherwise
  if (cloud->size() < 30) return plane;
  pcl::SACSegmentation<pcl::PointXYZ> sac;
  sac.setModelType(pcl::SACMODEL_PERPENDICULAR_PLANE);
  sac.setMethodType(pcl::SAC_RANSAC);
  sac.setAxis(Eigen::Vector3f::UnitZ());
  sac.setEpsAngle(10.0 * kPi / 180.0);
  sac.setDistanceThreshold(0.5 * params.height_tolerance);
  sac.setMaxIterations(200);
  sac.setInputCloud(cloud);
  pcl::ModelCoefficients coefficients;
  pcl::PointIndices inliers;
  sac.segment(inliers, coefficients);
  if (inliers.indices.size() >= 30 && coefficients.values.size() == 4) {
    Eigen::Vector4d fitted(coefficients.values[0], coefficients.values[1], coefficients.values[2], coefficients.values[3]);
    if (fitted.z() < 0) fitted = -fitted;
    fitted /= fitted.head<3>().norm();
    plane = fitted;
  }
  return plane;
}

// The error model's draw: whether this view takes raised horizontal surfaces for ground. It depends
// only on the seed and the view's pose: repeatable per view.
bool drawsRaisedSurfaces(const ObservationView& view, const GeometricGroundParams& params) {
  if (params.raised_surface_rate <= 0.0) return false;
  const Eigen::Vector3d t = view.X_WC.translation();
  const auto quantised = [](double x) { return static_cast<long long>(std::llround(x * 1000.0)); };
  std::seed_seq seq{static_cast<long long>(params.seed), quantised(t.x()), quantised(t.y()), quantised(t.z()),
                    static_cast<long long>(view.direction)};
  std::mt19937 rng(seq);
  return std::uniform_real_distribution<double>(0.0, 1.0)(rng) < params.raised_surface_rate;
}

}  // namespace

Expected<GroundMask> GeometricGroundSegmenter::segment(const ObservationView& view, const AgentPose& agent) const {
  const DepthImage& depth = view.depth;
  if (!depth.consistent() || depth.width != view.intrinsics.width || depth.height != view.intrinsics.height) {
    return Error{"no_depth", std::string("view ") + viewName(view.direction) + " has no depth matching its intrinsics"};
  }
  const ViewPoints points = worldPoints(view, params_.max_range);
  const Eigen::Vector4d plane = fitFloorPlane(points, agent.p_WB.z(), params_);
  const double min_up = std::cos(params_.max_slope_deg * kPi / 180.0);
  const bool raised = drawsRaisedSurfaces(view, params_);
  const int k = params_.normal_step_px;
  const int W = points.width, H = points.height;
  GroundMask mask(W, H, 1, 0);
  // The tangent along one image axis from whichever neighbour (ahead or behind) lies on the same
  // surface, so that occlusion edges and image borders do not lose ground pixels.
  auto tangent = [&points, W, H](int u, int v, int du, int dv, Eigen::Vector3d& t) {
    const Eigen::Vector3d& p = points.at(u, v);
    double best = std::numeric_limits<double>::infinity();
    for (int s : {1, -1}) {
      const int uu = u + s * du, vv = v + s * dv;
      if (uu < 0 || vv < 0 || uu >= W || vv >= H) continue;
      if (!points.usableAt(uu, vv)) continue;
      const Eigen::Vector3d& q = points.at(uu, vv);
      const double d = (q - p).norm();
      if (d < best) {
        best = d;
        t = s * (q - p);
      }
    }
    return std::isfinite(best);
  };
  for (int v = 0; v < H; ++v) {
    for (int u = 0; u < W; ++u) {
      if (!points.usableAt(u, v)) continue;
      const Eigen::Vector3d& p = points.at(u, v);
      const double height = plane.head<3>().dot(p) + plane[3];
      const bool on_floor = std::fabs(height) <= params_.height_tolerance;
      if (!on_floor && !(raised && height > 0.2 && height < 1.2)) continue;
      Eigen::Vector3d tu = Eigen::Vector3d::Zero(), tv = Eigen::Vector3d::Zero();
      if (!tangent(u, v, k, 0, tu) || !tangent(u, v, 0, k, tv)) continue;
      const Eigen::Vector3d n = tu.cross(tv);
      const double norm = n.norm();
      if (norm < 1e-12) continue;
      // The unit normal's z, as normalize() divides it (the other components are not needed).
      if (std::fabs(n.z() / norm) < min_up) continue;
      mask.data[static_cast<size_t>(v) * W + u] = 255;
    }
  }
  return mask;
}

SemanticGroundSegmenter::SemanticGroundSegmenter(std::set<std::uint16_t> floor_ids) : floor_ids_(std::move(floor_ids)) {}

Expected<GroundMask> SemanticGroundSegmenter::segment(const ObservationView& view, const AgentPose&) const {
  if (view.semantic.empty()) {
    return Error{"no_semantics", std::string("view ") + viewName(view.direction) + " carries no semantic ids"};
  }
  GroundMask mask(view.semantic.width, view.semantic.height, 1, 0);
  for (size_t i = 0; i < view.semantic.data.size(); ++i) {
    if (floor_ids_.count(view.semantic.data[i])) mask.data[i] = 255;
  }
  return mask;
}

}  // namespace aonav::perception

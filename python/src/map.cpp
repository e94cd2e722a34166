// SPDX-License-Identifier: Apache-2.0
// The occupancy map: an OccupancyMapBuilder behind a mutex, so that Python threads (which run
// its long calls without the GIL) never read it during an insertion.
#include <cmath>
#include <memory>
#include <mutex>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include <octomap/OcTree.h>
#include <pybind11/stl.h>

#include "aonav/common/camera_model.hpp"
#include "aonav/common/errors.hpp"
#include "aonav/common/observation.hpp"
#include "aonav/perception/depth_view.hpp"
#include "aonav/perception/map_io.hpp"
#include "aonav/perception/occupancy_map_builder.hpp"
#include "aonav/planning/path_validator.hpp"
#include "bindings.hpp"
#include "map.hpp"

namespace aonav::python {

using namespace pybind11::literals;  // NOLINT(google-build-using-namespace)

std::shared_ptr<const octomap::OcTree> OccupancyMap::snapshot() const {
  std::lock_guard<std::mutex> lock(mutex);
  return builder->snapshot();
}

std::pair<std::shared_ptr<const octomap::OcTree>, std::shared_ptr<const SubVoxelEvidence>>
OccupancyMap::snapshotWithEvidence() const {
  std::lock_guard<std::mutex> lock(mutex);
  const auto evidence = builder->evidence();
  return {builder->snapshot(), evidence ? std::make_shared<const SubVoxelEvidence>(*evidence) : nullptr};
}

namespace {

using MapClass = py::class_<OccupancyMap, std::shared_ptr<OccupancyMap>>;

const char* zeroDepthName(perception::ZeroDepth z) {
  return z == perception::ZeroDepth::kInvalid ? "invalid" : "no_return";
}

perception::DepthView makeDepthView(const py::handle& depth, const CameraModel& camera, const py::handle& X_WC,
                                    const std::string& name) {
  perception::DepthView view;
  view.depth = depthFromNumpy(depth, name + ".depth");
  view.camera = camera;
  view.X_WC = poseFromNumpy(X_WC, name + ".X_WC");
  if (view.depth.width != camera.intrinsics().width || view.depth.height != camera.intrinsics().height) {
    throw py::value_error(name + ".depth: the image is " + std::to_string(view.depth.width) + " x " +
                          std::to_string(view.depth.height) + " (W x H) but the camera is " +
                          std::to_string(camera.intrinsics().width) + " x " +
                          std::to_string(camera.intrinsics().height));
  }
  return view;
}

py::dict insertStatsToDict(const perception::InsertStats& s) {
  const auto& d = s.depth;
  return py::dict("pixels"_a = d.pixels, "hits"_a = d.hits, "beyond_max_range"_a = d.beyond_max_range,
                  "positive_infinity"_a = d.positive_infinity, "zero"_a = d.zero, "nan"_a = d.nan,
                  "negative"_a = d.negative, "below_min_range"_a = d.below_min_range, "out_of_map"_a = d.out_of_map,
                  "rays"_a = s.rays, "occupied_updates"_a = s.occupied_updates, "free_updates"_a = s.free_updates,
                  "skipped_clamped"_a = s.skipped_clamped, "seconds"_a = s.seconds);
}

perception::OccupancyMapParams mapParams(const py::object& params, const py::kwargs& keywords) {
  return paramsWith<perception::OccupancyMapParams>(params, keywords, "OccupancyMapParams");
}

// OccupancyMap.load: the file fixes the voxel size. A resolution the caller gives (the keyword, or a
// params object's other than the default) must be the file's; otherwise the file's is taken, and
// every other field comes from params and the keywords.
perception::OccupancyMapParams loadedMapParams(perception::OccupancyMapParams params, bool resolution_given,
                                               double file_resolution, const std::string& filename) {
  if (resolution_given && std::fabs(params.resolution - file_resolution) > 1e-9) {
    std::ostringstream message;
    message << filename << ": resolution = " << params.resolution << " differs from the map file's resolution "
            << file_resolution << " (leave resolution out to take the file's)";
    throw InvalidArgument(message.str());
  }
  params.resolution = file_resolution;
  params.validate();
  return params;
}

// The insertions and the footprint clearing.
void defMapInsertions(MapClass& cls) {
  cls.def(
          "insert_depth",
          [](OccupancyMap& self, const py::object& depth, const CameraModel& camera, const py::object& X_WC) {
            std::vector<perception::DepthView> views{makeDepthView(depth, camera, X_WC, "view")};
            py::gil_scoped_release release;
            std::lock_guard<std::mutex> lock(self.mutex);
            return self.builder->insertViews(views);
          },
          "depth"_a, "camera"_a, "X_WC"_a,
          "Inserts one depth image (float32 m or uint16 mm, H x W) seen by `camera` at pose X_WC (4 x 4, OpenCV axes).")
      .def(
          "insert_views",
          [](OccupancyMap& self, const py::list& views) {
            std::vector<perception::DepthView> converted;
            for (size_t i = 0; i < views.size(); ++i) {
              const py::object v = views[i];
              const std::string name = "views[" + std::to_string(i) + "]";
              if (!py::isinstance<py::tuple>(v) || py::len(v) != 3) {
                throw py::value_error(name + ": expected a tuple (depth, camera, X_WC)");
              }
              const py::tuple t = v.cast<py::tuple>();
              converted.push_back(makeDepthView(t[0], t[1].cast<CameraModel>(), t[2], name));
            }
            py::gil_scoped_release release;
            std::lock_guard<std::mutex> lock(self.mutex);
            return self.builder->insertViews(converted);
          },
          "views"_a,
          "Inserts several (depth, camera, X_WC) views; views sharing a camera origin are merged into one update.")
      .def(
          "insert_observation",
          [](OccupancyMap& self, const std::shared_ptr<Observation>& observation, const py::object& robot) {
            if (!observation) throw py::value_error("observation: None");
            std::optional<planning::RobotShape> shape;
            if (!robot.is_none()) shape = robot.cast<planning::RobotShape>();
            const std::vector<perception::DepthView> views = perception::depthViewsOf(*observation);
            py::gil_scoped_release release;
            std::lock_guard<std::mutex> lock(self.mutex);
            const perception::InsertStats stats = self.builder->insertViews(views);
            if (shape) {
              self.builder->clearCylinder(observation->agent.p_WB, shape->checkedRadius(), shape->checkedBottom(),
                                          shape->checkedTop());
            }
            return stats;
          },
          "observation"_a, "robot"_a = py::none(),
          "Inserts an Observation's depth views. With a RobotShape, then clears the robot's own cylinder at the "
          "agent's foot point (spurious returns where it stands), as the executive does after every update "
          "(executive.clear_footprint).")
      .def(
          "insert_point_cloud",
          [](OccupancyMap& self, const py::object& points, const py::object& origin) {
            const Path3 p = pathFromNumpy(points, "points");
            std::vector<Eigen::Vector3f> cloud;
            cloud.reserve(p.size());
            for (const auto& q : p) cloud.push_back(q.cast<float>());
            const Eigen::Vector3d o = vector3FromPython(origin, "origin");
            py::gil_scoped_release release;
            std::lock_guard<std::mutex> lock(self.mutex);
            return self.builder->insertPointCloud(cloud, o);
          },
          "points"_a, "origin"_a, "Inserts an N x 3 point cloud (W, m) seen from `origin`.")
      .def(
          "clear_cylinder",
          [](OccupancyMap& self, const py::object& foot, double radius, double z_lo, double z_hi) {
            const Eigen::Vector3d f = vector3FromPython(foot, "foot");
            py::gil_scoped_release release;
            std::lock_guard<std::mutex> lock(self.mutex);
            return self.builder->clearCylinder(f, radius, z_lo, z_hi);
          },
          "foot"_a, "radius"_a, "z_lo"_a, "z_hi"_a,
          "Footprint clearing: occupied voxels lying wholly inside the robot's cylinder (the whole voxel square within "
          "`radius` of the axis, the whole voxel height within [z_lo, z_hi] above `foot`) are lowered to just below the "
          "occupancy threshold; voxels that only reach into it are kept. Returns the count.");
}

// Emptying, the occupancy query and the map's properties.
void defMapQueries(MapClass& cls) {
  cls.def(
          "clear",
          [](OccupancyMap& self) {
            std::lock_guard<std::mutex> lock(self.mutex);
            self.builder->clear();
          },
          "Empties the map.")
      .def(
          "query",
          [](OccupancyMap& self, const py::object& points) {
            const py::array a = py::array::ensure(points);
            const bool single = a && a.ndim() == 1;
            const Path3 p = single ? Path3{vector3FromPython(points, "points")} : pathFromNumpy(points, "points");
            py::array_t<std::int8_t> out(static_cast<py::ssize_t>(p.size()));
            auto* o = out.mutable_data();
            {
              py::gil_scoped_release release;
              std::lock_guard<std::mutex> lock(self.mutex);
              const octomap::OcTree& tree = self.builder->tree();
              for (size_t i = 0; i < p.size(); ++i) {
                o[i] = -1;
                if (!p[i].allFinite()) continue;
                octomap::OcTreeKey key;
                if (!tree.coordToKeyChecked(p[i].x(), p[i].y(), p[i].z(), key)) continue;
                const octomap::OcTreeNode* node = tree.search(key);
                if (node != nullptr) o[i] = tree.isNodeOccupied(node) ? 1 : 0;
              }
            }
            if (single) return py::object(py::int_(o[0]));
            return py::object(out);
          },
          "points"_a,
          "Occupancy at a point (3,) or points (N, 3): 1 occupied, 0 free, -1 unknown (never observed or outside).")
      .def_property_readonly("resolution", [](OccupancyMap& self) {
        std::lock_guard<std::mutex> lock(self.mutex);
        return self.builder->tree().getResolution();
      })
      .def_property_readonly("leaf_count", [](OccupancyMap& self) {
        std::lock_guard<std::mutex> lock(self.mutex);
        return self.builder->tree().getNumLeafNodes();
      }, "number of leaves of the octree")
      .def_property_readonly("bounds", [](OccupancyMap& self) -> py::object {
        std::lock_guard<std::mutex> lock(self.mutex);
        const octomap::OcTree& tree = self.builder->tree();
        if (tree.size() == 0) return py::none();
        double x0, y0, z0, x1, y1, z1;
        tree.getMetricMin(x0, y0, z0);
        tree.getMetricMax(x1, y1, z1);
        return py::make_tuple(vector3ToNumpy({x0, y0, z0}), vector3ToNumpy({x1, y1, z1}));
      }, "(min, max) of the known space (m, W), or None for an empty map")
      .def_property_readonly("params", [](OccupancyMap& self) { return self.builder->params(); });
}

}  // namespace

void bindMap(py::module_& m) {
  py::class_<perception::OccupancyMapParams> map_params(m, "OccupancyMapParams",
                                                        "OctoMap's sensor model and depth insertion (config map.*).");
  map_params.def_readwrite("resolution", &perception::OccupancyMapParams::resolution, "voxel edge (m)")
      .def_readwrite("prob_hit", &perception::OccupancyMapParams::prob_hit)
      .def_readwrite("prob_miss", &perception::OccupancyMapParams::prob_miss)
      .def_readwrite("clamping_min", &perception::OccupancyMapParams::clamping_min)
      .def_readwrite("clamping_max", &perception::OccupancyMapParams::clamping_max)
      .def_readwrite("occupancy_threshold", &perception::OccupancyMapParams::occupancy_threshold)
      .def_readwrite("max_range", &perception::OccupancyMapParams::max_range, "sensor range along the ray (m)")
      .def_readwrite("min_range", &perception::OccupancyMapParams::min_range, "closer returns ignored (m)")
      .def_property(
          "zero_depth", [](const perception::OccupancyMapParams& p) { return zeroDepthName(p.zero_depth); },
          [](perception::OccupancyMapParams& p, const std::string& v) { p.zero_depth = perception::parseZeroDepth(v); },
          "meaning of a depth of exactly 0: invalid | no_return")
      .def_readwrite("threads", &perception::OccupancyMapParams::threads, "ray traversal threads")
      .def_readwrite("subvoxel_evidence", &perception::OccupancyMapParams::subvoxel_evidence,
                     "keep per voxel the box of the surface its returns stand for (validators check against it)")
      .def_readwrite("evidence_noise", &perception::OccupancyMapParams::evidence_noise,
                     "depth noise the evidence boxes assume (m)");
  addKeywordConstructor<perception::OccupancyMapParams>(map_params, "OccupancyMapParams");

  MapClass cls(m, "OccupancyMap",
      "An OctoMap built from depth views (OccupancyMapBuilder). Keyword arguments are OccupancyMapParams fields. "
      "Insertions release the GIL; calls on one map are serialised.");
  cls.def(py::init([](const py::object& params, const py::kwargs& keywords) {
             auto map = std::make_shared<OccupancyMap>();
             map->builder = std::make_unique<perception::OccupancyMapBuilder>(mapParams(params, keywords));
             return map;
           }),
           "params"_a = py::none())
      .def_static(
          "load",
          [](const std::string& filename, const py::object& params, const py::kwargs& keywords) {
            const auto given = mapParams(params, keywords);  // a misspelt keyword fails before the read
            const bool resolution_given =
                keywords.contains("resolution") ||
                (!params.is_none() && given.resolution != perception::OccupancyMapParams{}.resolution);
            std::shared_ptr<octomap::OcTree> tree;
            {
              py::gil_scoped_release release;
              tree = perception::readOcTree(filename);
            }
            const auto p = loadedMapParams(given, resolution_given, tree->getResolution(), filename);
            auto map = std::make_shared<OccupancyMap>();
            map->builder = std::make_unique<perception::OccupancyMapBuilder>(p, tree);
            return map;
          },
          "filename"_a, "params"_a = py::none(),
          "Reads a .bt or .ot file (checked as the CLI does) at the file's resolution; the other fields come from "
          "params and the keywords. A resolution given (the keyword, or set in params to other than the default) "
          "must be the file's. ValueError naming the file when it is not a sane map or the resolutions differ.")
      .def(
          "save",
          [](OccupancyMap& self, const std::string& filename) {
            py::gil_scoped_release release;
            std::lock_guard<std::mutex> lock(self.mutex);
            perception::writeOcTree(self.builder->tree(), filename);
          },
          "filename"_a, "Writes .bt (maximum likelihood) or .ot (full probabilities), by extension.");
  defMapInsertions(cls);
  defMapQueries(cls);

  py::class_<perception::InsertStats>(m, "InsertStats", "What one insertion did.")
      .def_readonly("rays", &perception::InsertStats::rays)
      .def_readonly("occupied_updates", &perception::InsertStats::occupied_updates)
      .def_readonly("free_updates", &perception::InsertStats::free_updates)
      .def_readonly("skipped_clamped", &perception::InsertStats::skipped_clamped)
      .def_readonly("seconds", &perception::InsertStats::seconds)
      .def_property_readonly("hits", [](const perception::InsertStats& s) { return s.depth.hits; })
      .def_property_readonly("pixels", [](const perception::InsertStats& s) { return s.depth.pixels; })
      .def("to_dict", &insertStatsToDict)
      .def("__repr__", [](const perception::InsertStats& s) { return std::string(py::repr(insertStatsToDict(s))); });
}

}  // namespace aonav::python

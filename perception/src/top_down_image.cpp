// SPDX-License-Identifier: Apache-2.0
#include "aonav/perception/top_down_image.hpp"

#include <algorithm>
#include <cmath>

#include <octomap/OcTree.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "aonav/common/errors.hpp"
#include "png_file.hpp"

namespace aonav::perception {

void writeTopDownPng(const octomap::OcTree& tree, const TopDownOptions& options,
                     const std::vector<Overlay>& overlays, const std::string& filename) {
  requireParam(options.pixels_per_metre > 0.0 && options.pixels_per_metre <= 1000.0,
               "pixels_per_metre", options.pixels_per_metre, "must be in (0, 1000]");
  requireParam(options.z_max > options.z_min, "z_max", options.z_max, "must exceed z_min");
  Eigen::Vector2d lo(1e9, 1e9);
  Eigen::Vector2d hi(-1e9, -1e9);
  if (tree.size() > 0) {
    double x0, y0, z0, x1, y1, z1;
    tree.getMetricMin(x0, y0, z0);
    tree.getMetricMax(x1, y1, z1);
    lo = lo.cwiseMin(Eigen::Vector2d(x0, y0));
    hi = hi.cwiseMax(Eigen::Vector2d(x1, y1));
  }
  for (const Overlay& o : overlays) {
    for (const auto& p : o.points) {
      lo = lo.cwiseMin(p.head<2>());
      hi = hi.cwiseMax(p.head<2>());
    }
  }
  if (lo.x() > hi.x()) {
    lo.setZero();
    hi.setOnes();
  }
  lo.array() -= options.margin;
  hi.array() += options.margin;
  const double s = options.pixels_per_metre;
  const int width = std::clamp(static_cast<int>(std::ceil((hi.x() - lo.x()) * s)), 16, 8000);
  const int height = std::clamp(static_cast<int>(std::ceil((hi.y() - lo.y()) * s)), 16, 8000);
  cv::Mat image(height, width, CV_8UC3, cv::Scalar(170, 170, 170));  // unknown: grey
  // x right, y up on the picture.
  auto toPixel = [&](double x, double y) {
    return cv::Point2d((x - lo.x()) * s, (hi.y() - y) * s);
  };
  // Free first, then occupied on top so that any obstacle in the slice shows.
  cv::Mat occupied(height, width, CV_8UC1, cv::Scalar(0));
  cv::Mat free(height, width, CV_8UC1, cv::Scalar(0));
  const octomap::point3d bmin(static_cast<float>(lo.x()), static_cast<float>(lo.y()),
                              static_cast<float>(options.z_min));
  const octomap::point3d bmax(static_cast<float>(hi.x()), static_cast<float>(hi.y()),
                              static_cast<float>(options.z_max));
  for (auto it = tree.begin_leafs_bbx(bmin, bmax), end = tree.end_leafs_bbx(); it != end; ++it) {
    const double half = it.getSize() / 2.0;
    const cv::Point2d a = toPixel(it.getX() - half, it.getY() + half);
    const cv::Point2d b = toPixel(it.getX() + half, it.getY() - half);
    const cv::Rect rect(cv::Point(static_cast<int>(std::floor(a.x)), static_cast<int>(std::floor(a.y))),
                        cv::Point(static_cast<int>(std::ceil(b.x)), static_cast<int>(std::ceil(b.y))));
    cv::rectangle(tree.isNodeOccupied(*it) ? occupied : free, rect, cv::Scalar(255), cv::FILLED);
  }
  image.setTo(cv::Scalar(245, 245, 245), free);
  image.setTo(cv::Scalar(40, 40, 40), occupied);
  // 1 m grid.
  for (double x = std::ceil(lo.x()); x <= hi.x(); x += 1.0) {
    cv::line(image, toPixel(x, lo.y()), toPixel(x, hi.y()), cv::Scalar(210, 200, 190), 1);
  }
  for (double y = std::ceil(lo.y()); y <= hi.y(); y += 1.0) {
    cv::line(image, toPixel(lo.x(), y), toPixel(hi.x(), y), cv::Scalar(210, 200, 190), 1);
  }
  std::vector<const Overlay*> legend;
  for (const Overlay& o : overlays) {
    const cv::Scalar colour(o.rgb[2], o.rgb[1], o.rgb[0]);
    for (size_t i = 0; o.thickness > 0 && i + 1 < o.points.size(); ++i) {
      cv::line(image, toPixel(o.points[i].x(), o.points[i].y()),
               toPixel(o.points[i + 1].x(), o.points[i + 1].y()), colour, o.thickness,
               cv::LINE_AA);
    }
    if (o.mark_vertices) {
      for (const auto& p : o.points) {
        if (o.thickness > 0) {
          cv::circle(image, toPixel(p.x(), p.y()), o.thickness + 2, colour, cv::FILLED, cv::LINE_AA);
        } else {  // markers only: an X per point (collisions)
          const cv::Point2d c = toPixel(p.x(), p.y());
          cv::line(image, c + cv::Point2d(-5, -5), c + cv::Point2d(5, 5), colour, 2, cv::LINE_AA);
          cv::line(image, c + cv::Point2d(-5, 5), c + cv::Point2d(5, -5), colour, 2, cv::LINE_AA);
        }
      }
    }
    if (!o.label.empty()) legend.push_back(&o);
  }
  // Title and legend go in a band above the map so they never hide it.
  const int band = 28 + 20 * static_cast<int>(legend.size());
  cv::Mat header(band, width, CV_8UC3, cv::Scalar(255, 255, 255));
  if (!options.title.empty()) {
    cv::putText(header, options.title, {8, 18}, cv::FONT_HERSHEY_SIMPLEX, 0.45,
                cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  }
  int legend_y = 36;
  for (const Overlay* o : legend) {
    cv::line(header, {10, legend_y}, {40, legend_y}, cv::Scalar(o->rgb[2], o->rgb[1], o->rgb[0]),
             3, cv::LINE_AA);
    cv::putText(header, o->label, {48, legend_y + 5}, cv::FONT_HERSHEY_SIMPLEX, 0.45,
                cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    legend_y += 20;
  }
  const int bar = static_cast<int>(s);
  cv::line(image, {width - bar - 10, height - 12}, {width - 10, height - 12}, cv::Scalar(0, 0, 0), 3);
  cv::putText(image, "1 m", {width - bar / 2 - 22, height - 18}, cv::FONT_HERSHEY_SIMPLEX, 0.45,
              cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  cv::Mat picture;
  cv::vconcat(header, image, picture);
  internal::writePngAtomic(picture, filename);
}

}  // namespace aonav::perception

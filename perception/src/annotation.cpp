// SPDX-License-Identifier: Apache-2.0
#include "aonav/perception/annotation.hpp"

#include <algorithm>
#include <cmath>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "aonav/common/errors.hpp"
#include "png_file.hpp"

namespace aonav::perception {

namespace {
cv::Mat toMat(const RgbImage& rgb) {
  if (!rgb.consistent() || rgb.channels != 3) throw InvalidArgument("annotation: expected an RGB image");
  return cv::Mat(rgb.height, rgb.width, CV_8UC3, const_cast<std::uint8_t*>(rgb.data.data())).clone();
}
RgbImage fromMat(const cv::Mat& m) {
  RgbImage out(m.cols, m.rows, 3, 0);
  std::copy(m.data, m.data + out.data.size(), out.data.begin());
  return out;
}
cv::Point toPoint(const Eigen::Vector2d& p) {
  return {static_cast<int>(std::lround(p.x())), static_cast<int>(std::lround(p.y()))};
}
}  // namespace

RgbImage drawMarkers(const RgbImage& rgb, const ViewMarkers& markers) {
  cv::Mat image = toMat(rgb);
  // Sizes follow the image: about 11 px radius at 512 px, never below 7 px.
  const double scale = image.cols / 512.0;
  const int radius = std::max(7, static_cast<int>(std::lround(11 * scale)));
  const double font = std::max(0.3, 0.45 * scale);
  const int thickness = std::max(1, static_cast<int>(std::lround(1.4 * scale)));
  for (const Marker& m : markers.markers) {
    if (m.id == 0) continue;
    const cv::Point c = toPoint(m.pixel);
    cv::circle(image, c, radius, cv::Scalar(255, 255, 255), cv::FILLED, cv::LINE_AA);
    cv::circle(image, c, radius, cv::Scalar(0, 0, 0), std::max(1, thickness / 2), cv::LINE_AA);
    const std::string text = std::to_string(m.id);
    int baseline = 0;
    const cv::Size size = cv::getTextSize(text, cv::FONT_HERSHEY_SIMPLEX, font, thickness, &baseline);
    cv::putText(image, text, c + cv::Point(-size.width / 2, size.height / 2), cv::FONT_HERSHEY_SIMPLEX, font,
                cv::Scalar(0, 0, 0), thickness, cv::LINE_AA);
  }
  return fromMat(image);
}

namespace {
int overlapArea(const cv::Rect& a, const cv::Rect& b) { return (a & b).area(); }
}  // namespace

std::vector<PixelBox> layoutTags(const std::vector<Eigen::Vector2d>& anchors, const std::vector<Eigen::Vector2i>& sizes,
                                 int width, int height) {
  if (anchors.size() != sizes.size()) throw InvalidArgument("layoutTags: one size per anchor");
  if (width <= 0 || height <= 0) throw InvalidArgument("layoutTags: empty image");
  // Top-left offsets from the anchor, in units of the tag's size, and the way each moves farther out.
  struct Place {
    double x, y, dx, dy;
  };
  static const Place kPlaces[] = {{-0.5, -1, 0, -1}, {-0.5, 0, 0, 1}, {0, -0.5, 1, 0}, {-1, -0.5, -1, 0},
                                  {0, -1, 1, -1},    {-1, -1, -1, -1}, {0, 0, 1, 1},   {-1, 0, -1, 1}};
  std::vector<cv::Rect> placed;
  std::vector<PixelBox> out;
  for (size_t i = 0; i < anchors.size(); ++i) {
    if (sizes[i].x() <= 0 || sizes[i].y() <= 0) throw InvalidArgument("layoutTags: a tag size is not positive");
    const int w = std::min(sizes[i].x(), width), h = std::min(sizes[i].y(), height);
    const double step = std::max(2.0, h / 2.0);
    cv::Rect best;
    int best_overlap = -1;
    for (int ring = 0; ring <= 8 && best_overlap != 0; ++ring) {
      for (const Place& p : kPlaces) {
        const double x = anchors[i].x() + p.x * w + p.dx * ring * step;
        const double y = anchors[i].y() + p.y * h + p.dy * ring * step;
        const cv::Rect box(std::clamp(static_cast<int>(std::lround(x)), 0, width - w),
                           std::clamp(static_cast<int>(std::lround(y)), 0, height - h), w, h);
        int overlap = 0;
        for (const cv::Rect& other : placed) overlap += overlapArea(box, other);
        if (best_overlap < 0 || overlap < best_overlap) {
          best = box;
          best_overlap = overlap;
        }
        if (overlap == 0) break;
      }
    }
    placed.push_back(best);
    out.push_back({best.x, best.y, best.width, best.height});
  }
  return out;
}

RgbImage drawCandidates(const RgbImage& rgb, const std::vector<CandidateDrawing>& candidates) {
  static const cv::Scalar kColours[] = {{230, 25, 75},  {60, 180, 75},  {0, 130, 200}, {245, 130, 48},
                                        {145, 30, 180}, {70, 240, 240}, {240, 50, 230}, {210, 245, 60}};
  cv::Mat image = toMat(rgb);
  const double scale = image.cols / 512.0;
  const int thickness = std::max(2, static_cast<int>(std::lround(3 * scale)));
  const double font = std::max(0.4, 0.6 * scale);
  // Every path first, then every tag, so that no path runs over a tag.
  std::vector<size_t> tagged;
  std::vector<Eigen::Vector2d> anchors;
  std::vector<Eigen::Vector2i> sizes;
  for (size_t i = 0; i < candidates.size(); ++i) {
    const CandidateDrawing& c = candidates[i];
    if (c.pixels.empty()) continue;
    for (size_t k = 1; k < c.pixels.size(); ++k) {
      cv::line(image, toPoint(c.pixels[k - 1]), toPoint(c.pixels[k]), kColours[i % 8], thickness, cv::LINE_AA);
    }
    int baseline = 0;
    const cv::Size size = cv::getTextSize(std::to_string(c.id), cv::FONT_HERSHEY_SIMPLEX, font, thickness, &baseline);
    tagged.push_back(i);
    anchors.push_back(c.pixels.back());
    sizes.emplace_back(size.width + 8, size.height + 8);
  }
  const std::vector<PixelBox> boxes = layoutTags(anchors, sizes, image.cols, image.rows);
  for (size_t t = 0; t < tagged.size(); ++t) {
    const cv::Scalar colour = kColours[tagged[t] % 8];
    const cv::Rect box(boxes[t].x, boxes[t].y, boxes[t].width, boxes[t].height);
    const cv::Point end = toPoint(anchors[t]);
    // A tag moved away from its path's end keeps a thin line back to it.
    const cv::Point nearest(std::clamp(end.x, box.x, box.x + box.width - 1), std::clamp(end.y, box.y, box.y + box.height - 1));
    if (std::hypot(nearest.x - end.x, nearest.y - end.y) > 3.0) {
      cv::line(image, end, nearest, colour, std::max(1, thickness / 2), cv::LINE_AA);
    }
    cv::rectangle(image, box, colour, cv::FILLED);
    const std::string text = std::to_string(candidates[tagged[t]].id);
    int baseline = 0;
    const cv::Size size = cv::getTextSize(text, cv::FONT_HERSHEY_SIMPLEX, font, thickness, &baseline);
    cv::putText(image, text, {box.x + (box.width - size.width) / 2, box.y + (box.height + size.height) / 2},
                cv::FONT_HERSHEY_SIMPLEX, font, cv::Scalar(255, 255, 255), std::max(1, thickness - 1), cv::LINE_AA);
  }
  return fromMat(image);
}

RgbImage highlightChosen(const RgbImage& candidates_image, const CandidateDrawing& chosen) {
  cv::Mat image = toMat(candidates_image);
  const double scale = image.cols / 512.0;
  const int band = std::max(8, static_cast<int>(std::lround(14 * scale)));
  const cv::Scalar yellow(255, 220, 0);  // the image is RGB
  // A translucent band along the path keeps the candidate's own line visible through it.
  cv::Mat halo = image.clone();
  for (size_t k = 1; k < chosen.pixels.size(); ++k) {
    cv::line(halo, toPoint(chosen.pixels[k - 1]), toPoint(chosen.pixels[k]), yellow, band, cv::LINE_AA);
  }
  cv::addWeighted(halo, 0.45, image, 0.55, 0.0, image);
  if (!chosen.pixels.empty()) {
    cv::circle(image, toPoint(chosen.pixels.back()), band + 4, yellow, std::max(2, band / 4), cv::LINE_AA);
  }
  const std::string text = "chosen: " + std::to_string(chosen.id);
  const double font = std::max(0.4, 0.6 * scale);
  const int thickness = std::max(1, static_cast<int>(std::lround(1.5 * scale)));
  int baseline = 0;
  const cv::Size size = cv::getTextSize(text, cv::FONT_HERSHEY_SIMPLEX, font, thickness, &baseline);
  cv::rectangle(image, cv::Rect(0, 0, size.width + 12, size.height + baseline + 10), cv::Scalar(0, 0, 0), cv::FILLED);
  cv::putText(image, text, {6, size.height + 5}, cv::FONT_HERSHEY_SIMPLEX, font, yellow, thickness, cv::LINE_AA);
  return fromMat(image);
}

std::string encodePng(const RgbImage& rgb) {
  cv::Mat bgr;
  cv::cvtColor(toMat(rgb), bgr, cv::COLOR_RGB2BGR);
  std::vector<unsigned char> bytes;
  if (!cv::imencode(".png", bgr, bytes)) throw InvalidArgument("annotation: PNG encoding failed");
  return std::string(bytes.begin(), bytes.end());
}

void writeRgbPng(const RgbImage& rgb, const std::string& filename) {
  cv::Mat bgr;
  cv::cvtColor(toMat(rgb), bgr, cv::COLOR_RGB2BGR);
  internal::writePngAtomic(bgr, filename);
}

}  // namespace aonav::perception

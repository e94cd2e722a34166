// SPDX-License-Identifier: Apache-2.0
#include "aonav/perception/top_down_image.hpp"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <sstream>

#include <octomap/OcTree.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "aonav/common/errors.hpp"
#include "aonav/common/text.hpp"
#include "png_file.hpp"

namespace aonav::perception {

namespace {

constexpr int kMinWidth = 480;     // px: room for the wrapped title and the legend
constexpr double kFont = 0.45;     // OpenCV font scale of the header text (about 12 px high)
constexpr int kTitleLine = 18;     // px per title line
constexpr int kLegendLine = 20;    // px per legend entry

// What the PNG and the SVG share: the region, the scale, the map's masks and the header's text.
struct Layout {
  Eigen::Vector2d lo;
  Eigen::Vector2d hi;
  double s = 1.0;
  int map_width = 0;
  int map_height = 0;
  int width = 0;  // of the picture (the map, padded to kMinWidth)
  int band = 0;   // height of the header above the map
  cv::Mat occupied;
  cv::Mat free;
  std::vector<std::string> title_lines;
  std::vector<const Overlay*> legend;
  cv::Point2d toPixel(double x, double y) const { return {(x - lo.x()) * s, (hi.y() - y) * s}; }
};

// Greedy word wrap to `max_px` at the header font; a word longer than a line is cut by characters.
std::vector<std::string> wrap(const std::string& text, int max_px) {
  std::vector<std::string> lines;
  std::istringstream words(text);
  std::string word, line;
  auto fits = [&](const std::string& t) {
    int baseline = 0;
    return cv::getTextSize(t, cv::FONT_HERSHEY_SIMPLEX, kFont, 1, &baseline).width <= max_px;
  };
  while (words >> word) {
    const std::string candidate = line.empty() ? word : line + " " + word;
    if (fits(candidate)) {
      line = candidate;
      continue;
    }
    if (!line.empty()) lines.push_back(line);
    line.clear();
    while (!fits(word) && word.size() > 1) {
      size_t n = word.size() - 1;
      while (n > 1 && !fits(word.substr(0, n))) --n;
      lines.push_back(word.substr(0, n));
      word = word.substr(n);
    }
    line = word;
  }
  if (!line.empty()) lines.push_back(line);
  return lines;
}

Layout layout(const octomap::OcTree& tree, const TopDownOptions& options, const std::vector<Overlay>& overlays) {
  requireParam(options.pixels_per_metre > 0.0 && options.pixels_per_metre <= 1000.0, "pixels_per_metre",
               options.pixels_per_metre, "must be in (0, 1000]");
  requireParam(options.z_max > options.z_min, "z_max", options.z_max, "must exceed z_min");
  requireParam(std::isfinite(options.floor_z), "floor_z", options.floor_z, "must be finite");
  requireParam(options.fill_holes_m >= 0.0 && options.fill_holes_m <= 1.0, "fill_holes_m", options.fill_holes_m,
               "must be in [0, 1]");
  if (options.free_bounds) {
    requireParam(options.free_bounds->min().allFinite() && options.free_bounds->max().allFinite(), "free_bounds",
                 options.free_bounds->min().transpose(), "must be finite");
  }
  Layout l;
  if (options.extent) {
    requireParam(options.extent->min().allFinite() && options.extent->max().allFinite() && !options.extent->isEmpty(),
                 "extent", options.extent->min().transpose(), "must be a finite, non-empty box");
    l.lo = options.extent->min();
    l.hi = options.extent->max();
  } else {
    l.lo = Eigen::Vector2d(1e9, 1e9);
    l.hi = Eigen::Vector2d(-1e9, -1e9);
    if (tree.size() > 0) {
      double x0, y0, z0, x1, y1, z1;
      tree.getMetricMin(x0, y0, z0);
      tree.getMetricMax(x1, y1, z1);
      l.lo = l.lo.cwiseMin(Eigen::Vector2d(x0, y0));
      l.hi = l.hi.cwiseMax(Eigen::Vector2d(x1, y1));
    }
    for (const Overlay& o : overlays) {
      for (const auto& p : o.points) {
        l.lo = l.lo.cwiseMin(p.head<2>() - Eigen::Vector2d::Constant(o.circle_radius));
        l.hi = l.hi.cwiseMax(p.head<2>() + Eigen::Vector2d::Constant(o.circle_radius));
      }
    }
    if (l.lo.x() > l.hi.x()) {
      l.lo.setZero();
      l.hi.setOnes();
    }
    l.lo.array() -= options.margin;
    l.hi.array() += options.margin;
  }
  l.s = options.pixels_per_metre;
  // Whole pixels up to rounding: a crop of 120 px computed as 120.0000001 gets no grey extra row.
  constexpr double kPixelSlack = 1e-6;
  l.map_width = std::clamp(static_cast<int>(std::ceil((l.hi.x() - l.lo.x()) * l.s - kPixelSlack)), 16, 8000);
  l.map_height = std::clamp(static_cast<int>(std::ceil((l.hi.y() - l.lo.y()) * l.s - kPixelSlack)), 16, 8000);
  l.width = std::max(l.map_width, kMinWidth);
  l.occupied = cv::Mat(l.map_height, l.map_width, CV_8UC1, cv::Scalar(0));
  l.free = cv::Mat(l.map_height, l.map_width, CV_8UC1, cv::Scalar(0));
  const octomap::point3d bmin(static_cast<float>(l.lo.x()), static_cast<float>(l.lo.y()),
                              static_cast<float>(options.floor_z + options.z_min));
  const octomap::point3d bmax(static_cast<float>(l.hi.x()), static_cast<float>(l.hi.y()),
                              static_cast<float>(options.floor_z + options.z_max));
  for (auto it = tree.begin_leafs_bbx(bmin, bmax), end = tree.end_leafs_bbx(); it != end; ++it) {
    const double half = it.getSize() / 2.0;
    // A leaf the bbx iterator yields may reach below the slice (a coarse leaf): only leaves that
    // overlap the slice are drawn, so the floor layer stays out.
    if (it.getZ() + half <= options.floor_z + options.z_min || it.getZ() - half >= options.floor_z + options.z_max) {
      continue;
    }
    // Both corners rounded to the nearest pixel edge: with the crop on the voxel grid and a whole
    // number s of pixels per voxel, corners lie at whole pixels up to rounding (k +- 1e-12), and
    // every voxel gets exactly s pixels (floor and ceil would give one more to some). A voxel
    // under half a pixel wide still gets one.
    const cv::Point2d a = l.toPixel(it.getX() - half, it.getY() + half);
    const cv::Point2d b = l.toPixel(it.getX() + half, it.getY() - half);
    const int x0 = static_cast<int>(std::lround(a.x)), y0 = static_cast<int>(std::lround(a.y));
    const int x1 = std::max(static_cast<int>(std::lround(b.x)), x0 + 1);
    const int y1 = std::max(static_cast<int>(std::lround(b.y)), y0 + 1);
    const cv::Rect rect(cv::Point(x0, y0), cv::Point(x1, y1));
    cv::rectangle(tree.isNodeOccupied(*it) ? l.occupied : l.free, rect, cv::Scalar(255), cv::FILLED);
  }
  if (options.fill_holes_m > 0.0) {
    const int k = static_cast<int>(std::ceil(options.fill_holes_m * l.s)) + 1;
    cv::morphologyEx(l.occupied, l.occupied, cv::MORPH_CLOSE, cv::getStructuringElement(cv::MORPH_RECT, {k, k}));
  }
  if (options.free_bounds) {
    // Pixels whose centre lies outside the bounds lose their free space.
    cv::Mat inside(l.map_height, l.map_width, CV_8UC1, cv::Scalar(0));
    const cv::Point2d a = l.toPixel(options.free_bounds->min().x(), options.free_bounds->max().y());
    const cv::Point2d b = l.toPixel(options.free_bounds->max().x(), options.free_bounds->min().y());
    const cv::Rect bounds(cv::Point(static_cast<int>(std::lround(a.x)), static_cast<int>(std::lround(a.y))),
                          cv::Point(static_cast<int>(std::lround(b.x)), static_cast<int>(std::lround(b.y))));
    inside(bounds & cv::Rect(0, 0, l.map_width, l.map_height)).setTo(cv::Scalar(255));
    l.free.setTo(cv::Scalar(0), inside == 0);
  }
  l.free.setTo(cv::Scalar(0), l.occupied);  // any obstacle in the slice shows
  if (!options.title.empty()) l.title_lines = wrap(options.title, l.width - 16);
  for (const Overlay& o : overlays) {
    if (!o.label.empty()) l.legend.push_back(&o);
  }
  l.band = 10 + kTitleLine * static_cast<int>(l.title_lines.size()) + kLegendLine * static_cast<int>(l.legend.size()) + 6;
  return l;
}

// On/off lengths (px) of a line style; empty for solid, {0, gap} for dots.
std::vector<double> dashPattern(LineStyle style, int thickness) {
  const double t = std::max(1, thickness);
  switch (style) {
    case LineStyle::kSolid: return {};
    case LineStyle::kDashed: return {4 * t, 2.5 * t};
    case LineStyle::kDotted: return {0.0, 2.5 * t};
  }
  return {};
}

void drawPolyline(cv::Mat& image, const std::vector<cv::Point2d>& points, const cv::Scalar& colour, int thickness,
                  LineStyle style) {
  const std::vector<double> pattern = dashPattern(style, thickness);
  if (pattern.empty()) {
    for (size_t i = 0; i + 1 < points.size(); ++i) cv::line(image, points[i], points[i + 1], colour, thickness, cv::LINE_AA);
    return;
  }
  // Walk the polyline by arc length, drawing the "on" parts (dots for a zero length); the pattern
  // runs on across vertices.
  const double on = pattern[0];
  const double period = pattern[0] + pattern[1];
  double phase = 0.0;  // arc length of the polyline so far, modulo the period
  for (size_t i = 0; i + 1 < points.size(); ++i) {
    const cv::Point2d d = points[i + 1] - points[i];
    const double length = std::hypot(d.x, d.y);
    if (length <= 0.0) continue;
    // The first period start at or after this segment's start, then one per period.
    double start = phase == 0.0 ? 0.0 : period - phase;
    if (phase > 0.0 && phase < on) {  // a dash begun on the previous segment goes on here
      cv::line(image, points[i], points[i] + d * (std::min(length, on - phase) / length), colour, thickness, cv::LINE_AA);
    }
    for (; start < length; start += period) {
      const cv::Point2d a = points[i] + d * (start / length);
      if (on == 0.0) {
        cv::circle(image, a, std::max(1, thickness / 2 + 1), colour, cv::FILLED, cv::LINE_AA);
      } else {
        cv::line(image, a, points[i] + d * (std::min(length, start + on) / length), colour, thickness, cv::LINE_AA);
      }
    }
    phase = std::fmod(phase + length, period);
  }
}

std::vector<cv::Point2d> circlePoints(const cv::Point2d& centre, double radius_px) {
  std::vector<cv::Point2d> points;
  const int n = std::clamp(static_cast<int>(radius_px), 24, 256);
  for (int k = 0; k <= n; ++k) {
    const double a = 2 * kPi * k / n;
    points.emplace_back(centre.x + radius_px * std::cos(a), centre.y + radius_px * std::sin(a));
  }
  return points;
}

std::vector<cv::Point2d> pixelsOf(const Layout& l, const Path3& path) {
  std::vector<cv::Point2d> pixels;
  for (const auto& p : path) pixels.push_back(l.toPixel(p.x(), p.y()));
  return pixels;
}

// An X with a white halo, so that it shows on a line of its own colour.
void drawCross(cv::Mat& image, const cv::Point2d& c, const cv::Scalar& colour) {
  cv::line(image, c + cv::Point2d(-5, -5), c + cv::Point2d(5, 5), cv::Scalar(255, 255, 255), 4, cv::LINE_AA);
  cv::line(image, c + cv::Point2d(-5, 5), c + cv::Point2d(5, -5), cv::Scalar(255, 255, 255), 4, cv::LINE_AA);
  cv::line(image, c + cv::Point2d(-5, -5), c + cv::Point2d(5, 5), colour, 2, cv::LINE_AA);
  cv::line(image, c + cv::Point2d(-5, 5), c + cv::Point2d(5, -5), colour, 2, cv::LINE_AA);
}

// The corners of an octagon (flat top) or a diamond around c.
std::vector<cv::Point2d> polygonPoints(Glyph glyph, const cv::Point2d& c, double r) {
  std::vector<cv::Point2d> points;
  const int n = glyph == Glyph::kOctagon ? 8 : 4;
  const double phase = glyph == Glyph::kOctagon ? kPi / 8 : 0.0;
  for (int k = 0; k < n; ++k) {
    const double a = phase + 2 * kPi * k / n;
    points.emplace_back(c.x + r * std::cos(a), c.y + r * std::sin(a));
  }
  return points;
}

void fillPolygon(cv::Mat& image, const std::vector<cv::Point2d>& corners, const cv::Scalar& colour) {
  std::vector<cv::Point> points;
  constexpr int kShift = 4;  // sub-pixel corners
  for (const auto& p : corners) {
    points.emplace_back(static_cast<int>(std::lround(p.x * (1 << kShift))), static_cast<int>(std::lround(p.y * (1 << kShift))));
  }
  cv::fillPoly(image, std::vector<std::vector<cv::Point>>{points}, colour, cv::LINE_AA, kShift);
}

// A glyph in `colour` with a white outline, so that it shows on a line of its own colour.
void drawGlyph(cv::Mat& image, Glyph glyph, const cv::Point2d& c, double r, const cv::Scalar& colour) {
  const cv::Scalar white(255, 255, 255);
  switch (glyph) {
    case Glyph::kNone: return;
    case Glyph::kOctagon:
    case Glyph::kDiamond: {
      const double grow = glyph == Glyph::kDiamond ? 1.41 : 1.0;  // a diamond's corners are on its radius
      fillPolygon(image, polygonPoints(glyph, c, grow * r + 2), white);
      fillPolygon(image, polygonPoints(glyph, c, grow * r), colour);
      return;
    }
    case Glyph::kSquare: {
      const cv::Rect2d box(c.x - r, c.y - r, 2 * r, 2 * r);
      cv::rectangle(image, box.tl(), box.br(), white, 5, cv::LINE_AA);
      cv::rectangle(image, box.tl(), box.br(), colour, 2, cv::LINE_AA);
      return;
    }
    case Glyph::kRing:
      cv::circle(image, c, static_cast<int>(std::lround(r)), white, 5, cv::LINE_AA);
      cv::circle(image, c, static_cast<int>(std::lround(r)), colour, 2, cv::LINE_AA);
      return;
  }
}

// An overlay's legend sample in a 30 px wide slot from `left` at height `y`.
void drawSample(cv::Mat& image, const Overlay& o, int left, int y) {
  const cv::Scalar colour(o.rgb[2], o.rgb[1], o.rgb[0]);
  if (o.glyph != Glyph::kNone) {
    drawGlyph(image, o.glyph, {left + 15.0, static_cast<double>(y)}, std::min(o.glyph_radius, 7.0), colour);
  } else if (o.thickness == 0) {
    drawCross(image, {left + 15.0, static_cast<double>(y)}, colour);
  } else if (o.circle_radius > 0.0) {
    drawPolyline(image, circlePoints({left + 15.0, static_cast<double>(y)}, 7.0), colour, std::min(o.thickness, 2), o.style);
  } else if (o.points.size() == 1) {
    cv::circle(image, {left + 15, y}, o.thickness + 2, colour, cv::FILLED, cv::LINE_AA);
  } else {
    drawPolyline(image, {{left + 0.0, static_cast<double>(y)}, {left + 30.0, static_cast<double>(y)}}, colour,
                 o.thickness, o.style);
  }
}

cv::Mat renderPng(const Layout& l, const std::vector<Overlay>& overlays) {
  cv::Mat image(l.map_height, l.width, CV_8UC3, cv::Scalar(255, 255, 255));
  cv::Mat map = image(cv::Rect(0, 0, l.map_width, l.map_height));
  map.setTo(cv::Scalar(170, 170, 170));  // unknown: grey
  map.setTo(cv::Scalar(245, 245, 245), l.free);
  map.setTo(cv::Scalar(40, 40, 40), l.occupied);
  for (double x = std::ceil(l.lo.x()); x <= l.hi.x(); x += 1.0) {
    cv::line(map, l.toPixel(x, l.lo.y()), l.toPixel(x, l.hi.y()), cv::Scalar(210, 200, 190), 1);
  }
  for (double y = std::ceil(l.lo.y()); y <= l.hi.y(); y += 1.0) {
    cv::line(map, l.toPixel(l.lo.x(), y), l.toPixel(l.hi.x(), y), cv::Scalar(210, 200, 190), 1);
  }
  for (const Overlay& o : overlays) {
    const cv::Scalar colour(o.rgb[2], o.rgb[1], o.rgb[0]);
    const std::vector<cv::Point2d> pixels = pixelsOf(l, o.points);
    if (o.glyph != Glyph::kNone) {
      for (const auto& c : pixels) drawGlyph(map, o.glyph, c, o.glyph_radius, colour);
      continue;
    }
    if (o.circle_radius > 0.0) {
      for (const auto& c : pixels) drawPolyline(map, circlePoints(c, o.circle_radius * l.s), colour, std::max(1, o.thickness), o.style);
    } else if (o.thickness > 0) {
      drawPolyline(map, pixels, colour, o.thickness, o.style);
    }
    if (o.mark_vertices) {
      for (const auto& c : pixels) {
        if (o.thickness > 0) {
          cv::circle(map, c, o.thickness + 2, colour, cv::FILLED, cv::LINE_AA);
        } else {  // markers only: an X per point (collisions)
          drawCross(map, c, colour);
        }
      }
    }
  }
  const int bar = static_cast<int>(l.s);
  cv::line(map, {l.map_width - bar - 10, l.map_height - 12}, {l.map_width - 10, l.map_height - 12}, cv::Scalar(0, 0, 0), 3);
  cv::putText(map, "1 m", {l.map_width - bar / 2 - 22, l.map_height - 18}, cv::FONT_HERSHEY_SIMPLEX, kFont,
              cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  // Title and legend go in a band above the map so they never hide it.
  cv::Mat header(l.band, l.width, CV_8UC3, cv::Scalar(255, 255, 255));
  int y = 4;
  for (const std::string& line : l.title_lines) {
    y += kTitleLine;
    cv::putText(header, line, {8, y - 4}, cv::FONT_HERSHEY_SIMPLEX, kFont, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  }
  y += 4;
  for (const Overlay* o : l.legend) {
    y += kLegendLine;
    drawSample(header, *o, 10, y - 6);
    cv::putText(header, o->label, {48, y - 1}, cv::FONT_HERSHEY_SIMPLEX, kFont, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  }
  cv::Mat picture;
  cv::vconcat(header, image, picture);
  return picture;
}

std::string xmlEscaped(const std::string& text) {
  std::string out;
  for (char c : text) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      default: out += c;
    }
  }
  return out;
}

std::string rgbText(const std::array<std::uint8_t, 3>& rgb) {
  return "rgb(" + std::to_string(rgb[0]) + "," + std::to_string(rgb[1]) + "," + std::to_string(rgb[2]) + ")";
}

// The outlines of a mask's regions as one even-odd path (pixel centres, stroked by a pixel so
// that the region keeps its full extent and one-pixel features show).
std::string maskPath(const cv::Mat& mask, const std::string& fill) {
  std::vector<std::vector<cv::Point>> contours;
  cv::findContours(mask.clone(), contours, cv::RETR_LIST, cv::CHAIN_APPROX_SIMPLE);
  if (contours.empty()) return "";
  std::ostringstream d;
  for (const auto& contour : contours) {
    for (size_t i = 0; i < contour.size(); ++i) {
      d << (i == 0 ? "M" : "L") << contour[i].x + 0.5 << " " << contour[i].y + 0.5 << " ";
    }
    d << "Z ";
  }
  return "<path fill=\"" + fill + "\" fill-rule=\"evenodd\" stroke=\"" + fill + "\" stroke-width=\"1\" d=\"" + d.str() +
         "\"/>\n";
}

std::string svgPolyline(const std::vector<cv::Point2d>& points, const std::array<std::uint8_t, 3>& rgb, int thickness,
                        LineStyle style) {
  std::ostringstream out;
  out << std::fixed << std::setprecision(2) << "<polyline fill=\"none\" stroke=\"" << rgbText(rgb) << "\" stroke-width=\""
      << thickness << "\" stroke-linecap=\"round\" stroke-linejoin=\"round\"";
  const std::vector<double> pattern = dashPattern(style, thickness);
  if (!pattern.empty()) out << " stroke-dasharray=\"" << pattern[0] << " " << pattern[1] << "\"";
  out << " points=\"";
  for (const auto& p : points) out << p.x << "," << p.y << " ";
  out << "\"/>\n";
  return out.str();
}

std::string svgCross(const cv::Point2d& c, const std::array<std::uint8_t, 3>& rgb) {
  std::ostringstream out;
  std::ostringstream d;
  d << std::fixed << std::setprecision(2) << "M" << c.x - 5 << " " << c.y - 5 << " L" << c.x + 5 << " " << c.y + 5 << " M"
    << c.x - 5 << " " << c.y + 5 << " L" << c.x + 5 << " " << c.y - 5;
  out << "<path fill=\"none\" stroke=\"white\" stroke-width=\"4\" d=\"" << d.str() << "\"/>\n"
      << "<path fill=\"none\" stroke=\"" << rgbText(rgb) << "\" stroke-width=\"2\" d=\"" << d.str() << "\"/>\n";
  return out.str();
}

std::string svgDot(const cv::Point2d& c, double r, const std::array<std::uint8_t, 3>& rgb) {
  std::ostringstream out;
  out << std::fixed << std::setprecision(2) << "<circle cx=\"" << c.x << "\" cy=\"" << c.y << "\" r=\"" << r
      << "\" fill=\"" << rgbText(rgb) << "\"/>\n";
  return out.str();
}

std::string svgCircle(const cv::Point2d& c, double r, const std::array<std::uint8_t, 3>& rgb, int thickness, LineStyle style) {
  std::ostringstream out;
  out << std::fixed << std::setprecision(2) << "<circle cx=\"" << c.x << "\" cy=\"" << c.y << "\" r=\"" << r
      << "\" fill=\"none\" stroke=\"" << rgbText(rgb) << "\" stroke-width=\"" << thickness << "\" stroke-linecap=\"round\"";
  const std::vector<double> pattern = dashPattern(style, thickness);
  if (!pattern.empty()) out << " stroke-dasharray=\"" << pattern[0] << " " << pattern[1] << "\"";
  out << "/>\n";
  return out.str();
}

std::string svgGlyph(Glyph glyph, const cv::Point2d& c, double r, const std::array<std::uint8_t, 3>& rgb) {
  std::ostringstream out;
  out << std::fixed << std::setprecision(2);
  switch (glyph) {
    case Glyph::kNone: break;
    case Glyph::kOctagon:
    case Glyph::kDiamond:
      out << "<polygon fill=\"" << rgbText(rgb) << "\" stroke=\"white\" stroke-width=\"2\" points=\"";
      for (const auto& p : polygonPoints(glyph, c, (glyph == Glyph::kDiamond ? 1.41 : 1.0) * r + 1)) out << p.x << "," << p.y << " ";
      out << "\"/>\n";
      break;
    case Glyph::kSquare:
      for (const auto& [stroke, width] : {std::pair<std::string, int>{"white", 5}, {rgbText(rgb), 2}}) {
        out << "<rect x=\"" << c.x - r << "\" y=\"" << c.y - r << "\" width=\"" << 2 * r << "\" height=\"" << 2 * r
            << "\" fill=\"none\" stroke=\"" << stroke << "\" stroke-width=\"" << width << "\"/>\n";
      }
      break;
    case Glyph::kRing:
      for (const auto& [stroke, width] : {std::pair<std::string, int>{"white", 5}, {rgbText(rgb), 2}}) {
        out << "<circle cx=\"" << c.x << "\" cy=\"" << c.y << "\" r=\"" << r << "\" fill=\"none\" stroke=\"" << stroke
            << "\" stroke-width=\"" << width << "\"/>\n";
      }
      break;
  }
  return out.str();
}

std::string svgText(double x, double y, const std::string& text) {
  std::ostringstream out;
  out << std::fixed << std::setprecision(1) << "<text x=\"" << x << "\" y=\"" << y
      << "\" font-family=\"sans-serif\" font-size=\"12\">" << xmlEscaped(text) << "</text>\n";
  return out.str();
}

std::string renderSvg(const Layout& l, const std::vector<Overlay>& overlays) {
  std::ostringstream svg;
  const int height = l.band + l.map_height;
  svg << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
      << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << l.width << "\" height=\"" << height << "\" viewBox=\"0 0 "
      << l.width << " " << height << "\">\n"
      << "<rect x=\"0\" y=\"0\" width=\"" << l.width << "\" height=\"" << height << "\" fill=\"white\"/>\n";
  int y = 4;
  for (const std::string& line : l.title_lines) {
    y += kTitleLine;
    svg << svgText(8, y - 4, line);
  }
  y += 4;
  for (const Overlay* o : l.legend) {
    y += kLegendLine;
    const double cy = y - 6;
    if (o->glyph != Glyph::kNone) {
      svg << svgGlyph(o->glyph, {25, cy}, std::min(o->glyph_radius, 7.0), o->rgb);
    } else if (o->thickness == 0) {
      svg << svgCross({25, cy}, o->rgb);
    } else if (o->circle_radius > 0.0) {
      svg << svgCircle({25, cy}, 7, o->rgb, std::min(o->thickness, 2), o->style);
    } else if (o->points.size() == 1) {
      svg << svgDot({25, cy}, o->thickness + 2, o->rgb);
    } else {
      svg << svgPolyline({{10, cy}, {40, cy}}, o->rgb, o->thickness, o->style);
    }
    svg << svgText(48, y - 1, o->label);
  }
  // The map's group is clipped to the map: a goal circle reaching past the crop stops at its edge.
  svg << "<defs><clipPath id=\"map\"><rect x=\"0\" y=\"0\" width=\"" << l.map_width << "\" height=\"" << l.map_height
      << "\"/></clipPath></defs>\n"
      << "<g transform=\"translate(0," << l.band << ")\">\n<g clip-path=\"url(#map)\">\n"
      << "<rect x=\"0\" y=\"0\" width=\"" << l.map_width << "\" height=\"" << l.map_height << "\" fill=\"rgb(170,170,170)\"/>\n"
      << maskPath(l.free, "rgb(245,245,245)") << maskPath(l.occupied, "rgb(40,40,40)");
  std::ostringstream grid;
  grid << std::fixed << std::setprecision(2);
  for (double x = std::ceil(l.lo.x()); x <= l.hi.x(); x += 1.0) {
    const cv::Point2d a = l.toPixel(x, l.lo.y()), b = l.toPixel(x, l.hi.y());
    grid << "M" << a.x << " " << a.y << " L" << b.x << " " << b.y << " ";
  }
  for (double yy = std::ceil(l.lo.y()); yy <= l.hi.y(); yy += 1.0) {
    const cv::Point2d a = l.toPixel(l.lo.x(), yy), b = l.toPixel(l.hi.x(), yy);
    grid << "M" << a.x << " " << a.y << " L" << b.x << " " << b.y << " ";
  }
  if (!grid.str().empty()) svg << "<path fill=\"none\" stroke=\"rgb(190,200,210)\" stroke-width=\"1\" d=\"" << grid.str() << "\"/>\n";
  for (const Overlay& o : overlays) {
    const std::vector<cv::Point2d> pixels = pixelsOf(l, o.points);
    if (o.glyph != Glyph::kNone) {
      for (const auto& c : pixels) svg << svgGlyph(o.glyph, c, o.glyph_radius, o.rgb);
      continue;
    }
    if (o.circle_radius > 0.0) {
      for (const auto& c : pixels) svg << svgCircle(c, o.circle_radius * l.s, o.rgb, std::max(1, o.thickness), o.style);
    } else if (o.thickness > 0 && pixels.size() > 1) {
      svg << svgPolyline(pixels, o.rgb, o.thickness, o.style);
    }
    if (o.mark_vertices) {
      for (const auto& c : pixels) svg << (o.thickness > 0 ? svgDot(c, o.thickness + 2, o.rgb) : svgCross(c, o.rgb));
    }
  }
  const double bar = l.s;
  svg << "</g>\n<path stroke=\"black\" stroke-width=\"3\" d=\"M" << l.map_width - bar - 10 << " " << l.map_height - 12 << " L"
      << l.map_width - 10 << " " << l.map_height - 12 << "\"/>\n"
      << svgText(l.map_width - bar / 2 - 22, l.map_height - 18, "1 m") << "</g>\n</svg>\n";
  return svg.str();
}

}  // namespace

std::optional<Eigen::AlignedBox2d> occupiedExtent(const octomap::OcTree& tree, const TopDownOptions& options) {
  if (tree.size() == 0) return std::nullopt;
  double x0, y0, z0, x1, y1, z1;
  tree.getMetricMin(x0, y0, z0);
  tree.getMetricMax(x1, y1, z1);
  const double bottom = options.floor_z + options.z_min, top = options.floor_z + options.z_max;
  const octomap::point3d bmin(static_cast<float>(x0), static_cast<float>(y0), static_cast<float>(bottom));
  const octomap::point3d bmax(static_cast<float>(x1), static_cast<float>(y1), static_cast<float>(top));
  Eigen::AlignedBox2d box;
  for (auto it = tree.begin_leafs_bbx(bmin, bmax), end = tree.end_leafs_bbx(); it != end; ++it) {
    const double half = it.getSize() / 2.0;
    if (!tree.isNodeOccupied(*it) || it.getZ() + half <= bottom || it.getZ() - half >= top) continue;
    box.extend(Eigen::Vector2d(it.getX() - half, it.getY() - half));
    box.extend(Eigen::Vector2d(it.getX() + half, it.getY() + half));
  }
  if (box.isEmpty()) return std::nullopt;
  return box;
}

void writeTopDownPng(const octomap::OcTree& tree, const TopDownOptions& options,
                     const std::vector<Overlay>& overlays, const std::string& filename) {
  internal::writePngAtomic(renderPng(layout(tree, options, overlays), overlays), filename);
}

void writeTopDownSvg(const octomap::OcTree& tree, const TopDownOptions& options,
                     const std::vector<Overlay>& overlays, const std::string& filename) {
  writeFileAtomic(filename, renderSvg(layout(tree, options, overlays), overlays));
}

}  // namespace aonav::perception

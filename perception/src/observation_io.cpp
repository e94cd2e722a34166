// SPDX-License-Identifier: Apache-2.0
#include "aonav/perception/observation_io.hpp"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <cstring>
#include <sstream>
#include <utility>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "aonav/common/errors.hpp"
#include "aonav/common/text.hpp"
#include "aonav/perception/annotation.hpp"
#include "aonav/perception/frame_sequence.hpp"
#include "png_file.hpp"

namespace aonav::perception {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {
constexpr double kDepthScale = 0.001;

ViewDirection viewFromName(const std::string& name, const std::string& where) {
  for (ViewDirection v : kAllViews) {
    if (name == viewName(v)) return v;
  }
  throwInvalid(where, name, "expected front, left, back or right");
}
}  // namespace

namespace {

// One view's entry of observation.json; its images are written as <prefix><name>.<kind>.png.
json writeView(const ObservationView& view, const std::string& directory, const std::string& prefix) {
  const std::string name = viewName(view.direction);
  json v = {{"name", name}};
  const auto& k = view.intrinsics;
  v["intrinsics"] = {{"fx", k.fx}, {"fy", k.fy}, {"cx", k.cx}, {"cy", k.cy}, {"width", k.width}, {"height", k.height}};
  json pose = json::array();
  const Eigen::Matrix4d M = view.X_WC.matrix();
  for (int r = 0; r < 4; ++r) pose.push_back({M(r, 0), M(r, 1), M(r, 2), M(r, 3)});
  v["X_WC"] = pose;
  if (!view.rgb.empty()) {
    const std::string file = prefix + name + ".rgb.png";
    writeRgbPng(view.rgb, (fs::path(directory) / file).string());
    v["rgb"] = file;
  }
  if (!view.depth.empty()) {
    const std::string file = prefix + name + ".depth.png";
    writeDepthPng(view.depth, (fs::path(directory) / file).string(), kDepthScale);
    v["depth"] = file;
  }
  if (!view.semantic.empty()) {
    const std::string file = prefix + name + ".semantic.png";
    cv::Mat ids(view.semantic.height, view.semantic.width, CV_16UC1,
                const_cast<std::uint16_t*>(view.semantic.data.data()));
    internal::writePngAtomic(ids, (fs::path(directory) / file).string());
    v["semantic"] = file;
  }
  return v;
}

ObservationView readView(const json& v, const std::string& where, const std::string& directory, double scale) {
  ObservationView view;
  view.direction = viewFromName(v.at("name").get<std::string>(), where + ".name");
  const json& k = v.at("intrinsics");
  view.intrinsics.fx = k.at("fx").get<double>();
  view.intrinsics.fy = k.at("fy").get<double>();
  view.intrinsics.cx = k.at("cx").get<double>();
  view.intrinsics.cy = k.at("cy").get<double>();
  view.intrinsics.width = k.at("width").get<int>();
  view.intrinsics.height = k.at("height").get<int>();
  try {
    view.intrinsics.validate();
  } catch (const InvalidArgument& e) {
    throw InvalidArgument(where + ".intrinsics: " + e.what());
  }
  Eigen::Matrix4d M;
  const json& pose = v.at("X_WC");
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) M(r, c) = pose.at(static_cast<size_t>(r)).at(static_cast<size_t>(c)).get<double>();
  }
  view.X_WC.matrix() = M;
  if (v.contains("depth")) {
    view.depth = readDepthPng((fs::path(directory) / v["depth"].get<std::string>()).string(), scale);
    for (float& d : view.depth.data) {
      if (d == 0.0f) d = std::numeric_limits<float>::infinity();
    }
    if (view.depth.width != view.intrinsics.width || view.depth.height != view.intrinsics.height) {
      throw InvalidArgument(where + ".depth: image size differs from the intrinsics");
    }
  }
  if (v.contains("rgb")) {
    const std::string path = (fs::path(directory) / v["rgb"].get<std::string>()).string();
    const cv::Mat bgr = cv::imread(path, cv::IMREAD_COLOR);
    if (bgr.empty()) throw InvalidArgument(path + ": cannot read colour image");
    cv::Mat rgb;
    cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
    view.rgb = RgbImage(rgb.cols, rgb.rows, 3, 0);
    std::memcpy(view.rgb.data.data(), rgb.data, view.rgb.data.size());
  }
  if (v.contains("semantic")) {
    const std::string path = (fs::path(directory) / v["semantic"].get<std::string>()).string();
    const cv::Mat ids = cv::imread(path, cv::IMREAD_UNCHANGED);
    if (ids.empty() || ids.type() != CV_16UC1) throw InvalidArgument(path + ": expected a 16-bit id PNG");
    view.semantic = Image<std::uint16_t>(ids.cols, ids.rows, 1, 0);
    std::memcpy(view.semantic.data.data(), ids.data, view.semantic.data.size() * 2);
  }
  return view;
}

}  // namespace

void writeObservation(const Observation& obs, const std::string& directory) {
  createFolders(directory);
  json views = json::array();
  for (const ObservationView& view : obs.views) views.push_back(writeView(view, directory, ""));
  json doc = {{"format", "aonav-observation-1"},
              {"frame", "W: z up, metres; cameras OpenCV axes (x right, y down, z forward)"},
              {"depth_scale", kDepthScale},
              {"depth_zero_means", "no return"},
              {"agent", {{"position", {obs.agent.p_WB.x(), obs.agent.p_WB.y(), obs.agent.p_WB.z()}},
                         {"yaw", obs.agent.yaw}}},
              {"step", obs.step},
              {"views", views}};
  if (!obs.map_views.empty()) {
    json map_views = json::array();
    for (const ObservationView& view : obs.map_views) map_views.push_back(writeView(view, directory, "floor_"));
    doc["map_views"] = map_views;
  }
  const std::string file = (fs::path(directory) / "observation.json").string();
  writeTextFileAtomic(file, doc.dump(2) + "\n");  // last: a folder without it is no observation
}

Observation readObservation(const std::string& directory) {
  const std::string file = (fs::path(directory) / "observation.json").string();
  std::ifstream in(file);
  if (!in) throw InvalidArgument(file + ": missing (not an observation folder)");
  json doc;
  try {
    in >> doc;
  } catch (const json::exception& e) {
    throw InvalidArgument(file + ": not valid JSON: " + e.what());
  }
  Observation obs;
  try {
    const double scale = doc.value("depth_scale", kDepthScale);
    const auto& agent = doc.at("agent");
    obs.agent.p_WB = Eigen::Vector3d(agent.at("position")[0].get<double>(), agent.at("position")[1].get<double>(),
                                     agent.at("position")[2].get<double>());
    obs.agent.yaw = agent.at("yaw").get<double>();
    obs.step = doc.value("step", 0);
    const auto& views = doc.at("views");
    for (size_t i = 0; i < views.size(); ++i) {
      obs.views.push_back(readView(views[i], file + ": views[" + std::to_string(i) + "]", directory, scale));
    }
    if (doc.contains("map_views")) {
      const auto& map_views = doc.at("map_views");
      for (size_t i = 0; i < map_views.size(); ++i) {
        obs.map_views.push_back(
            readView(map_views[i], file + ": map_views[" + std::to_string(i) + "]", directory, scale));
      }
    }
  } catch (const json::exception& e) {
    throw InvalidArgument(file + ": " + e.what());
  }
  // One view per direction in each list: its images are named by it, so a second one would pair one
  // view's pose with the other's pictures.
  for (const auto& [list, name] : {std::pair{&obs.views, "views"}, std::pair{&obs.map_views, "map_views"}}) {
    for (size_t i = 0; i < list->size(); ++i) {
      for (size_t j = 0; j < i; ++j) {
        if ((*list)[i].direction == (*list)[j].direction) {
          throwInvalid(file + ": " + name + "[" + std::to_string(i) + "].name", viewName((*list)[i].direction),
                       std::string("given twice (also ") + name + "[" + std::to_string(j) + "])");
        }
      }
    }
  }
  return obs;
}

}  // namespace aonav::perception

// SPDX-License-Identifier: Apache-2.0
#include "aonav/common/path_io.hpp"

#include <cmath>
#include <cstdint>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "aonav/common/errors.hpp"
#include "aonav/common/text.hpp"

namespace aonav {

namespace {
constexpr std::uint64_t kMaxPathFileBytes = 64ull << 20;  // a million points is ~40 MB of JSON
}  // namespace

Path3 parsePathJson(const std::string& text, const std::string& source) {
  requireJsonNesting(text, source);
  nlohmann::json doc;
  try {
    doc = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {  // parse errors, and numbers out of range (1e400)
    throw InvalidArgument(source + ": not valid JSON: " + e.what());
  }
  if (!doc.is_object() || !doc.contains("points")) {
    throw InvalidArgument(source + ": expected an object with a \"points\" array");
  }
  const nlohmann::json& points = doc["points"];
  if (!points.is_array()) throw InvalidArgument(source + ": \"points\" must be an array");
  Path3 path;
  path.reserve(points.size());
  for (size_t i = 0; i < points.size(); ++i) {
    const std::string field = source + ": points[" + std::to_string(i) + "]";
    const nlohmann::json& p = points[i];
    if (!p.is_array() || p.size() != 3) {
      throw InvalidArgument(field + " = " + p.dump() + ": expected [x, y, z]");
    }
    Eigen::Vector3d point;
    for (int k = 0; k < 3; ++k) {
      if (!p[k].is_number()) throw InvalidArgument(field + " = " + p.dump() + ": not a number");
      point[k] = p[k].get<double>();
      if (!std::isfinite(point[k])) throw InvalidArgument(field + " = " + p.dump() + ": not finite");
    }
    path.push_back(point);
  }
  if (path.empty()) throw InvalidArgument(source + ": \"points\" is empty");
  return path;
}

Path3 readPathFile(const std::string& filename) {
  return parsePathJson(readTextFile(filename, kMaxPathFileBytes, "the path file size limit (64 MiB)"), filename);
}

std::string pathToJson(const Path3& path) {
  nlohmann::json points = nlohmann::json::array();
  for (const auto& p : path) points.push_back({p.x(), p.y(), p.z()});
  return nlohmann::json{{"points", points}}.dump();
}

}  // namespace aonav

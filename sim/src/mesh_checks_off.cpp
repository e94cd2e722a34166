// SPDX-License-Identifier: Apache-2.0
// OFF: "OFF" (or COFF, NOFF, CNOFF), "vertices faces edges", a line per vertex (x y z, then
// optional normal/colour numbers), a line per face (n, then n vertex indices, then an optional
// colour). Assimp 5.2 silently drops a truncated face and clamps bad indices; the whole file is
// checked here first. Empty lines and # comments are skipped.
#include <algorithm>
#include <cmath>
#include <optional>
#include <sstream>
#include <vector>

#include "aonav/common/text.hpp"
#include "mesh_checks.hpp"

namespace aonav::sim::internal {

void checkOff(const std::string& bytes, const std::string& source, const MeshLoadParams& params) {
  // OFF is text. Assimp ends a line at NUL and form feed and reads other control bytes as part of a
  // word, where this check would split differently: both readers must see the same lines.
  for (size_t i = 0; i < bytes.size(); ++i) {
    const auto c = static_cast<unsigned char>(bytes[i]);
    if (isControlByte(c, "\t\n\r")) {
      refuse(source, "OFF is a text format, but byte " + std::to_string(i) + " is the control byte " + hexByte(c));
    }
  }
  size_t at = 0;
  auto nextLine = [&](std::vector<std::string>& tokens) {
    while (at < bytes.size()) {
      size_t end = bytes.find_first_of("\r\n", at);  // assimp ends a line at either
      if (end == std::string::npos) end = bytes.size();
      std::string line = bytes.substr(at, end - at);
      at = end + 1;
      const size_t hash = line.find('#');
      if (hash != std::string::npos) line.resize(hash);
      std::istringstream words(line);
      tokens.clear();
      for (std::string w; words >> w;) tokens.push_back(w);
      if (!tokens.empty()) return true;
    }
    return false;
  };
  auto number = [&](const std::string& token, const std::string& where) {
    const std::optional<double> value = parseDouble(token);
    if (!value) refuse(source, "OFF " + where + ": \"" + shortPrefix(token) + "\" is not a number");
    return *value;
  };
  auto count = [&](const std::string& token, const std::string& what) {
    const std::optional<std::uint64_t> value = parseCount(token);
    if (!value) refuse(source, "OFF header " + what + " count \"" + shortPrefix(token) + "\" is not a count");
    return *value;
  };
  std::vector<std::string> tokens;
  if (!nextLine(tokens)) refuse(source, "empty OFF file");
  static const std::vector<std::string> kMagic = {"OFF", "COFF", "NOFF", "CNOFF"};
  if (std::find(kMagic.begin(), kMagic.end(), tokens[0]) == kMagic.end()) {
    refuse(source, "not an OFF file (first word \"" + shortPrefix(tokens[0]) + "\")");
  }
  tokens.erase(tokens.begin());
  if (tokens.empty() && !nextLine(tokens)) refuse(source, "OFF header without counts");
  if (tokens.size() < 2) refuse(source, "OFF header without vertex and face counts");
  const std::uint64_t nv = count(tokens[0], "vertex"), nf = count(tokens[1], "face");
  requireAtMost(nv, params.max_vertices, "vertices (OFF header)", "sim.max_mesh_vertices", source);
  requireAtMost(nf, params.max_triangles, "faces (OFF header)", "sim.max_mesh_triangles", source);
  // Each vertex takes at least "x y z" (6 bytes with separators), each face at least "1 0" (4).
  if (6.0L * nv + 4.0L * nf > static_cast<long double>(bytes.size())) {
    refuse(source, "the OFF header's counts (" + tokens[0] + " vertices, " + tokens[1] +
                       " faces) need more bytes than the " + std::to_string(bytes.size()) +
                       " the file holds (truncated or a false header)");
  }
  for (std::uint64_t v = 0; v < nv; ++v) {
    const std::string where = "vertex " + std::to_string(v);
    if (!nextLine(tokens)) refuse(source, "truncated OFF: the file ends at " + where + " of " + std::to_string(nv));
    if (tokens.size() < 3) refuse(source, "OFF " + where + ": fewer than 3 coordinates");
    for (const std::string& t : tokens) number(t, where);
  }
  std::uint64_t triangles = 0;
  for (std::uint64_t f = 0; f < nf; ++f) {
    const std::string where = "face " + std::to_string(f);
    if (!nextLine(tokens)) refuse(source, "truncated OFF: the file ends at " + where + " of " + std::to_string(nf));
    const double n = number(tokens[0], where);
    if (!(n >= 1 && n == std::floor(n) && n + 1 <= static_cast<double>(tokens.size()))) {
      refuse(source, "OFF " + where + ": \"" + shortPrefix(tokens[0]) + "\" vertices but " +
                         std::to_string(tokens.size() - 1) + " numbers follow");
    }
    const auto corners = static_cast<size_t>(n);
    for (size_t k = 1; k <= corners; ++k) {
      const double index = number(tokens[k], where);
      if (!(index >= 0 && index < static_cast<double>(nv) && index == std::floor(index))) {
        refuse(source, "OFF " + where + " has vertex index " + shortPrefix(tokens[k]) + ", outside [0, " +
                           std::to_string(nv) + ")");
      }
    }
    for (size_t k = corners + 1; k < tokens.size(); ++k) number(tokens[k], where);  // a colour
    triangles += corners >= 3 ? corners - 2 : 0;
  }
  requireAtMost(triangles, params.max_triangles, "triangles", "sim.max_mesh_triangles", source);
  if (nextLine(tokens)) refuse(source, "OFF data goes on after its last face (\"" + shortPrefix(tokens[0]) + "\")");
}

}  // namespace aonav::sim::internal

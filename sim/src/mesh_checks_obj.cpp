// SPDX-License-Identifier: Apache-2.0
// OBJ is text without counts: every index of a face, line or point element ("f", "l", "p"; each
// corner "v", "v/vt", "v//vn" or "v/vt/vn") must name a vertex, texture coordinate or normal the
// file defines ("v", "vt", "vn" lines; 1-based, or negative: relative to those defined so far).
// Assimp 5.2 throws on a bad index after allocating the mesh of a group and leaks it (found by the
// mesh fuzzer); refused here first, naming the line. Lines end at CR, LF, NUL or form feed, as
// assimp's OBJ parser ends them.
#include <algorithm>
#include <array>
#include <cstdlib>
#include <sstream>
#include <vector>

#include "aonav/common/text.hpp"
#include "mesh_checks.hpp"

namespace aonav::sim::internal {

void checkObj(const std::string& bytes, const std::string& source) {
  struct Corner {
    size_t line;
    long long index;
    int kind;  // 0 v, 1 vt, 2 vn
  };
  std::array<size_t, 3> defined{0, 0, 0};
  std::vector<Corner> positive;  // checked against the totals at the end
  static const char* const kKinds[] = {"vertex", "texture coordinate", "normal"};
  size_t at = 0, line = 0;
  while (at < bytes.size()) {
    size_t end = bytes.find_first_of(std::string("\r\n\f\0", 4), at);
    if (end == std::string::npos) end = bytes.size();
    const std::string text = bytes.substr(at, end - at);
    at = end + 1;
    ++line;
    std::istringstream words(text);
    std::string head;
    if (!(words >> head)) continue;
    if (head == "v" || head == "vt" || head == "vn") {
      ++defined[head == "v" ? 0 : head == "vt" ? 1 : 2];
      continue;
    }
    // Assimp takes any line whose first character is f, l or p for an element: a keyword that runs
    // on into other bytes ("f\xff") is refused rather than guessed at.
    if (head[0] == 'f' || head[0] == 'l' || head[0] == 'p') {
      if (head.size() > 1) {
        refuse(source, "OBJ line " + std::to_string(line) + ": \"" + shortPrefix(head, 20) +
                           "\" is not an f, l or p statement (the keyword must be followed by a space)");
      }
    } else {
      continue;
    }
    for (std::string corner; words >> corner;) {
      size_t from = 0;
      for (int kind = 0; kind < 3 && from <= corner.size(); ++kind) {
        const size_t slash = std::min(corner.find('/', from), corner.size());
        const std::string part = corner.substr(from, slash - from);
        from = slash + 1;
        if (part.empty() && kind > 0) continue;  // "v//vn", "v/vt"
        char* stop = nullptr;
        const long long index = std::strtoll(part.c_str(), &stop, 10);
        const bool integer = !part.empty() && stop == part.c_str() + part.size();
        if (!integer || index == 0 || (index < 0 && static_cast<unsigned long long>(-index) > defined[kind])) {
          refuse(source, "OBJ line " + std::to_string(line) + ": " + kKinds[kind] + " index \"" + shortPrefix(part, 20) +
                             "\" names no " + kKinds[kind] + " defined before it");
        }
        if (index > 0) positive.push_back({line, index, kind});
        if (slash == corner.size()) break;
      }
    }
  }
  for (const Corner& c : positive) {
    if (static_cast<unsigned long long>(c.index) > defined[c.kind]) {
      refuse(source, "OBJ line " + std::to_string(c.line) + ": " + kKinds[c.kind] + " index " + std::to_string(c.index) +
                         " is past the file's " + std::to_string(defined[c.kind]) + " " + kKinds[c.kind] + "(s)");
    }
  }
}

}  // namespace aonav::sim::internal

// SPDX-License-Identifier: Apache-2.0
#pragma once

// The bytes of JSON text outside its strings, which decide how it nests: one scan for the nesting
// bound (requireJsonNesting) and for finding balanced objects in free text (an LLM's answer).

#include <cstddef>
#include <optional>
#include <string>

#include "aonav/common/text.hpp"  // kMaxJsonNesting

namespace aonav {

/// Calls `visit(c, i)` (returning bool) for each byte c at offset i >= `from` of JSON `text` that lies
/// outside a string, in order, until `visit` returns false. A string's quotes and its bytes, escaped
/// ones included, are skipped. Does not otherwise validate.
template <typename Visit>
void forEachJsonStructuralByte(const std::string& text, size_t from, Visit visit) {
  bool in_string = false;
  for (size_t i = from; i < text.size(); ++i) {
    const char c = text[i];
    if (in_string) {
      if (c == '\\') {
        ++i;
      } else if (c == '"') {
        in_string = false;
      }
    } else if (c == '"') {
      in_string = true;
    } else if (!visit(c, i)) {
      return;
    }
  }
}

/// The offset of the first byte at which `text`'s arrays/objects nest deeper than `max_depth`, or
/// nothing when they never do (see requireJsonNesting, which throws instead).
inline std::optional<size_t> jsonNestingExceeded(const std::string& text, size_t max_depth = kMaxJsonNesting) {
  size_t depth = 0;
  std::optional<size_t> at;
  forEachJsonStructuralByte(text, 0, [&](char c, size_t i) {
    if (c == '[' || c == '{') {
      if (++depth > max_depth) at = i;
    } else if ((c == ']' || c == '}') && depth > 0) {
      --depth;
    }
    return !at;
  });
  return at;
}

}  // namespace aonav

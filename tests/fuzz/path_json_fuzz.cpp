// SPDX-License-Identifier: Apache-2.0
// libFuzzer target for PATH.json parsing (what `aonav check/repair/actions --path` read): any bytes
// must give a path or an InvalidArgument, never a crash, hang or sanitizer report. A parsed path is
// non-empty and finite, and survives pathToJson -> parsePathJson unchanged.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>

#include "aonav/common/errors.hpp"
#include "aonav/common/path_io.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  aonav::Path3 path;
  try {
    path = aonav::parsePathJson(text, "fuzz.json");
  } catch (const aonav::InvalidArgument&) {
    return 0;
  }
  if (path.empty()) __builtin_trap();
  for (const auto& p : path) {
    if (!p.allFinite()) __builtin_trap();
  }
  const aonav::Path3 back = aonav::parsePathJson(aonav::pathToJson(path), "round trip");
  if (back != path) __builtin_trap();
  return 0;
}

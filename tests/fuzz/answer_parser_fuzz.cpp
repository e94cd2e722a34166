// SPDX-License-Identifier: Apache-2.0
// libFuzzer target for the LLM answer parsers: any bytes must give a value or an Error, never a
// crash, hang or sanitizer report. Build and run: see tests/fuzz/CMakeLists.txt.
#include <cstddef>
#include <cstdint>
#include <string>

#include "aonav/llm/answer_parser.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  static const std::set<int> ids = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10};
  const auto low = aonav::llm::parseLowLevelAnswer(text, ids);
  if (low) {
    for (const auto& path : low->paths) {
      for (int id : path) {
        if (!ids.count(id)) __builtin_trap();
      }
    }
    if (low->paths.size() > 3 || low->paths.size() != low->waypoints.size()) __builtin_trap();
  }
  const auto high = aonav::llm::parseHighLevelAnswer(text, ids);
  if (high && high->candidate != -1 && !ids.count(high->candidate)) __builtin_trap();
  return 0;
}

// SPDX-License-Identifier: Apache-2.0
// libFuzzer target for the executive's configuration loader. An input is either YAML text (what
// `--config FILE` and a regression case's `config:` section hold; configFromYaml), or "--set"
// on the first line followed by one `key.path=value` per line (loadConfig with those --set
// options). Either must give a validated AonavConfig or an InvalidArgument, never another
// exception, a crash, a hang or a sanitizer report.
#include <cstddef>
#include <cstdint>
#include <sstream>
#include <string>
#include <vector>

#include "aonav/common/errors.hpp"
#include "aonav/executive/config.hpp"
#include "fuzz_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  // Prompt and tree entries name files that the loader reads; device files would only test the
  // kernel (and /dev/zero never ends).
  if (aonav::fuzz::namesSystemFile(text)) return 0;
  const std::string set_marker = "--set\n";
  try {
    if (text.compare(0, set_marker.size(), set_marker) == 0) {
      std::vector<std::string> sets;
      std::istringstream lines(text.substr(set_marker.size()));
      for (std::string line; std::getline(lines, line);) sets.push_back(line);
      aonav::executive::loadConfig("", sets);
    } else {
      aonav::executive::configFromYaml(text, "fuzz.yaml");
    }
  } catch (const aonav::InvalidArgument&) {
  }
  return 0;
}

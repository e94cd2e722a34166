// SPDX-License-Identifier: Apache-2.0
// libFuzzer target for regression case folders (evaluation/regression.hpp readCase): case.yaml,
// proposals.json and expect.yaml. An input is the three files joined by a line "----8<----"
// (`case.yaml`, then `proposals.json`, then optionally `expect.yaml`); they are written to a
// private temporary folder beside an empty map.bt, scene.obj and views/ (readCase only checks
// that these exist). Any input must give a case or an InvalidArgument, never another exception,
// a crash, a hang or a sanitizer report.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "aonav/common/errors.hpp"
#include "aonav/evaluation/regression.hpp"
#include "fuzz_support.hpp"

namespace {

namespace fs = std::filesystem;

void writeFile(const fs::path& file, const std::string& text) {
  std::ofstream out(file, std::ios::binary | std::ios::trunc);
  out << text;
  if (!out) std::abort();  // the harness itself failed, not the code under test
}

// The folder lives as long as the process (a pointer, so it outlives the atexit clean-up).
const fs::path& caseDirectory() {
  static const fs::path* const dir = [] {
    std::string pattern = (fs::temp_directory_path() / "aonav_case_fuzz_XXXXXX").string();
    if (mkdtemp(pattern.data()) == nullptr) std::abort();
    const auto* d = new fs::path(pattern);
    writeFile(*d / "map.bt", "");
    writeFile(*d / "scene.obj", "");
    fs::create_directory(*d / "views");
    return d;
  }();
  static const bool cleanup = std::atexit([] {
    std::error_code ec;
    fs::remove_all(*dir, ec);
  }) == 0;
  (void)cleanup;
  return *dir;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  if (aonav::fuzz::namesSystemFile(text)) return 0;  // the `config:` section names prompt files
  const std::string separator = "\n----8<----\n";
  const size_t first = text.find(separator);
  if (first == std::string::npos) return 0;
  const size_t second = text.find(separator, first + separator.size());
  const fs::path& dir = caseDirectory();
  writeFile(dir / "case.yaml", text.substr(0, first));
  const size_t proposals_begin = first + separator.size();
  if (second == std::string::npos) {
    writeFile(dir / "proposals.json", text.substr(proposals_begin));
    std::error_code ec;
    fs::remove(dir / "expect.yaml", ec);
  } else {
    writeFile(dir / "proposals.json", text.substr(proposals_begin, second - proposals_begin));
    writeFile(dir / "expect.yaml", text.substr(second + separator.size()));
  }
  try {
    const aonav::evaluation::RegressionCase c = aonav::evaluation::readCase(dir.string());
    if (c.proposals.empty()) __builtin_trap();
  } catch (const aonav::InvalidArgument&) {
  }
  return 0;
}

// SPDX-License-Identifier: Apache-2.0
// `aonav bench`: the options (cli_commands.cpp) handed to the driver of benchmarks/, which prints
// the table and the targets; then its JSON line.
#include <filesystem>
#include <iostream>
#include <system_error>

#include "aonav/benchmarks/bench_driver.hpp"
#include "commands.hpp"

namespace aonav::apps {

int runBench(const BenchOptions& options) {
  benchmarks::BenchSettings settings = options;
  // The throughput run starts this very binary (a rebuild during the bench changes nothing).
  std::error_code ec;
  settings.aonav_binary = std::filesystem::read_symlink("/proc/self/exe", ec).string();
  std::cout << benchmarks::runBench(settings, std::cout, std::cerr).dump() << "\n";
  return 0;
}

}  // namespace aonav::apps

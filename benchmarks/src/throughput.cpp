// SPDX-License-Identifier: Apache-2.0
#include <fcntl.h>
#include <spawn.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>

#include "aonav/benchmarks/measurements.hpp"
#include "aonav/benchmarks/statistics.hpp"

extern char** environ;

namespace aonav::benchmarks {

namespace {

namespace fs = std::filesystem;

std::string lastLines(const fs::path& file, size_t count) {
  std::ifstream in(file);
  std::vector<std::string> lines;
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  std::string out;
  for (size_t i = lines.size() > count ? lines.size() - count : 0; i < lines.size(); ++i) out += lines[i] + "\n";
  return out;
}

double seconds(const timeval& t) { return static_cast<double>(t.tv_sec) + 1e-6 * static_cast<double>(t.tv_usec); }

}  // namespace

CompareThroughputFigures measureCompareThroughput(const CompareThroughputOptions& options) {
  CompareThroughputFigures out;
  std::error_code ec;
  const fs::path dir = fs::temp_directory_path(ec) / ("aonav-bench-compare-" + std::to_string(::getpid()));
  fs::remove_all(dir, ec);
  if (!fs::create_directories(dir, ec)) {
    out.error = "cannot create " + dir.string();
    return out;
  }
  const std::string seed = std::to_string(options.seed);
  std::vector<std::string> args = {options.aonav_binary, "compare",
                                   "--set", "llm.high.provider=oracle",
                                   "--set", "run.episodes=" + std::to_string(options.episodes),
                                   "--set", "run.seed=" + seed,
                                   "--set", "sim.scene=builtin:" + seed,
                                   "--arms", options.arms,
                                   "--out", (dir / "compare").string()};
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  const std::string out_file = (dir / "stdout.json").string(), err_file = (dir / "stderr.log").string();
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 1, out_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_addopen(&actions, 2, err_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  pid_t pid = 0;
  const auto t0 = Clock::now();
  const int spawned = posix_spawn(&pid, argv[0], &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (spawned != 0) {
    out.error = "cannot run " + options.aonav_binary;
    fs::remove_all(dir, ec);
    return out;
  }
  int status = 0;
  rusage usage{};
  while (::wait4(pid, &status, 0, &usage) < 0 && errno == EINTR) {
  }
  out.wall_s = msSince(t0) / 1e3;
  out.cpu_s = seconds(usage.ru_utime) + seconds(usage.ru_stime);
  std::ifstream summary_file(dir / "compare" / "summary.json");
  const nlohmann::json summary = nlohmann::json::parse(summary_file, nullptr, false);
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0 || !summary.is_object() || !summary.contains("arms")) {
    out.error = "aonav compare failed (" +
                (WIFEXITED(status) ? "exit " + std::to_string(WEXITSTATUS(status)) : std::string("killed")) +
                "); its stderr ended:\n" + lastLines(err_file, 8);
  } else {
    out.ok = true;
    out.episodes = -1;
    for (const auto& [name, arm] : summary["arms"].items()) {
      ++out.arms;
      const int episodes = arm.value("episodes", 0);
      out.episodes = out.episodes < 0 ? episodes : std::min(out.episodes, episodes);
      out.decisions += arm.value("decisions", 0L);
    }
    out.episodes = std::max(out.episodes, 0);
  }
  fs::remove_all(dir, ec);
  return out;
}

}  // namespace aonav::benchmarks

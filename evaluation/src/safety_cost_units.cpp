// SPDX-License-Identifier: Apache-2.0
// The units of `aonav safety-cost` as child processes of this binary, and the facts of the machine
// they ran on.
#include <fcntl.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>

#include "aonav/common/errors.hpp"
#include "safety_cost_parts.hpp"

namespace aonav::evaluation::internal {

using nlohmann::json;

namespace {

std::string shellQuote(const std::string& word) {
  if (!word.empty() && word.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789"
                                              "_-./:=,+@%") == std::string::npos) {
    return word;
  }
  std::string quoted = "'";
  for (const char c : word) quoted += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return quoted + "'";
}

}  // namespace

std::string commandText(const std::vector<std::string>& argv) {
  std::string text;
  for (const std::string& word : argv) text += (text.empty() ? "" : " ") + shellQuote(word);
  return text;
}

// This process's command line, as typed (argv from /proc/self/cmdline).
std::string thisCommandLine() {
  std::ifstream in("/proc/self/cmdline", std::ios::binary);
  std::vector<std::string> argv;
  for (std::string word; std::getline(in, word, '\0');) argv.push_back(word);
  return commandText(argv);
}

json loadAverage() {
  double load[3] = {0, 0, 0};
  if (::getloadavg(load, 3) != 3) return json();
  const auto round2 = [](double x) { return std::round(100.0 * x) / 100.0; };
  return {round2(load[0]), round2(load[1]), round2(load[2])};
}

std::string cpuModel() {
  std::ifstream in("/proc/cpuinfo");
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("model name", 0) == 0 && line.find(':') != std::string::npos) return line.substr(line.find(':') + 2);
  }
  return "unknown";
}

std::string utcNow() {
  const std::time_t now = std::time(nullptr);
  std::tm tm{};
  ::gmtime_r(&now, &tm);
  char buffer[32];
  std::strftime(buffer, sizeof(buffer), "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buffer;
}

double secondsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// Starts a unit: this very binary (/proc/self/exe, so a rebuild during the benchmark changes
// nothing), stdin /dev/null, stdout and stderr appended to its log. The child dies with us.
pid_t startUnit(const Unit& u) {
  std::ofstream(u.log, std::ios::app) << "=== " << utcNow() << " aonav safety-cost unit: " << commandText(u.argv)
                                      << " ===\n";
  const int log = ::open(u.log.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  if (log < 0) throw InvalidArgument(u.log + ": cannot open the unit's log: " + std::strerror(errno));
  const int null = ::open("/dev/null", O_RDONLY | O_CLOEXEC);
  std::vector<char*> argv;
  for (const std::string& word : u.argv) argv.push_back(const_cast<char*>(word.c_str()));
  argv.push_back(nullptr);
  const pid_t parent = ::getpid();
  const pid_t pid = ::fork();
  if (pid == 0) {  // only async-signal-safe calls until exec
    ::prctl(PR_SET_PDEATHSIG, SIGTERM);
    if (::getppid() != parent) ::_exit(127);
    if (null >= 0) ::dup2(null, 0);
    ::dup2(log, 1);
    ::dup2(log, 2);
    ::execv("/proc/self/exe", argv.data());
    ::_exit(127);
  }
  const int error = errno;
  ::close(log);
  if (null >= 0) ::close(null);
  if (pid < 0) throw InvalidArgument(std::string("cannot start a unit (fork): ") + std::strerror(error));
  return pid;
}

// Runs the units, at most `jobs` at once, in order; progress on stderr.
std::vector<UnitRun> runUnits(const std::vector<Unit>& units, const std::vector<PlannedScene>& scenes, int jobs,
                              std::chrono::steady_clock::time_point t0) {
  std::vector<UnitRun> runs(units.size());
  std::map<pid_t, std::pair<size_t, std::chrono::steady_clock::time_point>> running;
  size_t next = 0, done = 0;
  auto name = [&](size_t i) { return scenes[units[i].scene].name + "/" + units[i].arm; };
  while (next < units.size() || !running.empty()) {
    while (next < units.size() && running.size() < static_cast<size_t>(jobs)) {
      running[startUnit(units[next])] = {next, std::chrono::steady_clock::now()};
      std::cerr << "aonav safety-cost: [" << std::fixed << std::setprecision(0) << secondsSince(t0) << " s] started "
                << name(next) << " (" << scenes[units[next].scene].episodes << " episodes; " << running.size()
                << " running, " << done << " of " << units.size() << " done)\n";
      ++next;
    }
    int status = 0;
    const pid_t pid = ::waitpid(-1, &status, 0);
    if (pid < 0) {
      if (errno == EINTR) continue;
      throw InvalidArgument(std::string("waiting for the units: ") + std::strerror(errno));
    }
    const auto it = running.find(pid);
    if (it == running.end()) continue;  // not one of ours
    const size_t i = it->second.first;
    runs[i].seconds = secondsSince(it->second.second);
    if (WIFEXITED(status)) runs[i].exit_code = WEXITSTATUS(status);
    if (WIFSIGNALED(status)) runs[i].signal = WTERMSIG(status);
    running.erase(it);
    ++done;
    const bool ok = runs[i].exit_code == 0;
    std::cerr << "aonav safety-cost: [" << std::fixed << std::setprecision(0) << secondsSince(t0) << " s] "
              << (ok ? "finished " : "FAILED ") << name(i) << " in " << runs[i].seconds << " s"
              << (ok ? std::string()
                     : runs[i].signal ? ", killed by signal " + std::to_string(runs[i].signal)
                                      : ", exit " + std::to_string(runs[i].exit_code))
              << (ok ? std::string() : " (log: " + units[i].log + ")") << "; " << done << " of " << units.size()
              << " done\n";
  }
  return runs;
}


}  // namespace aonav::evaluation::internal

// SPDX-License-Identifier: Apache-2.0
#pragma once

// Runs the aonav CLI as a child process under a wall-time limit and an address-space cap, the way
// the robustness suite judges a hostile input: exit code, signal, time, and what it printed.

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <fcntl.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

namespace aonav::testing {

/// What a child process did.
struct CommandResult {
  int exit_code = -1;      ///< exit status, or -1 when killed by a signal
  int signal = 0;          ///< the terminating signal, 0 when it exited
  bool timed_out = false;  ///< killed by the runner at its wall-time limit
  double seconds = 0.0;    ///< wall time
  std::string out;         ///< stdout
  std::string err;         ///< stderr

  /// One line for a failure message.
  std::string describe() const {
    std::ostringstream s;
    s << "exit " << exit_code << ", signal " << signal << (timed_out ? " (timed out)" : "") << ", "
      << seconds << " s; stderr: " << err.substr(0, 600);
    return s.str();
  }
};

/// Limits a hostile input must stay within.
struct CommandLimits {
  double seconds = 20.0;                           ///< wall time before SIGKILL
  std::uint64_t address_space_bytes = 4ull << 30;  ///< RLIMIT_AS of the child (0 = none)
  std::uint64_t file_size_bytes = 0;               ///< RLIMIT_FSIZE of the child (0 = none); SIGXFSZ left at its default
};

/// The aonav binary under test (its path is compiled in by CMake).
inline std::string aonavBinary() { return AONAV_BINARY; }

inline std::string readWholeFile(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

inline void writeWholeFile(const std::filesystem::path& file, const std::string& bytes) {
  std::filesystem::create_directories(file.parent_path());
  std::ofstream out(file, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  if (!out) throw std::runtime_error("test could not write " + file.string());
}

/// A fresh directory removed at the end of the test.
class ScratchDirectory {
 public:
  ScratchDirectory() {
    std::mt19937_64 random(static_cast<std::uint64_t>(::getpid()) ^
                           static_cast<std::uint64_t>(std::chrono::steady_clock::now().time_since_epoch().count()));
    path_ = std::filesystem::temp_directory_path() / ("aonav-robustness-" + std::to_string(random()));
    std::filesystem::create_directories(path_);
  }
  ~ScratchDirectory() {
    std::error_code ignored;
    std::filesystem::remove_all(path_, ignored);
  }
  ScratchDirectory(const ScratchDirectory&) = delete;
  ScratchDirectory& operator=(const ScratchDirectory&) = delete;
  const std::filesystem::path& path() const { return path_; }
  std::string operator/(const std::string& name) const { return (path_ / name).string(); }

 private:
  std::filesystem::path path_;
};

/// Runs `program args...` with `stdin_text` on its stdin and `environment` added to its own.
inline CommandResult runCommand(const std::string& program, const std::vector<std::string>& args,
                                const CommandLimits& limits = {}, const std::string& stdin_text = "",
                                const std::map<std::string, std::string>& environment = {}) {
  ScratchDirectory io;
  const std::string in_file = io / "stdin", out_file = io / "stdout", err_file = io / "stderr";
  writeWholeFile(in_file, stdin_text);
  const auto start = std::chrono::steady_clock::now();
  const pid_t child = ::fork();
  if (child < 0) throw std::runtime_error("fork failed");
  if (child == 0) {
    const int in = ::open(in_file.c_str(), O_RDONLY);
    const int out = ::open(out_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    const int err = ::open(err_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (in < 0 || out < 0 || err < 0) ::_exit(125);
    ::dup2(in, 0);
    ::dup2(out, 1);
    ::dup2(err, 2);
    ::setpgid(0, 0);
    if (limits.address_space_bytes > 0) {
      const rlimit as{limits.address_space_bytes, limits.address_space_bytes};
      ::setrlimit(RLIMIT_AS, &as);
    }
    if (limits.file_size_bytes > 0) {
      // SIGXFSZ keeps its default action (terminate): aonav itself must ignore it so that a write
      // past the limit fails with EFBIG, as on a full disk, and is reported.
      ::signal(SIGXFSZ, SIG_DFL);
      const rlimit fsize{limits.file_size_bytes, limits.file_size_bytes};
      ::setrlimit(RLIMIT_FSIZE, &fsize);
    }
    for (const auto& [name, value] : environment) ::setenv(name.c_str(), value.c_str(), 1);
    std::vector<char*> argv;
    argv.push_back(const_cast<char*>(program.c_str()));
    for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    ::execv(program.c_str(), argv.data());
    ::_exit(127);
  }
  CommandResult result;
  int status = 0;
  while (true) {
    const pid_t done = ::waitpid(child, &status, WNOHANG);
    if (done == child) break;
    const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (elapsed > limits.seconds) {
      ::kill(-child, SIGKILL);
      ::kill(child, SIGKILL);
      ::waitpid(child, &status, 0);
      result.timed_out = true;
      break;
    }
    ::usleep(5000);
  }
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (WIFEXITED(status)) result.exit_code = WEXITSTATUS(status);
  if (WIFSIGNALED(status)) result.signal = WTERMSIG(status);
  result.out = readWholeFile(out_file);
  result.err = readWholeFile(err_file);
  return result;
}

/// Runs the aonav CLI.
inline CommandResult runAonav(const std::vector<std::string>& args, const CommandLimits& limits = {},
                              const std::string& stdin_text = "",
                              const std::map<std::string, std::string>& environment = {}) {
  return runCommand(aonavBinary(), args, limits, stdin_text, environment);
}

}  // namespace aonav::testing

/// A hostile input was refused as the README promises: exit 2, no signal, within its limit, and
/// stderr naming `needle` (a file, field or value).
#define EXPECT_REFUSED(result, needle)                                                          \
  do {                                                                                          \
    const ::aonav::testing::CommandResult& r_ = (result);                                      \
    EXPECT_FALSE(r_.timed_out) << r_.describe();                                                \
    EXPECT_EQ(r_.signal, 0) << r_.describe();                                                   \
    EXPECT_EQ(r_.exit_code, 2) << r_.describe();                                                \
    EXPECT_NE(r_.err.find(needle), std::string::npos) << "stderr lacks \"" << (needle) << "\": " \
                                                      << r_.describe();                         \
  } while (false)

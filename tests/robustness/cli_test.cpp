// SPDX-License-Identifier: Apache-2.0
// Robustness: cli. Filled in by issue 11.
#include <gtest/gtest.h>

#include "command_runner.hpp"

namespace aonav::testing {
namespace {

// The runner itself must be able to see each kind of failure the suite looks for.
TEST(CommandRunner, SeesASignalATimeoutAndAnExitCode) {
  const CommandResult crashed = runCommand("/bin/sh", {"-c", "kill -SEGV $$"});
  EXPECT_EQ(crashed.signal, SIGSEGV) << crashed.describe();
  const CommandResult hung = runCommand("/bin/sh", {"-c", "sleep 30"}, CommandLimits{0.3, 0, 0});
  EXPECT_TRUE(hung.timed_out);
  EXPECT_LT(hung.seconds, 5.0);
  const CommandResult exited = runCommand("/bin/sh", {"-c", "echo hello >&2; exit 2"});
  EXPECT_REFUSED(exited, "hello");
}

TEST(CommandRunner, CapsTheChildsAddressSpace) {
  // python allocating 3 GiB under a 1 GiB cap dies with MemoryError (exit 1), not after using it.
  const CommandResult r = runCommand("/usr/bin/env", {"python3", "-c", "b = bytearray(3 << 30)"},
                                     CommandLimits{20.0, 1ull << 30, 0});
  EXPECT_NE(r.exit_code, 0) << r.describe();
  EXPECT_NE(r.err.find("MemoryError"), std::string::npos) << r.describe();
}

}  // namespace
}  // namespace aonav::testing

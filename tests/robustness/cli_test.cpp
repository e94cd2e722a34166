// SPDX-License-Identifier: Apache-2.0
// Robustness: cli. Filled in by issue 11.
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include <sys/stat.h>

#include <nlohmann/json.hpp>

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

// Hostile CLI input (issue 11): each run under a time limit and a 2 GiB address-space cap, and
// each refusal must be exit 2 naming the option, file, field or value.
CommandLimits hostile() { return CommandLimits{30.0, 2ull << 30, 0}; }

const std::vector<std::string> kCommands = {"map",     "check", "repair",  "actions", "demo",    "bench",
                                            "render",  "episodes", "metrics", "propose", "run", "compare",
                                            "merge",   "regress", "corpus",  "config"};

TEST(Cli, EveryCommandsHelpExitsZero) {
  const CommandResult top = runAonav({"--help"}, hostile());
  EXPECT_EQ(top.exit_code, 0) << top.describe();
  for (const std::string& command : kCommands) {
    EXPECT_NE(top.out.find(command), std::string::npos) << "aonav --help lacks " << command;
    const CommandResult r = runAonav({command, "--help"}, hostile());
    EXPECT_EQ(r.exit_code, 0) << command << ": " << r.describe();
    EXPECT_NE(r.out.find("Usage"), std::string::npos) << command << ": " << r.out;
  }
}

TEST(Cli, EveryMissingRequiredOptionIsNamed) {
  // The first required option of each command that has one (as its --help lists them).
  const std::vector<std::pair<std::string, std::string>> required = {
      {"map", "--frames"},      {"check", "--map"},       {"repair", "--map"},         {"actions", "--path"},
      {"render", "--scene"},    {"metrics", "--episodes"}, {"propose", "--observation"}, {"merge", "dirs"},
      {"regress", "paths"},     {"corpus", "--out"},      {"config", "--print"}};
  for (const auto& [command, option] : required) {
    const CommandResult r = runAonav({command}, hostile());
    EXPECT_REFUSED(r, option);
    EXPECT_NE(r.err.find("aonav " + command), std::string::npos) << r.describe();
  }
}

TEST(Cli, UnknownCommandIsNamed) {
  EXPECT_REFUSED(runAonav({"no-such-command"}, hostile()), "unknown command 'no-such-command'");
}

TEST(Cli, NonFiniteOrAbsurdAgentPoseIsRefused) {
  ScratchDirectory dir;
  for (const std::string pose : {"nan 0 0 0", "0 inf 0 0", "1e300 0 0 0", "0 0 0 -nan", "1e400 0 0 0"}) {
    const CommandResult r = runAonav({"render", "--scene", "builtin:1", "--agent-pose", pose, "--view-size", "32",
                                      "--out", dir / "views"},
                                     hostile());
    EXPECT_REFUSED(r, "--agent-pose");
  }
}

TEST(Cli, ActionsRefuseANonFinitePose) {
  ScratchDirectory dir;
  writeWholeFile(dir / "path.json", R"({"points": [[0, 0, 0], [2, 0, 0]]})");
  for (const std::string pose : {"nan 0 0 0", "0 0 0 inf", "1e300 0 0 0"}) {
    const CommandResult r = runAonav({"actions", "--path", dir / "path.json", "--pose", pose}, hostile());
    EXPECT_REFUSED(r, "--pose");
    EXPECT_EQ(r.out.find("null"), std::string::npos) << r.out.substr(0, 400);
  }
}

TEST(Cli, ActionsRefuseAnAbsurdPathByPoint) {
  ScratchDirectory dir;
  writeWholeFile(dir / "far.json", R"({"points": [[0, 0, 0], [1e100, 0, 0]]})");
  const CommandResult r = runAonav({"actions", "--path", dir / "far.json", "--pose", "0 0 0 0"}, hostile());
  EXPECT_REFUSED(r, "path[1]");
  EXPECT_NE(r.err.find("far.json"), std::string::npos) << r.describe();
}

TEST(Cli, ActionsStateTheirTruncationAndEndDistance) {
  // 10 km at 0.25 m a step is 40000 steps: far beyond max_actions (500), so the answer must say so.
  ScratchDirectory dir;
  writeWholeFile(dir / "long.json", R"({"points": [[0, 0, 0], [10000, 0, 0]]})");
  const CommandResult r = runAonav({"actions", "--path", dir / "long.json", "--pose", "0 0 0 0"}, hostile());
  ASSERT_EQ(r.exit_code, 0) << r.describe();
  EXPECT_NE(r.out.find("\"truncated\": true"), std::string::npos) << r.out.substr(r.out.size() - 300);
  EXPECT_NE(r.out.find("\"end_distance_m\""), std::string::npos) << r.out.substr(r.out.size() - 300);
  EXPECT_EQ(r.out.find("null"), std::string::npos);
}

TEST(Cli, RenderRefusesADepthOutThatIsNotPng) {
  ScratchDirectory dir;
  writeWholeFile(dir / "pose.txt", "1 0 0 0\n0 1 0 0\n0 0 1 1\n0 0 0 1\n");
  const CommandResult r = runAonav({"render", "--scene", "builtin:1", "--intrinsics", "32 32 15.5 15.5 32 32",
                                    "--pose-file", dir / "pose.txt", "--depth-out", dir / "depth.jpg2"},
                                   hostile());
  EXPECT_REFUSED(r, "--depth-out");
  EXPECT_NE(r.err.find("depth.jpg2"), std::string::npos) << r.describe();
}

TEST(Cli, RenderRefusesAHugeCameraByItsLimit) {
  ScratchDirectory dir;
  writeWholeFile(dir / "pose.txt", "1 0 0 0\n0 1 0 0\n0 0 1 1\n0 0 0 1\n");
  const auto render = [&](const std::string& intrinsics) {
    return runAonav({"render", "--scene", "builtin:1", "--intrinsics", intrinsics, "--pose-file",
                     dir / "pose.txt", "--depth-out", dir / "depth.png"},
                    hostile());
  };
  EXPECT_REFUSED(render("100 100 50 50 100000 100000"), "--intrinsics");    // 10^10 pixels
  EXPECT_REFUSED(render("100 100 50 50 32768 32768"), "kMaxCameraPixels");  // each side allowed, not both
  EXPECT_REFUSED(render("100 100 50 50 1e10 1"), "--intrinsics");
}

TEST(Cli, AnOutFolderThatIsAFileIsRefused) {
  ScratchDirectory dir;
  writeWholeFile(dir / "file", "not a folder");
  EXPECT_REFUSED(runAonav({"render", "--scene", "builtin:1", "--view-size", "32", "--out", dir / "file"}, hostile()),
                 "--out");
  EXPECT_REFUSED(runAonav({"corpus", "--out", dir / "file"}, hostile()), "--out");
}

TEST(Cli, RegressWalksPastSymlinkLoops) {
  ScratchDirectory dir;
  std::filesystem::create_directories(dir / "cases/deeper");
  std::filesystem::create_symlink("loop", dir / "cases/loop");     // resolves to itself
  std::filesystem::create_symlink("..", dir / "cases/deeper/up");  // a folder cycle
  const CommandResult r = runAonav({"regress", dir / "cases", "--report", dir / "report.json"}, hostile());
  EXPECT_REFUSED(r, "holds no case");
  EXPECT_NE(r.err.find(dir / "cases"), std::string::npos) << r.describe();
}

// Episodes of builtin:1 and one prediction file per hostile content.
class CliMetrics : public ::testing::Test {
 protected:
  void SetUp() override {
    const CommandResult made =
        runAonav({"episodes", "--scene", "builtin:1", "--n", "1", "--out", dir_ / "e.json"}, hostile());
    ASSERT_EQ(made.exit_code, 0) << made.describe();
    const std::string text = readWholeFile(dir_ / "e.json");
    const size_t key = text.find("\"episode_id\"");
    ASSERT_NE(key, std::string::npos);
    const size_t open = text.find_first_not_of(" :", key + 12);
    const size_t close = text.find_first_of(",}", open);
    id_ = text.substr(open, close - open);  // as written: a JSON number or string
    if (id_.front() != '"') id_ = "\"" + id_ + "\"";
    const auto episodes = nlohmann::json::parse(text, nullptr, false);
    ASSERT_TRUE(episodes.is_object());
    start_ = episodes["episodes"][0]["start_position"].dump();  // Habitat frame, as predictions are
  }
  CommandResult metrics(const std::string& steps) {
    writeWholeFile(dir_ / "pred.json", "{" + id_ + ": " + steps + "}");
    return runAonav({"metrics", "--episodes", dir_ / "e.json", "--pred", dir_ / "pred.json", "--scene", "builtin:1"},
                    hostile());
  }
  ScratchDirectory dir_;
  std::string id_;
  std::string start_;
};

TEST_F(CliMetrics, PredictionFieldsOfTheWrongTypeAreNamed) {
  EXPECT_REFUSED(metrics(R"([{"position": [0, 0, 0], "stop": "yes"}])"), ".stop");
  EXPECT_REFUSED(metrics(R"([{"position": ["a", 0, 0]}])"), ".position");
  EXPECT_REFUSED(metrics(R"([{"position": [0, 0, 0], "heading": "north"}])"), ".heading");
  EXPECT_REFUSED(metrics(R"([{"position": [0, 0, 0], "collided": 1}])"), ".collided");
  EXPECT_REFUSED(metrics(R"(["step"])"), "[0]");
  EXPECT_REFUSED(metrics(R"([{"position": [1e400, 0, 0]}])"), "pred.json");
  EXPECT_REFUSED(metrics(R"([{"heading": 0}])"), "position");
}

TEST_F(CliMetrics, AFinalPositionWithNoGeodesicIsRefusedNotPrintedAsNull) {
  // 10 km off the scene: no navmesh path to the goal, so the navigation error is undefined.
  const CommandResult r =
      metrics("[{\"position\": " + start_ + R"(}, {"position": [10000, 0, 10000], "stop": true}])");
  EXPECT_REFUSED(r, "[1].position");
  EXPECT_EQ(r.out.find("null"), std::string::npos) << r.out;
}

// Found by the hostile-input campaign: a single step at the goal, never at the start, scored SR 1.
TEST_F(CliMetrics, ATrajectoryThatDoesNotBeginAtTheStartIsRefused) {
  EXPECT_REFUSED(metrics(R"([{"position": [40, 0, 40], "stop": true}])"), "from the episode's start");
  const CommandResult stopped_at_start = metrics("[{\"position\": " + start_ + ", \"stop\": true}]");
  ASSERT_EQ(stopped_at_start.exit_code, 0) << stopped_at_start.describe();
  const auto answer = nlohmann::json::parse(stopped_at_start.out, nullptr, false);
  ASSERT_TRUE(answer.is_object()) << stopped_at_start.out;
  EXPECT_EQ(answer["aggregate"]["sr"].get<double>(), 0.0) << "generated episodes are at least 4 m long";
}

TEST(Cli, FramesWhollyOutsideTheMapAreRefused) {
  // One real depth frame of builtin:1, taken by a camera standing at x = 1637 m looking along +x:
  // the map's addressable volume ends at 1638.4 m (2^15 voxels of 5 cm), so with depths read five
  // times longer every return lies outside it (yet within max range).
  ScratchDirectory dir;
  const std::string pose = "0 0 1 3\n-1 0 0 3\n0 -1 0 1.2\n0 0 0 1\n";  // camera looking along +x
  writeWholeFile(dir / "pose.txt", pose);
  std::filesystem::create_directories(dir / "frames/seq-01");
  const CommandResult shot =
      runAonav({"render", "--scene", "builtin:1", "--intrinsics", "32 32 15.5 15.5 32 32", "--pose-file",
                dir / "pose.txt", "--depth-out", dir / "frames/seq-01/frame-000000.depth.png"},
               hostile());
  ASSERT_EQ(shot.exit_code, 0) << shot.describe();
  ASSERT_EQ(shot.out.find("\"pixels_with_surface\": 0"), std::string::npos) << shot.out;
  writeWholeFile(dir / "frames/seq-01/frame-000000.pose.txt", "0 0 1 1637\n-1 0 0 0\n0 -1 0 0\n0 0 0 1\n");
  writeWholeFile(dir / "frames/camera-intrinsics.txt", "32 0 15.5\n0 32 15.5\n0 0 1\n");
  const CommandResult r = runAonav({"map", "--frames", dir / "frames", "--out", dir / "map.bt", "--depth-scale",
                                    "0.005", "--max-range", "20"},
                                   hostile());
  EXPECT_REFUSED(r, "nothing was inserted");
  EXPECT_NE(r.err.find("outside the map"), std::string::npos) << r.describe();
  EXPECT_FALSE(std::filesystem::exists(dir / "map.bt"));
  // The same frame at its true scale is a map, with its count stated.
  const CommandResult good = runAonav({"map", "--frames", dir / "frames", "--out", dir / "good.bt"}, hostile());
  ASSERT_EQ(good.exit_code, 0) << good.describe();
  EXPECT_NE(good.out.find("\"points_inserted\""), std::string::npos) << good.out;
}

TEST(Cli, ExceptionsFromAnyLayerExitTwoNamingTheInput) {
  // A folder given as the config file: whichever layer notices, the answer is exit 2 naming it.
  ScratchDirectory dir;
  std::filesystem::create_directories(dir / "conf");
  EXPECT_REFUSED(runAonav({"config", "--print", "--config", dir / "conf"}, hostile()), dir / "conf");
}

// A credential pasted under a misspelt --set key is named by the key only, never echoed.
TEST(Cli, AMisspeltSetKeyIsNamedWithoutEchoingItsValue) {
  const std::string secret = "sk-proj-Zq8xT3vN5bW1mK7pR2cY9dL4fH6jS0aE";
  const CommandResult r = runAonav({"config", "--print", "--set", "llm.low.api_kee=" + secret}, hostile());
  EXPECT_REFUSED(r, "llm.low.api_kee");
  EXPECT_EQ(r.err.find("Zq8xT3vN"), std::string::npos) << r.err;
  EXPECT_EQ(r.out.find("Zq8xT3vN"), std::string::npos) << r.out;
  // The same key pasted without "key=" at all.
  const CommandResult bare = runAonav({"config", "--print", "--set", secret}, hostile());
  EXPECT_REFUSED(bare, "--set");
  EXPECT_EQ(bare.err.find("Zq8xT3vN"), std::string::npos) << bare.err;
  // And pasted as the value of another key: the key is named, the value is not printed.
  const CommandResult value = runAonav({"config", "--print", "--set", "llm.low.provider=" + secret}, hostile());
  EXPECT_REFUSED(value, "llm.low.provider");
  EXPECT_EQ(value.err.find("Zq8xT3vN"), std::string::npos) << value.err;
}

// Opening a FIFO blocks until a writer comes and a device never ends: every whole-file reader
// refuses what is not a regular file at once.
TEST(Cli, AFifoOrADeviceGivenAsAnInputFileIsRefusedAtOnce) {
  ScratchDirectory dir;
  const std::string fifo = dir / "pipe";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0644), 0);
  const CommandLimits quick{8.0, 2ull << 30, 0};
  EXPECT_REFUSED(runAonav({"actions", "--path", fifo, "--pose", "0 0 0 0"}, quick), "not a regular file");
  EXPECT_REFUSED(runAonav({"config", "--print", "--config", fifo}, quick), "not a regular file");
  EXPECT_REFUSED(runAonav({"config", "--print", "--set", "executive.tree=" + fifo}, quick), "not a regular file");
  EXPECT_REFUSED(runAonav({"actions", "--path", "/dev/zero", "--pose", "0 0 0 0"}, quick), "/dev/zero");
  // A case folder whose case.yaml is a FIFO is an erroneous case (regress exits 1), not a hang.
  std::filesystem::create_directories(dir / "cases/c1");
  ASSERT_EQ(::mkfifo((dir / "cases/c1/case.yaml").c_str(), 0644), 0);
  const CommandResult r = runAonav({"regress", dir / "cases", "--report", dir / "report.json"}, quick);
  EXPECT_FALSE(r.timed_out) << r.describe();
  EXPECT_EQ(r.exit_code, 1) << r.describe();
  EXPECT_NE(r.out.find("not a regular file"), std::string::npos) << r.out;
}

// Under a file-size limit (ulimit -f) a write fails with EFBIG and is reported; aonav is not
// killed by SIGXFSZ, which the runner leaves at its default action.
TEST(Cli, AFileSizeLimitIsAnErrorNamingTheFileNotASignal) {
  ScratchDirectory dir;
  const CommandResult r = runAonav({"render", "--scene", "builtin:1", "--seed", "1", "--out", dir / "views",
                                    "--view-size", "64"},
                                   CommandLimits{30.0, 4ull << 30, 2000});
  EXPECT_REFUSED(r, dir / "views");
  EXPECT_NE(r.err.find("File too large"), std::string::npos) << r.describe();
}

}  // namespace
}  // namespace aonav::testing

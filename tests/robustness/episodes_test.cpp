// SPDX-License-Identifier: Apache-2.0
// Robustness: episode files. Hostile R2R-CE episode files (.json, .json.gz) given to the commands
// that read them (`episodes --info`, `metrics --episodes`, `run --episodes`) must be refused with
// exit 2 naming the file, never a crash, within a time limit and an address-space cap.
#include <gtest/gtest.h>

#include <zlib.h>

#include "command_runner.hpp"

namespace aonav::testing {
namespace {

// One gzip member holding `bytes` zeros (deflate shrinks zeros about 1000-fold).
std::string gzipZeros(size_t bytes) {
  const std::string zeros(bytes, '\0');
  z_stream z{};
  if (deflateInit2(&z, Z_BEST_COMPRESSION, Z_DEFLATED, 15 + 16, 9, Z_DEFAULT_STRATEGY) != Z_OK) {
    throw std::runtime_error("deflateInit2");
  }
  std::string out(deflateBound(&z, static_cast<uLong>(bytes)), '\0');
  z.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(zeros.data()));
  z.avail_in = static_cast<uInt>(zeros.size());
  z.next_out = reinterpret_cast<Bytef*>(out.data());
  z.avail_out = static_cast<uInt>(out.size());
  if (deflate(&z, Z_FINISH) != Z_STREAM_END) throw std::runtime_error("deflate");
  out.resize(z.total_out);
  deflateEnd(&z);
  return out;
}

std::string oneEpisode() {
  return R"({"episodes": [{"episode_id": 1, "scene_id": "builtin:1", "start_position": [1, 0, -1],
            "start_rotation": [0, 0, 0, 1], "goals": [{"position": [2, 0, -2], "radius": 3.0}],
            "reference_path": [[1, 0, -1], [2, 0, -2]], "instruction": {"instruction_text": "go"},
            "info": {"geodesic_distance": 1.4}}]})";
}

class EpisodeFiles : public ::testing::Test {
 protected:
  std::string write(const std::string& name, const std::string& bytes) {
    const std::string file = dir_ / name;
    writeWholeFile(file, bytes);
    return file;
  }
  CommandResult info(const std::string& file, CommandLimits limits = CommandLimits{20.0, 2ull << 30, 0}) {
    return runAonav({"episodes", "--info", file}, limits);
  }
  ScratchDirectory dir_;
};

// The control: the hand-written file reads.
TEST_F(EpisodeFiles, TheHandWrittenFileReads) {
  const CommandResult r = info(write("one.json", oneEpisode()));
  EXPECT_EQ(r.exit_code, 0) << r.describe();
  EXPECT_NE(r.out.find("\"episodes\": 1"), std::string::npos) << r.out;
}

TEST_F(EpisodeFiles, AHundredThousandDeepArrayIsRefused) {
  const std::string deep = std::string(100000, '[') + std::string(100000, ']');
  for (const std::string& text : {R"({"episodes": [], "instruction_vocab": )" + deep + "}",
                                  R"({"episodes": [{"episode_id": 1, "x": )" + deep + "}]}", deep}) {
    const std::string file = write("deep.json", text);
    EXPECT_REFUSED(info(file), file);
    EXPECT_REFUSED(runAonav({"metrics", "--episodes", file, "--pred", file, "--scene", "builtin:1"},
                            CommandLimits{20.0, 2ull << 30, 0}),
                   file);
  }
}

TEST_F(EpisodeFiles, AGroundTruthFileNestedTooDeepIsRefused) {
  const std::string episodes = write("one.json", oneEpisode());
  const std::string pred = write("pred.json", R"({"1": [{"position": [1, 0, -1], "stop": true}]})");
  const std::string gt = write("gt.json", R"({"1": {"locations": )" + std::string(100000, '[') +
                                              std::string(100000, ']') + "}}");
  const CommandResult r = runAonav(
      {"metrics", "--episodes", episodes, "--pred", pred, "--gt", gt, "--scene", "builtin:1"},
      CommandLimits{60.0, 2ull << 30, 0});
  EXPECT_REFUSED(r, gt);
}

// About 3.7 GiB of zeros in 60 concatenated gzip members, a ~4 MB file: the reader must stop at
// its limit instead of inflating all of it. The limit is lowered to 64 MiB through its config key
// to keep the test fast (at the 1 GiB default the same file is refused after ~1 GiB inflated).
TEST_F(EpisodeFiles, AGzipBombStopsInflatingAtTheLimit) {
  const std::string member = gzipZeros(64u << 20);
  std::string bomb;
  for (int i = 0; i < 60; ++i) bomb += member;
  ASSERT_LT(bomb.size(), 8u << 20);
  const std::string file = write("bomb.json.gz", bomb);
  const CommandResult r = runAonav({"run", "--episodes", file, "--out", dir_ / "run", "--set",
                                    "sim.max_episode_file_bytes=67108864"},
                                   CommandLimits{20.0, 2ull << 30, 0});
  EXPECT_REFUSED(r, file + ": more than sim.max_episode_file_bytes = 67108864 bytes (after gunzip; stopped inflating");
  EXPECT_LT(r.seconds, 10.0);
}

TEST_F(EpisodeFiles, TheEpisodeFileLimitIsTheConfigKeyInRun) {
  const std::string file = write("one.json", oneEpisode());
  const CommandResult r = runAonav({"run", "--episodes", file, "--out", dir_ / "run", "--set",
                                    "sim.max_episode_file_bytes=100"},
                                   CommandLimits{60.0, 4ull << 30, 0});
  EXPECT_REFUSED(r, file);
  EXPECT_REFUSED(r, "sim.max_episode_file_bytes");
}

TEST_F(EpisodeFiles, CorruptGzipIsRefused) {
  std::string gz = gzipZeros(1 << 20);
  gz[gz.size() / 2] = static_cast<char>(gz[gz.size() / 2] ^ 0x55);
  const std::string file = write("corrupt.json.gz", gz.substr(0, gz.size() - 4));
  EXPECT_REFUSED(info(file), file);
}

}  // namespace
}  // namespace aonav::testing

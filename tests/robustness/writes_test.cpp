// SPDX-License-Identifier: Apache-2.0
// Robustness: writes (issue 11, items 1, 9, 10). A full disk, a file-size limit, two runs on one
// folder and damaged results files: every failed write is exit 2 naming the file, nothing written
// before is lost, and every episode ends up with exactly one complete result row.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/mount.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <regex>
#include <set>
#include <thread>

#include <nlohmann/json.hpp>

#include "command_runner.hpp"
#include "support/shared_data.hpp"

namespace aonav::testing {
namespace {

namespace fs = std::filesystem;

// Small, quick runs of the built-in scene.
std::vector<std::string> runArgs(const std::string& out, int episodes) {
  return {"run",   "--out", out, "--set", "run.episodes=" + std::to_string(episodes), "--set", "sim.view_size=64",
          "--set", "executive.max_decisions=1"};
}

std::vector<std::string> with(std::vector<std::string> args, const std::vector<std::string>& more) {
  args.insert(args.end(), more.begin(), more.end());
  return args;
}

std::vector<std::string> linesOf(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) lines.push_back(line);
  return lines;
}

// A complete result row as aonav writes it (one JSON object per line, keys in nlohmann's sorted
// order): judged here by its shape, independently of aonav's own reader.
bool isCompleteRow(const std::string& line) {
  static const std::regex row(
      R"re(^\{"arm":"(off|check|repair)","episode_id":"[^"]+","llm_error":"(?:[^"\\]|\\.)*","llm_failed_steps":[0-9]+,)re"
      R"re("metrics":\{.*"steps":[-0-9.e+]+\},"scene_id":"[^"]*",)re"
      R"re("seconds":[-0-9.e+]+,(?:"setup_sha256":"[0-9a-f]{64}",)?)re"
      R"re("stats":\{.*"usable_candidates":[-0-9.e+]+,"validator":\{[^{}]*\}\},)re"
      R"re("status":"(ok|llm_failed)","stopped":(true|false),)re"
      R"re("tree_status":"[A-Z_]+"\}$)re");
  return std::regex_match(line, row);
}

std::string episodeOf(const std::string& line) {
  static const std::regex id(R"re("episode_id":"([^"]+)")re");
  std::smatch m;
  return std::regex_search(line, m, id) ? m[1].str() : "";
}

// Episode id -> number of complete rows; fails the test on any line that is not one.
std::map<std::string, int> completeRows(const fs::path& results, bool allow_other_lines = false) {
  std::map<std::string, int> rows;
  const std::string text = readWholeFile(results);
  EXPECT_TRUE(text.empty() || text.back() == '\n') << results << " ends in a torn line";
  for (const std::string& line : linesOf(text)) {
    if (isCompleteRow(line)) {
      ++rows[episodeOf(line)];
    } else if (!allow_other_lines) {
      ADD_FAILURE() << results << " holds a line that is not a complete row: " << line.substr(0, 200);
    }
  }
  return rows;
}

std::vector<std::string> leftoverTemporaries(const fs::path& folder) {
  std::vector<std::string> found;
  if (!fs::is_directory(folder)) return found;
  for (const auto& entry : fs::recursive_directory_iterator(folder)) {
    if (entry.path().filename().string().find(".tmp") != std::string::npos) found.push_back(entry.path().string());
  }
  return found;
}

// --- results.jsonl, maps and every other file under a file-size limit (EFBIG, as on a full disk) ---

TEST(Writes, AResultRowThatCannotBeWrittenIsExitTwoNamingResultsAndKeepsTheRowsBefore) {
  ScratchDirectory dir;
  const std::string out = dir / "run";
  // Episode 1 of 3 first (the shard), so the resumed run has two left.
  const CommandResult first = runAonav(with(runArgs(out, 3), {"--shard", "0/3"}));
  ASSERT_EQ(first.exit_code, 0) << first.describe();
  const fs::path results = fs::path(out) / "results.jsonl";
  ASSERT_EQ(completeRows(results).size(), 1u);
  // Pad results.jsonl with complete rows of episodes that do not exist, so it is the largest file
  // of the run; a file-size cap just above its size then fails only its next append.
  const std::string row = linesOf(readWholeFile(results)).front();
  std::string padded = readWholeFile(results);
  for (int i = 0; padded.size() < 400000; ++i) {
    padded += std::regex_replace(row, std::regex(R"re("episode_id":"[^"]+")re"), "\"episode_id\":\"padding-" + std::to_string(i) + "\"") + "\n";
  }
  writeWholeFile(results, padded);
  CommandLimits limits;
  limits.file_size_bytes = padded.size() + 200;  // less than one more row
  const CommandResult second = runAonav(runArgs(out, 3), limits);
  EXPECT_REFUSED(second, results.string());
  EXPECT_EQ(readWholeFile(results), padded) << "rows written before were changed, or a partial row was left";
  EXPECT_TRUE(leftoverTemporaries(out).empty());
}

TEST(Writes, ARunThatCannotWriteAnyFileIsExitTwoNamingAFileOfTheRun) {
  ScratchDirectory dir;
  const std::string out = dir / "run";
  CommandLimits limits;
  limits.file_size_bytes = 3000;  // smaller than the config, the pictures and the episodes file
  const CommandResult result = runAonav(runArgs(out, 2), limits);
  EXPECT_REFUSED(result, out);
  if (fs::exists(fs::path(out) / "results.jsonl")) completeRows(fs::path(out) / "results.jsonl");
  EXPECT_TRUE(leftoverTemporaries(out).empty());
}

TEST(Writes, AMapThatCannotBeWrittenIsExitTwoNamingItAndTheOldMapStaysWhole) {
  AONAV_REQUIRE_SHARED_DATA(frames, "sun3d_3dmatch");  // the real frames; skipped where they are absent
  // The new maps of these frames: about 920 KB (.ot) and 45 KB (.bt, pruned).
  for (const auto& [ext, cap] : std::vector<std::pair<std::string, std::uint64_t>>{{".ot", 100000}, {".bt", 30000}}) {
    ScratchDirectory dir;
    const std::string map = dir / ("x" + ext);
    const std::string old_map(cap / 2, 'o');
    writeWholeFile(map, old_map);
    CommandLimits limits;
    limits.file_size_bytes = cap;  // the new map is larger
    const CommandResult result = runAonav({"map", "--frames", frames, "--out", map}, limits);
    EXPECT_REFUSED(result, map);
    EXPECT_EQ(readWholeFile(map), old_map) << ext << ": the old map was damaged";
    EXPECT_TRUE(leftoverTemporaries(dir.path()).empty()) << ext;
    // Without the cap the new map replaces the old one whole.
    const CommandResult unlimited = runAonav({"map", "--frames", frames, "--out", map});
    EXPECT_EQ(unlimited.exit_code, 0) << unlimited.describe();
    EXPECT_GT(fs::file_size(map), cap) << ext;
  }
}

// --- a real full disk: a 2 MB tmpfs ---

class FullDisk : public ::testing::Test {
 protected:
  void SetUp() override {
    mount_point_ = scratch_.path() / "disk";
    fs::create_directories(mount_point_);
    if (::mount("tmpfs", mount_point_.c_str(), "tmpfs", 0, "size=2m") != 0) {
      GTEST_SKIP() << "cannot mount a 2 MB tmpfs at " << mount_point_ << " (" << std::strerror(errno)
                   << "; needs root or CAP_SYS_ADMIN); the file-size-limit tests cover the same paths";
    }
    mounted_ = true;
  }
  void TearDown() override {
    if (mounted_) ::umount2(mount_point_.c_str(), MNT_DETACH);
  }
  // Fills the disk with whole pages, then frees `keep` bytes (a multiple of the 4096-byte page).
  void fillLeaving(std::uint64_t keep) {
    const fs::path filler = mount_point_ / "filler";
    const int fd = ::open(filler.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    ASSERT_GE(fd, 0);
    const std::string page(kPage, 'f');
    std::uint64_t size = 0;
    while (::write(fd, page.data(), page.size()) == static_cast<ssize_t>(page.size())) size += kPage;
    ASSERT_EQ(::ftruncate(fd, static_cast<off_t>(size > keep ? size - keep : 0)), 0);
    ::close(fd);
  }
  static std::uint64_t pages(std::uint64_t bytes) { return (bytes + kPage - 1) / kPage * kPage; }
  static constexpr std::uint64_t kPage = 4096;
  ScratchDirectory scratch_;
  fs::path mount_point_;
  bool mounted_ = false;
};

TEST_F(FullDisk, AMapOnAFullDiskIsExitTwoNamingItAndTheOldMapStaysWhole) {
  AONAV_REQUIRE_SHARED_DATA(frames, "sun3d_3dmatch");  // the real frames; skipped where they are absent
  const std::string map = (mount_point_ / "x.ot").string();
  const std::string old_map(100000, 'o');
  writeWholeFile(map, old_map);
  fillLeaving(200000);  // less than the new map
  const CommandResult result = runAonav({"map", "--frames", frames, "--out", map});
  EXPECT_REFUSED(result, map);
  EXPECT_NE(result.err.find(std::strerror(ENOSPC)), std::string::npos) << result.describe();
  EXPECT_EQ(readWholeFile(map), old_map);
  EXPECT_TRUE(leftoverTemporaries(mount_point_).empty());
}

TEST_F(FullDisk, ARunOnAFullDiskIsExitTwoNamingAFileAndKeepsTheRowsBefore) {
  const std::string out = (mount_point_ / "run").string();
  const CommandResult first = runAonav(with(runArgs(out, 4), {"--shard", "0/4"}));
  ASSERT_EQ(first.exit_code, 0) << first.describe();
  const fs::path results = fs::path(out) / "results.jsonl";
  const std::string before = readWholeFile(results);
  ASSERT_EQ(completeRows(results).size(), 1u);
  fillLeaving(0);
  const CommandResult second = runAonav(runArgs(out, 4));
  EXPECT_REFUSED(second, out);
  EXPECT_NE(second.err.find(std::strerror(ENOSPC)), std::string::npos) << second.describe();
  EXPECT_EQ(readWholeFile(results).substr(0, before.size()), before);
  completeRows(results);
}

TEST_F(FullDisk, TheCoreDemoOnAFullDiskIsExitTwoNamingTheFileThatDidNotFit) {
  const std::string out = (mount_point_ / "demo").string();
  const std::vector<std::string> demo = {"demo", "--core", "--out", out, "--view-size", "64"};
  const CommandResult sized = runAonav(demo);
  ASSERT_EQ(sized.exit_code, 0) << sized.describe();
  const fs::path map = fs::path(out) / "map.bt", picture = fs::path(out) / "topdown.png",
                 svg = fs::path(out) / "topdown.svg", result = fs::path(out) / "result.json";
  const std::uint64_t room = pages(fs::file_size(map)) + pages(fs::file_size(picture)) + pages(fs::file_size(svg));
  fs::remove_all(out);
  fillLeaving(room);  // the map and the pictures fit, result.json (written last) does not
  const CommandResult full = runAonav(demo);
  EXPECT_REFUSED(full, result.string());
  EXPECT_FALSE(fs::exists(result));
  EXPECT_TRUE(leftoverTemporaries(out).empty());
}

// --- two runs on one folder ---

TEST(Writes, ASecondRunOnAFolderInUseIsRefusedAtOnceNamingTheFolderAndTheHoldersPid) {
  ScratchDirectory dir;
  const std::string out = dir / "run";
  const int episodes = 3;
  CommandResult first;
  std::thread holder([&] { first = runAonav(runArgs(out, episodes), CommandLimits{120.0}); });
  // Wait until the first run works in the folder (it generates and saves its episodes first).
  const auto start = std::chrono::steady_clock::now();
  while (!fs::exists(fs::path(out) / "episodes.json.gz") &&
         std::chrono::steady_clock::now() - start < std::chrono::seconds(30)) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  const bool first_still_running = !fs::exists(fs::path(out) / "results.jsonl") ||
                                   completeRows(fs::path(out) / "results.jsonl", true).size() < episodes;
  const CommandResult second = runAonav(runArgs(out, episodes));
  holder.join();
  ASSERT_TRUE(first_still_running) << "the first run ended before the second started: no overlap tested";
  EXPECT_REFUSED(second, out);
  EXPECT_LT(second.seconds, 5.0) << "the second run did not refuse at once";
  std::smatch pid;
  ASSERT_TRUE(std::regex_search(second.err, pid, std::regex(R"re(pid ([0-9]+))re"))) << second.err;
  EXPECT_NE(std::stoi(pid[1].str()), ::getpid()) << "names the test, not the holder";
  EXPECT_EQ(first.exit_code, 0) << first.describe();
  const auto rows = completeRows(fs::path(out) / "results.jsonl");
  EXPECT_EQ(rows.size(), static_cast<size_t>(episodes));
  for (const auto& [id, n] : rows) EXPECT_EQ(n, 1) << "episode " << id << " ran " << n << " times";
}

TEST(Writes, TheFolderLockDiesWithItsHolderEvenOnKillNine) {
  ScratchDirectory dir;
  const std::string out = dir / "run";
  // The runner SIGKILLs the child at its time limit, mid-run.
  const CommandResult killed = runAonav(runArgs(out, 20), CommandLimits{1.5});
  ASSERT_TRUE(killed.timed_out) << killed.describe();
  const CommandResult next = runAonav(with(runArgs(out, 20), {"--shard", "0/20"}));
  EXPECT_EQ(next.exit_code, 0) << next.describe();
}

// --- resume with damaged results ---

TEST(Writes, ResumeReRunsMalformedRowsAndCutsATornLastLineSoEachEpisodeHasOneRow) {
  ScratchDirectory dir;
  const std::string out = dir / "run";
  const int episodes = 4;
  const CommandResult first = runAonav(runArgs(out, episodes));
  ASSERT_EQ(first.exit_code, 0) << first.describe();
  const fs::path results = fs::path(out) / "results.jsonl";
  std::vector<std::string> lines = linesOf(readWholeFile(results));
  ASSERT_EQ(lines.size(), static_cast<size_t>(episodes));
  const std::string damaged_id = episodeOf(lines[1]), wrong_type_id = episodeOf(lines[2]), torn_id = episodeOf(lines[3]);
  // Line 2: the fields a naive reader looks at, nothing else. Line 3: an id of the wrong type.
  // Line 4: torn by a kill (no newline).
  lines[1] = "{\"episode_id\":\"" + damaged_id + "\",\"arm\":\"repair\"}";
  lines[2] = std::regex_replace(lines[2], std::regex(R"re("episode_id":"[^"]+")re"), "\"episode_id\":" + wrong_type_id);
  lines[3] = lines[3].substr(0, lines[3].size() / 2);
  writeWholeFile(results, lines[0] + "\n" + lines[1] + "\n" + lines[2] + "\n" + lines[3]);

  const CommandResult resumed = runAonav(runArgs(out, episodes));
  ASSERT_EQ(resumed.exit_code, 0) << resumed.describe();
  EXPECT_NE(resumed.err.find(results.string() + ":2"), std::string::npos) << resumed.err;
  EXPECT_NE(resumed.err.find(results.string() + ":3"), std::string::npos) << resumed.err;
  EXPECT_NE(resumed.err.find("torn"), std::string::npos) << resumed.err;
  EXPECT_NE(resumed.err.find("3 episode(s) to run"), std::string::npos) << resumed.err;
  const auto rows = completeRows(results, /*allow_other_lines=*/true);
  EXPECT_EQ(rows.size(), static_cast<size_t>(episodes));
  for (const std::string& id : {episodeOf(lines[0]), damaged_id, wrong_type_id, torn_id}) {
    EXPECT_EQ(rows.count(id) ? rows.at(id) : 0, 1) << "episode " << id;
  }
  for (const std::string& line : linesOf(readWholeFile(results))) {
    EXPECT_NE(line, lines[3]) << "the torn line is still there";
  }
  EXPECT_EQ(readWholeFile(results).back(), '\n');
}

// Found by the hostile-input campaign: rows with impossible values (SR 5, SPL -3) or of an episode
// the run does not have were counted, giving a summary SR of 2.5 at exit 0.
TEST(Writes, ResumeRefusesImpossibleRowsAndLeavesForeignEpisodesOutOfTheSummary) {
  ScratchDirectory dir;
  const std::string out = dir / "run";
  const CommandResult first = runAonav(runArgs(out, 2));
  ASSERT_EQ(first.exit_code, 0) << first.describe();
  const fs::path results = fs::path(out) / "results.jsonl";
  std::vector<std::string> lines = linesOf(readWholeFile(results));
  ASSERT_EQ(lines.size(), 2u);
  const std::string edited_id = episodeOf(lines[1]);
  lines[1] = std::regex_replace(lines[1], std::regex(R"re("sr":[-0-9.e+]+)re"), "\"sr\":5.0");
  const std::string foreign = std::regex_replace(lines[0], std::regex(R"re("episode_id":"[^"]+")re"),
                                                 "\"episode_id\":\"999\"");
  writeWholeFile(results, lines[0] + "\n" + lines[1] + "\n" + foreign + "\n");
  const CommandResult resumed = runAonav(runArgs(out, 2));
  ASSERT_EQ(resumed.exit_code, 0) << resumed.describe();
  EXPECT_NE(resumed.err.find(results.string() + ":2"), std::string::npos) << resumed.err;
  EXPECT_NE(resumed.err.find("metrics.sr = 5.0 is not in [0, 1]"), std::string::npos) << resumed.err;
  EXPECT_NE(resumed.err.find("episode 999 is not in this run's episodes"), std::string::npos) << resumed.err;
  const auto summary = nlohmann::json::parse(resumed.out, nullptr, false);  // stdout is the JSON answer only
  ASSERT_TRUE(summary.is_object()) << resumed.out;
  const std::string text = summary["summary"].dump();
  EXPECT_NE(text.find("\"episodes\":2"), std::string::npos) << text;
  const std::vector<std::string> after = linesOf(readWholeFile(results));
  ASSERT_EQ(after.size(), 4u) << "the edited episode ran again, once";
  EXPECT_EQ(episodeOf(after.back()), edited_id);
  EXPECT_EQ(after.back().find("\"sr\":5.0"), std::string::npos) << after.back();
}

TEST(Writes, MergeSkipsMalformedRowsNamingThemAndFailsWholeOnAFullDisk) {
  ScratchDirectory dir;
  const std::string run = dir / "run";
  ASSERT_EQ(runAonav(runArgs(run, 2)).exit_code, 0);
  const fs::path results = fs::path(run) / "results.jsonl";
  writeWholeFile(results, readWholeFile(results) + "{\"episode_id\":\"99\",\"arm\":\"repair\"}\n");
  const std::string merged = dir / "merged";
  const CommandResult merge = runAonav({"merge", run, "--out", merged});
  ASSERT_EQ(merge.exit_code, 0) << merge.describe();
  EXPECT_NE(merge.err.find(results.string() + ":3"), std::string::npos) << merge.err;
  const auto rows = completeRows(fs::path(merged) / "results.jsonl");
  EXPECT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows.count("99"), 0u);
  // A merge that cannot write its output is exit 2 and leaves the previous output whole.
  const std::string before = readWholeFile(fs::path(merged) / "results.jsonl");
  ASSERT_GT(before.size(), 1500u);
  CommandLimits limits;
  limits.file_size_bytes = 1200;  // room for the messages on stderr (a file under the same cap), not the output
  const CommandResult full = runAonav({"merge", run, "--out", merged}, limits);
  EXPECT_REFUSED(full, (fs::path(merged) / "results.jsonl").string());
  EXPECT_EQ(readWholeFile(fs::path(merged) / "results.jsonl"), before);
  EXPECT_TRUE(leftoverTemporaries(merged).empty());
}

// --- --shard parsed strictly ---

TEST(Writes, AShardThatIsNotIOfNIsRefusedByName) {
  ScratchDirectory dir;
  for (const std::string shard : {"", "0/1/2", "2/2", "a/b", "1/0", "1", "/2", "1/", "-1/2", "+1/2", " 1/2", "1/2 ",
                                  "1 /2", "0x1/2", "1.0/2", "18446744073709551617/18446744073709551618"}) {
    const std::string out = dir / "never";
    const CommandResult result = runAonav(with(runArgs(out, 1), {"--shard", shard}));
    EXPECT_REFUSED(result, "--shard");
    EXPECT_NE(result.err.find("--shard = " + shard), std::string::npos) << "\"" << shard << "\": " << result.err;
    EXPECT_FALSE(fs::exists(out)) << "\"" << shard << "\": the run wrote before refusing";
  }
}

}  // namespace
}  // namespace aonav::testing

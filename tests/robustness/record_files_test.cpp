// SPDX-License-Identifier: Apache-2.0
// Robustness: reads without bounds (issue 27 item 4). Every record file aonav reads (a run's
// results.jsonl, predictions.jsonl and decisions.jsonl on resume and merge, pseudolabels'
// labels.jsonl, a cassette) must be a regular file, at most 4 GiB, with lines of at most 64 MiB;
// and the --scenes-dir walk lists each real folder once, however many link paths lead to it.
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <filesystem>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "command_runner.hpp"

namespace aonav::testing {
namespace {

namespace fs = std::filesystem;

std::vector<std::string> runArgs(const std::string& out) {
  return {"run",
          "--out",
          out,
          "--set",
          "run.episodes=1",
          "--set",
          "sim.view_size=64",
          "--set",
          "executive.max_decisions=1"};
}

// Quick: the refusal comes before any episode runs; 2 GiB of address space, so a reader that
// grows a line from /dev/zero dies instead of taking the machine.
CommandLimits quick() { return CommandLimits{30.0, 2ull << 30, 0}; }

// Replaces `file` by a FIFO, a link to /dev/zero, or a folder.
void makeHostile(const fs::path& file, const std::string& kind) {
  fs::remove_all(file);
  if (kind == "fifo") {
    ASSERT_EQ(::mkfifo(file.c_str(), 0644), 0);
  } else if (kind == "zero") {
    fs::create_symlink("/dev/zero", file);
  } else {
    fs::create_directories(file);
  }
}

// Calls `check` with each record file of the run folder `run` (results, decisions, predictions)
// replaced in turn by each hostile kind of makeHostile, restoring the file after each call.
void forEachHostileRecordFile(const std::string& run, const std::function<void(const fs::path& file)>& check) {
  for (const std::string name : {"results.jsonl", "decisions.jsonl", "predictions.jsonl"}) {
    for (const std::string kind : {"fifo", "zero", "folder"}) {
      SCOPED_TRACE(name + " as a " + kind);
      const fs::path file = fs::path(run) / name;
      const std::string kept = readWholeFile(file);
      makeHostile(file, kind);
      check(file);
      fs::remove_all(file);
      writeWholeFile(file, kept);
    }
  }
}

// Found by the hostile-input campaign: results.jsonl linked to /dev/zero grew past 6 GiB, and a
// FIFO where a record file was expected blocked the run forever.
TEST(RecordFiles, ARunRefusesAFifoADeviceOrAFolderWhereItsRecordsShouldBe) {
  ScratchDirectory dir;
  const std::string out = dir / "run";
  const CommandResult first = runAonav(runArgs(out), CommandLimits{120.0});
  ASSERT_EQ(first.exit_code, 0) << first.describe();
  forEachHostileRecordFile(out, [&](const fs::path& file) {
    const CommandResult resumed = runAonav(runArgs(out), quick());
    EXPECT_REFUSED(resumed, file.string());
    EXPECT_NE(resumed.err.find("not a regular file"), std::string::npos) << resumed.describe();
  });
}

TEST(RecordFiles, AResultsLineOverTheLineCapIsRefusedNamingTheCap) {
  ScratchDirectory dir;
  const std::string out = dir / "run";
  writeWholeFile(fs::path(out) / "results.jsonl",
                 "{\"x\":\"" + std::string(65u << 20, 'x') + "\"}\n");
  const CommandResult r = runAonav(runArgs(out), quick());
  EXPECT_REFUSED(r, (fs::path(out) / "results.jsonl").string() + ": line 1");
  EXPECT_NE(r.err.find("the record line limit (64 MiB) = 67108864 bytes"), std::string::npos)
      << r.describe();
  EXPECT_LT(r.err.size(), 2000u) << "the line is not echoed";
}

TEST(RecordFiles, MergeRefusesAFifoADeviceOrAFolderAmongItsInputsNamingIt) {
  ScratchDirectory dir;
  const std::string run = dir / "run";
  ASSERT_EQ(runAonav(runArgs(run), CommandLimits{120.0}).exit_code, 0);
  forEachHostileRecordFile(run, [&](const fs::path& file) {
    const CommandResult merged = runAonav({"merge", run, "--out", dir / "merged"}, quick());
    EXPECT_REFUSED(merged, file.string());
    EXPECT_NE(merged.err.find("not a regular file"), std::string::npos) << merged.describe();
  });
}

TEST(RecordFiles, PseudolabelsRefuseALabelsFileThatIsNotARegularFile) {
  ScratchDirectory dir;
  for (const std::string kind : {"fifo", "zero", "folder"}) {
    SCOPED_TRACE(kind);
    const fs::path out = dir / ("labels-" + kind);
    fs::create_directories(out);
    const fs::path labels = out / "labels.jsonl";
    makeHostile(labels, kind);
    const CommandResult labelling =
        runAonav({"pseudolabels", "--scene", "builtin:1", "--locations", "1", "--headings", "1",
                  "--set", "sim.view_size=64", "--out", out.string()},
                 quick());
    EXPECT_REFUSED(labelling, labels.string());
    const CommandResult exported = runAonav(
        {"pseudolabels", "--scene", "builtin:1", "--export-only", "--out", out.string()}, quick());
    EXPECT_REFUSED(exported, labels.string());
    const CommandResult evaluated = runAonav(
        {"pseudolabels", "--evaluate", labels.string(), "--reference", labels.string()}, quick());
    EXPECT_REFUSED(evaluated, labels.string());
    for (const CommandResult* r : {&labelling, &exported, &evaluated}) {
      if (r == &evaluated && kind == "folder")
        continue;  // LABELS may be a folder: its labels.jsonl is missing
      // "zero" is a link to /dev/zero: the labelling run refuses the link itself before it reads.
      EXPECT_TRUE(r->err.find("not a regular file") != std::string::npos ||
                  (kind == "zero" && r->err.find("is a symbolic link") != std::string::npos))
          << r->describe();
    }
  }
}

TEST(RecordFiles, ACassetteThatIsNotARegularFileIsRefused) {
  ScratchDirectory dir;
  for (const std::string kind : {"fifo", "zero", "folder"}) {
    SCOPED_TRACE(kind);
    const fs::path cassette = dir / ("cassette-" + kind + ".jsonl");
    makeHostile(cassette, kind);
    std::vector<std::string> args = runArgs(dir / ("run-" + kind));
    args.insert(args.end(),
                {"--set", "llm.low.provider=replay", "--set", "llm.cassette.mode=replay", "--set",
                 "llm.cassette.path=" + cassette.string()});
    const CommandResult r = runAonav(args, quick());
    EXPECT_REFUSED(r, cassette.string());
    EXPECT_NE(r.err.find("not a regular file"), std::string::npos) << r.describe();
  }
}

// Found by the hostile-input campaign: 18 folders, each with two links to the next, are 2^18 paths;
// walked path by path, --scenes-dir was killed at 60 s.
TEST(ScenesDir, AFolderLinkDagIsWalkedOnceAFolder) {
  ScratchDirectory dir;
  const fs::path dataset = dir / "dataset";
  constexpr int kLevels = 18;
  for (int i = 0; i <= kLevels; ++i)
    fs::create_directories(dataset / ("n" + std::to_string(100 + i)));
  for (int i = 0; i < kLevels; ++i) {
    const fs::path from = dataset / ("n" + std::to_string(100 + i));
    const fs::path next = fs::path("..") / ("n" + std::to_string(101 + i));
    fs::create_directory_symlink(next, from / "a");
    fs::create_directory_symlink(next, from / "b");
  }
  writeWholeFile(dataset / ("n" + std::to_string(100 + kLevels)) / "room.obj",
                 "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
  const CommandResult r = runAonav(
      {"pseudolabels", "--scenes-dir", dataset.string(), "--dry-run", "--out", dir / "out"},
      quick());
  ASSERT_FALSE(r.timed_out) << r.describe();
  ASSERT_EQ(r.exit_code, 0) << r.describe();
  const nlohmann::json answer = nlohmann::json::parse(r.out, nullptr, false);
  ASSERT_TRUE(answer.is_object()) << r.out;
  EXPECT_EQ(answer["scenes"], 1) << r.out;  // one mesh, named by its first path in sorted order
  EXPECT_LT(r.seconds, 10.0) << r.describe();
}

}  // namespace
}  // namespace aonav::testing

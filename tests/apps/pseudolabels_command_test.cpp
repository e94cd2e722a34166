// SPDX-License-Identifier: Apache-2.0
// `aonav pseudolabels --export-only` never writes outside --out: a label record whose location_id is
// not a plain file name (a path, "..", empty, too long, a control byte) is refused naming the file,
// the line and the value, before anything is exported. Runs the built aonav as a child.
#include <algorithm>
#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "aonav/sim/mesh_loader.hpp"
#include "aonav/sim/scene.hpp"
#include "robustness/command_runner.hpp"
#include "support/builtin_scenes.hpp"
#include "support/fake_llm_server.hpp"

// In aonav::testing, as the robustness tests that share this command runner: its names read unqualified.
namespace aonav::testing {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

const std::vector<std::string> kOptions = {"--scene", "builtin:1", "--locations", "2", "--headings", "1",
                                           "--set", "sim.view_size=64"};

CommandResult pseudolabels(const std::string& out, const std::vector<std::string>& extra = {}) {
  std::vector<std::string> args = {"pseudolabels", "--out", out};
  args.insert(args.end(), kOptions.begin(), kOptions.end());
  args.insert(args.end(), extra.begin(), extra.end());
  return runAonav(args, CommandLimits{120.0});
}

std::vector<std::string> linesOf(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

// Every regular file under `dir`, relative to it.
std::vector<std::string> filesUnder(const fs::path& dir) {
  std::vector<std::string> files;
  for (const auto& entry : fs::recursive_directory_iterator(dir)) {
    if (entry.is_regular_file()) files.push_back(fs::relative(entry.path(), dir).generic_string());
  }
  return files;
}

class ExportOnly : public ::testing::Test {
 protected:
  // A two-location labelling in DIR/a/b/out, so that "../../../x" from its export's views folder
  // (DIR/a/b/out/export/views) lands in DIR/a, outside --out.
  void SetUp() override {
    out_ = dir_.path() / "a" / "b" / "out";
    const CommandResult r = pseudolabels(out_.string());
    ASSERT_EQ(r.exit_code, 0) << r.describe();
    lines_ = linesOf(readWholeFile(out_ / "labels.jsonl"));
    ASSERT_EQ(lines_.size(), 2u);
  }

  // Rewrites the second record's location_id and runs the export with views.
  CommandResult exportWithSecondId(const std::string& id) {
    json second = json::parse(lines_[1]);
    second["location_id"] = id;
    writeWholeFile(out_ / "labels.jsonl", lines_[0] + "\n" + second.dump() + "\n");
    index_before_ = readWholeFile(out_ / "export" / "index.json");
    return pseudolabels(out_.string(), {"--export-only", "--views", "12"});
  }

  std::vector<std::string> filesOutsideOut() const {
    std::vector<std::string> outside;
    for (const std::string& f : filesUnder(dir_.path())) {
      if (f.rfind("a/b/out/", 0) != 0) outside.push_back(f);
    }
    return outside;
  }

  ScratchDirectory dir_;
  fs::path out_;
  std::vector<std::string> lines_;
  std::string index_before_;
};

TEST_F(ExportOnly, WritesEveryLocationsViewsUnderTheExportFolder) {
  const CommandResult r = pseudolabels(out_.string(), {"--export-only", "--views", "12"});
  ASSERT_EQ(r.exit_code, 0) << r.describe();
  for (const char* id : {"000000", "000001"}) {
    EXPECT_TRUE(fs::is_regular_file(out_ / "export" / "views" / (std::string(id) + ".rgb.npy"))) << id;
    EXPECT_TRUE(fs::is_regular_file(out_ / "export" / "views" / (std::string(id) + ".depth.npy"))) << id;
  }
  EXPECT_TRUE(filesOutsideOut().empty());
}

TEST_F(ExportOnly, ALocationIdThatClimbsOutOfTheFolderIsRefusedNamingFileLineAndValue) {
  const CommandResult r = exportWithSecondId("../../../escaped");
  EXPECT_REFUSED(r, (out_ / "labels.jsonl").string() + ":2: location_id = \"../../../escaped\"");
  EXPECT_FALSE(fs::exists(dir_.path() / "a" / "escaped.rgb.npy"));
  EXPECT_EQ(filesOutsideOut(), std::vector<std::string>{});
  EXPECT_EQ(readWholeFile(out_ / "export" / "index.json"), index_before_)
      << "the export of the labelling run is left as it was";
}

TEST_F(ExportOnly, AnAbsoluteLocationIdIsRefused) {
  const std::string target = dir_ / "absolute";
  const CommandResult r = exportWithSecondId(target);
  EXPECT_REFUSED(r, ":2: location_id = \"" + target + "\"");
  EXPECT_FALSE(fs::exists(target + ".rgb.npy"));
  EXPECT_EQ(filesOutsideOut(), std::vector<std::string>{});
}

TEST_F(ExportOnly, EmptyDotsLongAndControlByteIdsAreRefused) {
  for (const std::string& id : {std::string(), std::string(".."), std::string(200, 'x'), std::string("a\x1b[2Jb"),
                                std::string("a\\b")}) {
    const CommandResult r = exportWithSecondId(id);
    EXPECT_REFUSED(r, ":2: location_id = \"");
    EXPECT_EQ(r.err.find('\x1b'), std::string::npos) << "the escape byte reached the terminal";
  }
  EXPECT_EQ(filesOutsideOut(), std::vector<std::string>{});
}

// Issue 27: a low-level call whose error body is not UTF-8 is a failed call of that view, recorded
// in the location's record; it never ends the labelling.
TEST(Labelling, AServerErrorBodyThatIsNotUtf8FailsTheCallNotTheRun) {
  testing::FakeLlmServer server;
  server.failEveryRequest(500, "upstream \xff\xfe\xc3 failed");
  ScratchDirectory dir;
  const std::string out = dir / "labels";
  std::vector<std::string> args = {"pseudolabels", "--out", out};
  args.insert(args.end(), kOptions.begin(), kOptions.end());
  for (const std::string& s : std::vector<std::string>{"llm.low.provider=openai", "llm.low.base_url=" + server.openaiUrl(),
                                                       "llm.low.api_key_env=AONAV_TEST_KEY", "llm.retry.max_attempts=1",
                                                       "llm.retry.timeout_s=2"}) {
    args.push_back("--set");
    args.push_back(s);
  }
  const CommandResult r = runAonav(args, CommandLimits{120.0}, "", {{"AONAV_TEST_KEY", "sk-test-key"}});
  EXPECT_EQ(r.exit_code, 0) << r.describe();
  ASSERT_GT(server.requests(), 0) << "no view was sent: nothing tested";
  const std::vector<std::string> records = linesOf(readWholeFile(fs::path(out) / "labels.jsonl"));
  ASSERT_EQ(records.size(), 2u) << r.describe();
  size_t failed = 0;
  for (const std::string& line : records) {
    const json record = json::parse(line);
    for (const json& answer : record["raw_answers"]) {
      failed += answer.value("error", "").find("HTTP 500: upstream \xef\xbf\xbd") != std::string::npos;
    }
  }
  EXPECT_GT(failed, 0u) << records[0];
}

// Issue 27: label records did not say at which scale and up axis their scene was loaded, and a
// rerun under another configuration was refused without naming what differs. A record carries
// both; a rerun names every differing key, and one over a mesh file whose bytes changed is refused
// (locations.json keeps its SHA-256), the records and config.yaml left as they were.
TEST(Labelling, RecordsCarryTheScenesScaleAndUpAndAChangedSetupIsRefusedByName) {
  ScratchDirectory dir;
  const std::string mesh = dir / "apartment_cm.obj";
  writeApartmentInCentimetres(mesh);
  const std::string mesh_text = readWholeFile(mesh);
  const std::string out = dir / "labels";
  auto label = [&](const std::string& scale) {
    return runAonav({"pseudolabels", "--out", out, "--scene", mesh, "--locations", "1", "--headings", "1", "--set",
                     "sim.view_size=64", "--set", "sim.scale=" + scale},
                    CommandLimits{120.0});
  };
  const CommandResult first = label("0.01");
  ASSERT_EQ(first.exit_code, 0) << first.describe();
  const std::vector<std::string> records = linesOf(readWholeFile(fs::path(out) / "labels.jsonl"));
  ASSERT_EQ(records.size(), 1u);
  const json record = json::parse(records[0]);
  EXPECT_EQ(record["scale"], 0.01) << records[0].substr(0, 300);
  EXPECT_EQ(record["up"], "z");
  const std::string config_before = readWholeFile(fs::path(out) / "config.yaml");

  EXPECT_REFUSED(label("0.02"), "sim.scale: 0.01 then, 0.02 now");
  writeWholeFile(mesh, mesh_text + "# edited\n");
  EXPECT_REFUSED(label("0.01"), "locations.json: scene_sha256 = ");
  EXPECT_EQ(linesOf(readWholeFile(fs::path(out) / "labels.jsonl")), records);
  EXPECT_EQ(readWholeFile(fs::path(out) / "config.yaml"), config_before);

  writeWholeFile(mesh, mesh_text);
  const CommandResult same = label("0.01");
  EXPECT_EQ(same.exit_code, 0) << same.describe();
  EXPECT_EQ(linesOf(readWholeFile(fs::path(out) / "labels.jsonl")), records) << "nothing to label again";
}

// Review of issue 27 item 7 (M1 for pseudolabels): labels made by another aonav build were resumed
// silently. OUT/builds.json names the builds that made the folder's labels; a rerun by another
// build is refused naming both, unless --resume-other-build (said on stderr; the list then holds both).
TEST(Labelling, LabelsOfAnotherBuildAreRefusedNamingBothUnlessResumeOtherBuild) {
  ScratchDirectory dir;
  const std::string out = dir / "labels";
  const CommandResult first = pseudolabels(out);
  ASSERT_EQ(first.exit_code, 0) << first.describe();
  const json builds = json::parse(readWholeFile(fs::path(out) / "builds.json"));
  ASSERT_EQ(builds["aonav_versions"].size(), 1u) << builds.dump();
  const std::string build = builds["aonav_versions"][0].get<std::string>();
  writeWholeFile(fs::path(out) / "builds.json", json{{"aonav_versions", {"v0.1-older"}}}.dump());
  const std::string records = readWholeFile(fs::path(out) / "labels.jsonl");
  EXPECT_REFUSED(pseudolabels(out), "another aonav build (v0.1-older) than this one (" + build + ")");
  EXPECT_EQ(readWholeFile(fs::path(out) / "labels.jsonl"), records);
  const CommandResult accepted = pseudolabels(out, {"--resume-other-build"});
  EXPECT_EQ(accepted.exit_code, 0) << accepted.describe();
  EXPECT_NE(accepted.err.find("resumed as --resume-other-build asks"), std::string::npos) << accepted.describe();
  EXPECT_EQ(json::parse(readWholeFile(fs::path(out) / "builds.json"))["aonav_versions"], json({"v0.1-older", build}));
  EXPECT_REFUSED(pseudolabels(out), "another aonav build (v0.1-older)");  // the older build stays named
}

// Review of issue 27 item 7 (L9): a scene whose mesh changed was refused only when its turn came,
// after the scenes before it were labelled (model calls spent). Every scene is checked first.
TEST(Labelling, AChangedMeshOfALaterSceneIsRefusedBeforeAnySceneIsLabelled) {
  ScratchDirectory dir;
  const fs::path dataset = fs::path(dir / "dataset");
  fs::create_directories(dataset);
  sim::writeMesh(sim::Scene::load("builtin:1")->mesh(), (dataset / "a.obj").string());
  sim::writeMesh(sim::Scene::load("builtin:2")->mesh(), (dataset / "b.obj").string());
  const std::string out = dir / "labels";
  auto label = [&]() {
    return runAonav({"pseudolabels", "--out", out, "--scenes-dir", dataset.string(), "--locations", "1", "--headings",
                     "1", "--set", "sim.view_size=64"},
                    CommandLimits{240.0});
  };
  const CommandResult first = label();
  ASSERT_EQ(first.exit_code, 0) << first.describe();
  std::vector<fs::path> records;
  for (const auto& entry : fs::recursive_directory_iterator(out)) {
    if (entry.path().filename() == "labels.jsonl") records.push_back(entry.path());
  }
  std::sort(records.begin(), records.end());
  ASSERT_EQ(records.size(), 2u) << first.describe();
  ASSERT_EQ(records[0].parent_path().filename().string().substr(0, 1), "a") << records[0];
  writeWholeFile(records[0], "");  // scene a has its location to label again
  writeWholeFile(dataset / "b.obj", readWholeFile(dataset / "b.obj") + "# edited\n");
  EXPECT_REFUSED(label(), "scene_sha256 = ");
  EXPECT_EQ(readWholeFile(records[0]), "") << "scene a was not labelled before scene b's refusal";
}

}  // namespace
}  // namespace aonav::testing

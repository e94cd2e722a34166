// SPDX-License-Identifier: Apache-2.0
#include "aonav/evaluation/regression.hpp"

#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>
#include <octomap/OcTree.h>

#include "aonav/common/errors.hpp"
#include "aonav/common/text.hpp"
#include "aonav/evaluation/regression_corpus.hpp"
#include "aonav/perception/occupancy_map_builder.hpp"
#include "aonav/sim/environment.hpp"
#include "aonav/sim/scene.hpp"
#include "support/scratch_folder.hpp"

namespace aonav::evaluation {
namespace {

namespace fs = std::filesystem;

std::string freshDir(const std::string& name) {
  return testing::freshTempPath("aonav_regression_" + name).string();
}

// A map of a floor only (observed free above it), and a scene mesh that may hold a box the map
// never saw.
std::shared_ptr<octomap::OcTree> floorMap() {
  auto tree = std::make_shared<octomap::OcTree>(0.05);
  for (double x = -0.975; x < 4.0; x += 0.05) {
    for (double y = -1.475; y < 1.5; y += 0.05) {
      for (double z = -0.025; z < 1.7; z += 0.05) tree->updateNode(x, y, z, z < 0.0, false);
    }
  }
  tree->updateInnerOccupancy();
  return tree;
}

sim::TriangleMesh floorMesh(bool with_box) {
  sim::TriangleMesh mesh;
  mesh.addBox({-1, -1.5, -0.1}, {4, 1.5, 0}, mesh.addObject({"floor", "", {100, 100, 100}, {}}), {100, 100, 100});
  if (with_box) mesh.addBox({1.8, -0.2, 0}, {2.2, 0.2, 0.8}, mesh.addObject({"box", "", {200, 0, 0}, {}}), {200, 0, 0});
  return mesh;
}

CaseProposal straight(int id, double y) {
  CaseProposal p;
  p.id = id;
  p.points = {{0, y, 0}, {3.5, y, 0}};
  return p;
}

TEST(Regression, AWrittenCaseRecordsItsBehaviourAndPassesThenCatchesAChange) {
  const std::string dir = freshDir("basic");
  const sim::TriangleMesh mesh = floorMesh(false);
  CaseSpec spec;
  spec.name = "floor";
  spec.tags = {"test"};
  spec.map = floorMap();
  spec.scene_mesh = &mesh;
  spec.proposals = {straight(1, 0.0), straight(2, 0.5)};
  const RegressionCase c = writeCase(dir, spec);
  ASSERT_TRUE(c.has_expectations);
  ASSERT_EQ(c.expectations.size(), 2u);
  EXPECT_EQ(c.expectations[0].verdict, "free");
  EXPECT_EQ(c.expectations[0].truly_collides, std::optional<bool>(false));
  const CaseResult r = runCase(c);
  EXPECT_EQ(r.status, "pass") << r.error;

  // Nothing is overwritten: a second write into the same folder is refused.
  EXPECT_THROW(writeCase(dir, spec), InvalidArgument);

  // An expectation the behaviour breaks is a failure that names it.
  writeTextFileAtomic(dir + "/expect.yaml", "proposals:\n  - {id: 1, verdict: collision, first_failing_segment: 0}\n");
  const CaseResult changed = runCase(readCase(dir));
  EXPECT_EQ(changed.status, "fail");
  ASSERT_FALSE(changed.proposals[0].failures.empty());
  EXPECT_NE(changed.proposals[0].failures[0].find("verdict free, expected collision"), std::string::npos);
  EXPECT_FALSE(changed.proposals[1].failures.empty()) << "proposal 2 has no expectation now";

  // --update writes today's behaviour back.
  updateExpectations(readCase(dir), changed);
  EXPECT_EQ(runCase(readCase(dir)).status, "pass");
}

TEST(Regression, AMissAgainstTheSceneAlwaysFailsWhateverTheExpectationsSay) {
  const std::string dir = freshDir("miss");
  const sim::TriangleMesh mesh = floorMesh(true);  // the box the map never saw
  CaseSpec spec;
  spec.name = "unseen-box";
  spec.map = floorMap();
  spec.scene_mesh = &mesh;
  spec.proposals = {straight(1, 0.0)};
  ProposalExpectation e;
  e.id = 1;
  e.verdict = "free";
  e.repair = "unchanged";
  spec.expectations = {e};
  const RegressionCase c = writeCase(dir, spec);
  const CaseResult r = runCase(c);
  ASSERT_EQ(r.status, "fail");
  ASSERT_EQ(r.proposals.size(), 1u);
  EXPECT_EQ(r.proposals[0].raw_truly_collides, std::optional<bool>(true));
  ASSERT_EQ(r.proposals[0].failures.size(), 1u);
  EXPECT_NE(r.proposals[0].failures[0].find("a miss"), std::string::npos);
  updateExpectations(c, r);
  EXPECT_EQ(runCase(readCase(dir)).status, "fail") << "an update cannot accept a miss";
}

TEST(Regression, BadCaseFilesAreNamedErrors) {
  const std::string dir = freshDir("bad");
  const sim::TriangleMesh mesh = floorMesh(false);
  CaseSpec spec;
  spec.name = "bad";
  spec.map = floorMap();
  spec.scene_mesh = &mesh;
  spec.proposals = {straight(1, 0.0)};
  writeCase(dir, spec);
  const std::string yaml = readTextFile(dir + "/case.yaml");
  auto expectError = [&](const std::string& file, const std::string& text, const std::string& needle) {
    const std::string original = readTextFile(dir + "/" + file);
    writeTextFileAtomic(dir + "/" + file, text);
    try {
      readCase(dir);
      ADD_FAILURE() << "no error for " << file << ": " << text;
    } catch (const InvalidArgument& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
    writeTextFileAtomic(dir + "/" + file, original);
  };
  expectError("case.yaml", yaml + "colour: red\n", "unknown key \"colour\"");
  expectError("case.yaml", yaml + "config: {robot: {radius: -1}}\n", "robot.radius");
  expectError("case.yaml", yaml + "config: {robots: {}}\n", "robots");
  expectError("case.yaml", yaml + "camera_steepest_deg: 89\n", "without a viewpoint");
  expectError("case.yaml", yaml + "viewpoint: [0, 0, 0, 0]\ncamera_steepest_deg: 95\n", "camera_steepest_deg");
  expectError("case.yaml", yaml + "viewpoint: [0, 0, 0, 0]\ncamera_steepest_deg: .nan\n", "camera_steepest_deg");
  fs::create_directories(dir + "/views");
  expectError("case.yaml", yaml + "observation: views\nviewpoint: [0, 0, 0, 0]\ncamera_steepest_deg: 89\n",
              "given with an observation");
  expectError("proposals.json", "{\"proposals\": [{\"id\": 1, \"points\": [[0, 0]]}]}", "proposals[0].points[0]");
  expectError("proposals.json", "{\"proposals\": [{\"id\": 1, \"view\": \"front\", \"pixels\": [[1, 2]]}]}",
              "needs the case's observation");
  writeTextFileAtomic(dir + "/expect.yaml", "proposals:\n  - {id: 7, verdict: free}\n");
  EXPECT_THROW(readCase(dir), InvalidArgument);
  writeTextFileAtomic(dir + "/expect.yaml", "proposals:\n  - {id: 1, verdict: maybe}\n");
  EXPECT_THROW(readCase(dir), InvalidArgument);
  EXPECT_THROW(findCases({dir + "/nowhere"}), InvalidArgument);
  EXPECT_EQ(findCases({fs::path(dir).parent_path().string() + "/aonav_regression_bad"}).size(), 1u);
}

// A symlink loop or a dangling link under a case folder is skipped, not a filesystem_error abort.
TEST(Regression, FindingCasesWalksPastSymlinkLoops) {
  const std::string dir = freshDir("symlinks");
  fs::create_directories(dir + "/a/case1");
  writeTextFileAtomic(dir + "/a/case1/case.yaml", "scene: builtin:1\n");
  fs::create_symlink("loop", dir + "/a/loop");             // links to itself: ELOOP when followed
  fs::create_symlink("nowhere", dir + "/a/dangling");      // points at nothing
  fs::create_directory_symlink(dir + "/a", dir + "/a/up");  // a folder cycle, not followed
  const std::vector<std::string> cases = findCases({dir});
  ASSERT_EQ(cases.size(), 1u);
  EXPECT_EQ(fs::path(cases[0]).filename(), "case1");
}

// Pixel paths are unprojected with the case's view, so a marker on a table top becomes a point in
// the air that the validator calls unsupported.
TEST(Regression, PixelPathsAreUnprojectedWithTheViewsDepth) {
  const std::string root = freshDir("corpus");
  const CorpusReport report = generateCorpus(root);  // 192 px views, as the shipped corpus
  EXPECT_GE(report.cases.size(), 30u);
  EXPECT_TRUE(report.problems.empty()) << report.problems.front();
  // Issue 23: a case whose map the floor cameras saw says so, so that its blind region is theirs
  // (with the level views' region the stairwell's unseen depths of drop-off-2 passed as floor).
  const RegressionCase stairwell = readCase(root + "/drop-off-2");
  ASSERT_TRUE(stairwell.camera_steepest_deg.has_value());
  EXPECT_GT(*stairwell.camera_steepest_deg, 89.0);
  const RegressionCase c = readCase(root + "/table-top-marker-1");
  ASSERT_FALSE(c.observation_dir.empty());
  ASSERT_FALSE(c.proposals[0].pixels.empty());
  const CaseResult r = runCase(c);
  ASSERT_EQ(r.status, "pass") << r.error;
  EXPECT_EQ(r.proposals[0].verdict, "unsupported");
  EXPECT_GT(r.proposals[0].raw.back().z(), 0.4) << "the waypoint lies on the table top";
  EXPECT_EQ(r.proposals[1].verdict, "free");
  EXPECT_NEAR(r.proposals[1].raw.back().z(), 0.0, 0.05) << "floor markers stay on the floor (192 px views)";
}

}  // namespace
}  // namespace aonav::evaluation

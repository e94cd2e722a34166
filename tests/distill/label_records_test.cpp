// SPDX-License-Identifier: Apache-2.0
// The records of labels.jsonl read back (distill::readRecords) and the JSON of poses and waypoints.
#include "aonav/distill/label_records.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>

#include "aonav/common/errors.hpp"

namespace aonav::distill {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

class LabelRecords : public ::testing::Test {
 protected:
  void SetUp() override {
    std::mt19937_64 random(
        static_cast<std::uint64_t>(std::chrono::steady_clock::now().time_since_epoch().count()));
    dir_ = fs::temp_directory_path() / ("aonav-distill-" + std::to_string(random()));
    fs::create_directories(dir_);
  }
  void TearDown() override {
    std::error_code ignored;
    fs::remove_all(dir_, ignored);
  }
  std::string write(const std::string& name, const std::string& text) {
    const fs::path file = dir_ / name;
    fs::create_directories(file.parent_path());
    std::ofstream(file) << text;
    return file.string();
  }
  static std::string record(const std::string& id, const std::string& scene, int marker) {
    return json{{"location_id", id},
                {"scene", scene},
                {"pose", {{"position", {0, 0, 0}}, {"yaw", 0.0}}},
                {"waypoints", json::array({{{"candidate", marker}}})}}
        .dump();
  }
  fs::path dir_;
};

TEST_F(LabelRecords, ReadBackLeavesOutTornIncompleteAndRepeatedLinesNamingEach) {
  const std::string file =
      write("labels.jsonl",
            record("000001", "builtin:1", 1) + "\n" + "{\"location_id\": \"000003\", \"waypo\n" +
                "{\"location_id\": \"000004\", \"pose\": {}}\n" + record("000001", "builtin:1", 2) +
                "\n" + record("000002", "builtin:1", 3) + "\n");
  std::ostringstream report;
  const auto records = readRecords(file, &report);
  ASSERT_EQ(records.size(), 2u);
  EXPECT_EQ(records.at("000001")["waypoints"][0]["candidate"], 1)
      << "the first record of a location counts";
  EXPECT_EQ(records.at("000002")["waypoints"][0]["candidate"], 3);
  const std::string said = report.str();
  EXPECT_NE(said.find(file + ":2: not a complete label record"), std::string::npos) << said;
  EXPECT_NE(said.find(file + ":3: not a complete label record"), std::string::npos) << said;
  EXPECT_NE(said.find(file + ":4: a second record of location 000001; the first one counts"),
            std::string::npos)
      << said;
  // Without a report stream the same records come back, silently.
  EXPECT_EQ(readRecords(file, nullptr), records);
}

TEST_F(LabelRecords, AMissingFileHasNoRecords) {
  EXPECT_TRUE(readRecords((dir_ / "none.jsonl").string(), nullptr).empty());
}

TEST_F(LabelRecords, ALocationIdThatIsAPathIsRefusedNamingFileAndLine) {
  for (const std::string id : {"../escape", "/abs", "a/b", ".."}) {
    const std::string file = write("labels.jsonl", record("000001", "builtin:1", 1) + "\n" +
                                                       record(id, "builtin:1", 2) + "\n");
    try {
      readRecords(file, nullptr);
      ADD_FAILURE() << "the id " << id << " was read";
    } catch (const InvalidArgument& e) {
      EXPECT_NE(std::string(e.what()).find(file + ":2: location_id"), std::string::npos)
          << e.what();
    }
  }
}

TEST_F(LabelRecords, BySceneKeysNameTheResolvedSceneFileThenTheLocation) {
  write("ds/a.ply", "");
  const std::string spelled = (dir_ / "ds" / "x" / ".." / "a.ply").string();
  const std::string file = write("labels.jsonl", record("000001", spelled, 1) + "\n" +
                                                     record("000001", "builtin:2", 2) + "\n");
  const auto records = readRecords(file, nullptr, true);
  ASSERT_EQ(records.size(), 2u) << "one location id in two scenes is two records";
  EXPECT_TRUE(records.count(fs::weakly_canonical(dir_ / "ds" / "a.ply").string() + "\n000001"));
  EXPECT_TRUE(records.count("builtin:2\n000001")) << "a builtin scene is its own name";
}

TEST(LabelJson, PosesRoundTripAndBadPointsAreNamed) {
  const AgentPose pose{Eigen::Vector3d(1.5, -2.25, 0.125), 0.75};
  const AgentPose back = poseFrom(poseJson(pose), "here");
  EXPECT_EQ(back.p_WB, pose.p_WB);
  EXPECT_EQ(back.yaw, pose.yaw);
  EXPECT_THROW(poseFrom(json{{"position", {0, 0, 0}}}, "here"), InvalidArgument);
  try {
    pointFrom(json::array({1, 2}), "where");
    ADD_FAILURE() << "a point of two numbers was read";
  } catch (const InvalidArgument& e) {
    EXPECT_EQ(std::string(e.what()), "where: expected [x, y, z]");
  }
}

TEST(LabelJson, AWaypointIsItsPathsLastPointWithItsDistanceAndThePath) {
  const AgentPose agent{Eigen::Vector3d(1.0, 1.0, 0.0), 0.3};
  const Path3 path = {agent.p_WB, Eigen::Vector3d(1.0, 2.0, 0.0), Eigen::Vector3d(3.0, 2.0, 0.0)};
  const json w = waypointJson(agent, path);
  EXPECT_EQ(w["world"], json::array({3.0, 2.0, 0.0}));
  EXPECT_EQ(w["path"].size(), 3u);
  EXPECT_NEAR(w["distance"].get<double>(), std::sqrt(5.0), 1e-12);
  EXPECT_EQ(locationId(42), "000042");
  EXPECT_EQ(locationId(1234567), "1234567");
}

}  // namespace
}  // namespace aonav::distill

// SPDX-License-Identifier: Apache-2.0
// `aonav metrics` refuses a predictions file that names one episode twice (issue 27: the last one was
// scored, exit 0), naming the file and the id. Runs the built aonav as a child.
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "aonav/sim/episode.hpp"
#include "aonav/sim/episode_generator.hpp"
#include "aonav/sim/scene.hpp"
#include "robustness/command_runner.hpp"

namespace aonav {
namespace {

using testing::CommandResult;
using testing::runAonav;
using testing::ScratchDirectory;
using testing::writeWholeFile;

class MetricsCommand : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto scene = sim::Scene::load("builtin:2");
    sim::EpisodeGenParams gen;
    gen.count = 2;
    gen.seed = 5;
    sim::EpisodeSet set;
    set.episodes = sim::generateEpisodes(*scene, gen);
    ASSERT_EQ(set.episodes.size(), 2u);
    set.episodes[0].episode_id = "1";
    set.episodes[1].episode_id = "2";
    sim::writeEpisodes(set, episodes_);
    for (const sim::Episode& e : set.episodes) {
      const Eigen::Vector3d& p = e.start.p_WB;  // W is z up; predictions are in Habitat's y-up frame
      starts_.push_back("[" + std::to_string(p.x()) + ", " + std::to_string(p.z()) + ", " + std::to_string(-p.y()) + "]");
    }
  }
  // A prediction that stops at episode `i`'s start.
  std::string stopAtStart(size_t i) const { return "[{\"position\": " + starts_[i] + ", \"stop\": true}]"; }
  CommandResult metrics(const std::string& predictions_text) const {
    writeWholeFile(predictions_, predictions_text);
    return runAonav({"metrics", "--episodes", episodes_, "--pred", predictions_, "--scene", "builtin:2"});
  }

  ScratchDirectory dir_;
  const std::string episodes_ = dir_ / "e.json.gz";
  const std::string predictions_ = dir_ / "pred.json";
  std::vector<std::string> starts_;
};

TEST_F(MetricsCommand, TwoPredictionsForOneEpisodeAreRefusedNamingTheFileAndTheId) {
  const CommandResult r =
      metrics("{\"1\": " + stopAtStart(0) + ", \"2\": " + stopAtStart(1) + ", \"1\": " + stopAtStart(0) + "}");
  EXPECT_REFUSED(r, predictions_ + ": episode \"1\" has two predictions");
  EXPECT_TRUE(r.out.empty()) << r.out;
}

TEST_F(MetricsCommand, OnePredictionPerEpisodeIsScored) {
  const CommandResult r = metrics("{\"1\": " + stopAtStart(0) + ", \"2\": " + stopAtStart(1) + "}");
  EXPECT_EQ(r.exit_code, 0) << r.describe();
}

}  // namespace
}  // namespace aonav

// SPDX-License-Identifier: Apache-2.0
#include "aonav/executive/proposal_step.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <numeric>
#include <optional>
#include <set>
#include <random>
#include <regex>
#include <sstream>
#include <string>
#include <thread>

#include <gtest/gtest.h>
#include <octomap/OcTree.h>

#include "aonav/common/errors.hpp"
#include "aonav/evaluation/simulated_episode.hpp"
#include "aonav/executive/components.hpp"
#include "aonav/perception/annotation.hpp"
#include "aonav/perception/occupancy_map_builder.hpp"
#include "aonav/sim/environment.hpp"
#include "support/fake_llm_server.hpp"

namespace aonav::executive {
namespace {

namespace fs = std::filesystem;

struct World {
  std::shared_ptr<const sim::Scene> scene = sim::Scene::load("builtin:3");
  Observation observe(unsigned seed) const {
    std::mt19937 rng(seed);
    const AgentPose agent = scene->randomAgentPose(rng);
    sim::SimParams params;
    params.view_size = 256;
    return sim::renderObservation(*scene, agent, params);
  }
  std::shared_ptr<const octomap::OcTree> map(const Observation& obs) const {
    perception::OccupancyMapBuilder builder(perception::OccupancyMapParams{});
    builder.insertViews(perception::depthViewsOf(obs));
    return builder.snapshot();
  }
};

std::optional<std::string> noSecrets(const std::string&) { return std::nullopt; }

// The PathAgent's reply to a prompt listing "Candidates:": the first candidate listed, else Stop.
std::string firstCandidate(const std::string& user) {
  std::smatch m;
  if (std::regex_search(user, m, std::regex("\\n(\\d+): in the"))) {
    return "{\"Thought\": \"go\", \"New Planning\": \"\", \"Action\": " + m[1].str() + "}";
  }
  return R"({"Thought": "nothing", "Action": "Stop"})";
}

// Issue 23: floor cameras narrow the blind region to the cone under the cameras' centre, the
// steepest ray of every camera; so every camera must stand at that centre: a displaced or non-rigid
// one is refused by name (fail closed: a camera elsewhere sees into the cone).
TEST(ValidatorParamsFor, FloorCamerasGiveTheSteepestRayAndEveryCameraMustStandAtTheCentre) {
  const World world;
  const Observation obs = world.observe(3);  // floor cameras on by default, 128 px
  ASSERT_EQ(obs.map_views.size(), 4u);
  const planning::ValidatorParams vp = validatorParamsFor(planning::ValidatorParams{}, obs);
  ASSERT_TRUE(vp.camera_steepest_deg.has_value());
  EXPECT_NEAR(*vp.camera_steepest_deg, 45.0 + std::atan(63.5 / 64.0) * 180.0 / kPi, 1e-9)
      << "the floor cameras' bottom row centre";
  Observation level = obs;
  level.map_views.clear();
  EXPECT_FALSE(validatorParamsFor(planning::ValidatorParams{}, level).camera_steepest_deg.has_value());
  auto refusal = [](const Observation& o) {
    try {
      validatorParamsFor(planning::ValidatorParams{}, o);
    } catch (const InvalidArgument& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  Observation moved = obs;
  moved.map_views[1].X_WC.translation().x() += 0.05;
  EXPECT_NE(refusal(moved).find("map_views[1].X_WC"), std::string::npos) << refusal(moved);
  Observation sheared = obs;
  sheared.map_views[2].X_WC.linear()(0, 1) += 0.1;
  EXPECT_NE(refusal(sheared).find("map_views[2].X_WC: not a finite rigid transform"), std::string::npos);
  Observation level_moved = obs;
  level_moved.views[3].X_WC.translation().y() -= 0.02;
  EXPECT_NE(refusal(level_moved).find("views[3].X_WC"), std::string::npos);
  Observation nudged = obs;
  nudged.map_views[0].X_WC.translation().z() += 0.5 * kCameraCentreTolerance;
  EXPECT_EQ(refusal(nudged), "") << "within the tolerance";
}

TEST(ProposalStep, UnprojectsChainsAndAppliesEachSafetyMode) {
  const World world;
  AonavConfig config = loadConfig("", {"affordance.segmenter=semantic", "proposer.corner_cut_rate=1.0"});
  int unsafe_raw = 0, repaired = 0, total = 0;
  for (unsigned seed = 1; seed <= 4; ++seed) {
    const Observation obs = world.observe(seed);
    const auto map = world.map(obs);
    for (SafetyMode mode : {SafetyMode::kOff, SafetyMode::kCheck, SafetyMode::kRepair}) {
      Components parts = evaluation::makeComponents(config, noSecrets, world.scene.get(), std::nullopt);
      ProposalStep step(*parts.segmenter, config.markers, *parts.low, *parts.high, config.validator, config.repair, mode);
      const StepProposal result = step.run(obs, map, "Walk forward and stop by the table.", {}, 0);
      ASSERT_EQ(result.views.size(), 4u);
      for (const ProposalCandidate& c : result.candidates) {
        ASSERT_GE(c.raw.size(), 2u);
        EXPECT_TRUE(c.raw.front().isApprox(obs.agent.p_WB)) << "paths start at the robot's foot point";
        for (size_t k = 1; k < c.raw.size(); ++k) EXPECT_NEAR(c.raw[k].z(), 0.0, 0.05) << "floor markers";
        if (mode == SafetyMode::kOff) {
          EXPECT_TRUE(c.usable);
          ++total;
          unsafe_raw += !c.raw_verdict.collision_free;
        } else if (mode == SafetyMode::kCheck) {
          EXPECT_EQ(c.usable, c.raw_verdict.collision_free);
        } else if (c.usable) {
          // The same policy as the step's: the blind region of these views at this pose.
          ASSERT_TRUE(result.validator.viewpoint && result.validator.viewpoint->yaw);
          EXPECT_NEAR(result.validator.camera_height, 1.25, 1e-9);
          EXPECT_NEAR(result.validator.camera_vfov_deg, 90.0, 1e-6);
          const planning::OctreePathValidator validator(map, result.validator);
          EXPECT_TRUE(validator.validate(c.path).collision_free) << "every usable repaired path is free";
          repaired += c.safety == "repaired";
        }
      }
      if (const auto* chosen = result.chosen()) {
        EXPECT_TRUE(chosen->usable);
      }
    }
  }
  EXPECT_GT(total, 8);
  EXPECT_GT(unsafe_raw, 0) << "corner cutting produces unsafe raw paths";
  EXPECT_GT(repaired, 0);
}

// Receding horizon: a failed repair's truncated prefix, re-validated free and at least
// repair.prefix_min_length long, is offered as "proven prefix" in the repair arm; never in the
// check arm, never when the setting is 0, never a path the step's own validator does not pass.
TEST(ProposalStep, AFailedRepairsProvenPrefixIsOfferedOnlyWhenLongEnoughAndProven) {
  const World world;
  int prefixes = 0, failed_long = 0;
  for (unsigned seed = 1; seed <= 20; ++seed) {
    const Observation obs = world.observe(seed);
    const auto map = world.map(obs);
    for (const double min_length : {0.5, 0.0}) {
      AonavConfig config = loadConfig("", {"affordance.segmenter=semantic",
                                           "repair.prefix_min_length=" + std::to_string(min_length)});
      // The check arm once (it never mends, whatever the setting).
      for (SafetyMode mode : {SafetyMode::kRepair, SafetyMode::kCheck}) {
        if (mode == SafetyMode::kCheck && min_length == 0.0) continue;
        Components parts = evaluation::makeComponents(config, noSecrets, world.scene.get(), std::nullopt);
        ProposalStep step(*parts.segmenter, config.markers, *parts.low, *parts.high, config.validator, config.repair,
                          mode);
        const StepProposal result = step.run(obs, map, "Walk forward and stop by the table.", {}, 0);
        const planning::OctreePathValidator validator(map, result.validator);
        for (const ProposalCandidate& c : result.candidates) {
          const bool long_truncation = c.repair.status == planning::RepairStatus::kFailed &&
                                       c.repair.failure_outcome == "truncated" && c.repair.points.size() >= 2 &&
                                       pathLength(c.repair.points) >= 0.5 && c.repair.verdict.collision_free;
          if (c.safety != "proven prefix") {
            if (mode == SafetyMode::kRepair && min_length == 0.0) {
              EXPECT_FALSE(long_truncation && c.usable) << "seed " << seed << ": off means dropped";
            }
            if (mode == SafetyMode::kRepair && min_length > 0.0) {
              EXPECT_FALSE(long_truncation) << "seed " << seed << " candidate " << c.id << " " << c.safety;
            }
            failed_long += long_truncation;
            continue;
          }
          ++prefixes;
          EXPECT_EQ(mode, SafetyMode::kRepair);
          EXPECT_GT(min_length, 0.0);
          EXPECT_TRUE(c.usable);
          EXPECT_EQ(c.repair.status, planning::RepairStatus::kFailed);
          EXPECT_GE(pathLength(c.path), 0.5 - 1e-9);
          // It starts where the robot stands and ends where the repair was cut (a detour kept
          // before an unrepairable span stays in it).
          ASSERT_GE(c.path.size(), 2u);
          EXPECT_TRUE(c.path.front().isApprox(c.raw.front()));
          EXPECT_TRUE(validator.validate(c.path).collision_free) << "proven by the step's own policy";
          EXPECT_FALSE(validator.validate(c.raw).collision_free);
        }
      }
    }
  }
  EXPECT_GT(prefixes, 0) << "control: some repairs fail with a long proven prefix";
  EXPECT_GT(failed_long, 0) << "control: the same truncations are dropped when the setting is 0";
}

// safety.provisional: a raw path the validator refused is offered as proposed ("provisional", the
// raw path) exactly when its first blocked segment is a collision or unknown space, the bound
// (provable_bound, unknown space free) passes it, and it is free for at least
// repair.prefix_min_length up to its first hit; in the check and repair arms alike, never with the
// setting off, never in the off arm (which checks nothing). The rule is evaluated here on its own
// validators, built from the map and its depth proof.
TEST(ProposalStep, ARefusedPathIsProvisionalExactlyWhenNoReturnBlocksItAndItsPrefixIsLongEnough) {
  const World world;
  int provisional = 0;
  int kept_out[3] = {0, 0, 0};  // unsupported, prefix too short, the bound refuses (setting on)
  for (unsigned seed = 1; seed <= 12; ++seed) {
    const Observation obs = world.observe(seed);
    for (const bool on : {true, false}) {
      AonavConfig config = loadConfig("", {"affordance.segmenter=semantic", "map.depth_proof=true",
                                           std::string("safety.provisional=") + (on ? "true" : "false")});
      perception::OccupancyMapBuilder builder(config.map);
      builder.insertViews(perception::depthViewsOf(obs));
      const auto map = builder.snapshot();
      const auto proof = builder.proof();
      ASSERT_NE(proof, nullptr);
      const ValidatorFactory factory = [proof](std::shared_ptr<const octomap::OcTree> m,
                                               const planning::ValidatorParams& p) {
        return std::unique_ptr<planning::PathValidator>(
            std::make_unique<planning::OctreePathValidator>(std::move(m), p, nullptr, proof));
      };
      // The oracle arm's step needs a validator factory (here the map's: only the arm matters).
      for (SafetyMode mode : {SafetyMode::kRepair, SafetyMode::kCheck, SafetyMode::kOff, SafetyMode::kOracle}) {
        Components parts = evaluation::makeComponents(config, noSecrets, world.scene.get(), std::nullopt);
        ProposalStep step(*parts.segmenter, config.markers, *parts.low, *parts.high, config.validator, config.repair,
                          mode, config.low.http.retry.step_deadline_s, factory, config.provisional);
        const StepProposal result = step.run(obs, map, "Walk forward and stop by the table.", {}, 0);
        const planning::OctreePathValidator strict(map, result.validator, nullptr, proof);
        planning::ValidatorParams bp = result.validator;
        bp.provable_bound = true;
        bp.unknown = planning::UnknownSpace::kFree;
        const planning::OctreePathValidator bound(map, bp, nullptr, proof);
        for (const ProposalCandidate& c : result.candidates) {
          const planning::PathVerdict v = strict.validate(c.raw);
          ASSERT_EQ(v.collision_free, c.raw_verdict.collision_free);
          if (v.collision_free) {
            EXPECT_FALSE(c.provisional);
            continue;
          }
          const auto first = v.firstBlocked();
          ASSERT_TRUE(first.has_value());
          ASSERT_TRUE(v.segments[*first].first_hit.has_value());
          const planning::SegmentStatus status = v.segments[*first].status;
          double prefix = 0.0;
          for (size_t i = 0; i < *first; ++i) prefix += (c.raw[i + 1] - c.raw[i]).norm();
          if (status != planning::SegmentStatus::kUnsupported) {
            prefix += (*v.segments[*first].first_hit - c.raw[*first]).norm();
            prefix = std::max(0.0, prefix - result.validator.first_hit_tolerance);
          }
          EXPECT_NEAR(c.proven_prefix_m, prefix, 1e-9);
          // Independently: the raw path cut at its proven prefix is free.
          if (c.proven_prefix_m > 0.0) {
            Path3 cut{c.raw.front()};
            double left = c.proven_prefix_m;
            for (size_t i = 0; i + 1 < c.raw.size() && left > 0.0; ++i) {
              const double l = (c.raw[i + 1] - c.raw[i]).norm();
              cut.push_back(l <= left ? c.raw[i + 1] : Eigen::Vector3d(c.raw[i] + (c.raw[i + 1] - c.raw[i]) * (left / l)));
              left -= l;
            }
            EXPECT_TRUE(strict.validate(cut).collision_free) << "seed " << seed << " candidate " << c.id;
          }
          const bool arm = mode == SafetyMode::kRepair || mode == SafetyMode::kCheck;
          const bool want = on && arm &&
                            (status == planning::SegmentStatus::kCollision || status == planning::SegmentStatus::kUnknown) &&
                            prefix >= config.repair.prefix_min_length - 1e-9 && bound.validate(c.raw).collision_free;
          EXPECT_EQ(c.provisional, want) << "seed " << seed << " candidate " << c.id;
          if (!arm) {
            EXPECT_NE(c.safety, "provisional");
            continue;
          }
          if (c.provisional) {
            ++provisional;
            EXPECT_TRUE(c.usable);
            EXPECT_EQ(c.safety, "provisional");
            EXPECT_TRUE(c.path == c.raw) << "offered as proposed";
          } else {
            EXPECT_NE(c.safety, "provisional");
            if (!on) continue;
            // Each condition that keeps a refused path from being provisional, seen at least once.
            if (status == planning::SegmentStatus::kUnsupported) {
              ++kept_out[0];
            } else if (prefix < config.repair.prefix_min_length - 1e-9) {
              ++kept_out[1];
            } else {
              EXPECT_FALSE(bound.validate(c.raw).collision_free);
              ++kept_out[2];
            }
          }
        }
      }
    }
  }
  EXPECT_GT(provisional, 0) << "control: some refused paths are provisional";
  EXPECT_GT(kept_out[1], 0) << "control: some refused paths have too short a prefix";
  EXPECT_GT(kept_out[2], 0) << "control: the bound refuses some (a return in the robot's volume)";
  RecordProperty("unsupported_refusals", kept_out[0]);
}

// The full LLM route: markers drawn, four low-level calls to a real local server in one batch, a
// PathAgent call, a recorded cassette, and a replay that needs no server and gives the same choice.
TEST(ProposalStep, LlmStepRecordsACassetteThatReplaysIdenticallyWithoutTheServer) {
  const World world;
  const Observation obs = world.observe(7);
  const auto map = world.map(obs);
  const std::string cassette = (fs::temp_directory_path() / "aonav_step_cassette.jsonl").string();
  fs::remove(cassette);
  const std::string secret = "sk-never-on-disk";
  int first_choice = -2;
  std::vector<int> first_ids;
  {
    aonav::testing::FakeLlmServer server([](const std::string& user) -> std::string {
      if (user.find("Candidates:") != std::string::npos) return firstCandidate(user);
      // Low level: take the first two marker ids listed.
      std::smatch m;
      if (std::regex_search(user, m, std::regex("ids?[^:]*: (\\d+), (\\d+)"))) {
        return "```json\n{\"Waypoints\": [" + m[2].str() + "], \"Paths\": [[" + m[1].str() + ", " + m[2].str() + "]]}\n```";
      }
      return "I see no floor.";
    });
    AonavConfig config = loadConfig("", {"llm.low.provider=openai", "llm.low.base_url=" + server.openaiUrl(),
                                         "llm.low.model=local", "llm.high.provider=openai",
                                         "llm.high.base_url=" + server.openaiUrl(), "llm.high.model=local",
                                         "llm.cassette.mode=record", "llm.cassette.path=" + cassette});
    const SecretLookup secrets = [&](const std::string&) { return std::optional<std::string>(secret); };
    Components parts = evaluation::makeComponents(config, secrets, world.scene.get(), std::nullopt);
    ProposalStep step(*parts.segmenter, config.markers, *parts.low, *parts.high, config.validator, config.repair,
                      SafetyMode::kRepair);
    const StepProposal result = step.run(obs, map, "Walk to the kitchen.", {}, 0);
    first_choice = result.choice.candidate;
    for (const auto& c : result.candidates) first_ids.push_back(c.id);
    EXPECT_GT(server.requests(), 1);
    EXPECT_LE(server.maxInFlight(), 4);
    for (const auto& h : server.headersSeen()) EXPECT_NE(h.find(secret), std::string::npos) << "sent as a header";
  }
  std::ifstream in(cassette);
  std::stringstream text;
  text << in.rdbuf();
  EXPECT_EQ(text.str().find(secret), std::string::npos) << "the key is never recorded";
  // Replay: the server is gone, no key is set.
  AonavConfig replay = loadConfig("", {"llm.low.provider=openai", "llm.low.base_url=http://127.0.0.1:9/v1",
                                       "llm.low.model=local", "llm.high.provider=openai",
                                       "llm.high.base_url=http://127.0.0.1:9/v1", "llm.high.model=local",
                                       "llm.cassette.mode=replay", "llm.cassette.path=" + cassette});
  Components parts = evaluation::makeComponents(replay, noSecrets, world.scene.get(), std::nullopt);
  ProposalStep step(*parts.segmenter, replay.markers, *parts.low, *parts.high, replay.validator, replay.repair,
                    SafetyMode::kRepair);
  const StepProposal again = step.run(obs, map, "Walk to the kitchen.", {}, 0);
  EXPECT_EQ(again.choice.candidate, first_choice);
  std::vector<int> ids;
  for (const auto& c : again.candidates) ids.push_back(c.id);
  EXPECT_EQ(ids, first_ids);
  fs::remove(cassette);
}

}  // namespace
}  // namespace aonav::executive

namespace aonav::executive {
namespace {

// Issue 10, defect 3: a candidate whose judgement throws is unusable in the check and repair arms
// (its verdict stays blocked), and the error is reported; only the unchecked off arm follows it.
TEST(ProposalStep, ACandidateWhoseJudgementThrowsIsNeverUsable) {
  const World world;
  const AonavConfig config = loadConfig("", {"affordance.segmenter=semantic"});
  const Observation obs = world.observe(2);
  // A map that holds nothing near the robot: every candidate lies far outside its bounds, so the
  // validator refuses to judge it (an InvalidArgument inside the step).
  auto far = std::make_shared<octomap::OcTree>(0.05);
  far->updateNode(200.0, 200.0, 0.0, true);
  far->updateInnerOccupancy();
  for (SafetyMode mode : {SafetyMode::kCheck, SafetyMode::kRepair, SafetyMode::kOff}) {
    Components parts = evaluation::makeComponents(config, noSecrets, world.scene.get(), std::nullopt);
    ProposalStep step(*parts.segmenter, config.markers, *parts.low, *parts.high, config.validator, config.repair, mode);
    const StepProposal result = step.run(obs, far, "Walk forward.", {}, 0);
    ASSERT_FALSE(result.candidates.empty());
    for (const ProposalCandidate& c : result.candidates) {
      EXPECT_NE(c.error.find("outside the map"), std::string::npos) << c.error;
      EXPECT_FALSE(c.raw_verdict.collision_free);
      EXPECT_EQ(c.repair.status, planning::RepairStatus::kFailed);
      if (mode == SafetyMode::kOff) {
        EXPECT_TRUE(c.usable) << "the off arm executes raw proposals unchecked, as AO-Planner does";
      } else {
        EXPECT_FALSE(c.usable);
        EXPECT_NE(c.safety.find("judging failed"), std::string::npos) << c.safety;
      }
    }
    if (mode != SafetyMode::kOff) {
      EXPECT_EQ(result.chosen(), nullptr) << "nothing to choose";
    }
  }
}

}  // namespace
}  // namespace aonav::executive

namespace aonav::executive {
namespace {

std::optional<std::string> aKey(const std::string&) { return std::string("test-key"); }

// Issue 11, item 8: one deadline bounds all model calls of a step, and a step whose calls all
// failed says so.
TEST(ProposalStep, ASilentModelCostsAStepItsDeadlineAndTheStepIsReportedFailed) {
  const World world;
  const Observation obs = world.observe(7);
  const auto map = world.map(obs);
  aonav::testing::FakeLlmServer server;
  server.setFallback({aonav::testing::Behaviour::kAnswer, 200, "", 2500});  // silent past every deadline
  AonavConfig config = loadConfig("", {"llm.low.provider=openai", "llm.low.base_url=" + server.openaiUrl(),
                                       "llm.low.model=local", "llm.high.provider=openai",
                                       "llm.high.base_url=" + server.openaiUrl(), "llm.high.model=local",
                                       "llm.retry.timeout_s=2", "llm.retry.max_attempts=4", "llm.retry.step_deadline_s=1"});
  Components parts = evaluation::makeComponents(config, aKey, world.scene.get(), std::nullopt);
  ProposalStep step(*parts.segmenter, config.markers, *parts.low, *parts.high, config.validator, config.repair,
                    SafetyMode::kRepair, config.low.http.retry.step_deadline_s);
  const auto t0 = std::chrono::steady_clock::now();
  const StepProposal result = step.run(obs, map, "Walk to the kitchen.", {}, 0);
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_GT(server.requests(), 0) << "the models were asked";
  EXPECT_GE(result.llm_seconds, 0.7) << "and waited for";
  EXPECT_LT(result.llm_seconds, 1.5) << "4 attempts x 2 s without the deadline";
  EXPECT_LT(s, 10.0);
  EXPECT_TRUE(result.llm_failed);
  ASSERT_FALSE(result.llm_errors.empty());
  for (const std::string& e : result.llm_errors) EXPECT_NE(e.find("step deadline"), std::string::npos) << e;
}

TEST(ProposalStep, AStepWithOneAnswerHasNotFailed) {
  const World world;
  const Observation obs = world.observe(7);
  const auto map = world.map(obs);
  aonav::testing::FakeLlmServer server([](const std::string&) { return std::string(R"({"Action": "Stop"})"); });
  AonavConfig config = loadConfig("", {"llm.high.provider=openai", "llm.high.base_url=" + server.openaiUrl(),
                                       "llm.high.model=local", "affordance.segmenter=semantic"});
  Components parts = evaluation::makeComponents(config, aKey, world.scene.get(), std::nullopt);
  ProposalStep step(*parts.segmenter, config.markers, *parts.low, *parts.high, config.validator, config.repair,
                    SafetyMode::kRepair);
  const StepProposal result = step.run(obs, map, "Walk to the kitchen.", {}, 0);
  EXPECT_FALSE(result.llm_failed);
  EXPECT_TRUE(result.llm_errors.empty());
  EXPECT_THROW(ProposalStep(*parts.segmenter, config.markers, *parts.low, *parts.high, config.validator, config.repair,
                            SafetyMode::kRepair, 0.0),
               InvalidArgument);
}

}  // namespace
}  // namespace aonav::executive

namespace aonav::executive {
namespace {

// The low-level reply: a path through the first two marker ids the prompt lists.
std::string firstTwoMarkers(const std::string& user) {
  if (user.find("Candidates:") != std::string::npos) return firstCandidate(user);
  std::smatch m;
  if (std::regex_search(user, m, std::regex("in this view: (\\d+), (\\d+)"))) {
    return "{\"Waypoints\": [" + m[2].str() + "], \"Paths\": [[" + m[1].str() + ", " + m[2].str() + "]]}";
  }
  return "I see no floor.";
}

void expectSameJudgement(const StepProposal& a, const StepProposal& b) {
  ASSERT_EQ(a.candidates.size(), b.candidates.size());
  for (size_t k = 0; k < a.candidates.size(); ++k) {
    const ProposalCandidate& x = a.candidates[k];
    const ProposalCandidate& y = b.candidates[k];
    EXPECT_EQ(x.id, y.id);
    EXPECT_EQ(x.markers, y.markers);
    ASSERT_EQ(x.raw.size(), y.raw.size());
    for (size_t i = 0; i < x.raw.size(); ++i) EXPECT_TRUE(x.raw[i].isApprox(y.raw[i])) << "candidate " << x.id;
    EXPECT_EQ(x.raw_verdict.collision_free, y.raw_verdict.collision_free) << "candidate " << x.id;
    EXPECT_EQ(x.repair.status, y.repair.status) << "candidate " << x.id;
    EXPECT_EQ(x.usable, y.usable) << "candidate " << x.id;
    EXPECT_EQ(x.safety, y.safety) << "candidate " << x.id;
    EXPECT_EQ(x.error, y.error) << "candidate " << x.id;
  }
  EXPECT_EQ(a.choice.candidate, b.choice.candidate);
}

// Issue 13, overlap: the map update of a step runs while its low-level model calls are in flight
// (a loopback model answering in 300 ms), and validation, repair and the PathAgent see the map
// after that update. The update here cannot finish before the server has received a low-level
// request, so a step that waited for the map before asking the models would never see one.
TEST(ProposalStep, TheMapUpdateRunsWhileTheLowLevelCallsAreInFlightAndIsWaitedForBeforeJudging) {
  const World world;
  const Observation obs = world.observe(7);
  aonav::testing::FakeLlmServer server(firstTwoMarkers);
  server.setFallback({aonav::testing::Behaviour::kAnswer, 200, "", 300});
  const AonavConfig config = loadConfig("", {"llm.low.provider=openai", "llm.low.base_url=" + server.openaiUrl(),
                                             "llm.low.model=local", "llm.high.provider=openai",
                                             "llm.high.base_url=" + server.openaiUrl(), "llm.high.model=local"});
  Components parts = evaluation::makeComponents(config, aKey, world.scene.get(), std::nullopt);
  ProposalStep step(*parts.segmenter, config.markers, *parts.low, *parts.high, config.validator, config.repair,
                    SafetyMode::kRepair);
  // Reference: the map built before the step, as the step was run before the overlap.
  const StepProposal reference = step.run(obs, world.map(obs), "Walk to the kitchen.", {}, 0);
  ASSERT_FALSE(reference.candidates.empty());

  perception::OccupancyMapBuilder builder(perception::OccupancyMapParams{});
  const int requests_before = server.requests();
  bool saw_request = false;
  AsyncMapUpdate update;
  update.start([&] {
    for (int i = 0; i < 20000 && !saw_request; ++i) {
      saw_request = server.requests() > requests_before;
      if (!saw_request) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    builder.insertViews(perception::depthViewsOf(obs));
    return builder.shared();
  });
  int map_calls = 0;
  const StepProposal overlapped = step.run(obs, MapSource([&] {
                                             ++map_calls;
                                             return update.wait();
                                           }),
                                           "Walk to the kitchen.", {}, 0);
  EXPECT_TRUE(saw_request) << "the low-level calls were sent while the map update ran";
  EXPECT_EQ(map_calls, 1);
  EXPECT_FALSE(update.pending());
  const StepTimeline& t = overlapped.timeline;
  EXPECT_LT(update.lastStarted(), t.low_finished) << "the update began before the models answered";
  EXPECT_GT(update.lastFinished(), t.low_started) << "and ended after they were asked: the two overlapped";
  EXPECT_LE(t.low_finished, t.map_ready);
  EXPECT_LE(update.lastFinished(), t.map_ready) << "the map was read only after the update";
  EXPECT_LE(t.map_ready, t.judged);
  // The same verdicts as against the map built first: the judging saw the updated map.
  expectSameJudgement(overlapped, reference);
}

// Issue 13: a map update that throws fails the step closed, with the update's error.
TEST(ProposalStep, AMapUpdateThatThrowsFailsTheStepWithItsError) {
  const World world;
  const Observation obs = world.observe(3);
  const AonavConfig config = loadConfig("", {"affordance.segmenter=semantic"});
  Components parts = evaluation::makeComponents(config, noSecrets, world.scene.get(), std::nullopt);
  ProposalStep step(*parts.segmenter, config.markers, *parts.low, *parts.high, config.validator, config.repair,
                    SafetyMode::kRepair);
  AsyncMapUpdate update;
  update.start([]() -> std::shared_ptr<const octomap::OcTree> {
    throw InvalidArgument("views[2].depth: 10x10 does not match the camera's 256x256");
  });
  try {
    step.run(obs, MapSource([&] { return update.wait(); }), "Walk forward.", {}, 0);
    ADD_FAILURE() << "the step returned";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("views[2].depth: 10x10"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(update.pending());
  EXPECT_EQ(update.wait(), nullptr) << "no map was produced";
  // A later update succeeds and is returned.
  auto map = world.map(obs);
  update.start([&] { return map; });
  EXPECT_EQ(update.wait(), map);
  EXPECT_EQ(update.wait(), map) << "without a pending update, the last map";
}

// Issue 13: one ProposalStep serves every decision of an episode; nothing of one step (its pool,
// its validator's map) may leak into the next. A reused step judges each observation against
// its own map exactly as a fresh step does.
TEST(ProposalStep, AReusedStepJudgesEachObservationAgainstItsOwnMapAsAFreshStepDoes) {
  const World world;
  // Repairs end at their iteration cap, not the wall-time cap, so that load cannot change a verdict.
  const AonavConfig config = loadConfig("", {"affordance.segmenter=semantic", "proposer.corner_cut_rate=1.0",
                                             "repair.time_budget=10"});
  Components reused_parts = evaluation::makeComponents(config, noSecrets, world.scene.get(), std::nullopt);
  Components fresh_parts = evaluation::makeComponents(config, noSecrets, world.scene.get(), std::nullopt);
  ProposalStep reused(*reused_parts.segmenter, config.markers, *reused_parts.low, *reused_parts.high, config.validator,
                      config.repair, SafetyMode::kRepair);
  int usable = 0, dropped = 0;
  for (unsigned seed : {1u, 2u, 3u, 4u, 1u}) {
    const Observation obs = world.observe(seed);
    const auto map = world.map(obs);
    ProposalStep fresh(*fresh_parts.segmenter, config.markers, *fresh_parts.low, *fresh_parts.high, config.validator,
                       config.repair, SafetyMode::kRepair);
    const StepProposal a = reused.run(obs, map, "Walk forward.", {}, 0);
    const StepProposal b = fresh.run(obs, map, "Walk forward.", {}, 0);
    expectSameJudgement(a, b);
    for (const ProposalCandidate& c : a.candidates) (c.usable ? usable : dropped) += 1;
  }
  EXPECT_GT(usable, 0);
  EXPECT_GT(dropped + usable, 8);
}

}  // namespace
}  // namespace aonav::executive

namespace aonav::executive {
namespace {

// Issue 26: what the PathAgent's model is sent in each safety arm on one decision.
using Chains = std::map<std::string, std::vector<std::vector<int>>>;  // view name -> marker chains

struct ArmRequest {
  StepProposal step;
  std::string body;  // the PathAgent's request body (OpenAI wire format)
  Chains usable;     // the usable candidates' marker chains, in order
};

// Keeps, in each view's answer, only the chains `keep` lists for that view (none for a view it
// does not name).
void keepOnly(const Chains& keep, const std::vector<llm::LowLevelQuery>& queries,
              std::vector<llm::LowLevelResult>& results) {
  for (size_t i = 0; i < results.size(); ++i) {
    if (!results[i].answer) continue;
    const auto kept = keep.find(viewName(queries[i].view->direction));
    std::vector<std::vector<int>> paths;
    for (const auto& chain : results[i].answer->paths) {
      if (kept != keep.end() && std::count(kept->second.begin(), kept->second.end(), chain)) paths.push_back(chain);
    }
    results[i].answer.value().paths = paths;
  }
}

// The offline low level with corner cutting (some paths run through furniture), or, with `keep`,
// only the chains it lists for each view.
class KeepingLowLevel final : public llm::LowLevelProposer {
 public:
  KeepingLowLevel(llm::LowLevelProposer& inner, const std::optional<Chains>& keep) : inner_(inner), keep_(keep) {}
  std::vector<llm::LowLevelResult> propose(const std::vector<llm::LowLevelQuery>& queries) override {
    std::vector<llm::LowLevelResult> results = inner_.propose(queries);
    if (keep_) keepOnly(*keep_, queries, results);
    return results;
  }
  std::string name() const override { return "keeping " + inner_.name(); }

 private:
  llm::LowLevelProposer& inner_;
  const std::optional<Chains>& keep_;
};

// One decision under `mode`; the PathAgent is a model on a loopback server that answers
// "candidate 2" (or, with `last`, the last number it was shown). `settings` come last.
ArmRequest runArm(const World& world, const Observation& obs, const std::shared_ptr<const octomap::OcTree>& map,
                  SafetyMode mode, const std::optional<Chains>& keep = std::nullopt,
                  const std::vector<std::string>& settings = {}, bool last = false) {
  aonav::testing::FakeLlmServer server([last](const std::string& user) {
    std::string number = "2";
    const std::regex line("\\n(\\d+): in the ");
    for (auto it = std::sregex_iterator(user.begin(), user.end(), line); last && it != std::sregex_iterator(); ++it) {
      number = (*it)[1].str();
    }
    return R"({"Thought": "t", "New Planning": "p", "Action": )" + number + "}";
  });
  // Repairs end at their iteration cap, not the wall-time cap, so that load cannot change them.
  std::vector<std::string> all = {"affordance.segmenter=semantic", "proposer.corner_cut_rate=1.0",
                                  "repair.time_budget=10",         "llm.high.provider=openai",
                                  "llm.high.base_url=" + server.openaiUrl(), "llm.high.model=local"};
  all.insert(all.end(), settings.begin(), settings.end());
  const AonavConfig config = loadConfig("", all);
  const SecretLookup secrets = [](const std::string&) { return std::optional<std::string>("sk-test"); };
  Components parts = evaluation::makeComponents(config, secrets, world.scene.get(), std::nullopt);
  KeepingLowLevel low(*parts.low, keep);
  ProposalStep step(*parts.segmenter, config.markers, low, *parts.high, config.validator, config.repair, mode);
  ArmRequest arm;
  arm.step = step.run(obs, map, "Walk to the kitchen.", {}, 0);
  const std::vector<std::string> bodies = server.bodiesSeen();
  EXPECT_LE(bodies.size(), 1u) << "one PathAgent request";
  if (!bodies.empty()) arm.body = bodies.front();
  for (const ProposalCandidate& c : arm.step.candidates) {
    if (c.usable) arm.usable[viewName(c.view)].emplace_back(c.markers.begin() + 1, c.markers.end());
  }
  return arm;
}

std::vector<int> numbersInPrompt(const std::string& body) {
  const std::string user = nlohmann::json::parse(body)["messages"][1]["content"][0]["text"].get<std::string>();
  std::vector<int> numbers;
  const std::regex line("\\n(\\d+): in the ");
  for (auto it = std::sregex_iterator(user.begin(), user.end(), line); it != std::sregex_iterator(); ++it) {
    numbers.push_back(std::stoi((*it)[1].str()));
  }
  return numbers;
}

// The body with what may differ blanked: the prompt's lines of the candidates numbered in
// `lines` and the images of the views in `views`, view i's at content[first_image + image_stride * i].
std::string blanked(const std::string& body, const std::set<int>& lines, const std::set<size_t>& views,
                    size_t first_image = 1, size_t image_stride = 1) {
  nlohmann::json b = nlohmann::json::parse(body);
  nlohmann::json& content = b["messages"][1]["content"];
  std::istringstream user(content[0]["text"].get<std::string>());
  std::string text;
  for (std::string l; std::getline(user, l);) {
    std::smatch m;
    const bool blank = std::regex_match(l, m, std::regex("(\\d+): in the .*")) && lines.count(std::stoi(m[1].str()));
    text += (blank ? m[1].str() + ": <differs>" : l) + "\n";
  }
  content[0]["text"] = text;
  for (size_t i : views) content[first_image + image_stride * i]["image_url"]["url"] = "<differs>";
  return b.dump();
}

// In every arm the model sees the usable candidates numbered 1..k, in the prompt and on the
// images, and its "2" is the second of them; the records keep the step's ids (1..n over every
// proposal, dropped or not). An arm's request is the one the off arm sends when offered the same
// candidates: byte for byte in check, and in repair apart from the lines and views of repaired
// paths. Before the renumbering the check and repair prompts numbered with gaps.
TEST(ProposalStep, EveryArmShowsThePathAgentCandidatesOneToKAndOtherwiseTheSameRequest) {
  const World world;
  int gaps = 0, repaired = 0, compared = 0;
  for (unsigned seed = 1; seed <= 6; ++seed) {
    const Observation obs = world.observe(seed);
    const auto map = world.map(obs);
    std::vector<int> ids_off;
    for (SafetyMode mode : {SafetyMode::kOff, SafetyMode::kCheck, SafetyMode::kRepair}) {
      const ArmRequest arm = runArm(world, obs, map, mode);
      const std::string where = "seed " + std::to_string(seed) + ", " + toString(mode);
      std::vector<int> ids, shown, usable_ids;
      for (const ProposalCandidate& c : arm.step.candidates) {
        ids.push_back(c.id);
        if (!c.usable) {
          EXPECT_EQ(c.shown, 0) << where;
          continue;
        }
        usable_ids.push_back(c.id);
        shown.push_back(c.shown);
      }
      if (mode == SafetyMode::kOff) ids_off = ids;
      EXPECT_EQ(ids, ids_off) << where << ": the records' ids do not depend on the arm";
      std::vector<int> one_to_k(usable_ids.size());
      std::iota(one_to_k.begin(), one_to_k.end(), 1);
      EXPECT_EQ(shown, one_to_k) << where;
      gaps += usable_ids != one_to_k;
      if (usable_ids.size() < 2) continue;
      ASSERT_FALSE(arm.body.empty()) << where;
      EXPECT_EQ(numbersInPrompt(arm.body), one_to_k) << where;
      EXPECT_EQ(arm.step.choice.candidate, usable_ids[1]) << where << ": the answer 2 is the second shown";
      ASSERT_NE(arm.step.chosen(), nullptr);
      EXPECT_EQ(arm.step.chosen()->shown, 2);

      // The off arm offered exactly this arm's usable candidates.
      const ArmRequest same = runArm(world, obs, map, SafetyMode::kOff, arm.usable);
      ASSERT_EQ(same.step.candidates.size(), usable_ids.size()) << where;
      // What may differ: the line and the view of a candidate whose path is not the raw one.
      std::vector<const ProposalCandidate*> offered;
      for (const ProposalCandidate& c : arm.step.candidates) {
        if (c.usable) offered.push_back(&c);
      }
      std::set<int> lines;
      std::set<size_t> views;
      for (size_t j = 0; j < offered.size(); ++j) {
        const ProposalCandidate& theirs = same.step.candidates[j];
        ASSERT_EQ(offered[j]->markers, theirs.markers) << where;
        ASSERT_EQ(offered[j]->view, theirs.view) << where;
        const bool same_path = offered[j]->path.size() == theirs.path.size() &&
                               std::equal(theirs.path.begin(), theirs.path.end(), offered[j]->path.begin(),
                                          [](const auto& a, const auto& b) { return a == b; });
        if (same_path) continue;
        lines.insert(static_cast<int>(j) + 1);
        for (size_t i = 0; i < obs.views.size(); ++i) {
          if (obs.views[i].direction == theirs.view) views.insert(i);
        }
      }
      if (mode != SafetyMode::kRepair) {
        EXPECT_TRUE(lines.empty()) << where;
      }
      repaired += !lines.empty();
      EXPECT_EQ(blanked(arm.body, lines, views), blanked(same.body, lines, views)) << where;
      if (lines.empty()) {
        EXPECT_EQ(arm.body, same.body) << where << ": byte for byte";
      }
      ++compared;
    }
  }
  EXPECT_GT(gaps, 0) << "control: some check or repair decisions drop a candidate before a usable one";
  EXPECT_GT(compared, 6);
  EXPECT_GT(repaired, 0) << "control: some repair decisions offer a repaired path";
}

// A cassette records the model's answer as it was given, a number it was shown; the replay maps
// that number to the same candidate id, here one past the shown number (a candidate before it
// was dropped).
TEST(ProposalStep, AReplayedPathAgentAnswerNamesTheShownNumberAndPicksTheSameCandidate) {
  const World world;
  const std::string cassette = (fs::temp_directory_path() / "aonav_shown_numbers_cassette.jsonl").string();
  int replayed = 0;
  for (unsigned seed = 1; seed <= 6; ++seed) {
    const Observation obs = world.observe(seed);
    const auto map = world.map(obs);
    fs::remove(cassette);
    const ArmRequest recorded = runArm(world, obs, map, SafetyMode::kCheck, std::nullopt,
                                       {"llm.cassette.mode=record", "llm.cassette.path=" + cassette}, true);
    const ProposalCandidate* chosen = recorded.step.chosen();
    if (chosen == nullptr || chosen->id == chosen->shown) continue;  // no gap before the last shown
    const ArmRequest again = runArm(world, obs, map, SafetyMode::kCheck, std::nullopt,
                                    {"llm.cassette.mode=replay", "llm.cassette.path=" + cassette,
                                     "llm.high.base_url=http://127.0.0.1:9/v1"});
    EXPECT_TRUE(again.body.empty()) << "seed " << seed << ": replayed without the server";
    EXPECT_EQ(again.step.choice.candidate, chosen->id) << "seed " << seed;
    EXPECT_EQ(again.step.choice.account.calls, 1) << "seed " << seed << ": answered from the cassette";
    ++replayed;
  }
  fs::remove(cassette);
  EXPECT_GT(replayed, 0) << "control: some decisions choose a candidate shown under another number";
}

}  // namespace
}  // namespace aonav::executive

namespace aonav::executive {
namespace {

// llm.protocol ao-planner over several decisions of one episode.
// The offline low level keeping, on its n-th call, only the chains keep[n] lists for each view
// (every chain when keep is empty).
class KeepingPerCall final : public llm::LowLevelProposer {
 public:
  KeepingPerCall(llm::LowLevelProposer& inner, std::vector<Chains> keep) : inner_(inner), keep_(std::move(keep)) {}
  std::vector<llm::LowLevelResult> propose(const std::vector<llm::LowLevelQuery>& queries) override {
    std::vector<llm::LowLevelResult> results = inner_.propose(queries);
    const size_t call = calls_++;
    if (!keep_.empty()) keepOnly(keep_.at(call), queries, results);
    return results;
  }
  std::string name() const override { return "keeping per call " + inner_.name(); }

 private:
  llm::LowLevelProposer& inner_;
  std::vector<Chains> keep_;
  size_t calls_ = 0;
};

// The decisions of one episode under `mode` and llm.protocol `protocol`, one step for all; the
// PathAgent is a model on a loopback server answering the second number it was shown (the first
// when there is one) with the New Planning "plan of answer N".
struct Episode {
  std::vector<StepProposal> steps;
  std::vector<std::string> bodies;  // the PathAgent's request of each decision ("" = none)
  std::vector<Chains> usable;       // each decision's usable chains
};

Episode runEpisode(const World& world, const std::vector<Observation>& observations, SafetyMode mode,
                   const std::string& protocol, const std::vector<Chains>& keep = {}, std::vector<int> decisions = {}) {
  std::atomic<int> answered{0};
  aonav::testing::FakeLlmServer server([&answered](const std::string& user) {
    std::vector<std::string> numbers;
    const std::regex line("\\n(\\d+): in the ");
    for (auto it = std::sregex_iterator(user.begin(), user.end(), line); it != std::sregex_iterator(); ++it) {
      numbers.push_back((*it)[1].str());
    }
    const std::string action = numbers.size() > 1 ? numbers[1] : numbers.empty() ? "1" : numbers[0];
    return R"({"Thought": "t", "New Planning": "plan of answer )" + std::to_string(++answered) +
           R"(", "Action": )" + action + "}";
  });
  const AonavConfig config = loadConfig("", {"affordance.segmenter=semantic", "proposer.corner_cut_rate=1.0",
                                             "repair.time_budget=10", "llm.high.provider=openai",
                                             "llm.high.base_url=" + server.openaiUrl(), "llm.high.model=local",
                                             "llm.protocol=" + protocol});
  const SecretLookup secrets = [](const std::string&) { return std::optional<std::string>("sk-test"); };
  Components parts = evaluation::makeComponents(config, secrets, world.scene.get(), std::nullopt);
  KeepingPerCall low(*parts.low, keep);
  ProposalStep step(*parts.segmenter, config.markers, low, *parts.high, config.validator, config.repair, mode);
  if (decisions.empty()) {
    for (size_t d = 0; d < observations.size(); ++d) decisions.push_back(static_cast<int>(d));
  }
  Episode episode;
  for (size_t k = 0; k < decisions.size(); ++k) {
    const Observation& obs = observations[k];
    const size_t before = server.bodiesSeen().size();
    episode.steps.push_back(step.run(obs, world.map(obs), "Walk to the kitchen.", {}, decisions[k]));
    const std::vector<std::string> bodies = server.bodiesSeen();
    EXPECT_LE(bodies.size(), before + 1) << "one PathAgent request per decision";
    episode.bodies.push_back(bodies.size() > before ? bodies.back() : std::string());
    Chains usable;
    for (const ProposalCandidate& c : episode.steps.back().candidates) {
      if (c.usable) usable[viewName(c.view)].emplace_back(c.markers.begin() + 1, c.markers.end());
    }
    episode.usable.push_back(usable);
  }
  return episode;
}

std::vector<int> shownNumbers(const StepProposal& step) {
  std::vector<int> shown;
  for (const ProposalCandidate& c : step.candidates) {
    if (c.usable) shown.push_back(c.shown);
  }
  return shown;
}

std::vector<int> consecutive(int first, size_t count) {
  std::vector<int> out(count);
  std::iota(out.begin(), out.end(), first);
  return out;
}

// ao-planner: the shown numbers continue from the previous decision's last (in the records, the
// prompt and the image labels), a decision run again keeps its first number and decision 0 starts
// again at 1; every image is labelled with its view and sent with detail; the previous answer's
// New Planning is the request's Previous Planning. Under aonav (the control) every decision
// numbers 1..k.
TEST(ProposalStep, UnderAoPlannerNumbersContinueAcrossDecisionsAndThePreviousPlanningIsSent) {
  const World world;
  const std::vector<Observation> obs = {world.observe(1), world.observe(2), world.observe(3), world.observe(4),
                                        world.observe(5)};
  const Episode ao = runEpisode(world, obs, SafetyMode::kOff, "ao-planner", {}, {0, 1, 2, 2, 0});
  const Episode plain = runEpisode(world, obs, SafetyMode::kOff, "aonav", {}, {0, 1, 2, 2, 0});
  int first = 1;
  std::vector<int> firsts;
  for (size_t k = 0; k < ao.steps.size(); ++k) {
    const std::string where = "run " + std::to_string(k);
    const std::vector<int> shown = shownNumbers(ao.steps[k]);
    ASSERT_FALSE(shown.empty()) << where << ": control: the decision offers candidates";
    if (k == 3) first = firsts[2];  // decision 2 again: its first number again
    if (k == 4) first = 1;          // decision 0: a new episode
    firsts.push_back(first);
    EXPECT_EQ(shown, consecutive(first, shown.size())) << where;
    EXPECT_EQ(shownNumbers(plain.steps[k]), consecutive(1, shownNumbers(plain.steps[k]).size())) << where;
    ASSERT_FALSE(ao.bodies[k].empty()) << where;
    EXPECT_EQ(numbersInPrompt(ao.bodies[k]), shown) << where;
    const nlohmann::json body = nlohmann::json::parse(ao.bodies[k]);
    const nlohmann::json& content = body["messages"][1]["content"];
    ASSERT_EQ(content.size(), 1 + 2 * obs[k].views.size()) << where;
    for (size_t i = 0; i < obs[k].views.size(); ++i) {
      const std::string view = viewName(obs[k].views[i].direction);
      std::string numbers;
      for (const ProposalCandidate& c : ao.steps[k].candidates) {
        if (c.usable && c.view == obs[k].views[i].direction) {
          numbers += (numbers.empty() ? "" : ", ") + std::to_string(c.shown);
        }
      }
      EXPECT_EQ(content[1 + 2 * i]["type"], "text") << where;
      EXPECT_EQ(content[1 + 2 * i]["text"],
                "(" + view + ") Locations {" + numbers + "} in Image " + std::to_string(i) + ":")
          << where;
      EXPECT_EQ(content[2 + 2 * i]["image_url"]["detail"], "low") << where << ", image " << i;
    }
    const std::string text = content[0]["text"];
    // The server numbers its answers 1, 2, ...: run k follows the answer of run k - 1, except the
    // new episode's first decision.
    const std::string previous = k == 0 || k == 4 ? "Navigation has just started, with no planning yet."
                                 : k == 3         ? "plan of answer 2"  // decision 2's own answer is forgotten
                                                  : "plan of answer " + std::to_string(k);
    EXPECT_NE(text.find("\nPrevious Planning: " + previous), std::string::npos) << where << "\n" << text;
    // The answer ("the second number shown") is the second usable candidate.
    if (shown.size() > 1) {
      ASSERT_NE(ao.steps[k].chosen(), nullptr) << where;
      EXPECT_EQ(ao.steps[k].chosen()->shown, first + 1) << where;
    }
    const nlohmann::json plain_body = nlohmann::json::parse(plain.bodies[k]);
    EXPECT_EQ(plain_body.dump().find("Previous Planning"), std::string::npos) << where;
    EXPECT_EQ(plain_body.dump().find("detail"), std::string::npos) << where;
    EXPECT_EQ(plain_body["messages"][1]["content"].size(), 1 + obs[k].views.size()) << where;
    first += static_cast<int>(shown.size());
  }
  EXPECT_GT(firsts[1], 1) << "control: decision 1 continues past 1";
}

// The ao-planner body with what may differ blanked: the prompt's lines of the candidates numbered
// in `lines` and the images (each after its label) of the views in `views`.
std::string blankedAoPlanner(const std::string& body, const std::set<int>& lines, const std::set<size_t>& views) {
  return blanked(body, lines, views, 2, 2);
}

// ao-planner keeps the arms' requests apart only where their candidates differ: at an episode's
// second decision, numbered on from the first decision's count, an arm's request is the one the
// off arm sends when offered the same candidates at both decisions: byte for byte in check, and in
// repair apart from the lines and views of repaired paths.
TEST(ProposalStep, UnderAoPlannerEveryArmsRequestDiffersFromTheOffArmsOnlyWhereItsCandidatesDo) {
  const World world;
  int repaired = 0, compared = 0, continued = 0;
  for (unsigned seed = 1; seed <= 4; ++seed) {
    const std::vector<Observation> obs = {world.observe(seed), world.observe(seed + 10)};
    for (SafetyMode mode : {SafetyMode::kOff, SafetyMode::kCheck, SafetyMode::kRepair}) {
      const Episode arm = runEpisode(world, obs, mode, "ao-planner");
      const std::string where = "seed " + std::to_string(seed) + ", " + toString(mode);
      const std::vector<int> first_shown = shownNumbers(arm.steps[0]);
      const std::vector<int> shown = shownNumbers(arm.steps[1]);
      if (shown.empty()) continue;
      const int first = 1 + static_cast<int>(first_shown.size());
      EXPECT_EQ(shown, consecutive(first, shown.size())) << where;
      continued += first > 1;
      ASSERT_FALSE(arm.bodies[1].empty()) << where;
      EXPECT_EQ(numbersInPrompt(arm.bodies[1]), shown) << where;
      const Episode same = runEpisode(world, obs, SafetyMode::kOff, "ao-planner", arm.usable);
      ASSERT_EQ(shownNumbers(same.steps[0]), first_shown) << where << ": the same first decision";
      ASSERT_EQ(shownNumbers(same.steps[1]), shown) << where;
      std::vector<const ProposalCandidate*> offered, theirs;
      for (const ProposalCandidate& c : arm.steps[1].candidates) {
        if (c.usable) offered.push_back(&c);
      }
      for (const ProposalCandidate& c : same.steps[1].candidates) theirs.push_back(&c);
      ASSERT_EQ(offered.size(), theirs.size()) << where;
      std::set<int> lines;
      std::set<size_t> views;
      for (size_t j = 0; j < offered.size(); ++j) {
        ASSERT_EQ(offered[j]->markers, theirs[j]->markers) << where;
        const bool same_path = offered[j]->path.size() == theirs[j]->path.size() &&
                               std::equal(theirs[j]->path.begin(), theirs[j]->path.end(), offered[j]->path.begin(),
                                          [](const auto& a, const auto& b) { return a == b; });
        if (same_path) continue;
        lines.insert(offered[j]->shown);
        for (size_t i = 0; i < obs[1].views.size(); ++i) {
          if (obs[1].views[i].direction == theirs[j]->view) views.insert(i);
        }
      }
      if (mode != SafetyMode::kRepair) {
        EXPECT_TRUE(lines.empty()) << where;
      }
      repaired += !lines.empty();
      EXPECT_EQ(blankedAoPlanner(arm.bodies[1], lines, views), blankedAoPlanner(same.bodies[1], lines, views)) << where;
      if (lines.empty()) {
        EXPECT_EQ(arm.bodies[1], same.bodies[1]) << where << ": byte for byte";
      }
      ++compared;
    }
  }
  EXPECT_GT(compared, 6);
  EXPECT_GT(continued, 6) << "control: second decisions numbered past 1";
  EXPECT_GT(repaired, 0) << "control: some repair decisions offer a repaired path";
}

}  // namespace
}  // namespace aonav::executive

namespace aonav::executive {
namespace {

// Issue 24: the proposal step encodes a model image only for a provider that reads it. A new
// offline low level (its error model counts calls), wrapped, with its readsImages() answer chosen;
// what it was asked is kept.
class ImageReadingLowLevel final : public llm::LowLevelProposer {
 public:
  ImageReadingLowLevel(const llm::HeuristicProposerParams& params, bool reads) : inner_(params), reads_(reads) {}
  std::vector<llm::LowLevelResult> propose(const std::vector<llm::LowLevelQuery>& queries) override {
    for (const llm::LowLevelQuery& q : queries) pngs.push_back(q.annotated_png);
    return inner_.propose(queries);
  }
  std::string name() const override { return inner_.name(); }
  bool readsImages() const override { return reads_; }
  std::vector<std::string> pngs;

 private:
  llm::HeuristicLowLevelProposer inner_;
  bool reads_;
};

// The offline PathAgent, wrapped the same way.
class ImageReadingPathAgent final : public llm::PathAgent {
 public:
  explicit ImageReadingPathAgent(bool reads) : reads_(reads) {}
  llm::PathChoice choose(const llm::PathAgentQuery& query) override {
    images = query.images;
    image_views = query.image_views;
    return inner_.choose(query);
  }
  std::string name() const override { return inner_.name(); }
  bool readsImages() const override { return reads_; }
  std::vector<std::string> images;
  std::vector<ViewDirection> image_views;

 private:
  llm::HeuristicPathAgent inner_;
  bool reads_;
};

// A provider that does not override readsImages() gets images: a new one is never starved.
class DefaultLowLevel final : public llm::LowLevelProposer {
 public:
  std::vector<llm::LowLevelResult> propose(const std::vector<llm::LowLevelQuery>& queries) override {
    return std::vector<llm::LowLevelResult>(queries.size());
  }
  std::string name() const override { return "default"; }
};
class DefaultPathAgent final : public llm::PathAgent {
 public:
  llm::PathChoice choose(const llm::PathAgentQuery&) override { return {}; }
  std::string name() const override { return "default"; }
};

TEST(ProposalStep, ModelImagesAreEncodedOnlyForAProviderThatReadsThemAndTheDrawnImagesAreKeptEither) {
  const AonavConfig offline = loadConfig("", {});
  const World world;
  const SecretLookup secrets = [](const std::string&) { return std::optional<std::string>("sk-test"); };
  Components parts = evaluation::makeComponents(offline, noSecrets, world.scene.get(), std::nullopt);
  EXPECT_FALSE(parts.low->readsImages()) << "the heuristic low level reads markers, mask and depth";
  EXPECT_FALSE(parts.high->readsImages()) << "the heuristic PathAgent reads the instruction and the candidates";
  EXPECT_FALSE(llm::OraclePathAgent([](const auto&, const auto&) { return 0.0; }, Eigen::Vector3d::Zero()).readsImages());
  EXPECT_TRUE(DefaultLowLevel().readsImages());
  EXPECT_TRUE(DefaultPathAgent().readsImages());
  const AonavConfig models = loadConfig("", {"llm.low.provider=openai", "llm.high.provider=openai"});
  Components llms = evaluation::makeComponents(models, secrets, world.scene.get(), std::nullopt);
  EXPECT_TRUE(llms.low->readsImages()) << "a model sees the annotated view";
  EXPECT_TRUE(llms.high->readsImages()) << "a model sees the candidates drawn";

  int compared_views = 0, compared_images = 0;
  for (unsigned seed = 1; seed <= 3; ++seed) {
    const Observation obs = world.observe(seed);
    const auto map = world.map(obs);
    std::vector<StepProposal> steps;
    std::vector<std::unique_ptr<ImageReadingLowLevel>> lows;
    std::vector<std::unique_ptr<ImageReadingPathAgent>> highs;
    for (bool reads : {true, false}) {
      lows.push_back(std::make_unique<ImageReadingLowLevel>(offline.proposer, reads));
      highs.push_back(std::make_unique<ImageReadingPathAgent>(reads));
      ProposalStep step(*parts.segmenter, offline.markers, *lows.back(), *highs.back(), offline.validator,
                        offline.repair, SafetyMode::kOff);
      steps.push_back(step.run(obs, map, "Walk forward and stop.", {}, 0));
    }
    const std::string where = "seed " + std::to_string(seed);
    const StepProposal& reading = steps[0];
    const StepProposal& blind = steps[1];
    ASSERT_EQ(lows[0]->pngs.size(), obs.views.size()) << where;
    ASSERT_EQ(lows[1]->pngs.size(), obs.views.size()) << where;
    ASSERT_EQ(reading.views.size(), blind.views.size()) << where;
    for (size_t i = 0; i < obs.views.size(); ++i) {
      ASSERT_FALSE(reading.views[i].annotated.empty()) << where;
      EXPECT_EQ(lows[0]->pngs[i], perception::encodePng(reading.views[i].annotated)) << where << ": the drawn view";
      EXPECT_TRUE(lows[1]->pngs[i].empty()) << where << ": not encoded for a proposer that does not read it";
      EXPECT_EQ(blind.views[i].annotated.data, reading.views[i].annotated.data) << where << ": drawn either way";
      EXPECT_EQ(blind.views[i].candidates_image.data, reading.views[i].candidates_image.data) << where;
      ++compared_views;
    }
    ASSERT_EQ(highs[0]->images.size(), obs.views.size()) << where << ": one image per view with RGB";
    ASSERT_EQ(highs[1]->images.size(), obs.views.size()) << where << ": one entry per view, left empty";
    EXPECT_EQ(highs[1]->image_views, highs[0]->image_views) << where;
    for (size_t i = 0; i < obs.views.size(); ++i) {
      EXPECT_EQ(highs[0]->images[i], perception::encodePng(reading.views[i].candidates_image)) << where;
      EXPECT_TRUE(highs[1]->images[i].empty()) << where;
      ++compared_images;
    }
    ASSERT_EQ(reading.candidates.size(), blind.candidates.size()) << where;
    for (size_t k = 0; k < reading.candidates.size(); ++k) {
      EXPECT_EQ(reading.candidates[k].markers, blind.candidates[k].markers) << where;
      EXPECT_EQ(reading.candidates[k].shown, blind.candidates[k].shown) << where;
    }
    EXPECT_EQ(reading.choice.candidate, blind.choice.candidate) << where;
  }
  EXPECT_EQ(compared_views, 12);
  EXPECT_EQ(compared_images, 12);
}

}  // namespace
}  // namespace aonav::executive

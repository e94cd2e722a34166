// SPDX-License-Identifier: Apache-2.0
#include "aonav/evaluation/mesh_judge.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <utility>
#include <vector>

#include <iostream>

#include <gtest/gtest.h>
#include <octomap/OcTree.h>

#include "aonav/common/text.hpp"
#include "aonav/evaluation/regression.hpp"
#include "aonav/perception/observation_io.hpp"
#include "aonav/planning/path_validator.hpp"
#include "aonav/sim/environment.hpp"
#include "aonav/sim/episode_generator.hpp"
#include "aonav/sim/mesh_loader.hpp"
#include "support/generated_episodes.hpp"

namespace aonav::evaluation {
namespace {

using executive::AonavConfig;
using evaluation::CaseResult;
using executive::Components;
using executive::NavigationContext;
using executive::ProposalCandidate;
using executive::StepProposal;
using evaluation::EpisodeOutcome;
using evaluation::RegressionCase;
using evaluation::findCases;
using executive::loadConfig;
using evaluation::readCase;
using evaluation::runCase;

using testing::oneEpisode;

std::optional<std::string> none(const std::string&) { return std::nullopt; }

TEST(MeshJudge, AnOracleEpisodeEndsWithStopAndJudgedProposals) {
  const auto scene = sim::Scene::load("builtin:2");
  const sim::Episode episode = oneEpisode(*scene, 3, 3.0, 6.0);
  const AonavConfig config = loadConfig("", {"llm.high.provider=oracle", "sim.view_size=128", "executive.max_decisions=8"});
  const std::string log = (std::filesystem::temp_directory_path() / "aonav_nav_bt.log").string();
  std::filesystem::remove(log);
  const EpisodeOutcome out = runJudgedEpisode(episode, scene, config, none, log);
  EXPECT_GT(out.stats.decisions, 0);
  EXPECT_LE(out.stats.decisions, 8);
  EXPECT_GT(out.stats.candidates, 0);
  EXPECT_EQ(static_cast<int>(out.judged.candidates.size()), out.stats.candidates);
  EXPECT_EQ(out.judged.stats.true_positives + out.judged.stats.false_positives + out.judged.stats.false_negatives + out.judged.stats.true_negatives,
            out.stats.candidates);
  EXPECT_EQ(out.judged.stats.truly_free_candidates, out.judged.stats.false_positives + out.judged.stats.true_negatives);
  EXPECT_EQ(out.judged.stats.false_alarms.total(), out.judged.stats.false_positives) << "every false alarm has one reason";
  EXPECT_GT(out.trajectory.steps, 0);
  EXPECT_LE(out.trajectory.steps, config.sim.max_steps);
  EXPECT_LT(out.metrics.navigation_error, episode.geodesic_distance) << "the oracle gets closer";
  std::ifstream in(log);
  std::vector<std::string> lines;
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  ASSERT_GE(lines.size(), 3u);
  EXPECT_EQ(lines.front(), "=== episode " + episode.episode_id + " arm repair begins ===");
  EXPECT_NE(lines[1].find("IDLE -> "), std::string::npos) << "transition log written";
  EXPECT_EQ(lines.back().rfind("=== episode " + episode.episode_id + " arm repair ends: SUCCESS, " +
                                   std::to_string(out.trajectory.steps) + " steps, " +
                                   std::to_string(out.stats.decisions) + " decisions",
                               0),
            0u)
      << lines.back();
  // What run writes per decision and per step comes from these.
  ASSERT_EQ(static_cast<int>(out.decisions.size()), out.stats.decisions);
  int candidates = 0;
  for (size_t k = 0; k < out.decisions.size(); ++k) {
    EXPECT_EQ(out.decisions[k].decision, static_cast<int>(k) + 1);
    candidates += static_cast<int>(out.decisions[k].candidates.size());
  }
  EXPECT_EQ(candidates, out.stats.candidates);
  EXPECT_EQ(out.decisions.front().agent.p_WB, out.trajectory.positions.front()) << "the first decision is at the start";
  ASSERT_EQ(out.yaws.size(), out.trajectory.positions.size());
  ASSERT_EQ(out.collided.size(), out.trajectory.positions.size());
  EXPECT_DOUBLE_EQ(out.yaws.front(), wrapToPi(episode.start.yaw));
  EXPECT_EQ(static_cast<int>(std::count(out.collided.begin(), out.collided.end(), true)), out.trajectory.collisions);
}

// Capture: decisions with truly colliding raw proposals become cases that regress can run, and
// their recorded ground truth agrees with the episode's own judgement.
TEST(MeshJudge, CapturedFailuresAreRunnableRegressionCases) {
  const auto scene = sim::Scene::load("builtin:2");
  const sim::Episode episode = oneEpisode(*scene, 3, 3.0, 6.0);
  const AonavConfig config = loadConfig("", {"llm.high.provider=oracle", "sim.view_size=128", "executive.max_decisions=4",
                                             "safety.mode=off", "proposer.corner_cut_rate=1.0"});
  const std::string dir = (std::filesystem::temp_directory_path() / "aonav_captured").string();
  std::filesystem::remove_all(dir);
  const EpisodeOutcome out = runJudgedEpisode(episode, scene, config, none, "", dir);
  ASSERT_GT(out.judged.stats.truly_colliding_proposals, 0) << "the error model makes colliding proposals";
  ASSERT_GT(out.judged.stats.captured_cases, 0);
  const std::vector<std::string> cases = findCases({dir});
  EXPECT_EQ(static_cast<int>(cases.size()), out.judged.stats.captured_cases);
  int colliding = 0;
  for (const std::string& c : cases) {
    const RegressionCase rc = readCase(c);
    EXPECT_EQ(rc.scene, "builtin:2");
    EXPECT_FALSE(rc.tags.empty());
    const CaseResult r = runCase(rc);
    EXPECT_NE(r.status, "error") << r.error;
    for (const auto& p : r.proposals) colliding += p.raw_truly_collides.value_or(false);
  }
  EXPECT_GT(colliding, 0);
}

// Issue 10, defect 6, and issue 22, item 4: the repair arm's safety figures, each measured against
// the scene mesh, over 20 seeds (one episode each; it used to pin seed 6, since seeds 5 and 7 gave a
// repaired detour through the blind region that truly collided): no executed FORWARD touches it
// (judged by the displacement that happened, whether or not the navmesh reported a collision), the
// validator misses nothing the map observed, and no repaired path truly collides, not even inside
// the cameras' blind region (detours are planned only through observed space). Positive controls:
// the error model makes truly colliding proposals that the validator catches (the contact counter's
// own positive control is MeshJudge.AForwardTheNavmeshAllowsThatTouchesTheMeshIsCounted).
TEST(MeshJudge, TheRepairArmHasNoContactNoMissAndNoCollidingRepairOver20Seeds) {
  const auto scene = sim::Scene::load("builtin:2");
  // The judge's counters with the runtime's decisions and repairs, summed over an arm's episodes.
  struct ArmTotals : JudgeStats {
    int decisions = 0;
    int repairs = 0;
  };
  ArmTotals repair{}, off{};
  int episodes = 0;
  for (unsigned seed = 1; seed <= 20; ++seed) {
    const sim::Episode e = oneEpisode(*scene, seed, 3.0, 6.0);
    for (const char* arm : {"repair", "off"}) {
      // The off arm on every fourth seed: its contacts are the positive control.
      if (std::string(arm) == "off" && seed % 4 != 1) continue;
      const AonavConfig config = loadConfig("", {"llm.high.provider=oracle", "sim.view_size=128", "executive.max_decisions=6",
                                                 std::string("safety.mode=") + arm, "proposer.corner_cut_rate=0.6"});
      ArmTotals& total = std::string(arm) == "repair" ? repair : off;
      const EpisodeOutcome out = runJudgedEpisode(e, scene, config, none, "");
      total.contact_collisions += out.judged.stats.contact_collisions;
      total.false_negatives += out.judged.stats.false_negatives;
      total.unobserved_misses += out.judged.stats.unobserved_misses;
      total.true_positives += out.judged.stats.true_positives;
      total.repaired_truly_colliding += out.judged.stats.repaired_truly_colliding;
      if (out.judged.stats.repaired_truly_colliding > 0 || out.judged.stats.contact_collisions > 0) {
        std::cout << "[mesh-judge] seed " << seed << " arm " << arm << ": " << out.judged.stats.repaired_truly_colliding
                  << " repaired paths truly colliding (" << out.judged.stats.repaired_unobserved_colliding
                  << " through unobserved space, " << out.judged.stats.repaired_subvoxel_colliding
                  << " within a voxel of an observed surface), " << out.judged.stats.contact_collisions << " executed contacts\n";
      }
      total.repaired_unobserved_colliding += out.judged.stats.repaired_unobserved_colliding;
      total.repaired_subvoxel_colliding += out.judged.stats.repaired_subvoxel_colliding;
      total.truly_colliding_proposals += out.judged.stats.truly_colliding_proposals;
      total.decisions += out.stats.decisions;
      total.repairs += out.stats.repairs;
      episodes += std::string(arm) == "repair";
    }
  }
  std::cout << "[mesh-judge] repair arm, " << episodes << " episodes: " << repair.decisions << " decisions, "
            << repair.truly_colliding_proposals << " truly colliding proposals, " << repair.true_positives << " caught, "
            << repair.false_negatives << " misses, " << repair.unobserved_misses << " passed through unobserved space, "
            << repair.repairs << " repairs, " << repair.repaired_truly_colliding << " truly colliding, "
            << repair.contact_collisions << " executed contacts; off arm: " << off.contact_collisions << " contacts\n";
  EXPECT_GE(episodes, 20);
  EXPECT_GT(repair.truly_colliding_proposals, 0) << "the error model makes colliding proposals to catch";
  EXPECT_GT(repair.true_positives, 0);
  EXPECT_GT(repair.repairs, 0);
  EXPECT_EQ(repair.contact_collisions, 0);
  EXPECT_EQ(repair.false_negatives, 0);
  // A repaired path may touch a surface the map does not hold: within a voxel of an observed one, in
  // voxels passing rays carved free (seed 19: a table top's edge 5 mm into such a voxel). That is
  // counted apart; every other truly colliding repair is a failure of the proof.
  EXPECT_EQ(repair.repaired_truly_colliding - repair.repaired_subvoxel_colliding, 0)
      << repair.repaired_unobserved_colliding << " in the blind region";
  EXPECT_GT(off.truly_colliding_proposals, 0);
}

// Issue 22: a captured case keeps the views its decision was judged from, so that regress takes
// the blind region from where those cameras stood (validatorParamsFor), not from each proposal's
// first point.

// An environment nobody steps: the context needs one, the judge never calls it.
class StandingRobot final : public Environment {
 public:
  Observation reset(const EpisodeStart&) override { return {}; }
  StepResult step(Action) override { return {}; }
  AgentPose pose() const override { return {}; }
};

// A mesh judge watching the context of a robot that stands still: the tests call the judge by hand.
struct JudgedContext {
  JudgedContext(std::shared_ptr<const sim::Scene> scene, const AonavConfig& config, const std::string& capture_dir = "")
      : primary(executive::makeComponents(config, none, nullptr, std::nullopt)),
        judge(std::move(scene), config, capture_dir),
        ctx(robot, config, primary, nullptr, {&judge}) {}
  Components primary;
  StandingRobot robot;
  MeshJudge judge;
  NavigationContext ctx;
};

// The robot at the origin facing +x: the scene's four views there, inserted into the context's map.
AgentPose observeFromOrigin(NavigationContext& ctx, const sim::Scene& scene, const AonavConfig& config) {
  AgentPose pose;
  pose.p_WB = Eigen::Vector3d(0.0, 0.0, 0.0);
  pose.yaw = 0.0;
  ctx.observation = sim::renderObservation(scene, pose, config.sim);
  ctx.updateMap();
  return pose;
}

using Box = std::pair<Eigen::Vector3d, Eigen::Vector3d>;

// A closed room, 6 x 6 x 2.5 m with the floor's top at z = 0, holding `boxes`; written as OBJ and
// loaded from that file, so that a captured case names it and regress judges against it.
std::shared_ptr<const sim::Scene> roomScene(const std::string& file, const std::vector<Box>& boxes,
                                            const AonavConfig& config) {
  sim::TriangleMesh mesh;
  const sim::Rgb grey{120, 120, 120};
  const std::uint16_t room = mesh.addObject({"wall", "", grey, {}});
  mesh.addBox({-3, -3, -0.1}, {3, 3, 0}, mesh.addObject({"floor", "", grey, {}}), grey);
  mesh.addBox({-3.1, -3.1, 0}, {-3, 3.1, 2.5}, room, grey);
  mesh.addBox({3, -3.1, 0}, {3.1, 3.1, 2.5}, room, grey);
  mesh.addBox({-3, -3.1, 0}, {3, -3, 2.5}, room, grey);
  mesh.addBox({-3, 3, 0}, {3, 3.1, 2.5}, room, grey);
  mesh.addBox({-3.1, -3.1, 2.5}, {3.1, 3.1, 2.6}, room, grey);
  for (const Box& b : boxes) mesh.addBox(b.first, b.second, mesh.addObject({"box", "", {200, 0, 0}, {}}), {200, 0, 0});
  sim::writeMesh(mesh, file);
  return sim::Scene::load(file, config.scene_load);
}

// `name` in the temporary folder, emptied and made.
std::filesystem::path freshFolder(const std::string& name) {
  const std::filesystem::path path = std::filesystem::temp_directory_path() / name;
  std::filesystem::remove_all(path);
  std::filesystem::create_directories(path);
  return path;
}

// A mesh judge's context in roomScene's room holding `boxes` (written to ROOT/room.obj, ROOT the
// fresh temporary folder `folder`), with the robot observed at the origin facing +x; with `capture`
// the judge writes its cases to ROOT/cases.
struct JudgedRoom {
  JudgedRoom(const std::string& folder, const std::vector<std::string>& settings, const std::vector<Box>& boxes,
             bool capture, const std::string& episode_id = "")
      : root(freshFolder(folder)),
        config(loadConfig("", settings)),
        scene(roomScene((root / "room.obj").string(), boxes, config)),
        judged(scene, config, capture ? (root / "cases").string() : "") {
    judged.ctx.episode_id = episode_id;
    pose = observeFromOrigin(judged.ctx, *scene, config);
  }
  std::filesystem::path root;
  AonavConfig config;
  std::shared_ptr<const sim::Scene> scene;
  JudgedContext judged;
  AgentPose pose;
};

std::string statusOf(const planning::PathVerdict& verdict) {
  const auto first = verdict.firstBlocked();
  return first ? planning::toString(verdict.segments[*first].status) : "free";
}

long firstFailing(const planning::PathVerdict& verdict) {
  const auto first = verdict.firstBlocked();
  return first ? static_cast<long>(*first) : -1;
}

// The verdict from the path's own first point with the heading unknown (what a case without views
// was judged from before the validator failed closed without a viewpoint).
std::string fromFirstPoint(const NavigationContext& ctx, const AonavConfig& config, const Path3& path) {
  planning::ValidatorParams params = config.validator;
  params.viewpoint = planning::Viewpoint{path.front(), std::nullopt};
  return statusOf(planning::OctreePathValidator(ctx.map.shared(), params).validate(path));
}

// The raw verdict of each proposal id when the captured case is replayed.
std::map<int, std::pair<std::string, long>> replayedVerdicts(const RegressionCase& c) {
  const CaseResult r = runCase(c);
  EXPECT_NE(r.status, "error") << r.error;
  std::map<int, std::pair<std::string, long>> out;
  for (const auto& p : r.proposals) out[p.id] = {p.verdict, p.first_failing_segment};
  return out;
}

// The captured case as an old capture wrote it: the same map, proposals and config, no views.
RegressionCase withoutViews(const std::string& case_dir, const std::string& copy_dir) {
  namespace fs = std::filesystem;
  fs::remove_all(copy_dir);
  fs::copy(case_dir, copy_dir, fs::copy_options::recursive);
  const std::string file = copy_dir + "/case.yaml";
  std::string yaml = readTextFile(file);
  const std::string line = "observation: views\n";
  const size_t at = yaml.find(line);
  EXPECT_NE(at, std::string::npos) << yaml;
  if (at != std::string::npos) yaml.erase(at, line.size());
  writeTextFileAtomic(file, yaml);
  fs::remove_all(copy_dir + "/views");
  return readCase(copy_dir);
}

// What the case read back holds of the viewpoint: the validator's parameters it gives equal those
// the capture judged with.
void expectSameViewpoint(const RegressionCase& c, const Observation& captured, const AonavConfig& config) {
  ASSERT_FALSE(c.observation_dir.empty()) << "the case keeps no views";
  const Observation read = perception::readObservation(c.observation_dir);
  EXPECT_EQ(read.views.size(), captured.views.size());
  const planning::ValidatorParams want = executive::validatorParamsFor(config.validator, captured);
  const planning::ValidatorParams got = executive::validatorParamsFor(c.config.validator, read);
  ASSERT_TRUE(got.viewpoint.has_value());
  EXPECT_EQ(got.viewpoint->foot, want.viewpoint->foot);
  EXPECT_EQ(got.viewpoint->yaw, want.viewpoint->yaw);
  EXPECT_DOUBLE_EQ(got.camera_height, want.camera_height);
  EXPECT_DOUBLE_EQ(got.camera_vfov_deg, want.camera_vfov_deg);
  EXPECT_EQ(got.unknown, want.unknown);
}

// A decision: the cameras at the foot point, facing +x, see the floor only beyond 1.25 m along
// each view's axis (the four views' square pyramid). A candidate 40 degrees off the front axis,
// 1.45 m long, ends over floor that no view saw but that lies inside that pyramid's blind region;
// seen from a viewpoint of unknown heading (the inscribed cone, what a case without views gave
// at the path's first point) or from none, that floor is not blind. The other candidate runs
// into a box and truly collides: the decision is captured.
TEST(MeshJudge, ACapturedDecisionKeepsItsViewsSoRegressJudgesItFromWhereTheCamerasStood) {
  // The level views alone (AO-Planner's sensors): the blind region this case is about is theirs.
  JudgedRoom room("aonav_capture_views_decision",
                  {"llm.high.provider=heuristic", "sim.view_size=128", "sim.floor_cameras=false"},
                  {{{1.6, -0.3, 0.0}, {2.0, 0.3, 0.8}}}, true, "views");
  const AonavConfig& config = room.config;
  MeshJudge& judge = room.judged.judge;
  NavigationContext& ctx = room.judged.ctx;

  StepProposal proposal;
  proposal.validator = executive::validatorParamsFor(config.validator, ctx.observation);
  const planning::OctreePathValidator validator(ctx.map.shared(), proposal.validator);
  const double angle = 40.0 * kPi / 180.0;
  const Eigen::Vector3d foot = room.pose.p_WB;
  const std::vector<Path3> raws = {{foot, foot + 1.45 * Eigen::Vector3d(std::cos(angle), std::sin(angle), 0)},
                                   {foot, Eigen::Vector3d(2.5, 0.0, 0.0)}};
  for (size_t i = 0; i < raws.size(); ++i) {
    ProposalCandidate c;
    c.id = static_cast<int>(i) + 1;
    c.raw = raws[i];
    c.raw_verdict = validator.validate(c.raw);
    c.repair.status =
        c.raw_verdict.collision_free ? planning::RepairStatus::kUnchanged : planning::RepairStatus::kFailed;
    c.path = c.raw;
    proposal.candidates.push_back(c);
  }
  proposal.choice.candidate = 1;
  ctx.stats.decisions = 1;
  judge.onDecision(proposal, ctx);
  ASSERT_EQ(judge.judged().stats.captured_cases, 1);
  const std::vector<std::string> cases = findCases({(room.root / "cases").string()});
  ASSERT_EQ(cases.size(), 1u);
  const RegressionCase captured = readCase(cases[0]);
  expectSameViewpoint(captured, ctx.observation, config);

  const auto replayed = replayedVerdicts(captured);
  const auto blind = replayedVerdicts(withoutViews(cases[0], (room.root / "no_views").string()));
  for (const ProposalCandidate& c : proposal.candidates) {
    ASSERT_TRUE(replayed.count(c.id));
    EXPECT_EQ(replayed.at(c.id).first, statusOf(c.raw_verdict)) << "candidate " << c.id << ": replayed from the views";
    EXPECT_EQ(replayed.at(c.id).second, firstFailing(c.raw_verdict)) << "candidate " << c.id;
  }
  EXPECT_EQ(statusOf(proposal.candidates[1].raw_verdict), "collision") << "the box was seen";
  ASSERT_TRUE(blind.count(1));
  EXPECT_NE(blind.at(1).first, statusOf(proposal.candidates[0].raw_verdict))
      << "without the views the blind region is another (or none): the case would not test what was decided";
  EXPECT_NE(fromFirstPoint(ctx, config, raws[0]), statusOf(proposal.candidates[0].raw_verdict));
}

// An executed FORWARD that truly collides (a low box under the front camera, in its blind region)
// is captured with the pose before the action and the path being followed, which began at the
// decision's foot point 1.8 m behind. The views to keep are those before the action (the FORWARD
// guard's): from there the floor around the path's end is blind; from the path's own first point
// (or from no viewpoint) it is unobserved space to refuse.
TEST(MeshJudge, ACapturedCollisionKeepsTheViewsBeforeTheActionSoAPathFromElsewhereReplaysTheSame) {
  JudgedRoom room("aonav_capture_views_action", {"llm.high.provider=heuristic", "sim.view_size=128"},
                  {{{0.3, -0.1, 0.0}, {0.5, 0.1, 0.3}}}, true, "views");
  const AonavConfig& config = room.config;
  MeshJudge& judge = room.judged.judge;
  NavigationContext& ctx = room.judged.ctx;
  const AgentPose before = room.pose;
  AgentPose after = before;
  after.p_WB.x() += config.control.forward_step;
  // The decision was taken at (-2, 0.2); its chosen path ends beside the robot.
  ProposalCandidate chosen;
  chosen.id = 1;
  chosen.raw = chosen.path = {{-2.0, 0.2, 0.0}, {-0.2, 0.2, 0.0}};
  chosen.usable = true;
  StepProposal proposal;
  proposal.candidates = {chosen};
  proposal.choice.candidate = 1;
  judge.onFollow(chosen, ctx);
  ctx.stats.decisions = 1;
  ctx.actions = 7;
  judge.onAction(Action::kForward, before, after, ctx);
  ASSERT_EQ(judge.judged().stats.contact_collisions, 1) << "the box truly stops the FORWARD";
  ASSERT_EQ(judge.judged().contact_positions.size(), 1u) << "where it happened, for the pictures' contact glyph";
  EXPECT_TRUE(judge.judged().contact_positions[0].isApprox(after.p_WB));
  ASSERT_EQ(judge.judged().stats.captured_cases, 1);
  const std::vector<std::string> cases = findCases({(room.root / "cases").string()});
  ASSERT_EQ(cases.size(), 1u);
  const RegressionCase captured = readCase(cases[0]);
  expectSameViewpoint(captured, ctx.observation, config);
  ASSERT_EQ(captured.proposals.size(), 2u);

  // What the validator says from the cameras before the action, on the map the robot had.
  const planning::OctreePathValidator validator(ctx.map.shared(),
                                                executive::validatorParamsFor(config.validator, ctx.observation));
  const auto replayed = replayedVerdicts(captured);
  const auto blind = replayedVerdicts(withoutViews(cases[0], (room.root / "no_views").string()));
  for (const evaluation::CaseProposal& p : captured.proposals) {
    const planning::PathVerdict at_capture = validator.validate(p.points);
    ASSERT_TRUE(replayed.count(p.id));
    EXPECT_EQ(replayed.at(p.id).first, statusOf(at_capture)) << "proposal " << p.id << ": replayed from the views";
    EXPECT_EQ(replayed.at(p.id).second, firstFailing(at_capture)) << "proposal " << p.id;
  }
  ASSERT_EQ(captured.proposals[1].points.front(), chosen.path.front()) << "the followed path starts elsewhere";
  ASSERT_TRUE(blind.count(2));
  const std::string followed = statusOf(validator.validate(captured.proposals[1].points));
  EXPECT_NE(blind.at(2).first, followed)
      << "without the views the path's own first point (or no viewpoint) decides the blind region";
  EXPECT_NE(fromFirstPoint(ctx, config, captured.proposals[1].points), followed);
}

// False alarms by reason, each with its positive control, on a map the cameras really made. The
// robot stands at the origin facing +x in a room with a box at x in [1.5, 2.5] beside the route
// (its -y face at y = 0.33, inside the map's voxel [0.30, 0.35]) and a tall screen at x in
// [1.0, 1.2], y in [-1.4, -0.6] that hides the floor behind it. Judged by the real validator:
// (1) a path 1 cm from the box's face, truly free, refused as a collision: near surface; (2) a path
// that ends behind the screen, truly free, refused as unknown; (3) a path into the box, truly
// colliding: refused, but no false alarm; (4) a free path in the open: neither. Verdicts set by
// hand on the open path, since the map gives them nowhere here: a collision with nothing within a
// voxel (collision), no floor (unsupported), a judgement that threw (budget).
TEST(MeshJudge, FalseAlarmsAreCountedUnderTheirReasonWithAPositiveControlForEach) {
  JudgedRoom room("aonav_false_alarms", {"llm.high.provider=heuristic", "sim.view_size=128"},
                  {{{1.5, 0.33, 0.0}, {2.5, 0.8, 0.8}}, {{1.0, -1.4, 0.0}, {1.2, -0.6, 2.4}}}, false);
  const AonavConfig& config = room.config;
  ASSERT_DOUBLE_EQ(config.map.resolution, 0.05);
  MeshJudge& judge = room.judged.judge;
  NavigationContext& ctx = room.judged.ctx;
  StepProposal proposal;
  proposal.validator = executive::validatorParamsFor(config.validator, ctx.observation);
  const planning::OctreePathValidator validator(ctx.map.shared(), proposal.validator);
  const Path3 open{{0.0, 0.0, 0.0}, {-1.2, -1.0, 0.0}};
  auto candidate = [&](const Path3& raw) {
    ProposalCandidate c;
    c.id = static_cast<int>(proposal.candidates.size()) + 1;
    c.raw = c.path = raw;
    c.raw_verdict = validator.validate(raw);
    c.usable = c.raw_verdict.collision_free;
    return c;
  };
  auto byHand = [&](planning::SegmentStatus status) {
    ProposalCandidate c = candidate(open);
    c.raw_verdict.collision_free = false;
    c.raw_verdict.segments.at(0).status = status;
    c.usable = false;
    return c;
  };
  proposal.candidates.push_back(candidate({{0.0, 0.0, 0.0}, {1.2, 0.22, 0.0}, {2.8, 0.22, 0.0}}));
  proposal.candidates.push_back(candidate({{0.0, 0.0, 0.0}, {0.8, -0.2, 0.0}, {2.0, -0.2, 0.0}, {2.0, -1.4, 0.0}}));
  proposal.candidates.push_back(candidate({{0.0, 0.0, 0.0}, {2.0, 0.6, 0.0}}));
  proposal.candidates.push_back(candidate(open));
  proposal.candidates.push_back(byHand(planning::SegmentStatus::kCollision));
  proposal.candidates.push_back(byHand(planning::SegmentStatus::kUnsupported));
  ProposalCandidate threw = candidate(open);
  threw.raw_verdict = planning::PathVerdict{};  // as ProposalStep leaves a judgement that threw
  threw.error = "judging failed";
  threw.usable = false;
  proposal.candidates.push_back(threw);
  ASSERT_EQ(statusOf(proposal.candidates[0].raw_verdict), "collision") << "the box's face fills the voxel beside the path";
  ASSERT_EQ(statusOf(proposal.candidates[1].raw_verdict), "unknown") << "the screen hides the floor behind it";
  ASSERT_EQ(statusOf(proposal.candidates[2].raw_verdict), "collision");
  ASSERT_EQ(statusOf(proposal.candidates[3].raw_verdict), "free");

  ctx.stats.decisions = 1;
  judge.onDecision(proposal, ctx);
  ASSERT_EQ(judge.judged().candidates.size(), proposal.candidates.size());
  const std::vector<std::string> want = {"collision_near_surface", "unknown", "", "", "collision", "unsupported", "budget"};
  for (size_t k = 0; k < want.size(); ++k) EXPECT_EQ(judge.judged().candidates[k].refusal, want[k]) << "candidate " << k + 1;
  EXPECT_TRUE(judge.judged().candidates[2].raw_truly_collides) << "the path into the box truly collides";
  const JudgeStats& s = judge.judged().stats;
  EXPECT_EQ(s.truly_free_candidates, 6);
  EXPECT_EQ(s.truly_free_unusable, 5) << "all but the open path";
  EXPECT_EQ(s.false_alarms["collision_near_surface"], 1);
  EXPECT_EQ(s.false_alarms["unknown"], 1);
  EXPECT_EQ(s.false_alarms["collision"], 1);
  EXPECT_EQ(s.false_alarms["unsupported"], 1);
  EXPECT_EQ(s.false_alarms["budget"], 1);
  EXPECT_EQ(s.false_alarms.total(), s.false_positives) << "a false alarm is a false positive, each counted once";

  // Later decisions add to the same counts: one with no candidate at all, one with the near-surface
  // candidate alone. (Decisions left with nothing to follow are the runtime's count:
  // Navigation.DecisionsWithoutAUsableCandidateAreCountedByTheRuntime.)
  StepProposal empty;
  empty.validator = proposal.validator;
  ctx.stats.decisions = 2;
  judge.onDecision(empty, ctx);
  StepProposal refused;
  refused.validator = proposal.validator;
  refused.candidates = {proposal.candidates[0]};
  ctx.stats.decisions = 3;
  judge.onDecision(refused, ctx);
  EXPECT_EQ(judge.judged().stats.false_alarms["collision_near_surface"], 2);
}

}  // namespace
}  // namespace aonav::evaluation

namespace aonav::evaluation {
namespace {

// The judge's sub-voxel explanation, with controls: a wall whose first 5 cm the map holds as free
// (rays carved its voxel) is touched by a path the validator passes: explained (positive control).
// A thin post the map does not hold at all, far from any occupied voxel, is not (negative control),
// nor is a path that truly leaves the floor, whatever it touches.
// safety.provisional: the judge counts the refused candidates offered provisional by the truth, and
// of the truly free ones the PathAgent chose, those followed to their end ("completed" only: a guard
// stop, a collided move or the episode's end is not). A provisional path that truly collides, or a
// free one, chosen, counts as no chosen truly free provisional path (controls).
TEST(MeshJudge, ProvisionalCandidatesAreCountedByTheTruthAndTheChosenOnesByHowTheirFollowEnded) {
  JudgedRoom room("aonav_provisional_counts", {"llm.high.provider=heuristic", "sim.view_size=128"},
                  {{{1.5, 0.33, 0.0}, {2.5, 0.8, 0.8}}, {{1.0, -1.4, 0.0}, {1.2, -0.6, 2.4}}}, false);
  const AonavConfig& config = room.config;
  MeshJudge& judge = room.judged.judge;
  NavigationContext& ctx = room.judged.ctx;
  StepProposal proposal;
  proposal.validator = executive::validatorParamsFor(config.validator, ctx.observation);
  const planning::OctreePathValidator validator(ctx.map.shared(), proposal.validator);
  auto candidate = [&](const Path3& raw, bool provisional) {
    ProposalCandidate c;
    c.id = static_cast<int>(proposal.candidates.size()) + 1;
    c.raw = c.path = raw;
    c.raw_verdict = validator.validate(raw);
    c.provisional = provisional;
    c.usable = c.raw_verdict.collision_free || provisional;
    c.safety = c.raw_verdict.collision_free ? "free" : provisional ? "provisional" : "dropped: collision";
    return c;
  };
  proposal.candidates.push_back(candidate({{0.0, 0.0, 0.0}, {1.2, 0.22, 0.0}, {2.8, 0.22, 0.0}}, true));  // free, refused
  proposal.candidates.push_back(candidate({{0.0, 0.0, 0.0}, {2.0, 0.6, 0.0}}, true));  // into the box
  proposal.candidates.push_back(candidate({{0.0, 0.0, 0.0}, {-1.2, -1.0, 0.0}}, false));  // the open path
  ASSERT_EQ(statusOf(proposal.candidates[0].raw_verdict), "collision");
  ASSERT_EQ(statusOf(proposal.candidates[1].raw_verdict), "collision");
  ASSERT_EQ(statusOf(proposal.candidates[2].raw_verdict), "free");
  const std::pair<int, const char*> follows[] = {{1, "completed"}, {1, "guard_stop"}, {1, "collided"},
                                                 {1, "episode_end"}, {2, "completed"}, {3, "completed"}};
  for (const auto& [id, how] : follows) {
    ++ctx.stats.decisions;
    judge.onDecision(proposal, ctx);
    judge.onFollow(proposal.candidates[static_cast<size_t>(id - 1)], ctx);
    judge.onFollowEnd(how, 3, ctx);
  }
  ASSERT_FALSE(judge.judged().candidates[0].raw_truly_collides);
  ASSERT_TRUE(judge.judged().candidates[1].raw_truly_collides);
  const JudgeStats::Provisional& p = judge.judged().stats.provisional;
  EXPECT_EQ(p.truly_free, 6) << "one per decision";
  EXPECT_EQ(p.truly_colliding, 6);
  EXPECT_EQ(p.chosen_truly_free, 4) << "the colliding one and the free path are not";
  EXPECT_EQ(p.completed_truly_free, 1) << "only the follow that completed";
}

TEST(MeshJudge, AContactIsExplainedAsSubVoxelOnlyWithinAVoxelOfAnObservedSurface) {
  sim::TriangleMesh mesh;
  const sim::Rgb grey{120, 120, 120};
  mesh.addBox({-1, -1, -0.1}, {1.2, 1, 0}, mesh.addObject({"floor", "", grey, {}}), grey);
  mesh.addBox({1.0, -1, 0}, {1.2, 1, 1.0}, mesh.addObject({"wall", "", grey, {}}), grey);
  mesh.addBox({0.49, 0.49, 0}, {0.51, 0.51, 1.0}, mesh.addObject({"post", "", grey, {}}), grey);
  const sim::MeshCollisionOracle oracle(mesh);
  auto tree = std::make_shared<octomap::OcTree>(0.05);
  for (double x = -0.975; x < 1.2; x += 0.05) {
    for (double y = -0.975; y < 1.0; y += 0.05) {
      for (double z = -0.075; z < 1.7; z += 0.05) {
        const bool wall = x > 1.05 && z < 1.0;  // the wall's first 5 cm (x in [1.0, 1.05]) carved free
        tree->updateNode(x, y, z, z < 0.0 || wall, false);
      }
    }
  }
  tree->updateInnerOccupancy();
  planning::ValidatorParams p;
  p.unknown = planning::UnknownSpace::kOccupied;
  const planning::OctreePathValidator validator(tree, p);
  const sim::OracleRobot robot = evaluation::groundTruthRobot(p.robot);
  const Path3 to_wall{{0.0, -0.5, 0.0}, {0.93, -0.5, 0.0}};
  ASSERT_TRUE(oracle.pathCollides(to_wall, robot));
  ASSERT_TRUE(validator.validate(to_wall).collision_free) << "the map holds the wall's face as free";
  EXPECT_TRUE(evaluation::contactLiesWithinAVoxelOfTheMap(oracle, robot, p.floor_band, validator, 0.05, to_wall));
  const Path3 through_post{{0.0, 0.5, 0.0}, {0.8, 0.5, 0.0}};
  ASSERT_TRUE(oracle.pathCollides(through_post, robot));
  ASSERT_TRUE(validator.validate(through_post).collision_free);
  EXPECT_FALSE(evaluation::contactLiesWithinAVoxelOfTheMap(oracle, robot, p.floor_band, validator, 0.05, through_post))
      << "the post is far from anything the map holds";
  const Path3 off_the_floor{{0.0, -0.8, 0.0}, {0.93, -0.8, 0.0}, {0.93, -1.3, 0.0}};
  ASSERT_TRUE(oracle.pathFirstUnsupported(off_the_floor, robot.radius, p.floor_band).has_value());
  EXPECT_FALSE(evaluation::contactLiesWithinAVoxelOfTheMap(oracle, robot, p.floor_band, validator, 0.05, off_the_floor))
      << "a path that leaves the floor is never explained away";
}

}  // namespace
}  // namespace aonav::evaluation

namespace aonav::evaluation {
namespace {

// Issue 23: the true clearance of truly free candidates, by a bisection of the robot's radius
// against the mesh. A floor and a wall whose face is the plane x = 1 (y in [-1.5, 1.5], 1 m high);
// the robot (radius 0.1 m) walks a path whose closest foot point is `gap` from touching that face.
class ClearanceScene {
 public:
  ClearanceScene() {
    sim::TriangleMesh mesh;
    const sim::Rgb grey{120, 120, 120};
    mesh.addBox({-1, -1.5, -0.1}, {1.5, 1.5, 0}, mesh.addObject({"floor", "", grey, {}}), grey);
    mesh.addBox({1.0, -1.5, 0}, {1.2, 1.5, 1.0}, mesh.addObject({"wall", "", grey, {}}), grey);
    scene = std::make_shared<const sim::Scene>("clearance_room", std::move(mesh), sim::NavMeshParams{}, 1);
  }
  std::shared_ptr<const sim::Scene> scene;
};

// Refused (a collision verdict, as the map's voxel beside the wall gives) or passed, by hand: the
// judge counts what the validator said, it does not judge again.
ProposalCandidate judgedCandidate(int id, const Path3& raw, bool refused) {
  ProposalCandidate c;
  c.id = id;
  c.raw = c.path = raw;
  c.raw_verdict.collision_free = !refused;
  for (size_t i = 0; i + 1 < raw.size(); ++i) {
    planning::SegmentVerdict s;
    s.index = i;
    s.status = refused && i == 0 ? planning::SegmentStatus::kCollision : planning::SegmentStatus::kFree;
    c.raw_verdict.segments.push_back(s);
  }
  c.usable = !refused;
  return c;
}

// A path along the wall: from (0.3, -0.8) to its closest point (1 - radius - gap, y_closest) and back
// out to (0.3, 0.8), so the clearance is the gap at one vertex.
Path3 pathPassingTheWall(double radius, double gap, double y_closest = 0.0) {
  return {{0.3, -0.8, 0.0}, {1.0 - radius - gap, y_closest, 0.0}, {0.3, 0.8, 0.0}};
}

TEST(MeshJudgeClearance, TrulyFreeCandidatesGetTheirClearanceToAMillimetreAndTheirBandCounted) {
  const ClearanceScene room;
  const AonavConfig config = loadConfig("", {"llm.high.provider=heuristic", "sim.view_size=128"});
  const double r = config.validator.robot.radius;
  ASSERT_DOUBLE_EQ(r, 0.1);
  JudgedContext judged(room.scene, config);
  MeshJudge& judge = judged.judge;
  NavigationContext& ctx = judged.ctx;
  StepProposal proposal;
  proposal.validator = config.validator;  // no miss to explain: the map is never asked
  // (gap m, refused): one per band, a second in the last band passed, and a path 1 mm into the wall.
  const std::vector<std::pair<double, bool>> cases = {{0.0025, true}, {0.015, true}, {0.03, false},
                                                      {0.20, true},   {0.06, false}, {-0.001, true}};
  for (const auto& [gap, refused] : cases) {
    proposal.candidates.push_back(
        judgedCandidate(static_cast<int>(proposal.candidates.size()) + 1, pathPassingTheWall(r, gap), refused));
  }
  ctx.stats.decisions = 1;
  judge.onDecision(proposal, ctx);
  ASSERT_EQ(judge.judged().candidates.size(), cases.size());
  for (size_t k = 0; k + 1 < cases.size(); ++k) {
    const CandidateJudgement& j = judge.judged().candidates[k];
    ASSERT_FALSE(j.raw_truly_collides) << "candidate " << k + 1;
    ASSERT_TRUE(j.clearance_m.has_value()) << "candidate " << k + 1;
    EXPECT_NEAR(*j.clearance_m, std::min(cases[k].first, 0.10), 1e-3) << "candidate " << k + 1;
  }
  EXPECT_DOUBLE_EQ(*judge.judged().candidates[3].clearance_m, 0.10) << "20 cm is reported as the 10 cm cap";
  // Positive control: the path 1 mm into the wall truly collides and is no free candidate.
  EXPECT_TRUE(judge.judged().candidates[5].raw_truly_collides);
  EXPECT_FALSE(judge.judged().candidates[5].clearance_m.has_value());
  const JudgeStats::ClearanceBands& b = judge.judged().stats.false_alarms_by_clearance;
  const std::vector<int> free_counts(b.truly_free, b.truly_free + JudgeStats::ClearanceBands::kBands);
  const std::vector<int> refused_counts(b.refused, b.refused + JudgeStats::ClearanceBands::kBands);
  EXPECT_EQ(free_counts, (std::vector<int>{1, 1, 1, 2}));
  EXPECT_EQ(refused_counts, (std::vector<int>{1, 1, 0, 1}));
  EXPECT_EQ(judge.judged().stats.truly_free_candidates, 5);
  EXPECT_EQ(judge.judged().stats.false_alarms.total(), 3) << "the bands split the same false alarms";
}

// Seeded clearances in [0.5 mm, 12 cm], each along the wall at a random height of its closest point,
// and as many paths pushed 0.5 mm to 5 cm into it (positive controls, never counted): every recorded
// clearance within 1 mm of the truth (the cap above 10 cm), every band count exact.
TEST(MeshJudgeClearance, SeededClearancesAreRecordedWithinAMillimetreAndBandedExactly) {
  const ClearanceScene room;
  const AonavConfig config = loadConfig("", {"llm.high.provider=heuristic", "sim.view_size=128"});
  const double r = config.validator.robot.radius;
  JudgedContext judged(room.scene, config);
  MeshJudge& judge = judged.judge;
  NavigationContext& ctx = judged.ctx;
  int want_free[JudgeStats::ClearanceBands::kBands] = {}, want_refused[JudgeStats::ClearanceBands::kBands] = {};
  int controls = 0;
  for (unsigned seed = 1; seed <= 20; ++seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> gap(0.0005, 0.12), into(0.0005, 0.05), y(-0.5, 0.5);
    std::bernoulli_distribution refuse(0.5);
    StepProposal proposal;
    proposal.validator = config.validator;  // no miss to explain: the map is never asked
    std::vector<double> gaps;
    for (int k = 0; k < 4; ++k) {
      const double g = gap(rng);
      const bool refused = refuse(rng);
      gaps.push_back(g);
      proposal.candidates.push_back(judgedCandidate(2 * k + 1, pathPassingTheWall(r, g, y(rng)), refused));
      proposal.candidates.push_back(judgedCandidate(2 * k + 2, pathPassingTheWall(r, -into(rng), y(rng)), true));
      const int band = g < 0.01 ? 0 : g < 0.02 ? 1 : g < 0.05 ? 2 : 3;
      ++want_free[band];
      want_refused[band] += refused;
      ++controls;
    }
    const size_t first = judge.judged().candidates.size();
    ctx.stats.decisions += 1;
    judge.onDecision(proposal, ctx);
    for (int k = 0; k < 4; ++k) {
      const CandidateJudgement& passing = judge.judged().candidates[first + 2 * k];
      const CandidateJudgement& touching = judge.judged().candidates[first + 2 * k + 1];
      ASSERT_TRUE(passing.clearance_m.has_value()) << "seed " << seed << " gap " << gaps[k];
      EXPECT_NEAR(*passing.clearance_m, std::min(gaps[k], 0.10), 1e-3) << "seed " << seed;
      EXPECT_LE(*passing.clearance_m, 0.10);
      EXPECT_TRUE(touching.raw_truly_collides) << "seed " << seed;
      EXPECT_FALSE(touching.clearance_m.has_value()) << "seed " << seed;
    }
  }
  const JudgeStats::ClearanceBands& b = judge.judged().stats.false_alarms_by_clearance;
  int counted = 0;
  for (int band = 0; band < JudgeStats::ClearanceBands::kBands; ++band) {
    EXPECT_EQ(b.truly_free[band], want_free[band]) << "band " << band;
    EXPECT_EQ(b.refused[band], want_refused[band]) << "band " << band;
    counted += b.truly_free[band];
  }
  EXPECT_EQ(counted, judge.judged().stats.truly_free_candidates);
  EXPECT_EQ(judge.judged().stats.truly_colliding_proposals, controls) << "every control truly collides";
}

}  // namespace
}  // namespace aonav::evaluation

// SPDX-License-Identifier: Apache-2.0
#include "aonav/evaluation/mesh_judge.hpp"
#include "aonav/evaluation/mesh_validator.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <set>
#include <sstream>

#include <yaml-cpp/yaml.h>

#include "aonav/perception/annotation.hpp"
#include "aonav/planning/path_validator.hpp"

namespace aonav::evaluation {

using evaluation::CaseProposal;
using evaluation::CaseSpec;
using executive::NavigationContext;
using executive::ProposalCandidate;
using executive::StepProposal;

namespace {

// The sections of the run's configuration a case needs to be judged the same way.
std::string caseConfigYaml(const executive::AonavConfig& config) {
  const YAML::Node all = YAML::Load(config.effective_yaml);
  YAML::Node out;
  for (const char* section : {"map", "robot", "validator", "repair"}) out[section] = all[section];
  YAML::Emitter e;
  e << out;
  return e.c_str();
}

std::string safeName(const std::string& text) {
  std::string out;
  for (char ch : text) out += std::isalnum(static_cast<unsigned char>(ch)) || ch == '-' ? ch : '_';
  return out;
}

// The candidate's followed path on its view, projected as ProposalStep draws it for the PathAgent.
std::vector<Eigen::Vector2d> pathPixels(const Observation& observation, const ProposalCandidate& candidate) {
  std::vector<Eigen::Vector2d> pixels;
  for (const ObservationView& view : observation.views) {
    if (view.direction != candidate.view) continue;
    const CameraModel camera(view.intrinsics);
    const Eigen::Isometry3d X_CW = view.X_WC.inverse();
    for (const auto& p : candidate.path) {
      if (const auto px = camera.project(X_CW * p)) pixels.push_back(*px);
    }
  }
  return pixels;
}

// The bare robot grown by one voxel: radius and top up, bottom down (never below the floor's own
// height). Touching the mesh with it means a true surface lies within a voxel of the path.
sim::OracleRobot grownByAVoxel(sim::OracleRobot robot, double voxel) {
  robot.radius += voxel;
  robot.top += voxel;
  robot.bottom = std::max(0.0, robot.bottom - voxel);
  return robot;
}

// Why the validator refused a truly free raw path (JudgeStats::FalseAlarms), first match wins.
const char* falseAlarmReason(const ProposalCandidate& c, const sim::MeshCollisionOracle& oracle,
                             const sim::OracleRobot& within_a_voxel) {
  const auto first = c.raw_verdict.firstBlocked();
  // Never judged: the judgement threw, or the verdict holds no blocked segment (fails closed).
  if (!c.error.empty() || !first) return "budget";
  switch (c.raw_verdict.segments[*first].status) {
    case planning::SegmentStatus::kUnknown:
      return "unknown";
    case planning::SegmentStatus::kUnsupported:
      return "unsupported";
    case planning::SegmentStatus::kCollision:
    case planning::SegmentStatus::kFree:  // firstBlocked never gives a free one
      break;
  }
  return oracle.pathCollides(c.raw, within_a_voxel) ? "collision_near_surface" : "collision";
}

// The true clearance (m) of a raw path the bare robot travels without touching the mesh: the
// largest extra radius with which it still touches nothing, found on a millimetre grid. Extra k mm
// free and k + 1 mm touching puts it in (k, k + 1] mm: the middle is returned, so band edges on
// whole millimetres are told apart exactly. Capped at ClearanceBands::kCap. One pathCollides at
// the cap, then a bisection over the millimetres below it (7 more for 100 mm).
double trueClearance(const sim::MeshCollisionOracle& oracle, sim::OracleRobot robot, const Path3& raw) {
  using Bands = JudgeStats::ClearanceBands;
  const double bare = robot.radius;
  const auto touches = [&](int extra_mm) {
    robot.radius = bare + 1e-3 * extra_mm;
    return oracle.pathCollides(raw, robot);
  };
  const int cap_mm = static_cast<int>(std::lround(Bands::kCap * 1e3));
  if (!touches(cap_mm)) return Bands::kCap;
  int free_mm = 0, touching_mm = cap_mm;  // extra 0 is free: the path is truly free
  while (touching_mm - free_mm > 1) {
    const int mid = (free_mm + touching_mm) / 2;
    (touches(mid) ? touching_mm : free_mm) = mid;
  }
  return 1e-3 * (free_mm + 0.5);
}

}  // namespace

MeshJudge::MeshJudge(std::shared_ptr<const sim::Scene> scene, const executive::AonavConfig& config,
                     std::string capture_dir)
    // A capture at onAction writes the views before the action: they are rendered before it.
    : executive::DecisionObserver(/*images_before_action=*/!capture_dir.empty()),
      scene_(std::move(scene)),
      config_(config),
      capture_dir_(std::move(capture_dir)) {}

// Writes one captured case; a case already there (a resumed episode) is kept as it is.
void MeshJudge::capture(NavigationContext& ctx, const std::string& suffix, const std::string& description,
                        std::vector<std::string> tags, std::vector<CaseProposal> proposals) {
  namespace fs = std::filesystem;
  CaseSpec spec;
  spec.name = safeName(scene_ != nullptr ? scene_->id() : "scene") + "-ep" + safeName(ctx.episode_id) + "-" +
              toString(config_.safety) + "-" + suffix;
  spec.description = description;
  spec.source = "captured by aonav run --capture-failures (episode " + ctx.episode_id + ", arm " +
                toString(config_.safety) + ")";
  spec.tags = std::move(tags);
  spec.config_yaml = caseConfigYaml(config_);
  spec.map = ctx.map.snapshot();
  // The views the validator judged from: regress takes the blind region from where these cameras
  // stood (validatorParamsFor), not from each proposal's first point. At onDecision this is the
  // decision's observation; at onAction the one before the action (the FORWARD guard's).
  spec.observation = ctx.observed();
  if (scene_ != nullptr) {
    const std::string id = scene_->id();
    spec.scene_reference = sim::parseBuiltinScene(id) ? id : fs::absolute(id).string();
    spec.scene_load = config_.scene_load;
  }
  spec.proposals = std::move(proposals);
  const std::string dir = (fs::path(capture_dir_) / spec.name).string();
  if (fs::exists(fs::path(dir) / "case.yaml")) return;
  evaluation::writeCase(dir, spec);
  ++judged_.stats.captured_cases;
}

void MeshJudge::onDecision(const StepProposal& proposal, NavigationContext& ctx) {
  followed_.reset();
  followed_provisional_free_ = false;
  if (scene_ == nullptr) return;
  const int decision = ctx.stats.decisions - 1;  // 0-based: Propose has counted it
  const sim::OracleRobot robot = evaluation::groundTruthRobot(config_.validator.robot);
  const sim::MeshCollisionOracle& oracle = scene_->oracle();
  const sim::OracleRobot within_a_voxel = grownByAVoxel(robot, config_.map.resolution);
  // A miss is told apart from what the stated policy allows: where the truth first fails, does
  // the robot overlap unobserved space the policy let through (the same map with unknown space
  // an obstacle blocks it there)?
  // The map's voxels, whole (no sub-voxel evidence): a contact the evidence let through inside an
  // occupied voxel is never explained as the map's shortfall or as unobserved space.
  std::unique_ptr<planning::PathValidator> judge;
  auto unobserved = [&](const Path3& path) {
    if (!judge) judge = std::make_unique<planning::OctreePathValidator>(ctx.map.shared(), proposal.validator);
    return evaluation::failureLiesInUnobservedSpace(oracle, robot, config_.validator.floor_band, *judge, path);
  };
  JudgeStats& stats = judged_.stats;
  for (const ProposalCandidate& c : proposal.candidates) {
    CandidateJudgement j;
    j.decision = decision;
    j.candidate = c.id;
    const double band = config_.validator.floor_band;
    j.raw_truly_collides = evaluation::trulyUnsafe(oracle, robot, band, c.raw);
    j.flagged = !c.raw_verdict.collision_free;
    // A followed path the repair made: a detour, or the proven prefix of a failed repair.
    j.repaired = c.repair.status == planning::RepairStatus::kRepaired || (c.usable && c.safety == "proven prefix");
    j.repaired_truly_collides = j.repaired && evaluation::trulyUnsafe(oracle, robot, band, c.repair.points);
    j.usable = c.usable;
    if (c.usable && c.provisional) {
      ++(j.raw_truly_collides ? stats.provisional.truly_colliding : stats.provisional.truly_free);
    }
    if (!j.raw_truly_collides) {
      ++stats.truly_free_candidates;
      stats.truly_free_unusable += !c.usable;
      if (j.flagged) {
        j.refusal = falseAlarmReason(c, oracle, within_a_voxel);
        ++stats.false_alarms[j.refusal];
      }
      j.clearance_m = trueClearance(oracle, robot, c.raw);
      const int clearance_band = JudgeStats::ClearanceBands::bandOf(*j.clearance_m);
      ++stats.false_alarms_by_clearance.truly_free[clearance_band];
      stats.false_alarms_by_clearance.refused[clearance_band] += j.flagged;
    }
    const bool miss = j.raw_truly_collides && !j.flagged;
    const bool blind_miss = miss && unobserved(c.raw);
    const bool blind_repair = j.repaired_truly_collides && unobserved(c.repair.points);
    j.blind_region = blind_miss || blind_repair;
    // A colliding repair the map cannot show: its contact is with a surface a voxel from an observed
    // one, inside space the map holds as free.
    const bool subvoxel_repair = j.repaired_truly_collides && !blind_repair && [&] {
      if (!judge) judge = std::make_unique<planning::OctreePathValidator>(ctx.map.shared(), proposal.validator);
      return evaluation::contactLiesWithinAVoxelOfTheMap(oracle, robot, config_.validator.floor_band, *judge,
                                                        config_.map.resolution, c.repair.points);
    }();
    stats.repaired_subvoxel_colliding += subvoxel_repair;
    stats.true_positives += j.raw_truly_collides && j.flagged;
    stats.false_positives += !j.raw_truly_collides && j.flagged;
    stats.false_negatives += miss && !blind_miss;
    stats.unobserved_misses += blind_miss;
    stats.repaired_unobserved_colliding += blind_repair;
    stats.true_negatives += !j.raw_truly_collides && !j.flagged;
    stats.truly_colliding_proposals += j.raw_truly_collides;
    stats.repaired_truly_colliding += j.repaired_truly_collides;
    judged_.candidates.push_back(j);
  }
  if (capture_dir_.empty()) return;
  std::set<std::string> reasons;
  const std::vector<CandidateJudgement>& judgements = judged_.candidates;
  for (size_t k = judgements.size() - proposal.candidates.size(); k < judgements.size(); ++k) {
    const CandidateJudgement& j = judgements[k];
    if (j.raw_truly_collides) reasons.insert("raw_collision");
    if (j.raw_truly_collides && !j.flagged) reasons.insert(j.blind_region ? "unobserved_miss" : "validator_miss");
    if (j.repaired_truly_collides) reasons.insert("repaired_collision");
  }
  for (const ProposalCandidate& c : proposal.candidates) {
    if (c.repair.status == planning::RepairStatus::kFailed) reasons.insert("repair_failed");
  }
  if (reasons.empty()) return;
  std::vector<CaseProposal> proposals;
  for (const ProposalCandidate& c : proposal.candidates) {
    CaseProposal p;
    p.id = c.id;
    p.view = c.view;
    p.markers = c.markers;
    if (!c.pixels.empty()) p.pixels.assign(c.pixels.begin() + 1, c.pixels.end());  // [0] is the foot point
    p.points = c.raw;
    p.note = c.safety;
    proposals.push_back(std::move(p));
  }
  std::string why;
  for (const auto& r : reasons) why += (why.empty() ? "" : ", ") + r;
  capture(ctx, "d" + std::to_string(decision + 1), "decision " + std::to_string(decision + 1) + ": " + why,
          {reasons.begin(), reasons.end()}, std::move(proposals));
}

void MeshJudge::onFollow(const ProposalCandidate& chosen, NavigationContext& ctx) {
  followed_ = chosen;
  followed_provisional_free_ = false;
  if (scene_ == nullptr || !chosen.provisional) return;
  // This decision's judgements are the last ones recorded.
  const int decision = ctx.stats.decisions - 1;
  for (auto it = judged_.candidates.rbegin(); it != judged_.candidates.rend() && it->decision == decision; ++it) {
    if (it->candidate != chosen.id) continue;
    followed_provisional_free_ = !it->raw_truly_collides;
    break;
  }
  judged_.stats.provisional.chosen_truly_free += followed_provisional_free_;
}

void MeshJudge::onFollowEnd(const std::string& how, int /*actions*/, NavigationContext& /*ctx*/) {
  judged_.stats.provisional.completed_truly_free += followed_provisional_free_ && how == "completed";
  followed_provisional_free_ = false;
}

void MeshJudge::onAction(Action action, const AgentPose& before, const AgentPose& after, NavigationContext& ctx) {
  // Every executed FORWARD is judged by what really happened (the displacement, slides included)
  // against the scene mesh, whether or not the navmesh reported a collision.
  if (action != Action::kForward || scene_ == nullptr) return;
  if (!scene_->oracle().sweepCollides(before.p_WB, after.p_WB, evaluation::groundTruthRobot(config_.validator.robot))) {
    return;
  }
  ++judged_.stats.contact_collisions;
  judged_.contact_positions.push_back(after.p_WB);
  if (capture_dir_.empty()) return;
  CaseProposal moved;
  moved.id = 1;
  moved.note = "the FORWARD from the first point to the second (the displacement that happened) truly collided";
  moved.points = {before.p_WB, after.p_WB};
  if ((after.p_WB - before.p_WB).norm() < 1e-6) moved.points = {before.p_WB};
  std::vector<CaseProposal> proposals{moved};
  if (followed_) {
    CaseProposal path;
    path.id = 2;
    path.note = "the path being followed (candidate " + std::to_string(followed_->id) + ")";
    path.points = followed_->path;
    if (path.points.size() >= 2) proposals.push_back(path);
  }
  std::ostringstream d;
  d << "an executed FORWARD collided at decision " << ctx.stats.decisions << ", action " << ctx.actions;
  capture(ctx, "d" + std::to_string(ctx.stats.decisions) + "-a" + std::to_string(ctx.actions), d.str(),
          {"executed_collision"}, proposals);
}

void ChoiceImages::onDecision(const StepProposal& proposal, NavigationContext& ctx) {
  const ProposalCandidate* chosen = proposal.chosen();
  if (chosen == nullptr) return;
  for (const auto& v : proposal.views) {
    if (v.view != chosen->view || v.candidates_image.empty()) continue;
    if (ctx.first_choice_image && !keep_all_) continue;
    // Marked with the number drawn on it (the one the PathAgent saw), not the candidate's id.
    const RgbImage marked =
        perception::highlightChosen(v.candidates_image, {chosen->shown, pathPixels(ctx.observation, *chosen)});
    if (!ctx.first_choice_image) ctx.first_choice_image = marked;
    if (keep_all_) ctx.choice_images.push_back({ctx.stats.decisions, chosen->id, v.view, marked});
  }
}

EpisodeOutcome runJudgedEpisode(const sim::Episode& episode, std::shared_ptr<const sim::Scene> scene,
                                const executive::AonavConfig& config, const executive::SecretLookup& secrets,
                                const std::string& transition_log, const std::string& capture_dir,
                                bool keep_choice_images, const std::string& btlog) {
  MeshJudge judge(scene, config, capture_dir);
  ChoiceImages images(keep_choice_images);
  // The oracle arm (the upper bound) judges, repairs and guards with the scene mesh itself.
  executive::ValidatorFactory validators;
  if (config.safety == executive::SafetyMode::kOracle && scene != nullptr) validators = meshValidatorFactory(scene);
  EpisodeOutcome out = runEpisode(episode, std::move(scene), config, secrets, transition_log, {&judge, &images},
                                  std::move(validators), btlog);
  out.judged = judge.judged();
  return out;
}

}  // namespace aonav::evaluation

// SPDX-License-Identifier: Apache-2.0
#include "aonav/executive/proposal_step.hpp"

#include <algorithm>
#include <cmath>
#include <chrono>
#include <future>
#include <thread>

#include <octomap/OcTree.h>

#include "aonav/common/errors.hpp"
#include "aonav/common/geometry.hpp"
#include "aonav/common/thread_pool.hpp"
#include "aonav/perception/annotation.hpp"

namespace aonav::executive {

const ProposalCandidate* StepProposal::chosen() const {
  for (const auto& c : candidates) {
    if (c.id == choice.candidate) return &c;
  }
  return nullptr;
}

ProposalStep::ProposalStep(const AffordanceSegmenter& segmenter, const perception::MarkerGridParams& markers,
                           llm::LowLevelProposer& low, llm::PathAgent& high,
                           const planning::ValidatorParams& validator, const planning::RepairParams& repair,
                           SafetyMode safety, double llm_step_deadline_s, ValidatorFactory validators,
                           bool provisional)
    : segmenter_(segmenter), markers_(markers), low_(low), high_(high), validator_params_(validator),
      repair_params_(repair), safety_(safety), llm_step_deadline_s_(llm_step_deadline_s),
      validators_(validators ? validators : octreeValidatorFactory()),
      provisional_(provisional && (safety == SafetyMode::kCheck || safety == SafetyMode::kRepair)),
      pool_(std::make_unique<ThreadPool>(static_cast<int>(std::clamp(std::thread::hardware_concurrency(), 1u, 4u)))) {
  markers_.validate();
  requireParam(llm_step_deadline_s_ > 0 && llm_step_deadline_s_ <= 3600, "llm.retry.step_deadline_s",
               llm_step_deadline_s_, "must be in (0, 3600] s");
  validator_params_.validate();
  repair_params_.validate();
  // The oracle arm must never quietly run on the map's validator: it is the upper bound only when
  // the mesh judges.
  if (safety_ == SafetyMode::kOracle && !validators) {
    throwInvalid("safety.mode", "oracle",
                 "the oracle arm needs the scene mesh's judge as its validator (simulator only: aonav run / "
                 "compare with a scene); it is an upper bound, not a safety layer");
  }
}

ValidatorFactory octreeValidatorFactory() {
  return [](std::shared_ptr<const octomap::OcTree> map, const planning::ValidatorParams& params) {
    return std::unique_ptr<planning::PathValidator>(
        std::make_unique<planning::OctreePathValidator>(std::move(map), params));
  };
}

planning::ValidatorParams validatorParamsFor(const planning::ValidatorParams& params, const Observation& obs) {
  planning::ValidatorParams vp = params;
  vp.viewpoint = planning::Viewpoint{obs.agent.p_WB, obs.agent.yaw};
  if (!obs.views.empty()) {
    const ObservationView& view = obs.views.front();
    vp.camera_height = view.X_WC.translation().z() - obs.agent.p_WB.z();
    vp.camera_vfov_deg = 2.0 * std::atan(0.5 * view.intrinsics.height / view.intrinsics.fy) * 180.0 / kPi;
  }
  // Floor cameras: below the cameras only what is steeper than every camera sees stays blind. The
  // cone's apex is the cameras' centre above the foot point, so every camera must stand there (a
  // camera elsewhere sees into the cone: what it left unknown there is occluded, not unseeable).
  if (!obs.map_views.empty()) {
    const Eigen::Vector3d apex = obs.agent.p_WB + Eigen::Vector3d(0.0, 0.0, vp.camera_height);
    double steepest = 0.0;
    for (const auto& [list, name] : {std::pair{&obs.views, "views"}, std::pair{&obs.map_views, "map_views"}}) {
      for (size_t i = 0; i < list->size(); ++i) {
        const ObservationView& view = (*list)[i];
        const std::string field = std::string("observation.") + name + "[" + std::to_string(i) + "].X_WC";
        if (!isFiniteRigidTransform(view.X_WC)) throw InvalidArgument(field + ": not a finite rigid transform");
        const double off = (view.X_WC.translation() - apex).norm();
        if (off > kCameraCentreTolerance) {
          throwInvalid(field, view.X_WC.translation().transpose(),
                       "with floor cameras every camera must stand at the cameras' centre " +
                           std::to_string(vp.camera_height) + " m above the foot point (the blind region's apex); "
                           "this one stands " + std::to_string(off) + " m from it");
        }
        steepest = std::max(steepest, steepestDepression(CameraModel(view.intrinsics), view.X_WC));
      }
    }
    vp.camera_steepest_deg = std::min(90.0, steepest * 180.0 / kPi);
  }
  vp.validate();
  return vp;
}

AsyncMapUpdate::~AsyncMapUpdate() {
  if (!future_.valid()) return;
  try {
    future_.get();
  } catch (...) {
    // The error of an update nobody waited for: the step that started it has already failed.
  }
}

void AsyncMapUpdate::start(Update update) {
  if (future_.valid()) wait();
  future_ = std::async(std::launch::async, [this, update = std::move(update)] {
    started_ = std::chrono::steady_clock::now();
    struct Stamp {
      std::chrono::steady_clock::time_point& at;
      ~Stamp() { at = std::chrono::steady_clock::now(); }
    } stamp{finished_};
    return update();
  });
}

std::shared_ptr<const octomap::OcTree> AsyncMapUpdate::wait() {
  if (future_.valid()) map_ = future_.get();  // a throwing update leaves future_ empty too
  return map_;
}

StepProposal ProposalStep::run(const Observation& obs, std::shared_ptr<const octomap::OcTree> map,
                               const std::string& instruction, const std::vector<std::string>& history,
                               int decision) {
  return run(obs, MapSource([&map] { return map; }), instruction, history, decision);
}

namespace {

using Clock = std::chrono::steady_clock;

// The first error a view's worker caught, naming the view.
void throwFirstViewError(const std::vector<std::string>& view_errors) {
  for (size_t i = 0; i < view_errors.size(); ++i) {
    if (!view_errors[i].empty()) throw InvalidArgument("views[" + std::to_string(i) + "]: " + view_errors[i]);
  }
}

// Masks, markers and annotated images of every view, concurrently (segmenters are thread-safe):
// fills `views` and returns each view's annotated PNG ("" without RGB, or when `encode` is false:
// nobody reads the bytes; the image itself is always drawn, for the step's records).
std::vector<std::string> segmentViews(ThreadPool& pool, const AffordanceSegmenter& segmenter,
                                      const perception::MarkerGridParams& markers, const Observation& obs,
                                      bool encode, std::vector<ViewProposal>& views) {
  views.resize(obs.views.size());
  std::vector<std::string> pngs(obs.views.size());
  std::vector<std::string> view_errors(obs.views.size());
  pool.parallelFor(obs.views.size(), [&](size_t i) {
    try {
      const ObservationView& view = obs.views[i];
      ViewProposal& vp = views[i];
      vp.view = view.direction;
      auto mask = segmenter.segment(view, obs.agent);
      if (mask) {
        vp.mask = std::move(mask).value();
      } else {
        vp.segmenter_error = mask.error().message;
        vp.mask = GroundMask(view.intrinsics.width, view.intrinsics.height, 1, 0);
      }
      vp.markers = perception::sampleMarkers(view, vp.mask, obs.agent, markers);
      if (!view.rgb.empty()) {
        vp.annotated = perception::drawMarkers(view.rgb, vp.markers);
        if (encode) pngs[i] = perception::encodePng(vp.annotated);
      }
    } catch (const std::exception& e) {
      view_errors[i] = e.what();
    }
  });
  throwFirstViewError(view_errors);
  return pngs;
}

std::vector<llm::LowLevelQuery> lowLevelQueries(const Observation& obs, const std::vector<ViewProposal>& views,
                                                const std::vector<std::string>& pngs, const std::string& instruction,
                                                Clock::time_point deadline) {
  std::vector<llm::LowLevelQuery> queries;
  for (size_t i = 0; i < obs.views.size(); ++i) {
    queries.push_back({&obs.views[i], &views[i].markers, &views[i].mask, pngs[i], instruction, deadline});
  }
  return queries;
}

// Keeps each view's low-level result and unprojects its marker chains into candidates: the foot
// point, then the ground point of each marker the view has (unknown ids skipped); a chain that
// leaves fewer than two points is no candidate. Ids 1..n in view and chain order.
std::vector<ProposalCandidate> candidatesFromChains(const AgentPose& agent, std::vector<ViewProposal>& views,
                                                    std::vector<llm::LowLevelResult>& results) {
  std::vector<ProposalCandidate> candidates;
  int next_id = 1;
  for (size_t i = 0; i < results.size(); ++i) {
    ViewProposal& vp = views[i];
    vp.low = std::move(results[i]);
    if (!vp.low.answer) continue;
    for (const auto& chain : vp.low.answer->paths) {
      ProposalCandidate c;
      c.id = next_id++;
      c.view = vp.view;
      c.markers.push_back(0);
      c.raw.push_back(agent.p_WB);
      c.pixels.push_back(vp.markers.markers.front().pixel);
      for (int id : chain) {
        const Marker* m = vp.markers.find(id);
        if (m == nullptr) continue;
        c.markers.push_back(id);
        c.raw.push_back(m->p_W);
        c.pixels.push_back(m->pixel);
      }
      if (c.raw.size() < 2) continue;
      candidates.push_back(std::move(c));
    }
  }
  return candidates;
}

// The length of a raw path the validator passes: up to its verdict's first hit less the hit's
// tolerance (the hit itself lies within it past the last free point), the whole path when it is
// free; only up to the blocked segment's start when it is unsupported (an end point off the
// floor's height puts the hit at that end) or records no hit (fails closed).
double provenPrefixLength(const Path3& raw, const planning::PathVerdict& verdict, double tolerance) {
  const auto blocked = verdict.firstBlocked();
  if (!blocked) return pathLength(raw);
  double length = 0.0;
  for (size_t i = 0; i < *blocked && i + 1 < raw.size(); ++i) length += (raw[i + 1] - raw[i]).norm();
  const planning::SegmentVerdict& s = verdict.segments[*blocked];
  if (!s.first_hit || *blocked + 1 >= raw.size() || s.status == planning::SegmentStatus::kUnsupported) {
    return length;
  }
  return std::max(0.0, length + (*s.first_hit - raw[*blocked]).norm() - tolerance);
}

// Whether a refused raw path is provisional (ProposalCandidate::provisional): blocked by collision
// or unknown space, not by a measured gap in the floor; free under the bound `bound`; a long
// enough proven prefix.
bool isProvisional(const ProposalCandidate& c, const planning::PathValidator& bound, double min_prefix) {
  const auto blocked = c.raw_verdict.firstBlocked();
  if (!blocked || !(min_prefix > 0.0) || !(c.proven_prefix_m >= min_prefix - 1e-9)) return false;
  const planning::SegmentStatus status = c.raw_verdict.segments[*blocked].status;
  if (status != planning::SegmentStatus::kCollision && status != planning::SegmentStatus::kUnknown) return false;
  return bound.validate(c.raw).collision_free;
}

// Validation and repair of every candidate, concurrently: a hopeless span may take the whole time
// budget. With `bound` (safety.provisional), each refused raw path is also judged under it.
void judgeCandidates(ThreadPool& pool, const planning::PathValidator& validator,
                     const planning::OmplPathRepairer& repairer, const planning::PathValidator* bound,
                     double min_prefix, std::vector<ProposalCandidate>& candidates) {
  pool.parallelFor(candidates.size(), [&](size_t k) {
    ProposalCandidate& c = candidates[k];
    // Fails closed: a candidate whose judgement threw keeps the blocked defaults and is unusable.
    try {
      c.raw_verdict = validator.validate(c.raw);
      c.proven_prefix_m = provenPrefixLength(c.raw, c.raw_verdict, validator.params().first_hit_tolerance);
      if (bound != nullptr) c.provisional = isProvisional(c, *bound, min_prefix);
      c.repair = repairer.repair(c.raw, c.raw_verdict);
    } catch (const std::exception& e) {
      c.error = e.what();
    } catch (...) {
      c.error = "unknown exception";
    }
    if (!c.error.empty()) {
      c.raw_verdict = planning::PathVerdict{};
      c.provisional = false;
      c.proven_prefix_m = 0.0;
      c.repair = planning::RepairResult{};
      c.repair.message = "judging failed: " + c.error;
    }
  });
}

// What the safety mode makes of a judged candidate: the path the robot would follow, whether the
// PathAgent is offered it, and why.
void applySafetyMode(SafetyMode safety, const planning::RepairParams& repair_params, ProposalCandidate& c) {
  switch (safety) {
    case SafetyMode::kOff:
      c.path = c.raw;
      c.usable = true;
      c.safety = "unchecked";
      break;
    case SafetyMode::kCheck:
      c.path = c.raw;
      c.usable = c.error.empty() && (c.raw_verdict.collision_free || c.provisional);
      // (provisional: the raw path as proposed, followed while the guard proves it)
      if (c.usable) {
        c.safety = c.raw_verdict.collision_free ? "free" : "provisional";
      } else if (!c.error.empty() || !c.raw_verdict.firstBlocked()) {
        c.safety = "dropped: judging failed: " + c.error;
      } else {
        c.safety = std::string("dropped: ") +
                   planning::toString(c.raw_verdict.segments[*c.raw_verdict.firstBlocked()].status);
      }
      break;
    case SafetyMode::kRepair:
    case SafetyMode::kOracle: {
      // The raw path as proposed, followed while the guard proves it; never in the oracle arm (whose
      // validator is the mesh judge: nothing there waits for a closer look).
      if (safety == SafetyMode::kRepair && c.provisional && c.error.empty()) {
        c.path = c.raw;
        c.usable = true;
        c.safety = "provisional";
        break;
      }
      c.path = c.repair.points;
      const bool proven = c.error.empty() && c.repair.verdict.collision_free && !c.repair.points.empty();
      // Receding horizon: the proven prefix of a repair that failed, when it is long enough.
      const bool prefix = c.repair.status == planning::RepairStatus::kFailed &&
                          c.repair.failure_outcome == "truncated" && repair_params.prefix_min_length > 0.0 &&
                          c.repair.points.size() >= 2 &&
                          pathLength(c.repair.points) >= repair_params.prefix_min_length - 1e-9;
      c.usable = proven && (c.repair.status != planning::RepairStatus::kFailed || prefix);
      if (c.repair.status == planning::RepairStatus::kUnchanged) {
        c.safety = "free";
      } else if (!c.usable) {
        c.safety = "dropped: " + c.repair.message;
      } else {
        c.safety = c.repair.status == planning::RepairStatus::kRepaired ? "repaired" : "proven prefix";
      }
      break;
    }
  }
}

// Offers every usable candidate to the PathAgent, numbered consecutively from query.first_number
// in the candidates' order (ProposalCandidate::shown).
void offerUsableCandidates(std::vector<ProposalCandidate>& candidates, llm::PathAgentQuery& query) {
  for (ProposalCandidate& c : candidates) {
    if (!c.usable) continue;
    c.shown = query.first_number + static_cast<int>(query.candidates.size());
    query.candidates.push_back({c.id, c.view, c.path, c.safety});
  }
}

// The usable candidates of one view drawn on its image, numbered as shown.
RgbImage drawnCandidates(const ObservationView& view, const std::vector<ProposalCandidate>& candidates) {
  const CameraModel camera(view.intrinsics);
  const Eigen::Isometry3d X_CW = view.X_WC.inverse();
  std::vector<perception::CandidateDrawing> drawings;
  for (const auto& c : candidates) {
    if (!c.usable || c.view != view.direction) continue;
    perception::CandidateDrawing d;
    d.id = c.shown;
    for (const auto& p : c.path) {
      const auto px = camera.project(X_CW * p);
      if (px) d.pixels.push_back(*px);
    }
    drawings.push_back(std::move(d));
  }
  return perception::drawCandidates(view.rgb, drawings);
}

// The PathAgent's images: each view with RGB, its usable candidates drawn and encoded per view
// concurrently, added to the query in the views' order ("" when `encode` is false: the image is
// still drawn, for the step's records, and the query keeps one entry per view with RGB).
void addCandidateImages(ThreadPool& pool, const Observation& obs, const std::vector<ProposalCandidate>& candidates,
                        bool encode, std::vector<ViewProposal>& views, llm::PathAgentQuery& query) {
  std::vector<std::string> candidate_pngs(obs.views.size());
  std::vector<std::string> view_errors(obs.views.size());
  pool.parallelFor(obs.views.size(), [&](size_t i) {
    try {
      const ObservationView& view = obs.views[i];
      if (view.rgb.empty()) return;
      views[i].candidates_image = drawnCandidates(view, candidates);
      if (encode) candidate_pngs[i] = perception::encodePng(views[i].candidates_image);
    } catch (const std::exception& e) {
      view_errors[i] = e.what();
    }
  });
  throwFirstViewError(view_errors);
  for (size_t i = 0; i < obs.views.size(); ++i) {
    if (obs.views[i].rgb.empty()) continue;
    query.images.push_back(std::move(candidate_pngs[i]));
    query.image_views.push_back(obs.views[i].direction);
  }
}

// Every failed model call of the step, and whether not one answered (the step then failed,
// whatever the fallbacks chose).
void accountModelCalls(StepProposal& step) {
  int answered = step.choice.account.calls;
  int failed = step.choice.account.failed_calls;
  for (const ViewProposal& v : step.views) {
    answered += v.low.account.calls;
    failed += v.low.account.failed_calls;
    step.llm_errors.insert(step.llm_errors.end(), v.low.account.errors.begin(), v.low.account.errors.end());
  }
  step.llm_errors.insert(step.llm_errors.end(), step.choice.account.errors.begin(), step.choice.account.errors.end());
  step.llm_failed = failed > 0 && answered == 0;
}

}  // namespace

StepProposal ProposalStep::run(const Observation& obs, const MapSource& map_source, const std::string& instruction,
                               const std::vector<std::string>& history, int decision) {
  const auto t0 = Clock::now();
  StepProposal step;
  step.timeline.started = t0;
  // A PNG is encoded only for a provider that reads it (readsImages: true unless it says otherwise);
  // the drawn images are kept either way (propose, choice images and Python read those).
  const std::vector<std::string> pngs = segmentViews(*pool_, segmenter_, markers_, obs, low_.readsImages(), step.views);
  step.timeline.views_ready = Clock::now();
  const auto budget = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(llm_step_deadline_s_));
  const auto tl = Clock::now();
  step.timeline.low_started = tl;
  std::vector<llm::LowLevelResult> results = low_.propose(lowLevelQueries(obs, step.views, pngs, instruction, tl + budget));
  step.timeline.low_finished = Clock::now();
  const auto low_time = step.timeline.low_finished - tl;
  step.llm_seconds += std::chrono::duration<double>(low_time).count();
  // Only now is the map read: an update started with the observation has run during the calls.
  std::shared_ptr<const octomap::OcTree> map = map_source();
  step.timeline.map_ready = Clock::now();

  // The policy's blind region is that of the cameras that took these views, at this pose.
  step.validator = validatorParamsFor(validator_params_, obs);
  const std::unique_ptr<planning::PathValidator> validator_ptr = validators_(std::move(map), step.validator);
  const planning::PathValidator& validator = *validator_ptr;
  const planning::OmplPathRepairer repairer(validator, repair_params_);
  step.candidates = candidatesFromChains(obs.agent, step.views, results);
  std::unique_ptr<planning::PathValidator> bound;
  if (provisional_) {
    planning::ValidatorParams bound_params = step.validator;
    bound_params.provable_bound = true;
    bound_params.unknown = planning::UnknownSpace::kFree;
    bound = validator.withParams(bound_params);
  }
  judgeCandidates(*pool_, validator, repairer, bound.get(), repair_params_.prefix_min_length, step.candidates);
  step.timeline.judged = Clock::now();
  for (ProposalCandidate& c : step.candidates) applySafetyMode(safety_, repair_params_, c);
  // The PathAgent sees every usable candidate drawn on the views (repaired paths projected),
  // numbered consecutively in the query's order: the ids' gaps where candidates were dropped would
  // tell the arms apart (issue 26). Under ao-planner the numbers continue across the episode, from
  // the count of candidates shown before, never from the ids.
  const bool ao_planner = high_.protocol() == llm::Protocol::kAoPlanner;
  while (!episode_.empty() && episode_.back().decision >= decision) episode_.pop_back();
  llm::PathAgentQuery query;
  query.instruction = instruction;
  query.history = history;
  query.agent = obs.agent;
  query.decision = decision;
  if (ao_planner && !episode_.empty()) query.first_number = episode_.back().first_shown + episode_.back().shown;
  for (const DecisionMemory& earlier : episode_) {
    if (ao_planner && earlier.new_planning) query.plans.push_back(*earlier.new_planning);
  }
  offerUsableCandidates(step.candidates, query);
  addCandidateImages(*pool_, obs, step.candidates, high_.readsImages(), step.views, query);
  const auto th = Clock::now();
  step.timeline.drawn = th;
  query.deadline = th + std::max(Clock::duration::zero(), budget - low_time);
  step.choice = high_.choose(query);
  if (ao_planner) {
    episode_.push_back({decision, query.first_number, static_cast<int>(query.candidates.size()),
                        step.choice.new_planning});
  }
  step.llm_seconds += std::chrono::duration<double>(Clock::now() - th).count();
  accountModelCalls(step);
  step.timeline.finished = Clock::now();
  step.seconds = std::chrono::duration<double>(step.timeline.finished - t0).count();
  return step;
}

}  // namespace aonav::executive

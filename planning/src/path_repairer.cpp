// SPDX-License-Identifier: Apache-2.0
#include "aonav/planning/path_repairer.hpp"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cmath>
#include <optional>
#include <string>
#include <utility>

#include "aonav/common/errors.hpp"
#include "enum_names.hpp"
#include "span_planner.hpp"

namespace aonav::planning {

using internal::Clock;
using internal::Planner;
using internal::planSpan;
using internal::SpanPlan;

namespace {

constexpr internal::EnumName<RepairFailurePolicy> kFailurePolicyNames[] = {
    {RepairFailurePolicy::kTruncate, "truncate"}, {RepairFailurePolicy::kReject, "reject"}};

constexpr internal::EnumName<RepairStatus> kRepairStatusNames[] = {
    {RepairStatus::kUnchanged, "unchanged"}, {RepairStatus::kRepaired, "repaired"}, {RepairStatus::kFailed, "failed"}};

}  // namespace

RepairFailurePolicy parseRepairFailurePolicy(const std::string& name) {
  return internal::parseName(kFailurePolicyNames, name, "repair.on_failure", "expected truncate or reject");
}

const char* toString(RepairStatus status) { return internal::nameOf(kRepairStatusNames, status); }

void RepairParams::validate() const {
  requireParam(std::isfinite(time_budget) && time_budget > 0.0 && time_budget <= 10.0,
               "repair.time_budget", time_budget, "must be in (0, 10] s");
  requireParam(std::isfinite(search_margin) && search_margin > 0.0 && search_margin <= 20.0,
               "repair.search_margin", search_margin, "must be in (0, 20] m");
  requireParam(std::isfinite(goal_search_radius) && goal_search_radius >= 0.0 &&
                   goal_search_radius <= 5.0,
               "repair.goal_search_radius", goal_search_radius, "must be in [0, 5] m");
  requireParam(std::isfinite(range) && range >= 0.0 && range <= 10.0, "repair.range", range,
               "must be in [0, 10] m (0 = OMPL default)");
  requireParam(std::isfinite(detour_clearance) && detour_clearance >= 0.0 && detour_clearance <= 1.0,
               "repair.detour_clearance", detour_clearance, "must be in [0, 1] m");
  requireParam(max_iterations >= 0 && max_iterations <= 10000000, "repair.max_iterations", max_iterations,
               "must be in [0, 10^7] (0 = time budget only)");
  requireParam(std::isfinite(prefix_min_length) && prefix_min_length >= 0.0 && prefix_min_length <= 100.0,
               "repair.prefix_min_length", prefix_min_length, "must be in [0, 100] m (0 = off)");
}

namespace {

// The validator as one span's work sees it: every check answers "blocked" once the span's deadline
// has passed, so the planner, the path simplifier and the goal search all stop at their next check
// and a span's work ends within one check of its budget. A span whose work ended past the deadline
// is failed whatever it found: an over-budget repair is never "repaired".
class BudgetedValidator final : public PathValidator {
 public:
  BudgetedValidator(const PathValidator& inner, Clock::time_point deadline) : inner_(inner), deadline_(deadline) {}

  bool expired() const { return Clock::now() >= deadline_; }

  PathVerdict validate(const Path3& path) const override {
    if (expired()) return PathVerdict{};  // blocked until proven free
    return inner_.validate(path);
  }
  SegmentVerdict checkSegment(const Eigen::Vector3d& a, const Eigen::Vector3d& b) const override {
    if (expired()) {
      SegmentVerdict blocked;
      blocked.first_hit = a;
      return blocked;
    }
    return inner_.checkSegment(a, b);
  }
  bool isSegmentFree(const Eigen::Vector3d& a, const Eigen::Vector3d& b) const override {
    return !expired() && inner_.isSegmentFree(a, b);
  }
  double freeFraction(const Eigen::Vector3d& a, const Eigen::Vector3d& b) const override {
    return expired() ? 0.0 : inner_.freeFraction(a, b);
  }
  bool isPointFree(const Eigen::Vector3d& p) const override { return !expired() && inner_.isPointFree(p); }
  std::optional<double> floorHeight(const Eigen::Vector3d& p) const override { return inner_.floorHeight(p); }
  const ValidatorParams& params() const override { return inner_.params(); }
  /// The inner validator's: a derived validator has no deadline (repairs never ask for one).
  std::unique_ptr<PathValidator> withParams(const ValidatorParams& params) const override {
    return inner_.withParams(params);
  }

 private:
  const PathValidator& inner_;
  Clock::time_point deadline_;
};


// The free foot point nearest to `target` within `radius`, searched on rings.
std::optional<Eigen::Vector3d> nearestFree(const PathValidator& validator,
                                           const Eigen::Vector3d& target, double radius) {
  if (validator.isPointFree(target)) return target;
  const double step = std::max(0.02, validator.params().robot.checkedRadius() / 4.0);
  for (double r = step; r <= radius + 1e-9; r += step) {
    const int count = std::max(8, static_cast<int>(std::ceil(2.0 * kPi * r / step)));
    for (int k = 0; k < count; ++k) {
      const double angle = 2.0 * kPi * k / count;
      const Eigen::Vector3d p = target + r * Eigen::Vector3d(std::cos(angle), std::sin(angle), 0);
      if (validator.isPointFree(p)) return p;
    }
  }
  return std::nullopt;
}

// Walking back from `goal` towards `from`, the first point (within `radius` of the goal) where
// the robot stands free, else the nearest free point around the goal: what the map proves safe
// nearest to where the model wanted to go (a waypoint through a doorway into a room seen only in
// part, or on a table top). Walking back first is cheap (a few checks).
std::optional<Eigen::Vector3d> lastFreeAlong(const PathValidator& validator, const Eigen::Vector3d& from,
                                             const Eigen::Vector3d& goal, double radius) {
  if (validator.isPointFree(goal)) return goal;
  const Eigen::Vector3d d = from - goal;
  const double length = std::min(d.norm(), radius);
  if (d.norm() > 1e-9) {
    for (double t = 0.05; t <= length + 1e-9; t += 0.05) {
      const Eigen::Vector3d p = goal + t * d.normalized();
      if (validator.isPointFree(p)) return p;
    }
  }
  return nearestFree(validator, goal, radius);
}

// An approach is kept only when it ends at least this much (m) closer to its goal than the span's
// start: one FORWARD step of the controller.
constexpr double kMinApproachGain = 0.25;

std::string approached(const RepairedSpan& span) {
  char buffer[160];
  std::snprintf(buffer, sizeof buffer,
                "; the path ends at the proven point nearest to the span's goal that the planner reached "
                "(%.2f m closer to it; repair.approach)",
                span.approach_gain_m);
  return buffer;
}

// One failing span's work: its deadline (one for all of it: finding its goal, every planning
// attempt and the simplification, enforced at every check through `timed`), the planner's
// validators under that deadline, and what is reported of the span.
struct SpanWork {
  SpanWork(const PathValidator& planner, const PathValidator* padded, double budget)
      : start(Clock::now()),
        deadline(start + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(budget))),
        timed(planner, deadline) {
    if (padded != nullptr) timed_padded.emplace(*padded, deadline);
  }
  double elapsedMs() const { return std::chrono::duration<double, std::milli>(Clock::now() - start).count(); }

  const Clock::time_point start;
  const Clock::time_point deadline;
  const BudgetedValidator timed;
  std::optional<BudgetedValidator> timed_padded;  // with the detour clearance
  RepairedSpan report;
  size_t s = 0;  // the kept point the detour starts from
};

// Where a span's detour goes: the first safe point after it, or (every later point blocked) the
// free point found near the final one, where the path then ends.
struct SpanGoal {
  size_t j = 0;  // that point's index (the final point's when relocated)
  Eigen::Vector3d point;
  bool ends_here = false;
};

// One call of OmplPathRepairer::repair. The span search walks the path for maximal runs of failing
// segments; for each, the goal (relocated when every later point is blocked), the attempt policy
// (with the clearance, then without; an approach when no detour reaches the goal) and the splice
// of the detour into the kept points. Nothing is reported before the validator has checked the
// whole output (finish, fail).
class PathRepair {
 public:
  PathRepair(const PathValidator& validator, const RepairParams& params, const Path3& path,
             const PathVerdict& verdict);
  RepairResult run();

 private:
  enum class SpanEnd { kGoOn, kLast, kFailed };  // kFailed: result_ is final

  // Span search.
  SpanEnd repairSpan(size_t& i);
  size_t spanStart(const SpanWork& w, size_t i) const;
  bool pointSafe(const SpanWork& w, size_t k) const;
  // Goal relocation.
  std::optional<SpanGoal> spanGoal(SpanWork& w, size_t i);
  std::optional<SpanGoal> relocatedGoal(SpanWork& w);
  // Attempt policy.
  std::optional<SpanPlan> planDetour(SpanWork& w, const SpanGoal& goal);
  std::optional<SpanPlan> approachOrFail(SpanWork& w, const SpanGoal& goal, bool time_capped);
  bool approachSpan(SpanWork& w, size_t last_point, const Eigen::Vector3d& toward, SpanPlan* exact);
  int iterationsFor(double share) const;
  std::pair<Eigen::Vector2d, Eigen::Vector2d> spanBox(size_t first, size_t last_point,
                                                      const Eigen::Vector3d& toward) const;
  // Splice, re-validation and truncation.
  void splice(SpanWork& w, const SpanGoal& goal, const SpanPlan& plan);
  void record(const SpanWork& w);
  void failSpan(SpanWork& w, size_t last, const std::string& why);
  void overBudget(SpanWork& w, size_t last);
  void failApproached(const std::string& why, const Eigen::Vector3d& toward, size_t s);
  void fail(const std::string& message);
  void finish(RepairStatus status);

  const PathValidator& validator_;
  const RepairParams& params_;
  const Path3& path_;
  const PathVerdict& verdict_;
  std::unique_ptr<PathValidator> planner_;
  std::unique_ptr<PathValidator> padded_;
  const double floor_z_;
  const double max_dev_;
  RepairResult result_;
  // Where each kept point of the path sits in the output (detours insert points), and the last point
  // a walk back may reach: the previous span's goal (planned to), or the start.
  std::vector<size_t> output_index_;
  size_t floor_index_ = 0;
};

// The verdict and the final check are the validator's. Detours are planned only through proven
// space: the same validator with the blind region narrowed to the robot's own column at its
// viewpoint (unknown space anywhere else is an obstacle to the planner and its goal search), so
// the blind region stays a concession for judging, never room for a detour. What passes the
// narrower policy passes the validator's.
PathRepair::PathRepair(const PathValidator& validator, const RepairParams& params, const Path3& path,
                       const PathVerdict& verdict)
    : validator_(validator),
      params_(params),
      path_(path),
      verdict_(verdict),
      floor_z_(path[0].z()),
      max_dev_(validator.params().max_floor_deviation),
      output_index_(path.size(), 0) {
  ValidatorParams planning_params = validator.params();
  planning_params.blind_scope = BlindScope::kOwnColumn;
  planner_ = validator.withParams(planning_params);
  if (params_.detour_clearance > 0.0) {
    ValidatorParams p = planning_params;
    p.robot.padding = std::min(1.0, p.robot.padding + params_.detour_clearance);
    padded_ = validator.withParams(p);
  }
}

RepairResult PathRepair::run() {
  if (verdict_.collision_free) {
    result_.points = path_;
    finish(RepairStatus::kUnchanged);
    return std::move(result_);
  }
  result_.points.push_back(path_[0]);
  if (path_.size() == 1 || !planner_->isPointFree(path_[0])) {
    fail("the start point itself is blocked: nothing to plan from");
    return std::move(result_);
  }
  size_t i = 0;
  while (i + 1 < path_.size()) {
    if (verdict_.segments[i].status == SegmentStatus::kFree) {
      result_.points.push_back(path_[i + 1]);
      output_index_[i + 1] = result_.points.size() - 1;
      ++i;
      continue;
    }
    const SpanEnd end = repairSpan(i);
    if (end == SpanEnd::kFailed) return std::move(result_);
    if (end == SpanEnd::kLast) break;
  }
  finish(RepairStatus::kRepaired);
  return std::move(result_);
}

// The failing span whose first failing segment is i; on kGoOn, i is where the walk goes on.
PathRepair::SpanEnd PathRepair::repairSpan(size_t& i) {
  SpanWork w(*planner_, padded_.get(), params_.time_budget);
  w.s = spanStart(w, i);
  if (w.s < i) result_.points.resize(output_index_[w.s] + 1);
  w.report.first_segment = w.s;
  const std::optional<SpanGoal> goal = spanGoal(w, i);
  if (!goal) return SpanEnd::kFailed;
  w.report.last_segment = goal->j - 1;
  const std::optional<SpanPlan> plan = planDetour(w, *goal);
  if (!plan) return SpanEnd::kFailed;
  splice(w, *goal, *plan);
  if (goal->ends_here) {
    result_.message = "the final point is blocked: the path ends at the free point nearest to it";
    return SpanEnd::kLast;
  }
  i = goal->j;
  return SpanEnd::kGoOn;
}

// A detour starts in proven space: the last kept point the planner's policy accepts, walking
// back along the kept prefix (the judging policy's blind region may have passed the points just
// before the span; the robot's own first point is in its own column). The segments walked back
// over are planned again; never past the previous span's goal, which the planner reached.
size_t PathRepair::spanStart(const SpanWork& w, size_t i) const {
  size_t s = i;
  while (s > floor_index_ && !w.timed.isPointFree(path_[s])) --s;
  return s;
}

bool PathRepair::pointSafe(const SpanWork& w, size_t k) const {
  return std::fabs(path_[k].z() - floor_z_) <= max_dev_ && w.timed.isPointFree(path_[k]);
}

// The first safe point after the span's first failing segment i, else a relocated final point.
// nullopt: the span failed (result_ is final).
std::optional<SpanGoal> PathRepair::spanGoal(SpanWork& w, size_t i) {
  size_t j = i + 1;
  while (j < path_.size() && !pointSafe(w, j)) ++j;
  if (j < path_.size()) return SpanGoal{j, path_[j], false};
  return relocatedGoal(w);
}

// Every later point is blocked: end at the free point nearest to the final one, walking back
// along the path first. A point off the floor (a table top) is dropped to it.
std::optional<SpanGoal> PathRepair::relocatedGoal(SpanWork& w) {
  const size_t j = path_.size() - 1;
  Eigen::Vector3d target = path_.back();
  target.z() = path_[w.s].z();
  Eigen::Vector3d from = path_[j - 1];
  from.z() = path_[w.s].z();
  const auto moved = lastFreeAlong(w.timed, from, target, params_.goal_search_radius);
  if (w.timed.expired()) {
    overBudget(w, j - 1);
    return std::nullopt;
  }
  if (!moved) {
    const std::string why = "the final point and every point after segment " + std::to_string(w.s) +
                            " are blocked, and no free point lies within " +
                            std::to_string(params_.goal_search_radius) + " m of the final point";
    if (approachSpan(w, j, target, nullptr)) {  // the goal is blocked: no exact detour
      w.report.last_segment = j - 1;
      record(w);
      failApproached(why, target, w.s);
    } else {
      failSpan(w, j - 1, why);
    }
    return std::nullopt;
  }
  w.report.goal_moved = (*moved - path_.back()).norm() > 1e-9;
  return SpanGoal{j, *moved, w.report.goal_moved};
}

// First with the clearance margin, in a quarter of the iterations and of the time (a detour
// that exists is found in a few milliseconds); then without it. nullopt: the span failed.
std::optional<SpanPlan> PathRepair::planDetour(SpanWork& w, const SpanGoal& goal) {
  const Eigen::Vector3d& start = path_[w.s];
  const auto [lo, hi] = spanBox(w.s, goal.j, goal.point);
  SpanPlan plan;
  if (w.timed_padded && w.timed_padded->isPointFree(start) && w.timed_padded->isPointFree(goal.point)) {
    const auto quarter = w.start + std::chrono::duration_cast<Clock::duration>(
                                       std::chrono::duration<double>(0.25 * params_.time_budget));
    plan = planSpan(*w.timed_padded, params_, iterationsFor(0.25), std::min(quarter, w.deadline), start,
                    goal.point, lo, hi);
  }
  if (!plan.solved) plan = planSpan(w.timed, params_, iterationsFor(1.0), w.deadline, start, goal.point, lo, hi);
  // Whatever was found, a span whose work ran past its deadline is not repaired.
  if (w.timed.expired()) {
    overBudget(w, goal.j - 1);
    return std::nullopt;
  }
  w.report.planning_ms = w.elapsedMs();
  w.report.time_capped = plan.time_capped;
  if (plan.solved) return plan;
  return approachOrFail(w, goal, plan.time_capped);
}

// No detour reached the goal: the approach's own detour when its RRT reached the goal after all,
// else the span fails (ending at its approach when there is one).
std::optional<SpanPlan> PathRepair::approachOrFail(SpanWork& w, const SpanGoal& goal, bool time_capped) {
  std::string why = "no detour found for segments " + std::to_string(w.s) + ".." + std::to_string(goal.j - 1) +
                    (time_capped ? " before the time cap of " + std::to_string(params_.time_budget) + " s"
                                 : " within " + std::to_string(params_.max_iterations) + " iterations");
  SpanPlan exact;  // approachSpan brings the span's planning_ms up to date
  const bool approach = !time_capped && approachSpan(w, goal.j, goal.point, &exact);
  if (exact.solved) return exact;  // spliced like the first planner's detour
  if (!approach && w.report.time_capped) why += " (and its approach reached the time cap)";
  record(w);
  if (approach) {
    failApproached(why, goal.point, w.s);
  } else {
    fail(why);
  }
  return std::nullopt;
}

// An approach (repair.approach, with on_failure: truncate): where no detour reaches the span's
// goal, the path ends at the proven point nearest to it that the planner reached (OMPL RRT's
// approximate solution from the span's start, in the same planning policy), when that is at
// least kMinApproachGain closer to the goal than the span's start; the output is then validated
// like any other (fail() keeps only what the validator proves). It shares the span's deadline
// and is dropped if the deadline passes.
// Appends the approach to result_.points and returns true, or returns false and appends nothing;
// when the RRT reached the goal itself, that detour is left in *exact (then false). The span's
// planning_ms is brought up to date either way (the caller records the span).
bool PathRepair::approachSpan(SpanWork& w, size_t last_point, const Eigen::Vector3d& toward, SpanPlan* exact) {
  if (!params_.approach || params_.on_failure != RepairFailurePolicy::kTruncate || w.timed.expired()) {
    return false;
  }
  const Eigen::Vector3d& start = path_[w.s];
  const auto [lo, hi] = spanBox(w.s, last_point, toward);
  SpanPlan plan = planSpan(w.timed, params_, iterationsFor(0.5), w.deadline, start, toward, lo, hi, Planner::kApproach);
  w.report.planning_ms = w.elapsedMs();
  if (w.timed.expired()) {  // past the span's deadline: not kept
    w.report.time_capped = true;
    return false;
  }
  if (plan.solved) {  // the single tree reached the goal: a detour like any other
    if (exact != nullptr) *exact = std::move(plan);
    return false;
  }
  const auto distance = [&](const Eigen::Vector3d& p) { return (p - toward).head<2>().norm(); };
  if (!plan.approximate || plan.detour.size() < 2 || distance(start) - distance(plan.detour.back()) < kMinApproachGain) {
    return false;
  }
  w.report.approached = true;
  w.report.approach_gain_m = distance(start) - distance(plan.detour.back());
  result_.points.insert(result_.points.end(), plan.detour.begin() + 1, plan.detour.end());
  return true;
}

// Iterations are shared between the attempts the same way as the time.
int PathRepair::iterationsFor(double share) const {
  return params_.max_iterations > 0 ? std::max(1, static_cast<int>(params_.max_iterations * share)) : 0;
}

// The planning box before its margin: the path's points first..last_point and `toward`.
std::pair<Eigen::Vector2d, Eigen::Vector2d> PathRepair::spanBox(size_t first, size_t last_point,
                                                                const Eigen::Vector3d& toward) const {
  Eigen::Vector2d lo = path_[first].head<2>();
  Eigen::Vector2d hi = lo;
  for (size_t k = first; k <= last_point; ++k) {
    lo = lo.cwiseMin(path_[k].head<2>());
    hi = hi.cwiseMax(path_[k].head<2>());
  }
  return {lo.cwiseMin(toward.head<2>()), hi.cwiseMax(toward.head<2>())};
}

// The detour replaces the span's segments s..j-1 in the output.
void PathRepair::splice(SpanWork& w, const SpanGoal& goal, const SpanPlan& plan) {
  const size_t s = w.s;
  const size_t j = goal.j;
  w.report.solved = plan.solved;
  double original = 0.0;
  for (size_t k = s; k < j; ++k) original += (path_[k + 1] - path_[k]).norm();
  w.report.added_length_m = pathLength(plan.detour) - original;
  result_.added_length_m += w.report.added_length_m;
  for (size_t k = s; k < j; ++k) result_.repaired_segments.push_back(k);
  result_.points.insert(result_.points.end(), plan.detour.begin() + 1, plan.detour.end());
  output_index_[j] = result_.points.size() - 1;
  floor_index_ = j;
  record(w);
}

void PathRepair::record(const SpanWork& w) {
  result_.planning_ms += w.report.planning_ms;
  result_.spans.push_back(w.report);
}

void PathRepair::failSpan(SpanWork& w, size_t last, const std::string& why) {
  w.report.last_segment = last;
  w.report.planning_ms = w.elapsedMs();
  record(w);
  fail(why);
}

void PathRepair::overBudget(SpanWork& w, size_t last) {
  w.report.time_capped = true;
  failSpan(w, last, "no detour found for segments " + std::to_string(w.s) + ".." + std::to_string(last) +
                        " before the time cap of " + std::to_string(params_.time_budget) +
                        " s (repair.time_budget, all of the span's work)");
}

// fail() for a span that ended at its approach: what the validator keeps of it is reported (its
// gain recomputed from the kept end; under kMinApproachGain it is no approach).
void PathRepair::failApproached(const std::string& why, const Eigen::Vector3d& toward, size_t s) {
  fail(why);
  RepairedSpan& sp = result_.spans.back();
  const auto distance = [&](const Eigen::Vector3d& p) { return (p - toward).head<2>().norm(); };
  const double gain = distance(path_[s]) - distance(result_.points.back());
  sp.approached = gain >= kMinApproachGain;
  sp.approach_gain_m = sp.approached ? gain : 0.0;
  if (sp.approached) result_.message += approached(sp);
}

void PathRepair::fail(const std::string& message) {
  result_.status = RepairStatus::kFailed;
  result_.message = message;
  if (params_.on_failure == RepairFailurePolicy::kReject) {
    result_.failure_outcome = "rejected";
    result_.points = path_;
    result_.verdict = validator_.validate(result_.points);
    return;
  }
  result_.failure_outcome = "truncated";
  // The kept prefix is followed only as far as the validator proves it.
  result_.verdict = validator_.validate(result_.points);
  if (const auto k = result_.verdict.firstBlocked()) {
    result_.points.resize(*k + 1);
    result_.verdict = validator_.validate(result_.points);
  }
}

// What is reported is what the validator says of the output: nothing else is "repaired".
void PathRepair::finish(RepairStatus status) {
  result_.verdict = validator_.validate(result_.points);
  if (result_.verdict.collision_free) {
    result_.status = status;
    return;
  }
  const size_t k = *result_.verdict.firstBlocked();
  const SegmentVerdict& bad = result_.verdict.segments[k];
  result_.status = RepairStatus::kFailed;
  result_.message = std::string("the output failed re-validation: segment ") + std::to_string(k) + " is " +
                    toString(bad.status);
  if (params_.on_failure == RepairFailurePolicy::kReject) {
    result_.failure_outcome = "rejected";
    result_.points = path_;
  } else {
    result_.failure_outcome = "truncated";
    result_.points.resize(k + 1);
  }
  result_.verdict = validator_.validate(result_.points);
}

}  // namespace

OmplPathRepairer::OmplPathRepairer(const PathValidator& validator, const RepairParams& params)
    : validator_(validator), params_(params) {
  params_.validate();
}

OmplPathRepairer::~OmplPathRepairer() = default;

RepairResult OmplPathRepairer::repair(const Path3& path, const PathVerdict& verdict) const {
  if (path.empty()) throw InvalidArgument("path: no points");
  const size_t segments = path.size() == 1 ? 1 : path.size() - 1;
  if (verdict.segments.size() != segments) {
    throwInvalid("verdict.segments", verdict.segments.size(),
                 "does not match the path's " + std::to_string(segments) + " segments");
  }
  return PathRepair(validator_, params_, path, verdict).run();
}

}  // namespace aonav::planning

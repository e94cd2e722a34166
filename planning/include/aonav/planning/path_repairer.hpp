// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "aonav/common/frames.hpp"
#include "aonav/planning/path_validator.hpp"

namespace aonav::planning {

/// What to do with a path whose failing span cannot be repaired in time.
enum class RepairFailurePolicy {
  kTruncate,  ///< keep the path up to the last safe point before the unrepaired span
  kReject,    ///< return the original path unchanged, marked failed
};

/// Parses "truncate" | "reject". @throws InvalidArgument.
RepairFailurePolicy parseRepairFailurePolicy(const std::string& name);

struct RepairParams {
  /// Wall-time bound per failing span (s), in (0, 10], on all of the span's work: finding its goal
  /// (the free point nearest a blocked final one), every planning attempt and the simplification.
  /// Once it has passed, every validator check of the span answers "blocked" (and OMPL's termination
  /// condition stops the planner), so the work ends within one check of it; a span whose work ended
  /// past it is failed (RepairedSpan::time_capped) even if a detour was found. Not inside it: the
  /// re-validation of the whole output, one PathValidator::validate() after the last span. So a
  /// repair takes at most spans * (time_budget + one check) + that re-validation. With the
  /// iteration bound below it is only reached on a loaded machine.
  double time_budget = 0.25;
  double search_margin = 1.5;       ///< planning bounds: the span's box grown by this (m), in (0, 20]
  double goal_search_radius = 0.5;  ///< a blocked final point may move this far to free space (m), in [0, 5]
  double range = 0.0;               ///< RRTConnect extension length (m), 0 = OMPL's default, in [0, 10]
  RepairFailurePolicy on_failure = RepairFailurePolicy::kTruncate;
  /// Extra radius a detour first tries to keep from obstacles (m), in [0, 1]: the controller turns
  /// in 15 deg steps and drifts from a path pulled tight against an obstacle. Where no such detour
  /// exists (within a quarter of the iterations and of the time cap), one without it is planned.
  double detour_clearance = 0.05;
  /// Planner iterations per span, in [0, 10^7]; 0 = bounded by time_budget only. The iteration
  /// bound makes a repair a function of its inputs alone: the same detour on any machine and load
  /// (as long as time_budget is not reached first).
  int max_iterations = 1000;
  /// Receding horizon (m), in [0, 100]; 0 = off. A failed repair whose kept prefix (on_failure:
  /// truncate, re-validated free) is at least this long is offered to the PathAgent as that prefix:
  /// the robot follows what is proven, looks again from its end and decides again, instead of
  /// losing the candidate. Read by the proposal step (executive::ProposalStep), not the repairer.
  double prefix_min_length = 0.5;
  /// Approach (with on_failure: truncate): a failing span that no detour reaches (or whose final
  /// point and every free point near it are blocked) ends at the proven point nearest to its goal
  /// that OMPL's RRT reached from the span's start (its approximate solution, in the same proven
  /// space as detours, with half of max_iterations and the rest of the span's time), when that is
  /// at least 0.25 m (one FORWARD) closer to the goal; else the path ends at the span's start as
  /// before. The result is still failed and validated like any truncated path; with
  /// prefix_min_length it is what the robot follows before it looks again, toward where the model
  /// wanted to go (a goal behind unobserved space, a room seen through a door). false = off.
  bool approach = true;

  /// @throws InvalidArgument naming the bad field ("repair.<field>").
  void validate() const;
};

enum class RepairStatus {
  kUnchanged,  ///< the path was already free
  kRepaired,   ///< every failing span was replaced by a free detour
  kFailed,     ///< some span could not be repaired (see failure_outcome)
};

const char* toString(RepairStatus status);

/// One failing span [first_segment, last_segment] of the original path and what became of it.
struct RepairedSpan {
  size_t first_segment = 0;
  size_t last_segment = 0;
  bool solved = false;
  bool goal_moved = false;       ///< the blocked final point was moved to nearby free space
  bool time_capped = false;      ///< the span's work reached RepairParams::time_budget (then it is failed)
  double planning_ms = 0.0;      ///< wall time of all of the span's work (goal search, planning, simplification)
  double added_length_m = 0.0;   ///< detour length minus the original span's length
  bool approached = false;       ///< not solved, and the path ends at its approach (RepairParams::approach)
  double approach_gain_m = 0.0;  ///< how much closer (m, in the plane) the approach's end is to the goal
};

struct RepairResult {
  /// Failed until the output has passed the validator: a result nobody finished is never usable.
  RepairStatus status = RepairStatus::kFailed;
  Path3 points;                          ///< the path to follow (kUnchanged, kRepaired) or what is left of it
  /// The same validator's verdict on `points`, made after the repair: kUnchanged and kRepaired are
  /// reported only when it is collision_free (and a truncated path is cut where it is not).
  PathVerdict verdict;
  std::vector<size_t> repaired_segments; ///< original segment indices that were replaced
  std::vector<RepairedSpan> spans;
  double added_length_m = 0.0;           ///< sum over solved spans
  double planning_ms = 0.0;              ///< sum of the spans' planning_ms
  std::string failure_outcome;           ///< "truncated", "rejected" or "" when not failed
  std::string message;                   ///< human-readable reason when failed
};

/// Seeds OMPL's global generator (once per process, before its first plan). Repairs do not need
/// it: each span is planned with generators seeded from its start and goal, so the same inputs
/// give the same detour in any run; this only fixes OMPL's remaining global draws.
void setPlannerSeed(unsigned seed);

/// Turns a path with failing segments into a safe one. A seam.
class PathRepairer {
 public:
  virtual ~PathRepairer() = default;
  /// Repairs `path` given its verdict from the same validator.
  virtual RepairResult repair(const Path3& path, const PathVerdict& verdict) const = 0;
};

/// Repairs each failing span with OMPL (RRTConnect in R²) from the last safe point before the span
/// to the first safe point after it, using the exact validator for states and motions, simplifies
/// the detour (reduceVertices, shortcutPath, collapseCloseVertices) and splices it in, keeping the
/// rest of the path unchanged. Every state is checked at the foot height it will have in the
/// output (the span's start-to-goal height ramp, projected), and the whole output is validated
/// again before it is called repaired or unchanged. Detours obey the validator's own unknown-space
/// policy (and viewpoint; without one the path's first point). Deterministic: the planner's random
/// generators are seeded from each span's start and goal and planning is bounded by iterations.
///
/// Thread-safe if the validator is.
class OmplPathRepairer final : public PathRepairer {
 public:
  /// Borrows `validator`, which must outlive this object.
  OmplPathRepairer(const PathValidator& validator, const RepairParams& params);
  ~OmplPathRepairer() override;
  RepairResult repair(const Path3& path, const PathVerdict& verdict) const override;
  const RepairParams& params() const { return params_; }

 private:
  const PathValidator& validator_;
  RepairParams params_;
};

}  // namespace aonav::planning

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

/// Where a repair's detours (the geometry it adds) may go in space the map has never observed.
enum class DetourUnknown {
  kAvoid,        ///< only through observed free space, except the blind disc around the robot
  kAsValidator,  ///< wherever the validator's unknown policy allows
};

/// Parses "avoid" | "as_validator". @throws InvalidArgument.
DetourUnknown parseDetourUnknown(const std::string& name);
const char* toString(DetourUnknown policy);

struct RepairParams {
  double time_budget = 0.05;        ///< planning time per failing span (s), in (0, 10]
  double search_margin = 1.5;       ///< planning bounds: the span's box grown by this (m), in (0, 20]
  double goal_search_radius = 0.5;  ///< a blocked final point may move this far to free space (m), in [0, 5]
  double range = 0.0;               ///< RRTConnect extension length (m), 0 = OMPL's default, in [0, 10]
  RepairFailurePolicy on_failure = RepairFailurePolicy::kTruncate;
  /// A detour is only as safe as the map it is planned in: with kAvoid it never enters unknown
  /// space (even when validator.unknown is free), except within blind_radius of the path's first
  /// point, the floor around the robot that its cameras cannot see.
  DetourUnknown detour_unknown = DetourUnknown::kAvoid;
  double blind_radius = 1.2;        ///< (m), in [0, 10]; level cameras at 1.25 m with 90 deg FOV
  /// Extra radius a detour first tries to keep from obstacles (m), in [0, 1]: the controller turns
  /// in 15 deg steps and drifts from a path pulled tight against an obstacle. Where no such detour
  /// exists (within a quarter of the time budget), one without it is planned.
  double detour_clearance = 0.05;
  /// Planner iterations per span, in [0, 10^7]; 0 = bounded by time_budget only. With both, the
  /// first reached ends planning; an iteration bound alone (and a generous time budget) makes
  /// repairs independent of machine speed and load (regression cases run so).
  int max_iterations = 0;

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
  double planning_ms = 0.0;
  double added_length_m = 0.0;   ///< detour length minus the original span's length
};

struct RepairResult {
  RepairStatus status = RepairStatus::kUnchanged;
  Path3 points;                          ///< the path to follow
  std::vector<size_t> repaired_segments; ///< original segment indices that were replaced
  std::vector<RepairedSpan> spans;
  double added_length_m = 0.0;           ///< sum over solved spans
  double planning_ms = 0.0;              ///< total planning time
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

/// Repairs each failing span with OMPL (RRTConnect in R², at the robot's floor height) from the
/// last safe point before the span to the first safe point after it, using the exact validator
/// for states and motions, simplifies the detour (reduceVertices, shortcutPath,
/// collapseCloseVertices) and splices it in, keeping the rest of the path unchanged. Deterministic:
/// the planner's random generators are seeded from each span's start and goal (within the time
/// budget; a span that needs the whole budget may still differ between runs).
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
  std::unique_ptr<PathValidator> observed_;  ///< unknown counts as occupied (kAvoid), or null
  std::unique_ptr<PathValidator> padded_;    ///< with detour_clearance (null when 0)
  std::unique_ptr<PathValidator> padded_observed_;
};

}  // namespace aonav::planning

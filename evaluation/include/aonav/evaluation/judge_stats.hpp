// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "aonav/common/demand.hpp"
#include "aonav/common/trajectory.hpp"

namespace aonav::evaluation {

/// Ground truth of one candidate, as the judge (MeshJudge) recorded it against the scene mesh.
struct CandidateJudgement {
  int decision = 0;                      ///< 0-based
  int candidate = 0;                     ///< the candidate's id
  bool raw_truly_collides = false;       ///< collides with the mesh or has no mesh floor under it (trulyUnsafe)
  bool flagged = false;                  ///< the validator said not free
  bool repaired = false;                 ///< a repair was made (status repaired)
  bool repaired_truly_collides = false;
  bool usable = false;
  bool blind_region = false;             ///< a miss or colliding repair that only the blind region allowed
  /// Why the validator refused a truly free raw path (a false alarm), one of "budget",
  /// "collision_near_surface", "collision", "unknown", "unsupported" (see JudgeStats::FalseAlarms);
  /// "" when the path truly collides or was not refused.
  std::string refusal;
  /// A truly free raw path's true clearance (m): the largest extra radius the bare robot cylinder
  /// (groundTruthRobot) could have and still not touch the scene mesh along it, found to 1 mm
  /// (the middle of the millimetre in which it first touches) and capped at
  /// JudgeStats::ClearanceBands::kCap (0.10 m: reported as 0.10). nullopt when the path truly
  /// collides (or no judge measured it).
  std::optional<double> clearance_m;
};

/// The judge's counters of one episode: what only the scene's ground truth can say about the
/// runtime's proposals, repairs and moves. A robot has none; the runtime's own counters are
/// executive::EpisodeStats. Result rows write both under "stats".
struct JudgeStats {
  int true_positives = 0;   ///< raw path truly collides and the validator flagged it
  int false_positives = 0;  ///< flagged but truly free (unknown space, unsupported, map noise)
  int false_negatives = 0;  ///< validator misses: truly collides, not flagged, and not explained by the policy
  /// Truly colliding raw paths the validator passed only because the contact lies in unobserved
  /// space the policy allowed (under blind_region: inside the cameras' blind region; under free:
  /// anywhere); unknown: occupied would have blocked them. Counted apart from false_negatives.
  int unobserved_misses = 0;
  int true_negatives = 0;
  int truly_colliding_proposals = 0;
  /// Raw candidates that are not truly unsafe (trulyUnsafe: no mesh contact, mesh floor all along).
  int truly_free_candidates = 0;
  int truly_free_unusable = 0;  ///< of which not usable in the arm (not offered to the PathAgent)
  /// False alarms: truly free raw candidates the validator refused, each counted under one reason,
  /// checked in this order. budget: it could not be judged (ProposalCandidate::error, or no
  /// blocked segment recorded). collision_near_surface: the first blocked segment is a collision
  /// and the bare robot grown by one map voxel (radius and top, bottom lowered, not below 0)
  /// touches the mesh along the path: a true surface within a voxel. collision: other collisions
  /// (nothing within a voxel: map noise or padding). unknown, unsupported: the first blocked
  /// segment's status.
  struct FalseAlarms {
    static constexpr int kReasons = 5;
    /// The reasons in the order they are checked, as result rows and CandidateJudgement::refusal
    /// name them.
    static constexpr const char* kReasonNames[kReasons] = {"budget", "collision_near_surface", "collision", "unknown",
                                                           "unsupported"};
    /// The count of `reason`, one of kReasonNames (aborts on another: a judge's broken invariant).
    int& operator[](std::string_view reason) { return by_reason[indexOf(reason)]; }
    int operator[](std::string_view reason) const { return by_reason[indexOf(reason)]; }
    int total() const {
      int sum = 0;
      for (int count : by_reason) sum += count;
      return sum;
    }
    int by_reason[kReasons] = {0, 0, 0, 0, 0};  ///< in the order of kReasonNames

   private:
    static int indexOf(std::string_view reason) {
      for (int k = 0; k < kReasons; ++k) {
        if (reason == kReasonNames[k]) return k;
      }
      AONAV_DEMAND(false, "a false alarm's reason is one of FalseAlarms::kReasonNames");
      return 0;
    }
  };
  FalseAlarms false_alarms;
  /// Truly free raw candidates and, of them, the refused ones (false alarms), by their true
  /// clearance (CandidateJudgement::clearance_m) in the bands [0, 0.01), [0.01, 0.02),
  /// [0.02, 0.05) and [0.05, inf) m: a candidate closer to a surface than the sensor's noise and
  /// the rays' spacing cannot be proven free by any map.
  struct ClearanceBands {
    static constexpr int kBands = 4;
    static constexpr double kCap = 0.10;  ///< clearances are measured up to this (m)
    /// The bands' lower edges (m); band k is [kLower[k], kLower[k + 1]), the last one unbounded.
    static constexpr double kLower[kBands] = {0.0, 0.01, 0.02, 0.05};
    /// The band of a clearance (m, >= 0).
    static int bandOf(double clearance_m) {
      int band = 0;
      while (band + 1 < kBands && clearance_m >= kLower[band + 1]) ++band;
      return band;
    }
    int truly_free[kBands] = {0, 0, 0, 0};
    int refused[kBands] = {0, 0, 0, 0};
  };
  ClearanceBands false_alarms_by_clearance;
  /// safety.provisional: refused raw candidates the arm offered as proposed
  /// (executive::ProposalCandidate::provisional), by the truth, and what became of the truly free
  /// ones the PathAgent chose: followed to their end, or stopped by the execution guard on the way
  /// (a false alarm after all, found late). A provisional false alarm still counts in false_alarms
  /// (the validator refused it); the PathAgent was not denied it.
  struct Provisional {
    int truly_free = 0;       ///< offered provisional, truly free (of the false alarms)
    int truly_colliding = 0;  ///< offered provisional, truly colliding
    int chosen_truly_free = 0;     ///< of truly_free, chosen and followed
    int completed_truly_free = 0;  ///< of which followed to the end (the guard proved every action)
  };
  Provisional provisional;
  int repaired_truly_colliding = 0;  ///< repaired paths that truly collide (blind-region ones included)
  int repaired_unobserved_colliding = 0;  ///< of which only the unknown-space policy let them through
  /// of which the contact is with a surface within a voxel of an observed one, in space the map holds
  /// as free (contactLiesWithinAVoxelOfTheMap): the map, not the proof, is short
  int repaired_subvoxel_colliding = 0;
  /// Executed FORWARDs whose actual displacement truly touches the scene mesh (the bare robot,
  /// groundTruthRobot), counted whether or not the navmesh reported a collision.
  int contact_collisions = 0;
  int captured_cases = 0;  ///< regression cases written (aonav run --capture-failures)
};

/// All the judge recorded of one episode: its counters, every candidate's ground truth (in
/// decision order) and where each executed FORWARD that truly touched the mesh ended
/// (stats.contact_collisions of them).
struct EpisodeJudgement {
  JudgeStats stats;
  std::vector<CandidateJudgement> candidates;
  Path3 contact_positions;
};

}  // namespace aonav::evaluation

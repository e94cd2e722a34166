// SPDX-License-Identifier: Apache-2.0
#pragma once

// The measurements `aonav bench` prints, one function each. Every ratio is taken against an anchor
// measured in the same call, on the same input (points, map, segments) and at the same thread count.
// Times are wall-clock milliseconds; nothing here is a test (speed is never asserted).

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "aonav/executive/config.hpp"
#include "aonav/perception/occupancy_map_builder.hpp"

namespace octomap {
class OcTree;
}

namespace aonav::benchmarks {

// ---- Map update against OctoMap ----------------------------------------------------------------

/// Four square views of `size`^2 of the generated demo room (seed), from beside its table, as
/// `aonav demo --core` sees it; `agent` is the pose they were taken from.
struct DemoRoomViews {
  std::vector<perception::DepthView> views;
  AgentPose agent;
};
DemoRoomViews demoRoomViews(unsigned seed, int size);

struct MapUpdateOptions {
  int view_size = 512;  ///< four square views of this size (px) from one pose of the demo room
  int repeats = 3;      ///< medians over this many runs of each side, interleaved
  unsigned seed = 7;    ///< demo room seed
  bool octomap_plain = true;  ///< also time insertPointCloud(discretize=false) (slow at large sizes)
};

/// One side of the map comparison at one thread count.
struct MapUpdateTimes {
  int threads = 1;
  double warm_ms = 0.0;  ///< a builder cleared between runs (an executive's next episode)
  double cold_ms = 0.0;  ///< the first insertion of a new builder
};

struct MapUpdateFigures {
  int view_size = 0;
  size_t returns = 0;                    ///< finite depth returns (the point cloud OctoMap gets)
  std::vector<MapUpdateTimes> aonav;     ///< threads 1 and 2
  double octomap_discretize_ms = 0.0;    ///< insertPointCloud(cloud, origin, max_range, false, true), 1 thread
  double octomap_plain_ms = 0.0;         ///< discretize=false (0 when not measured)
  /// aonav at 1 thread, warm, with map.subvoxel_evidence on (opt-in): what the evidence costs
  double aonav_with_evidence_ms = 0.0;
  size_t occupied_reference = 0;         ///< occupied voxels of OctoMap's map
  size_t occupied_ours = 0;
  size_t occupied_both = 0;              ///< occupied in both
  size_t free_reference = 0;
  size_t free_both = 0;                  ///< free in both
  std::shared_ptr<const octomap::OcTree> map;  ///< aonav's map (1 thread), for the swept check
  AgentPose agent;                             ///< the pose the views were taken from
};

/// Inserts the same four views into aonav's builder (1 and 2 threads, warm and cold) and the same
/// points, from the same origin, into OctoMap; compares the finest-level voxels of the two maps.
MapUpdateFigures measureMapUpdate(const MapUpdateOptions& options);

// ---- Swept check against sampled FCL -----------------------------------------------------------

struct SampledCheckFigures {
  double spacing = 0.0;    ///< FCL cylinder every this many metres (m)
  double ms = 0.0;         ///< all segments
  int hits = 0;            ///< segments the samples find in collision
  int missed = 0;          ///< collisions of the exact sweep the samples miss
  int exact_missed = 0;    ///< collisions the samples find and the exact sweep does not (must be 0)
};

struct SweptCheckFigures {
  int segments = 0;
  int repeats = 1;         ///< passes of each side, interleaved; the times are their medians
  double exact_ms = 0.0;   ///< all segments, OctreePathValidator::isSegmentFree, collisions only
  int exact_hits = 0;
  std::vector<SampledCheckFigures> sampled;
  /// The same segments under the shipped validator (config/default.yaml: its unknown-space policy
  /// with the blind region of the views' viewpoint, and the floor check): what the policy costs on
  /// top of the collisions-only sweep FCL is compared with.
  double shipped_policy_ms = 0.0;
  /// the shipped validator with its floor check off: the unknown-space policy's own cost
  double unknown_policy_ms = 0.0;
  int shipped_policy_not_free = 0;  ///< segments the shipped validator does not prove free
  int unknown_policy_not_free = 0;  ///< segments it does not prove free without its floor check
  std::string shipped_policy;       ///< the unknown-space policy it applies (e.g. "blind_region")
};

/// Random horizontal segments 0.5-3 m long inside `map` at floor height 0; each judged by the exact
/// sweep and by FCL cylinders sampled at each spacing, collisions only on both sides (unknown space
/// free, no floor check), same robot (the default RobotShape), 1 thread each; then by the exact
/// sweep under the shipped validator, the blind region at `viewpoint` (where the map's views were
/// taken from). Every pass runs `repeats` times in turn, each validator new each time, and the median
/// times are reported; the verdicts must be the same on every pass (AONAV_DEMAND).
SweptCheckFigures measureSweptCheck(std::shared_ptr<const octomap::OcTree> map, int segments,
                                    const std::vector<double>& spacings, unsigned seed, const AgentPose& viewpoint,
                                    int repeats = 1);

// ---- Repair under the shipped defaults ---------------------------------------------------------

struct RepairOptions {
  std::string scene = "builtin:1";  ///< a generated apartment
  int decisions = 30;               ///< views taken every 0.75 m along a route through it
  int spans_per_decision = 3;       ///< failing straight spans sought per decision
  unsigned seed = 7;
};

struct RepairFigures {
  int decisions = 0;
  int spans = 0;                 ///< failing spans repaired
  int exists = 0;                ///< of which the existence oracle found a path for
  int solved_where_exists = 0;   ///< repaired (validator re-checked) among those
  int solved_where_none = 0;     ///< repaired where the oracle found none (its lattice missed a passage)
  std::vector<double> span_ms;   ///< wall time of each repair call (one span each)
  double max_planning_ms = 0.0;  ///< largest RepairedSpan::planning_ms
  int time_capped = 0;           ///< spans stopped by the time budget
  double budget_ms = 0.0;        ///< repair.time_budget
  std::string policy;            ///< the unknown-space policy the spans were judged under
};

/// Builds the map as an episode does (views every decision along a generated route, footprint
/// cleared as the executive does) under config/default.yaml (blind_region), and at each decision
/// repairs straight spans from the robot's foot point to standable points 0.5-3 m away that the
/// validator (viewpoint of that decision) rejects, with the shipped repair parameters. The grid
/// existence oracle (same validator) decides whether a path exists.
RepairFigures measureRepair(const RepairOptions& options);

// ---- Whole decisions along a long route --------------------------------------------------------

struct DecisionOptions {
  int view_size = 256;
  int decisions = 60;            ///< decisions along the route (views every 0.75 m)
  int cold_samples = 5;          ///< first decisions on a new map, at the route's first poses
  int walks = 1;                 ///< times the route is walked, each on a new map (DecisionFigures::walks)
  /// One core: map.threads 1 and every thread of the decisions (the proposal step's pool, started
  /// after this) pinned to the CPU the caller runs on, so the whole decision runs on one core. The
  /// caller's CPU affinity is restored on return. Off: the shipped configuration (map.threads 2,
  /// threads free to run on every core).
  bool one_core = false;
  unsigned seed = 7;
  int apartment_seed = 1;
  int rooms_per_row = 0;         ///< 0 = the apartment's own (builtin:K); more rooms = a larger scene
  /// Equal-work probes (DecisionFigures::probes, EqualWorkProbe) at each of these decisions k, on
  /// walks of their own after the timed ones (as many), compared with the probe at decision 1 (which
  /// these should hold). Empty: none.
  std::vector<int> probe_after;
  int probe_repeats = 3;         ///< copies per probe; each probe's times are their medians
};

/// What one decision did, to tell whether two decisions did the same work.
struct DecisionWork {
  size_t rays = 0;           ///< rays of the map update (InsertStats::rays)
  size_t voxel_updates = 0;  ///< occupied + free voxel updates of the map update
  int candidates = 0;        ///< candidates of the proposal step
  int raw_free = 0;          ///< of them passed as proposed
  int repaired = 0;          ///< of them with a repair found
  int repair_failed = 0;     ///< of them whose repair failed
  int chosen = 0;            ///< the PathAgent's choice (PathChoice::candidate)
  size_t skipped_clamped = 0;  ///< voxel updates skipped on clamped voxels (depends on the map)
  uint64_t paths_hash = 0;   ///< FNV-1a of the bits of every candidate's offered path (ProposalCandidate::path)
  bool operator==(const DecisionWork& o) const {
    return rays == o.rays && voxel_updates == o.voxel_updates && candidates == o.candidates &&
           raw_free == o.raw_free && repaired == o.repaired && repair_failed == o.repair_failed &&
           chosen == o.chosen && skipped_clamped == o.skipped_clamped && paths_hash == o.paths_hash;
  }
  bool operator!=(const DecisionWork& o) const { return !(*this == o); }
};

/// Decision 1's observation replayed on a map of decision k's size with nothing near decision 1's
/// pose (the views of decisions 1..k moved beyond the reach of its rays): decision 1's first map
/// update (and footprint clearing) and its proposal step, timed as the route's decisions are, with
/// new proposers (the same model answers as decision 1's). The work is decision 1's at every k;
/// `work` records it, so that a report can check it against the route's decision 1
/// (DecisionFigures::first_work).
struct EqualWorkProbe {
  int after_decision = 0;    ///< k
  int walk = 0;
  double map_ms = 0.0;       ///< median over the repeats
  double proposal_ms = 0.0;  ///< median over the repeats
  double total_ms = 0.0;     ///< median over the repeats of map + proposal + control
  size_t map_leaves = 0;     ///< leaves of the probe's map (before the replay)
  DecisionWork work;         ///< what the (last) replay did
};

struct DecisionRecord {
  double total_ms = 0.0;     ///< map update + proposal step + controller, model time excluded
  double map_ms = 0.0;       ///< insertViews + footprint clearing
  double proposal_ms = 0.0;  ///< ProposalStep::run minus its model time
  double control_ms = 0.0;   ///< the controller on the chosen path
  size_t map_leaves = 0;     ///< leaves of the map after the update
  DecisionWork work;
};

struct DecisionFigures {
  int view_size = 0;
  std::vector<DecisionRecord> route;  ///< decision 1 is the first (a new map), then the map grows
  /// route's decisions again per further walk: walks[0] is `route`, walks[r] the same poses on a new
  /// map with new proposers, so the same work (the flat ratio's repeats); as many as DecisionOptions::walks
  std::vector<std::vector<DecisionRecord>> walks;
  std::vector<double> cold_ms;        ///< first decisions, each on a new map
  std::vector<EqualWorkProbe> probes;  ///< DecisionOptions::probe_after, per probe walk
  DecisionWork first_work;             ///< what the first walk's decision 1 did
  double route_length_m = 0.0;
  double scene_extent_m = 0.0;        ///< the apartment's larger side
  int map_threads = 0;                ///< map.threads the decisions ran with
  bool one_core = false;              ///< whether they were pinned to one CPU (false also when pinning failed)
};

/// Decisions as the executive runs them, with the offline proposers (heuristic low level and
/// PathAgent, geometric ground segmenter) and the shipped configuration: the robot's views every
/// 0.75 m along a long route (shortest paths between random navigable points, joined), each
/// decision timed from the map update to the controller's plan for the chosen candidate.
DecisionFigures measureDecisions(const DecisionOptions& options);

// ---- The map update hidden behind the model calls ---------------------------------------------

struct OverlapOptions {
  int view_size = 256;
  int decisions = 4;     ///< decisions along a route (views every 0.75 m), each run both ways
  int llm_delay_ms = 300;  ///< the loopback model answers every call after this long
  unsigned seed = 7;
};

/// One decision, map update + proposal step with a loopback model (controller excluded).
struct OverlapRecord {
  double wall_ms = 0.0;        ///< from the map update's start to the step's return
  double llm_ms = 0.0;         ///< of which the step waited for models (StepProposal::llm_seconds)
  double map_ms = 0.0;         ///< the map update's own duration (on its thread when overlapped)
  size_t candidates = 0;       ///< candidates the step judged (0 means the answers did not parse)
  size_t usable = 0;
};

struct OverlapFigures {
  std::vector<OverlapRecord> overlapped;  ///< AsyncMapUpdate + ProposalStep::run(MapSource), as the tree runs it
  std::vector<OverlapRecord> sequential;  ///< the map update, then ProposalStep::run(map)
};

/// Decisions at the shipped configuration with both models (low level and PathAgent) served by a
/// loopback OpenAI-style server that answers every call after `llm_delay_ms` with a parseable path
/// (the first two markers of the view) and choice (the first candidate). Each decision runs twice
/// on the same observation, each way on its own map fed the same observations, the order
/// alternating: (a) the map update overlapped with the low-level calls, (b) sequential.
OverlapFigures measureOverlap(const OverlapOptions& options);

// ---- Throughput of an offline comparison -------------------------------------------------------

struct CompareThroughputOptions {
  std::string aonav_binary;              ///< the aonav executable run as a child
  int episodes = 6;                      ///< generated episodes, each run in every arm
  std::string arms = "off,check,repair";
  unsigned seed = 7;                     ///< scene (builtin:seed) and episode seed
};

struct CompareThroughputFigures {
  bool ok = false;        ///< the child exited 0 and wrote its summary
  std::string error;      ///< why not (with the end of its stderr)
  int episodes = 0;       ///< episodes with a result in every arm (the fewest over the arms)
  int arms = 0;
  long decisions = 0;     ///< decisions over all arms
  double wall_s = 0.0;    ///< the child's wall time, start to exit (s)
  double cpu_s = 0.0;     ///< its CPU time, user + system over all its threads (s)
};

/// Runs `aonav compare` as a user would, offline: the heuristic low level and the oracle PathAgent
/// (`aonav demo`'s proposers, no model), `episodes` generated episodes in builtin:seed, every arm of
/// `arms`, the shipped configuration otherwise, into a temporary folder removed afterwards; times
/// the whole process (scene loads, episode generation, pictures and summary included).
CompareThroughputFigures measureCompareThroughput(const CompareThroughputOptions& options);

// ---- Rendering and model calls (unchanged figures) ---------------------------------------------

struct RenderFigures {
  double untextured_4x256_ms = 0.0;  ///< the apartment, vertex colours (the anchor)
  double textured_4x256_ms = 0.0;    ///< the same triangles with 4 x 2048^2 textures, bilinear
  double scene_4x256_ms = 0.0;       ///< renderObservation of builtin:1 (RGB, depth, semantics)
};

RenderFigures measureRendering(unsigned seed, int poses);

/// Median wall time of four concurrent calls to a loopback server answering each in `delay_ms`.
double measureLlmBatch(int delay_ms, int repeats);

}  // namespace aonav::benchmarks

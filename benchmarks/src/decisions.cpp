// SPDX-License-Identifier: Apache-2.0
#include <sched.h>

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <optional>
#include <random>

#include <octomap/OcTree.h>

#include "aonav/benchmarks/measurements.hpp"
#include "aonav/benchmarks/statistics.hpp"
#include "aonav/control/rotate_then_forward_controller.hpp"
#include "aonav/evaluation/simulated_episode.hpp"
#include "aonav/executive/components.hpp"
#include "aonav/executive/proposal_step.hpp"
#include "aonav/sim/environment.hpp"
#include "route.hpp"

namespace aonav::benchmarks {

namespace {

std::shared_ptr<const sim::Scene> apartmentScene(int seed, int rooms_per_row) {
  if (rooms_per_row == 0) return sim::Scene::load("builtin:" + std::to_string(seed));
  sim::ApartmentParams params;
  params.seed = static_cast<unsigned>(seed);
  params.rooms_per_row = rooms_per_row;
  sim::Apartment apartment = sim::generateApartment(params);
  sim::TriangleMesh mesh = sim::toMesh(apartment.scene);
  return std::make_shared<const sim::Scene>("builtin:" + std::to_string(seed) + " x" + std::to_string(rooms_per_row),
                                            std::move(mesh), sim::NavMeshParams{}, 2, std::move(apartment));
}

// The offline proposers (heuristic low level, the configured PathAgent, the geometric ground
// segmenter) and a proposal step of their own. New ones start the heuristic's error model afresh, so
// they answer a route as the first ones did. Neither copied nor moved: the step holds the parts.
struct OfflineStep {
  OfflineStep(const executive::AonavConfig& config, const sim::Scene& scene)
      : parts(evaluation::makeComponents(
            config, [](const std::string&) { return std::optional<std::string>(); }, &scene, {})),
        step(*parts.segmenter, config.markers, *parts.low, *parts.high, config.validator, config.repair,
             config.safety) {}
  executive::Components parts;
  executive::ProposalStep step;
};

// The map update of one observation as the executive makes it: its views, then the robot's footprint
// cleared at `foot` (when configured).
perception::InsertStats mapViews(const executive::AonavConfig& config, perception::OccupancyMapBuilder& builder,
                                 const std::vector<perception::DepthView>& views, const Eigen::Vector3d& foot) {
  const perception::InsertStats inserted = builder.insertViews(views);
  if (config.clear_footprint) {
    const planning::RobotShape& robot = config.validator.robot;
    builder.clearCylinder(foot, robot.checkedRadius(), robot.checkedBottom(), robot.checkedTop());
  }
  return inserted;
}

// One decision as the executive makes it: map update (and footprint clearing), proposal step with
// the offline proposers, the controller on the chosen candidate. Model time is excluded.
DecisionRecord decide(const executive::AonavConfig& config, executive::ProposalStep& step,
                      const control::RotateThenForwardController& controller,
                      perception::OccupancyMapBuilder& builder, const Observation& obs, int decision) {
  DecisionRecord record;
  const auto t0 = Clock::now();
  const perception::InsertStats inserted = mapViews(config, builder, perception::depthViewsOf(obs), obs.agent.p_WB);
  record.map_ms = msSince(t0);
  const auto t1 = Clock::now();
  const executive::StepProposal proposal = step.run(obs, builder.shared(), "Walk forward and stop.", {}, decision);
  record.proposal_ms = msSince(t1) - proposal.llm_seconds * 1e3;
  record.work.rays = inserted.rays;
  record.work.voxel_updates = inserted.occupied_updates + inserted.free_updates;
  record.work.skipped_clamped = inserted.skipped_clamped;
  // FNV-1a over the bits of every offered path's coordinates, a word at a time: the same paths, bit
  // for bit.
  uint64_t hash = 1469598103934665603ull;
  auto mix = [&hash](double x) {
    uint64_t bits = 0;
    std::memcpy(&bits, &x, sizeof bits);
    hash = (hash ^ bits) * 1099511628211ull;
  };
  for (const executive::ProposalCandidate& c : proposal.candidates) {
    ++record.work.candidates;
    record.work.raw_free += c.raw_verdict.collision_free;
    record.work.repaired += c.repair.status == planning::RepairStatus::kRepaired;
    record.work.repair_failed += c.repair.status == planning::RepairStatus::kFailed;
    for (const Eigen::Vector3d& q : c.path) {
      for (int a = 0; a < 3; ++a) mix(q[a]);
    }
  }
  record.work.chosen = proposal.choice.candidate;
  record.work.paths_hash = hash;
  const auto t2 = Clock::now();
  if (const executive::ProposalCandidate* chosen = proposal.chosen()) controller.plan(chosen->path, obs.agent);
  record.control_ms = msSince(t2);
  record.total_ms = record.map_ms + record.proposal_ms + record.control_ms;
  record.map_leaves = builder.tree().getNumLeafNodes();
  return record;
}

// Pins the calling thread (and every thread it starts afterwards, which inherit its affinity) to the
// CPU it runs on; restores the previous affinity when it goes. `pinned()` is false when Linux refused.
class PinToOneCpu {
 public:
  PinToOneCpu() {
    CPU_ZERO(&previous_);
    if (sched_getaffinity(0, sizeof previous_, &previous_) != 0) return;
    const int cpu = sched_getcpu();
    if (cpu < 0) return;
    cpu_set_t one;
    CPU_ZERO(&one);
    CPU_SET(cpu, &one);
    pinned_ = sched_setaffinity(0, sizeof one, &one) == 0;
  }
  ~PinToOneCpu() {
    if (pinned_) sched_setaffinity(0, sizeof previous_, &previous_);
  }
  PinToOneCpu(const PinToOneCpu&) = delete;
  PinToOneCpu& operator=(const PinToOneCpu&) = delete;
  bool pinned() const { return pinned_; }

 private:
  cpu_set_t previous_;
  bool pinned_ = false;
};

// Decision 1's observation replayed on copies of a map that holds the views of decisions 1..k moved
// along x by twice the map's range plus the scene's size, beyond the reach of every ray of decision
// 1's: a map of decision k's size with nothing near decision 1's pose, into which the replay makes
// decision 1's first insertion and on which it does decision 1's work (near its pose the maps are
// the same; the tree's size and its bounds are not). One for each k of options.probe_after, on
// walks of their own after the timed ones (so that no probe lands between two timed decisions).
// Each replay has new proposers and a new step, made outside the timing, so that it makes the model
// calls decision 1 made. What the replay did is kept, so that a report can check it against
// decision 1's.
std::vector<EqualWorkProbe> equalWorkProbes(const DecisionOptions& options, const executive::AonavConfig& config,
                                            const sim::Scene& scene,
                                            const control::RotateThenForwardController& controller,
                                            const std::vector<AgentPose>& poses) {
  const Eigen::Vector3d offset(2.0 * config.map.max_range + scene.mesh().bounds().sizes().maxCoeff() + 10.0, 0.0, 0.0);
  const Observation first = sim::renderObservation(scene, poses.front(), config.sim);
  auto replay = [&](const octomap::OcTree& map) {
    OfflineStep fresh(config, scene);
    // A continued map: a copy of the tree (made outside the timing), with no depth proof or evidence.
    perception::OccupancyMapBuilder copy(config.map, std::make_shared<octomap::OcTree>(map));
    return decide(config, fresh.step, controller, copy, first, 0);
  };
  const int last = *std::max_element(options.probe_after.begin(), options.probe_after.end());
  std::vector<EqualWorkProbe> probes;
  for (int walk = 0; walk < std::max(1, options.walks); ++walk) {
    // Only the moved views: the replay's own insertion is then decision 1's first one near its pose.
    perception::OccupancyMapBuilder builder(config.map);
    for (size_t i = 0; i < poses.size() && static_cast<int>(i) < last; ++i) {
      const Observation obs = sim::renderObservation(scene, poses[i], config.sim);
      std::vector<perception::DepthView> moved = perception::depthViewsOf(obs);
      for (perception::DepthView& view : moved) view.X_WC.translation() += offset;
      mapViews(config, builder, moved, obs.agent.p_WB + offset);
      const int k = static_cast<int>(i) + 1;
      if (std::find(options.probe_after.begin(), options.probe_after.end(), k) == options.probe_after.end()) continue;
      if (probes.empty()) replay(builder.tree());  // warm-up: the first use of the code paths, not timed
      std::vector<double> map_ms, proposal_ms, total_ms;
      EqualWorkProbe probe;
      for (int r = 0; r < std::max(1, options.probe_repeats); ++r) {
        const DecisionRecord record = replay(builder.tree());
        map_ms.push_back(record.map_ms);
        proposal_ms.push_back(record.proposal_ms);
        total_ms.push_back(record.total_ms);
        probe.work = record.work;
      }
      probe.after_decision = k;
      probe.walk = walk;
      probe.map_ms = median(map_ms);
      probe.proposal_ms = median(proposal_ms);
      probe.total_ms = median(total_ms);
      probe.map_leaves = builder.tree().getNumLeafNodes();
      probes.push_back(probe);
    }
  }
  return probes;
}

}  // namespace

DecisionFigures measureDecisions(const DecisionOptions& options) {
  executive::AonavConfig config = executive::loadConfig("", {});  // config/default.yaml, offline proposers
  config.sim.view_size = options.view_size;
  if (options.one_core) config.map.threads = 1;
  const auto scene = apartmentScene(options.apartment_seed, options.rooms_per_row);
  // Pinned after the scene is loaded (its renderer's threads stay free: rendering is not timed) and
  // before the components start their threads (the proposal step's pool).
  std::optional<PinToOneCpu> pin;
  if (options.one_core) pin.emplace();
  OfflineStep proposer(config, *scene);
  const control::RotateThenForwardController controller(config.control);
  DecisionFigures out;
  out.view_size = options.view_size;
  out.map_threads = config.map.threads;
  out.one_core = pin && pin->pinned();
  const Eigen::Vector2d extent = scene->mesh().bounds().sizes().head<2>();
  out.scene_extent_m = extent.maxCoeff();
  std::mt19937 rng(options.seed);
  const auto poses = internal::routePoses(*scene, rng, options.decisions, 0.75, &out.route_length_m);
  // Each walk renders its observations again (holding a long route's would take hundreds of MB), and
  // a walk after the first has new proposers and a new step (made before its first decision): the
  // heuristic's error model advances with every call, so that walks repeat the same work.
  for (int walk = 0; walk < std::max(1, options.walks); ++walk) {
    std::optional<OfflineStep> walk_step;
    if (walk > 0) walk_step.emplace(config, *scene);
    executive::ProposalStep& walk_proposal = walk_step ? walk_step->step : proposer.step;
    perception::OccupancyMapBuilder builder(config.map);
    std::vector<DecisionRecord> records;
    for (size_t i = 0; i < poses.size(); ++i) {
      const Observation obs = sim::renderObservation(*scene, poses[i], config.sim);
      records.push_back(decide(config, walk_proposal, controller, builder, obs, static_cast<int>(i)));
    }
    out.walks.push_back(std::move(records));
  }
  if (!options.probe_after.empty() && !poses.empty()) {
    out.probes = equalWorkProbes(options, config, *scene, controller, poses);
  }
  out.route = out.walks.front();
  if (!out.route.empty()) out.first_work = out.route.front().work;
  for (int i = 0; i < options.cold_samples && i < static_cast<int>(poses.size()); ++i) {
    perception::OccupancyMapBuilder fresh(config.map);
    const Observation obs = sim::renderObservation(*scene, poses[static_cast<size_t>(i)], config.sim);
    out.cold_ms.push_back(decide(config, proposer.step, controller, fresh, obs, 0).total_ms);
  }
  return out;
}

}  // namespace aonav::benchmarks

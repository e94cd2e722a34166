// SPDX-License-Identifier: Apache-2.0
// The kernels `aonav bench` measures, for regressions: map update at 1 and 2 threads against OctoMap's
// own insertPointCloud on the same points, the swept check against FCL cylinders sampled at 2, 5 and
// 10 cm on the same segments, one repair under the shipped defaults, one whole decision.
#include <cmath>
#include <random>

#include <benchmark/benchmark.h>
#include <octomap/OcTree.h>

#include "aonav/benchmarks/measurements.hpp"
#include "aonav/control/rotate_then_forward_controller.hpp"
#include "aonav/evaluation/simulated_episode.hpp"
#include "aonav/executive/components.hpp"
#include "aonav/executive/proposal_step.hpp"
#include "aonav/perception/occupancy_map_builder.hpp"
#include "aonav/planning/path_repairer.hpp"
#include "aonav/planning/path_validator.hpp"
#include "aonav/sim/environment.hpp"
#include "aonav/sim/scene.hpp"

namespace {

using namespace aonav;

struct Fixture {
  benchmarks::DemoRoomViews demo;
  octomap::Pointcloud cloud;
  octomap::point3d origin;
  std::shared_ptr<const octomap::OcTree> map;
  std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> segments;  // horizontal, 0.5-3 m

  explicit Fixture(int size) : demo(benchmarks::demoRoomViews(7, size)) {
    for (const auto& view : demo.views) {
      for (int y = 0; y < size; ++y) {
        for (int x = 0; x < size; ++x) {
          const float d = view.depth.at(x, y);
          if (!std::isfinite(d) || d <= 0.0f) continue;
          const Eigen::Vector3d p = view.X_WC * view.camera.unproject(x, y, d);
          cloud.push_back(static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z()));
        }
      }
    }
    const Eigen::Vector3d o = demo.views[0].X_WC.translation();
    origin = octomap::point3d(static_cast<float>(o.x()), static_cast<float>(o.y()), static_cast<float>(o.z()));
    perception::OccupancyMapBuilder builder(perception::OccupancyMapParams{});
    builder.insertViews(demo.views);
    map = builder.snapshot();
    double x0, y0, z0, x1, y1, z1;
    map->getMetricMin(x0, y0, z0);
    map->getMetricMax(x1, y1, z1);
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> ux(x0 + 0.3, x1 - 0.3), uy(y0 + 0.3, y1 - 0.3), th(-kPi, kPi), len(0.5, 3.0);
    for (int i = 0; i < 100; ++i) {
      const Eigen::Vector3d a(ux(rng), uy(rng), 0.0);
      const double t = th(rng);
      segments.emplace_back(a, a + len(rng) * Eigen::Vector3d(std::cos(t), std::sin(t), 0.0));
    }
  }
};

const Fixture& fixture() {
  static const Fixture f(512);
  return f;
}

// A long-running executive keeps one builder: scratch buffers are warm, only tree nodes are new.
void BM_AonavMapUpdateWarm(benchmark::State& state) {
  const Fixture& f = fixture();
  perception::OccupancyMapParams params;
  params.threads = static_cast<int>(state.range(0));
  perception::OccupancyMapBuilder builder(params);
  builder.insertViews(f.demo.views);
  for (auto _ : state) {
    state.PauseTiming();
    builder.clear();
    state.ResumeTiming();
    benchmark::DoNotOptimize(builder.insertViews(f.demo.views));
  }
}
BENCHMARK(BM_AonavMapUpdateWarm)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond);

// The first insertion of a new builder (built outside the timing, as OctoMap's tree below).
void BM_AonavMapUpdateCold(benchmark::State& state) {
  const Fixture& f = fixture();
  perception::OccupancyMapParams params;
  params.threads = static_cast<int>(state.range(0));
  for (auto _ : state) {
    state.PauseTiming();
    auto builder = std::make_unique<perception::OccupancyMapBuilder>(params);
    state.ResumeTiming();
    benchmark::DoNotOptimize(builder->insertViews(f.demo.views));
    state.PauseTiming();
    builder.reset();
    state.ResumeTiming();
  }
}
BENCHMARK(BM_AonavMapUpdateCold)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond);

// The anchor, single-threaded: Arg 1 discretize=true (the same work as ours), 0 discretize=false.
void BM_OctomapInsertPointCloud(benchmark::State& state) {
  const Fixture& f = fixture();
  for (auto _ : state) {
    state.PauseTiming();
    auto tree = std::make_unique<octomap::OcTree>(0.05);
    state.ResumeTiming();
    tree->insertPointCloud(f.cloud, f.origin, 10.0, false, state.range(0) != 0);
    state.PauseTiming();
    tree.reset();
    state.ResumeTiming();
  }
}
BENCHMARK(BM_OctomapInsertPointCloud)->Arg(1)->Arg(0)->Unit(benchmark::kMillisecond);

planning::ValidatorParams collisionsOnly() {
  planning::ValidatorParams vp;
  vp.unknown = planning::UnknownSpace::kFree;
  vp.floor_check = false;
  return vp;
}

// 100 segments per iteration, collisions only on both sides.
void BM_SweptCheck100Segments(benchmark::State& state) {
  const Fixture& f = fixture();
  const planning::OctreePathValidator validator(f.map, collisionsOnly());
  for (auto _ : state) {
    for (const auto& [a, b] : f.segments) benchmark::DoNotOptimize(validator.isSegmentFree(a, b));
  }
}
BENCHMARK(BM_SweptCheck100Segments)->Unit(benchmark::kMillisecond);

// Arg: sample spacing in cm.
void BM_FclSampled100Segments(benchmark::State& state) {
  const Fixture& f = fixture();
  const planning::SampledCylinderChecker sampled(f.map, planning::RobotShape{}, 0.01 * static_cast<double>(state.range(0)));
  for (auto _ : state) {
    for (const auto& [a, b] : f.segments) benchmark::DoNotOptimize(sampled.segmentCollides(a, b));
  }
}
BENCHMARK(BM_FclSampled100Segments)->Arg(2)->Arg(5)->Arg(10)->Unit(benchmark::kMillisecond);

// Repairs of the failing spans from the robot's foot point to standable points 0.5-3 m away, under
// the shipped validator (blind_region at the views' pose) and repair parameters.
void BM_RepairShippedDefaults(benchmark::State& state) {
  const Fixture& f = fixture();
  const executive::AonavConfig config = executive::loadConfig("", {});
  planning::ValidatorParams vp = config.validator;
  vp.viewpoint = planning::Viewpoint{f.demo.agent.p_WB, f.demo.agent.yaw};
  const planning::OctreePathValidator validator(f.map, vp);
  const planning::OmplPathRepairer repairer(validator, config.repair);
  std::vector<std::pair<Path3, planning::PathVerdict>> spans;
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> th(-kPi, kPi), len(0.5, 3.0);
  for (int i = 0; i < 500 && spans.size() < 5; ++i) {
    const double t = th(rng);
    const Eigen::Vector3d a = f.demo.agent.p_WB, b = a + len(rng) * Eigen::Vector3d(std::cos(t), std::sin(t), 0.0);
    if (!validator.isPointFree(b)) continue;
    planning::PathVerdict verdict = validator.validate({a, b});
    if (!verdict.collision_free) spans.emplace_back(Path3{a, b}, std::move(verdict));
  }
  if (spans.empty()) {
    state.SkipWithError("no failing span between standable points");
    return;
  }
  for (auto _ : state) {
    for (const auto& [path, verdict] : spans) benchmark::DoNotOptimize(repairer.repair(path, verdict));
  }
  state.counters["spans"] = static_cast<double>(spans.size());
}
BENCHMARK(BM_RepairShippedDefaults)->Unit(benchmark::kMillisecond);

// One whole decision at 4 x 256^2 on a new map: map update, proposal step (offline proposers),
// controller.
void BM_OneDecision256(benchmark::State& state) {
  const executive::AonavConfig config = executive::loadConfig("", {});
  const auto scene = sim::Scene::load("builtin:1");
  executive::Components parts = evaluation::makeComponents(
      config, [](const std::string&) { return std::optional<std::string>(); }, scene.get(), {});
  executive::ProposalStep step(*parts.segmenter, config.markers, *parts.low, *parts.high, config.validator,
                               config.repair, config.safety);
  const control::RotateThenForwardController controller(config.control);
  std::mt19937 rng(7);
  const Observation obs = sim::renderObservation(*scene, scene->randomAgentPose(rng), config.sim);
  perception::OccupancyMapBuilder builder(config.map);
  for (auto _ : state) {
    state.PauseTiming();
    builder.clear();
    state.ResumeTiming();
    builder.insertViews(perception::depthViewsOf(obs));
    const executive::StepProposal proposal = step.run(obs, builder.shared(), "Walk forward and stop.", {}, 0);
    if (const executive::ProposalCandidate* chosen = proposal.chosen()) {
      benchmark::DoNotOptimize(controller.plan(chosen->path, obs.agent));
    }
  }
}
BENCHMARK(BM_OneDecision256)->Unit(benchmark::kMillisecond);

void BM_RenderFourViews256(benchmark::State& state) {
  const sim::Apartment apt = sim::generateApartment({});
  const sim::EmbreeRenderer renderer(sim::toMesh(apt.scene), 2);
  std::vector<sim::CameraShot> shots;
  AgentPose agent;
  agent.p_WB << apt.rooms.back().area.center(), 0.0;
  for (ViewDirection v : kAllViews) {
    sim::CameraShot s;
    s.camera = CameraModel(CameraIntrinsics::fromHfov(256, 256, kPi / 2));
    s.X_WC = cameraPoseForView(agent, 1.25, v);
    shots.push_back(s);
  }
  for (auto _ : state) benchmark::DoNotOptimize(renderer.render(shots));
}
BENCHMARK(BM_RenderFourViews256)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();

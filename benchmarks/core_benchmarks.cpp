// SPDX-License-Identifier: Apache-2.0
// Map update against OctoMap's own insertPointCloud, run in the same process.
#include <cmath>

#include <benchmark/benchmark.h>
#include <octomap/OcTree.h>

#include "aonav/perception/occupancy_map_builder.hpp"
#include "aonav/planning/path_validator.hpp"
#include "aonav/sim/apartment_generator.hpp"
#include "aonav/sim/box_scene.hpp"
#include "aonav/sim/embree_renderer.hpp"

namespace {

using namespace aonav;

struct Fixture {
  std::vector<perception::DepthView> views;
  octomap::Pointcloud cloud;
  Eigen::Vector3d origin;

  explicit Fixture(int size) {
    const sim::BoxScene scene = sim::generateDemoRoom({});
    AgentPose agent;
    agent.p_WB = Eigen::Vector3d(2.0, 2.0, 0.0);
    const CameraModel camera(CameraIntrinsics::fromHfov(size, size, kPi / 2));
    for (ViewDirection v : kAllViews) {
      perception::DepthView view;
      view.camera = camera;
      view.X_WC = cameraPoseForView(agent, 1.25, v);
      view.depth = scene.renderDepth(camera, view.X_WC);
      for (int y = 0; y < size; ++y) {
        for (int x = 0; x < size; ++x) {
          const float d = view.depth.at(x, y);
          if (!std::isfinite(d)) continue;
          const Eigen::Vector3d p = view.X_WC * camera.unproject(x, y, d);
          cloud.push_back(static_cast<float>(p.x()), static_cast<float>(p.y()),
                          static_cast<float>(p.z()));
        }
      }
      views.push_back(view);
    }
    origin = views[0].X_WC.translation();
  }
};

const Fixture& fixture() {
  static const Fixture f(512);
  return f;
}

void BM_AonavInsertViews(benchmark::State& state) {
  const Fixture& f = fixture();
  perception::OccupancyMapParams params;
  params.threads = static_cast<int>(state.range(0));
  for (auto _ : state) {
    perception::OccupancyMapBuilder builder(params);
    benchmark::DoNotOptimize(builder.insertViews(f.views));
  }
}
BENCHMARK(BM_AonavInsertViews)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond);

// A long-running executive keeps one builder: scratch buffers are warm, only tree nodes are new.
void BM_AonavInsertViewsWarm(benchmark::State& state) {
  const Fixture& f = fixture();
  perception::OccupancyMapParams params;
  params.threads = static_cast<int>(state.range(0));
  perception::OccupancyMapBuilder builder(params);
  builder.insertViews(f.views);
  for (auto _ : state) {
    state.PauseTiming();
    builder.clear();
    state.ResumeTiming();
    benchmark::DoNotOptimize(builder.insertViews(f.views));
  }
}
BENCHMARK(BM_AonavInsertViewsWarm)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond);

void BM_OctomapInsertPointCloud(benchmark::State& state) {
  const Fixture& f = fixture();
  const octomap::point3d o(static_cast<float>(f.origin.x()), static_cast<float>(f.origin.y()),
                           static_cast<float>(f.origin.z()));
  for (auto _ : state) {
    octomap::OcTree tree(0.05);
    tree.insertPointCloud(f.cloud, o, 10.0, false, state.range(0) != 0);
  }
}
BENCHMARK(BM_OctomapInsertPointCloud)->Arg(1)->Unit(benchmark::kMillisecond);

void BM_SweptSegmentCheck(benchmark::State& state) {
  const Fixture& f = fixture();
  perception::OccupancyMapBuilder builder(perception::OccupancyMapParams{});
  builder.insertViews(f.views);
  const planning::OctreePathValidator validator(builder.shared(), planning::ValidatorParams{});
  const Eigen::Vector3d a(1.0, 1.0, 0.0), b(3.0, 2.5, 0.0);
  for (auto _ : state) benchmark::DoNotOptimize(validator.isSegmentFree(a, b));
}
BENCHMARK(BM_SweptSegmentCheck)->Unit(benchmark::kMicrosecond);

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

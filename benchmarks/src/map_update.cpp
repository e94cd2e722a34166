// SPDX-License-Identifier: Apache-2.0
#include <cmath>
#include <unordered_map>

#include <octomap/OcTree.h>

#include "aonav/benchmarks/measurements.hpp"
#include "aonav/benchmarks/statistics.hpp"
#include "aonav/common/depth_returns.hpp"
#include "aonav/sim/box_scene.hpp"

namespace aonav::benchmarks {

namespace {

// Finest-level voxels of a tree: packed key -> occupied.
std::unordered_map<uint64_t, bool> voxels(const octomap::OcTree& tree) {
  std::unordered_map<uint64_t, bool> out;
  const unsigned depth = tree.getTreeDepth();
  for (auto it = tree.begin_leafs(), end = tree.end_leafs(); it != end; ++it) {
    const unsigned span = 1u << (depth - it.getDepth());
    const octomap::OcTreeKey k = it.getKey();
    const unsigned mask = ~(span - 1u);
    const bool occ = tree.isNodeOccupied(*it);
    for (unsigned dx = 0; dx < span; ++dx)
      for (unsigned dy = 0; dy < span; ++dy)
        for (unsigned dz = 0; dz < span; ++dz)
          out[(uint64_t{(k[0] & mask) + dx} << 32) | (uint64_t{(k[1] & mask) + dy} << 16) | ((k[2] & mask) + dz)] =
              occ;
  }
  return out;
}

}  // namespace

DemoRoomViews demoRoomViews(unsigned seed, int size) {
  sim::DemoRoomParams room;
  room.seed = seed;
  const sim::BoxScene scene = sim::generateDemoRoom(room);
  Eigen::AlignedBox3d table;
  for (const auto& b : scene.boxes()) {
    if (b.label == "table") {
      table = b.box;
      break;
    }
  }
  AgentPose agent;
  agent.p_WB = Eigen::Vector3d(table.center().x() - 1.9, table.center().y() - 0.2, 0.0);
  const CameraModel camera(CameraIntrinsics::fromHfov(size, size, kPi / 2));
  DemoRoomViews out;
  out.agent = agent;
  for (ViewDirection v : kAllViews) {
    perception::DepthView view;
    view.camera = camera;
    view.X_WC = cameraPoseForView(agent, 1.25, v);
    view.depth = scene.renderDepth(camera, view.X_WC);
    out.views.push_back(std::move(view));
  }
  return out;
}

MapUpdateFigures measureMapUpdate(const MapUpdateOptions& options) {
  const DemoRoomViews room = demoRoomViews(options.seed, options.view_size);
  const std::vector<perception::DepthView>& views = room.views;
  const Eigen::Vector3d origin = views[0].X_WC.translation();
  octomap::Pointcloud cloud;  // the reference: each return's world point, as OctoMap is handed them
  for (const auto& view : views) {
    forEachReturnPoint(view.depth, view.camera, view.X_WC, [&](const Eigen::Vector3d& p) {
      cloud.push_back(static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z()));
    });
  }
  const octomap::point3d o(static_cast<float>(origin.x()), static_cast<float>(origin.y()),
                           static_cast<float>(origin.z()));
  MapUpdateFigures out;
  out.view_size = options.view_size;
  out.returns = cloud.size();

  // Interleaved runs, so load from other processes falls on both sides alike. OctoMap allocates its
  // key sets inside every call: each of its runs is the same, a new tree (built outside the timing).
  perception::OccupancyMapParams params;
  std::vector<std::unique_ptr<perception::OccupancyMapBuilder>> warm;
  for (int threads : {1, 2}) {
    params.threads = threads;
    warm.push_back(std::make_unique<perception::OccupancyMapBuilder>(params));
    warm.back()->insertViews(views);
  }
  std::vector<std::vector<double>> warm_ms(2), cold_ms(2);
  std::vector<double> disc_ms, plain_ms, bare_ms;
  perception::OccupancyMapParams bare_params;  // the shipped defaults with sub-voxel evidence on
  bare_params.threads = 1;
  bare_params.subvoxel_evidence = true;
  perception::OccupancyMapBuilder bare(bare_params);
  bare.insertViews(views);
  std::unique_ptr<octomap::OcTree> reference;
  for (int r = 0; r < options.repeats; ++r) {
    for (size_t t = 0; t < 2; ++t) {
      warm[t]->clear();
      auto t0 = Clock::now();
      warm[t]->insertViews(views);
      warm_ms[t].push_back(msSince(t0));
      params.threads = static_cast<int>(t) + 1;
      perception::OccupancyMapBuilder fresh(params);
      t0 = Clock::now();
      fresh.insertViews(views);
      cold_ms[t].push_back(msSince(t0));
    }
    bare.clear();
    auto t0 = Clock::now();
    bare.insertViews(views);
    bare_ms.push_back(msSince(t0));
    auto tree = std::make_unique<octomap::OcTree>(params.resolution);
    t0 = Clock::now();
    tree->insertPointCloud(cloud, o, params.max_range, false, true);
    disc_ms.push_back(msSince(t0));
    reference = std::move(tree);
    if (options.octomap_plain && r == 0) {
      octomap::OcTree plain(params.resolution);
      t0 = Clock::now();
      plain.insertPointCloud(cloud, o, params.max_range, false, false);
      plain_ms.push_back(msSince(t0));
    }
  }
  for (size_t t = 0; t < 2; ++t) out.aonav.push_back({static_cast<int>(t) + 1, median(warm_ms[t]), median(cold_ms[t])});
  out.octomap_discretize_ms = median(disc_ms);
  out.octomap_plain_ms = median(plain_ms);
  out.aonav_with_evidence_ms = median(bare_ms);

  const auto va = voxels(*reference);
  const auto vb = voxels(warm[0]->tree());
  for (const auto& [k, occ] : va) (occ ? out.occupied_reference : out.free_reference)++;
  for (const auto& [k, occ] : vb) {
    if (occ) ++out.occupied_ours;
    const auto it = va.find(k);
    if (it != va.end() && it->second == occ) (occ ? out.occupied_both : out.free_both)++;
  }
  out.map = warm[0]->snapshot();
  out.agent = room.agent;
  return out;
}

}  // namespace aonav::benchmarks

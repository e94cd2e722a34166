// SPDX-License-Identifier: Apache-2.0
#include "aonav/sim/box_scene.hpp"

#include <cmath>
#include <limits>
#include <random>
#include <thread>

#include "aonav/common/geometry.hpp"

namespace aonav::sim {

void BoxScene::add(const Eigen::Vector3d& min, const Eigen::Vector3d& max,
                   const std::string& label, std::array<std::uint8_t, 3> rgb) {
  addPart(addObject(label, "", rgb), min, max);
}

int BoxScene::addObject(const std::string& category, const std::string& room,
                        std::array<std::uint8_t, 3> rgb) {
  objects_.push_back({category, room, rgb});
  return static_cast<int>(objects_.size()) - 1;
}

void BoxScene::addPart(int object, const Eigen::Vector3d& min, const Eigen::Vector3d& max) {
  addPart(object, min, max, objects_.at(static_cast<size_t>(object)).rgb);
}

void BoxScene::addPart(int object, const Eigen::Vector3d& min, const Eigen::Vector3d& max,
                       std::array<std::uint8_t, 3> rgb) {
  boxes_.push_back({Eigen::AlignedBox3d(min.cwiseMin(max), min.cwiseMax(max)),
                    objects_.at(static_cast<size_t>(object)).category, rgb, object});
}

double BoxScene::castRay(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction,
                         int* hit) const {
  double best = std::numeric_limits<double>::infinity();
  int best_index = -1;
  for (size_t i = 0; i < boxes_.size(); ++i) {
    const double t = rayBoxDistance(origin, direction, boxes_[i].box);
    if (t < best) {
      best = t;
      best_index = static_cast<int>(i);
    }
  }
  if (hit != nullptr) *hit = best_index;
  return best;
}

DepthImage BoxScene::renderDepth(const CameraModel& camera, const Eigen::Isometry3d& X_WC,
                                 int threads) const {
  const CameraIntrinsics& k = camera.intrinsics();
  DepthImage depth(k.width, k.height, 1, std::numeric_limits<float>::infinity());
  const Eigen::Matrix3d R = X_WC.linear();
  const Eigen::Vector3d origin = X_WC.translation();
  auto work = [&](int t) {
    for (int v = t; v < k.height; v += threads) {
      for (int u = 0; u < k.width; ++u) {
        const Eigen::Vector3d ray_C = camera.unproject(u, v, 1.0);  // z = 1: planar depth = t/|ray|
        const double norm = ray_C.norm();
        const double range = castRay(origin, R * (ray_C / norm));
        if (std::isfinite(range)) depth.at(u, v) = static_cast<float>(range / norm);
      }
    }
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < threads; ++t) pool.emplace_back(work, t);
  work(0);
  for (auto& th : pool) th.join();
  return depth;
}

bool BoxScene::sweptCylinderCollides(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                     double radius, double z_lo, double z_hi) const {
  const double z_min = std::min(a.z(), b.z());
  const double z_max = std::max(a.z(), b.z());
  for (const SceneBox& s : boxes_) {
    if (s.label == "floor") continue;
    if (sweptCylinderHitsBox(a.head<2>(), b.head<2>(), radius, z_min + z_lo, z_max + z_hi, s.box)) {
      return true;
    }
  }
  return false;
}

BoxScene generateDemoRoom(const DemoRoomParams& params) {
  std::mt19937 rng(params.seed);
  auto jitter = [&](double amplitude) {
    return std::uniform_real_distribution<double>(-amplitude, amplitude)(rng);
  };
  const double L = params.length;
  const double W = params.width;
  const double H = params.height;
  const double t = 0.1;  // wall thickness
  BoxScene scene;
  scene.add({-t, -t, -0.1}, {L + t, W + t, 0.0}, "floor", {150, 120, 90});
  scene.add({-t, -t, H}, {L + t, W + t, H + t}, "ceiling", {245, 245, 245});
  scene.add({-t, -t, 0.0}, {0.0, W + t, H}, "wall", {230, 230, 225});
  scene.add({L, -t, 0.0}, {L + t, W + t, H}, "wall", {230, 230, 225});
  scene.add({0.0, -t, 0.0}, {L, 0.0, H}, "wall", {225, 225, 230});
  scene.add({0.0, W, 0.0}, {L, W + t, H}, "wall", {225, 225, 230});

  // Dining table near the middle: thin legs under an overhanging top.
  const Eigen::Vector2d table(L * 0.5 + jitter(0.3), W * 0.5 + jitter(0.3));
  const double tx = 0.7;
  const double ty = 0.45;
  scene.add({table.x() - tx, table.y() - ty, 0.72}, {table.x() + tx, table.y() + ty, 0.76}, "table",
            {140, 90, 40});
  const double inset = 0.12;
  const double leg = 0.05;
  for (int sx = -1; sx <= 1; sx += 2) {
    for (int sy = -1; sy <= 1; sy += 2) {
      const double lx = table.x() + sx * (tx - inset);
      const double ly = table.y() + sy * (ty - inset);
      scene.add({lx - leg / 2, ly - leg / 2, 0.0}, {lx + leg / 2, ly + leg / 2, 0.72}, "table",
                {120, 75, 30});
    }
  }
  // Two chairs: seat, four thin legs and a back.
  auto chair = [&](const Eigen::Vector2d& c, int facing) {
    const double s = 0.22;
    scene.add({c.x() - s, c.y() - s, 0.42}, {c.x() + s, c.y() + s, 0.46}, "chair", {60, 120, 200});
    for (int sx = -1; sx <= 1; sx += 2) {
      for (int sy = -1; sy <= 1; sy += 2) {
        const double lx = c.x() + sx * (s - 0.03);
        const double ly = c.y() + sy * (s - 0.03);
        scene.add({lx - 0.015, ly - 0.015, 0.0}, {lx + 0.015, ly + 0.015, 0.42}, "chair",
                  {50, 100, 180});
      }
    }
    const double by = c.y() + facing * s;
    scene.add({c.x() - s, by - 0.02, 0.46}, {c.x() + s, by + 0.02, 0.9}, "chair", {60, 120, 200});
  };
  chair({table.x() - 0.3, table.y() - ty - 0.35}, -1);
  chair({table.x() + 0.35, table.y() + ty + 0.35}, 1);
  // Sofa against the far wall, shelf on a side wall, a plant in a corner.
  const double sofa_x = 1.2 + jitter(0.3);
  scene.add({sofa_x, W - 0.9, 0.0}, {sofa_x + 2.0, W - 0.05, 0.45}, "sofa", {170, 40, 50});
  scene.add({sofa_x, W - 0.25, 0.45}, {sofa_x + 2.0, W - 0.05, 0.85}, "sofa", {160, 35, 45});
  const double shelf_y = 1.0 + jitter(0.3);
  scene.add({L - 0.35, shelf_y, 0.0}, {L - 0.02, shelf_y + 1.2, 1.9}, "shelf", {100, 70, 50});
  scene.add({0.25, 0.25, 0.0}, {0.55, 0.55, 0.35}, "plant", {110, 80, 60});
  scene.add({0.2, 0.2, 0.35}, {0.6, 0.6, 1.1}, "plant", {40, 150, 60});
  return scene;
}

}  // namespace aonav::sim

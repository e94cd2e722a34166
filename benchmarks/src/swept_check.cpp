// SPDX-License-Identifier: Apache-2.0
#include <cmath>
#include <random>
#include <utility>

#include <octomap/OcTree.h>

#include "aonav/benchmarks/measurements.hpp"
#include "aonav/benchmarks/statistics.hpp"
#include "aonav/executive/config.hpp"
#include "aonav/planning/path_validator.hpp"

namespace aonav::benchmarks {

SweptCheckFigures measureSweptCheck(std::shared_ptr<const octomap::OcTree> map, int segments,
                                    const std::vector<double>& spacings, unsigned seed, const AgentPose& viewpoint) {
  // Collisions only on both sides: FCL's samples read unknown space as free and check no floor.
  planning::ValidatorParams vp;
  vp.unknown = planning::UnknownSpace::kFree;
  vp.floor_check = false;
  const planning::OctreePathValidator validator(map, vp);
  std::mt19937 rng(seed);
  double x0, y0, z0, x1, y1, z1;
  map->getMetricMin(x0, y0, z0);
  map->getMetricMax(x1, y1, z1);
  std::uniform_real_distribution<double> ux(x0 + 0.3, x1 - 0.3), uy(y0 + 0.3, y1 - 0.3);
  std::uniform_real_distribution<double> angle(-kPi, kPi), length(0.5, 3.0);
  std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> cases;
  for (int i = 0; i < segments; ++i) {
    const Eigen::Vector3d a(ux(rng), uy(rng), 0.0);
    const double th = angle(rng);
    cases.emplace_back(a, a + length(rng) * Eigen::Vector3d(std::cos(th), std::sin(th), 0));
  }
  SweptCheckFigures out;
  out.segments = segments;
  std::vector<bool> exact(cases.size());
  auto t0 = Clock::now();
  for (size_t i = 0; i < cases.size(); ++i) exact[i] = !validator.isSegmentFree(cases[i].first, cases[i].second);
  out.exact_ms = msSince(t0);
  for (const bool hit : exact) out.exact_hits += hit;
  for (const double spacing : spacings) {
    const planning::SampledCylinderChecker sampled(map, vp.robot, spacing);
    SampledCheckFigures s;
    s.spacing = spacing;
    std::vector<bool> hit(cases.size());
    t0 = Clock::now();
    for (size_t i = 0; i < cases.size(); ++i) hit[i] = sampled.segmentCollides(cases[i].first, cases[i].second);
    s.ms = msSince(t0);
    for (size_t i = 0; i < cases.size(); ++i) {
      s.hits += hit[i];
      s.missed += exact[i] && !hit[i];
      s.exact_missed += hit[i] && !exact[i];
    }
    out.sampled.push_back(s);
  }
  // The shipped validator on the same segments: the unknown-space policy and the floor check cost
  // this on top of the collisions-only sweep (FCL has neither, so it is not part of the ratio).
  planning::ValidatorParams shipped = executive::loadConfig("", {}).validator;
  shipped.viewpoint = planning::Viewpoint{viewpoint.p_WB, viewpoint.yaw};
  const planning::OctreePathValidator shipped_validator(map, shipped);
  out.shipped_policy = planning::toString(planning::effectiveUnknown(shipped));
  std::vector<bool> shipped_free(cases.size());
  t0 = Clock::now();
  for (size_t i = 0; i < cases.size(); ++i) shipped_free[i] = shipped_validator.isSegmentFree(cases[i].first, cases[i].second);
  out.shipped_policy_ms = msSince(t0);
  for (const bool free : shipped_free) out.shipped_policy_not_free += !free;
  planning::ValidatorParams unknown_only = shipped;
  unknown_only.floor_check = false;
  const planning::OctreePathValidator unknown_validator(map, unknown_only);
  t0 = Clock::now();
  for (const auto& [a, b] : cases) out.unknown_policy_not_free += !unknown_validator.isSegmentFree(a, b);
  out.unknown_policy_ms = msSince(t0);
  return out;
}

}  // namespace aonav::benchmarks

// SPDX-License-Identifier: Apache-2.0
#include <cmath>
#include <random>
#include <utility>

#include <octomap/OcTree.h>

#include "aonav/benchmarks/measurements.hpp"
#include "aonav/benchmarks/statistics.hpp"
#include "aonav/common/demand.hpp"
#include "aonav/executive/config.hpp"
#include "aonav/planning/path_validator.hpp"

namespace aonav::benchmarks {

SweptCheckFigures measureSweptCheck(std::shared_ptr<const octomap::OcTree> map, int segments,
                                    const std::vector<double>& spacings, unsigned seed, const AgentPose& viewpoint,
                                    int repeats) {
  AONAV_DEMAND(repeats >= 1, "the swept check is measured at least once");
  // Collisions only on both sides: FCL's samples read unknown space as free and check no floor.
  planning::ValidatorParams vp;
  vp.unknown = planning::UnknownSpace::kFree;
  vp.floor_check = false;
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
  out.repeats = repeats;
  // Each repetition times both sides in turn, the exact sweep on a new validator (its voxel states
  // filled as the checks need them, as on a decision's new map); the medians are reported, so a
  // hiccup of the host during one pass does not decide the ratio. Every pass must give the verdicts
  // of the first.
  auto timed_pass = [&](int r, const char* what, std::vector<double>& ms, std::vector<bool>& verdicts, auto&& judge) {
    std::vector<bool> pass(cases.size());
    const auto t0 = Clock::now();
    for (size_t i = 0; i < cases.size(); ++i) pass[i] = judge(cases[i].first, cases[i].second);
    ms.push_back(msSince(t0));
    AONAV_DEMAND(r == 0 || pass == verdicts, what);
    verdicts = std::move(pass);
  };
  using Point = Eigen::Vector3d;
  std::vector<bool> exact;
  std::vector<double> exact_ms;
  std::vector<std::vector<double>> sampled_ms(spacings.size());
  std::vector<std::vector<bool>> sampled_hit(spacings.size());
  for (int r = 0; r < repeats; ++r) {
    const planning::OctreePathValidator validator(map, vp);
    timed_pass(r, "the exact sweep gives the same verdicts on every pass", exact_ms, exact,
               [&](const Point& a, const Point& b) { return !validator.isSegmentFree(a, b); });
    for (size_t k = 0; k < spacings.size(); ++k) {
      const planning::SampledCylinderChecker sampled(map, vp.robot, spacings[k]);
      timed_pass(r, "FCL's samples give the same verdicts on every pass", sampled_ms[k], sampled_hit[k],
                 [&](const Point& a, const Point& b) { return sampled.segmentCollides(a, b); });
    }
  }
  out.exact_ms = median(exact_ms);
  for (const bool hit : exact) out.exact_hits += hit;
  for (size_t k = 0; k < spacings.size(); ++k) {
    SampledCheckFigures s;
    s.spacing = spacings[k];
    s.ms = median(sampled_ms[k]);
    for (size_t i = 0; i < cases.size(); ++i) {
      s.hits += sampled_hit[k][i];
      s.missed += exact[i] && !sampled_hit[k][i];
      s.exact_missed += sampled_hit[k][i] && !exact[i];
    }
    out.sampled.push_back(s);
  }
  // The shipped validator on the same segments: the unknown-space policy and the floor check cost
  // this on top of the collisions-only sweep (FCL has neither, so it is not part of the ratio).
  planning::ValidatorParams shipped = executive::loadConfig("", {}).validator;
  shipped.viewpoint = planning::Viewpoint{viewpoint.p_WB, viewpoint.yaw};
  out.shipped_policy = planning::toString(planning::effectiveUnknown(shipped));
  planning::ValidatorParams unknown_only = shipped;
  unknown_only.floor_check = false;
  // The same way: `repeats` passes of each in turn, each on a new validator, medians.
  std::vector<double> shipped_ms, unknown_ms;
  std::vector<bool> shipped_free, unknown_free;
  for (int r = 0; r < repeats; ++r) {
    const planning::OctreePathValidator shipped_validator(map, shipped);
    timed_pass(r, "the shipped validator gives the same verdicts on every pass", shipped_ms, shipped_free,
               [&](const Point& a, const Point& b) { return shipped_validator.isSegmentFree(a, b); });
    const planning::OctreePathValidator unknown_validator(map, unknown_only);
    timed_pass(r, "the unknown-space policy gives the same verdicts on every pass", unknown_ms, unknown_free,
               [&](const Point& a, const Point& b) { return unknown_validator.isSegmentFree(a, b); });
  }
  for (const bool free : shipped_free) out.shipped_policy_not_free += !free;
  for (const bool free : unknown_free) out.unknown_policy_not_free += !free;
  out.shipped_policy_ms = median(shipped_ms);
  out.unknown_policy_ms = median(unknown_ms);
  return out;
}

}  // namespace aonav::benchmarks

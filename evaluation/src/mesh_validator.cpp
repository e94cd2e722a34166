// SPDX-License-Identifier: Apache-2.0
#include "aonav/evaluation/mesh_validator.hpp"

#include <chrono>
#include <cmath>
#include <limits>

#include "aonav/common/errors.hpp"
#include "aonav/evaluation/regression.hpp"

namespace aonav::evaluation {

using planning::PathVerdict;
using planning::SegmentStatus;
using planning::SegmentVerdict;

MeshPathValidator::MeshPathValidator(std::shared_ptr<const sim::Scene> scene, const planning::ValidatorParams& params)
    : scene_(std::move(scene)), params_(params) {
  if (scene_ == nullptr) throw InvalidArgument("mesh validator: no scene (the oracle arm needs the scene's mesh)");
  params_.validate();
}

bool MeshPathValidator::collides(const Eigen::Vector3d& a, const Eigen::Vector3d& b) const {
  // The bare robot, grown by the padding asked for (0 when judging; the repairer's detour clearance).
  sim::OracleRobot robot = evaluation::groundTruthRobot(params_.robot);
  robot.radius += params_.robot.padding;
  robot.top += params_.robot.padding;
  robot.floor_band = params_.floor_band;
  return scene_->oracle().sweepCollides(a, b, robot);
}

bool MeshPathValidator::unsupported(const Eigen::Vector3d& a, const Eigen::Vector3d& b) const {
  return scene_->oracle().firstUnsupported(a, b, params_.robot.radius, params_.floor_band).has_value();
}

template <typename Blocked>
double MeshPathValidator::lastFree(const Eigen::Vector3d& a, const Eigen::Vector3d& b, Blocked&& blocked) const {
  const double length = (b - a).norm();
  if (length <= 0.0 || blocked(a, a)) return 0.0;
  double lo = 0.0, hi = 1.0;  // a -> a + lo d is free, a -> a + hi d is not
  while ((hi - lo) * length > params_.first_hit_tolerance) {
    const double mid = 0.5 * (lo + hi);
    if (blocked(a, a + mid * (b - a))) {
      hi = mid;
    } else {
      lo = mid;
    }
  }
  return lo;
}

SegmentVerdict MeshPathValidator::checkSegment(const Eigen::Vector3d& a, const Eigen::Vector3d& b) const {
  SegmentVerdict v;  // blocked until proven free
  const bool hit = collides(a, b);
  const auto gap = scene_->oracle().firstUnsupported(a, b, params_.robot.radius, params_.floor_band);
  if (!hit && !gap) {
    v.status = SegmentStatus::kFree;
    return v;
  }
  const double length = (b - a).norm();
  constexpr double kNever = std::numeric_limits<double>::infinity();
  const double t_hit = hit ? lastFree(a, b, [this](const auto& p, const auto& q) { return collides(p, q); }) : kNever;
  const double t_gap = gap ? (length > 0 ? (*gap - a).norm() / length : 0.0) : kNever;
  v.status = t_gap <= t_hit ? SegmentStatus::kUnsupported : SegmentStatus::kCollision;
  const double t = std::min(t_hit, t_gap);
  v.first_hit = a + t * (b - a);
  return v;
}

bool MeshPathValidator::isSegmentFree(const Eigen::Vector3d& a, const Eigen::Vector3d& b) const {
  return !collides(a, b) && !unsupported(a, b);
}

double MeshPathValidator::freeFraction(const Eigen::Vector3d& a, const Eigen::Vector3d& b) const {
  if (isSegmentFree(a, b)) return 1.0;
  return lastFree(a, b, [this](const auto& p, const auto& q) { return !isSegmentFree(p, q); });
}

bool MeshPathValidator::isPointFree(const Eigen::Vector3d& p) const { return isSegmentFree(p, p); }

std::optional<double> MeshPathValidator::floorHeight(const Eigen::Vector3d& p) const {
  return scene_->oracle().floorHeight(p, params_.floor_band);
}

PathVerdict MeshPathValidator::validate(const Path3& path) const {
  if (path.empty()) throw InvalidArgument("path: no points");
  const auto start = std::chrono::steady_clock::now();
  PathVerdict verdict;
  const size_t segments = path.size() == 1 ? 1 : path.size() - 1;
  bool all_free = true;
  for (size_t i = 0; i < segments; ++i) {
    SegmentVerdict s = checkSegment(path[i], path.size() == 1 ? path[0] : path[i + 1]);
    s.index = i;
    all_free = all_free && s.status == SegmentStatus::kFree;
    verdict.segments.push_back(s);
  }
  verdict.collision_free = all_free;
  verdict.check_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return verdict;
}

std::unique_ptr<planning::PathValidator> MeshPathValidator::withParams(const planning::ValidatorParams& params) const {
  return std::make_unique<MeshPathValidator>(scene_, params);
}

executive::ValidatorFactory meshValidatorFactory(std::shared_ptr<const sim::Scene> scene) {
  if (scene == nullptr) throw InvalidArgument("mesh validator: no scene (the oracle arm needs the scene's mesh)");
  return [scene](std::shared_ptr<const octomap::OcTree> /*map*/, const planning::ValidatorParams& params) {
    return std::unique_ptr<planning::PathValidator>(std::make_unique<MeshPathValidator>(scene, params));
  };
}

}  // namespace aonav::evaluation

// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace aonav {

/// Distance (m) between the 2D segment [a, b] and the axis-aligned rectangle [lo, hi]
/// (0 when they touch or overlap).
double segmentRectangleDistance(const Eigen::Vector2d& a, const Eigen::Vector2d& b,
                                const Eigen::Vector2d& lo, const Eigen::Vector2d& hi);

/// Exact test of a vertical cylinder (radius r, vertical extent [z_lo, z_hi] in W) swept along the
/// horizontal segment a -> b against an axis-aligned box. Brute-force geometry for oracles.
bool sweptCylinderHitsBox(const Eigen::Vector2d& a, const Eigen::Vector2d& b, double radius,
                          double z_lo, double z_hi, const Eigen::AlignedBox3d& box);

/// Distance along the ray origin + t * direction (unit) to the box, or +inf when it misses
/// (slab method). A ray starting inside the box returns 0.
double rayBoxDistance(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction,
                      const Eigen::AlignedBox3d& box);

/// A finite rigid transform: finite entries and an orthonormal rotation (R^T R = I within 1e-6).
bool isFiniteRigidTransform(const Eigen::Isometry3d& X);

}  // namespace aonav

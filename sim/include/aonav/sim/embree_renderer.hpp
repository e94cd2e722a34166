// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include <Eigen/Geometry>

#include "aonav/common/camera_model.hpp"
#include "aonav/common/image.hpp"
#include "aonav/sim/triangle_mesh.hpp"

namespace aonav::sim {

/// One rendered camera image set.
struct RenderedView {
  /// 8-bit RGB. A textured triangle (TriangleMesh::triangle_material) shows its texture sampled
  /// bilinearly at the hit, times the material's factor, unlit (as Habitat renders scans); any other
  /// triangle its interpolated vertex colours under a headlight, 0.35 + 0.65 |cos| of the angle
  /// between the ray and the face normal.
  RgbImage rgb;
  DepthImage depth;                 ///< planar z-depth (m); +inf where no surface is hit
  Image<std::uint16_t> semantic;    ///< object ids (TriangleMesh::objects[id - 1]); 0 = none
};

/// A camera to render: intrinsics and camera-to-world pose X_WC (OpenCV axes).
struct CameraShot {
  CameraModel camera{CameraIntrinsics{}};
  Eigen::Isometry3d X_WC = Eigen::Isometry3d::Identity();
};

/// Embree ray caster over a triangle mesh: RGB, depth and semantic ids.
///
/// Rays are cast in packets of 8 neighbouring pixels on a persistent thread pool. Not
/// thread-safe: one render at a time per renderer.
class EmbreeRenderer {
 public:
  /// Builds the acceleration structure. @throws InvalidArgument for an invalid mesh.
  explicit EmbreeRenderer(const TriangleMesh& mesh, int threads = 2);
  ~EmbreeRenderer();
  EmbreeRenderer(const EmbreeRenderer&) = delete;
  EmbreeRenderer& operator=(const EmbreeRenderer&) = delete;

  /// Renders several cameras in one parallel pass (e.g. the four views of an observation).
  std::vector<RenderedView> render(const std::vector<CameraShot>& shots) const;
  RenderedView render(const CameraShot& shot) const;

  /// Distance along a unit ray to the first surface (+inf for none); `object` gets its id.
  double castRay(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction,
                 std::uint16_t* object = nullptr) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace aonav::sim

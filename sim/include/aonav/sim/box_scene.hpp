// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "aonav/common/camera_model.hpp"
#include "aonav/common/frames.hpp"
#include "aonav/common/image.hpp"

namespace aonav::sim {

/// One axis-aligned solid of a box scene.
struct SceneBox {
  Eigen::AlignedBox3d box;        ///< extent in W (m)
  std::string label;              ///< category, e.g. "table", "wall"
  std::array<std::uint8_t, 3> rgb{200, 200, 200};
  int object = -1;                ///< index of the object it belongs to (a table = top + legs)
};

/// A labelled object made of one or more boxes.
struct BoxObject {
  std::string category;
  std::string room;
  std::array<std::uint8_t, 3> rgb{200, 200, 200};
};

/// A world made of axis-aligned boxes with exact (analytic) ray casting and collision tests.
/// It is the ground truth for tests and the core demo; mesh scenes come with the simulator.
class BoxScene {
 public:
  /// Adds a one-box object.
  void add(const Eigen::Vector3d& min, const Eigen::Vector3d& max, const std::string& label,
           std::array<std::uint8_t, 3> rgb = {200, 200, 200});
  /// Starts an object and returns its index for addPart().
  int addObject(const std::string& category, const std::string& room,
                std::array<std::uint8_t, 3> rgb);
  /// Adds a box to object `object` (with the object's colour unless `rgb` is given).
  void addPart(int object, const Eigen::Vector3d& min, const Eigen::Vector3d& max);
  void addPart(int object, const Eigen::Vector3d& min, const Eigen::Vector3d& max,
               std::array<std::uint8_t, 3> rgb);
  const std::vector<SceneBox>& boxes() const { return boxes_; }
  const std::vector<BoxObject>& objects() const { return objects_; }

  /// Distance to the nearest surface along a unit ray, +inf when nothing is hit;
  /// `hit` receives the box index (or -1).
  double castRay(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction,
                 int* hit = nullptr) const;

  /// Planar z-depth (m) seen by a camera at X_WC (OpenCV axes); +inf where no surface is hit.
  /// Rows are rendered on `threads` threads.
  DepthImage renderDepth(const CameraModel& camera, const Eigen::Isometry3d& X_WC,
                         int threads = 2) const;

  /// True when the vertical robot cylinder (radius, vertical extent [z_lo, z_hi] above the foot
  /// point's z) swept from a to b intersects any box other than those labelled "floor".
  bool sweptCylinderCollides(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double radius,
                             double z_lo, double z_hi) const;

 private:
  std::vector<SceneBox> boxes_;
  std::vector<BoxObject> objects_;
};

/// Parameters of the generated demo room.
struct DemoRoomParams {
  unsigned seed = 7;       ///< layout seed
  double length = 7.0;     ///< interior size along x (m)
  double width = 5.0;      ///< interior size along y (m)
  double height = 2.6;     ///< wall height (m)
};

/// A furnished room: floor slab (top at z = 0), four walls, a ceiling, a table with thin legs and an
/// overhanging top, chairs, a sofa, a shelf and a plant, placed from the seed. The room spans
/// x in [0, length], y in [0, width].
BoxScene generateDemoRoom(const DemoRoomParams& params);

}  // namespace aonav::sim

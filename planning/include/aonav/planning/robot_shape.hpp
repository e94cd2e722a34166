// SPDX-License-Identifier: Apache-2.0
#pragma once

namespace aonav::planning {

/// The robot as a vertical cylinder standing on its foot point.
///
/// The checked volume is the cylinder of radius `radius + padding` from `ground_clearance` above
/// the foot point up to `height + padding`: floor voxels (and obstacles lower than the clearance,
/// which the robot steps over) never count as collisions.
struct RobotShape {
  double radius = 0.1;            ///< body radius (m), in [0.01, 5]; VLN-CE agent 0.1
  double height = 1.5;            ///< body height above the foot point (m), in (0, 5]; VLN-CE 1.5
  double ground_clearance = 0.1;  ///< bottom of the checked volume above the foot point (m), in [0, height)
  double padding = 0.0;           ///< safety margin added to radius and height (m), in [0, 1]

  double checkedRadius() const { return radius + padding; }
  double checkedBottom() const { return ground_clearance; }
  double checkedTop() const { return height + padding; }

  /// @throws InvalidArgument naming the bad field ("robot.<field>").
  void validate() const;
};

}  // namespace aonav::planning

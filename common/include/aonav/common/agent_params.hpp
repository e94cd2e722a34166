// SPDX-License-Identifier: Apache-2.0
#pragma once

#include "aonav/common/frames.hpp"

namespace aonav {

/// The agent's cameras and action space (config section `sim`; VLN-CE / AO-Planner defaults):
/// what the runtime and the environment it drives agree on, the simulator (sim::SimParams is this
/// type) or a robot. allow_sliding and render_semantic matter to the simulator alone.
struct AgentParams {
  int view_size = 256;                  ///< square views (px), in [16, 2048]; AO-Planner uses 512
  double hfov = kPi / 2;                ///< (rad), in (0, pi)
  double camera_height = 1.25;          ///< above the foot point (m), in (0, 3]
  double forward_step = 0.25;           ///< (m), in (0, 2]
  double turn_angle = 15.0 * kPi / 180; ///< (rad), in (0, pi/2]
  bool allow_sliding = true;            ///< Habitat's default
  int max_steps = 500;                  ///< VLN-CE's low-level action limit, in [1, 100000]
  bool render_semantic = true;
  /// Floor cameras: four more depth cameras at the level views' headings and height, tilted
  /// floor_camera_pitch toward the floor, for the map alone (Observation::map_views; the proposer
  /// never sees them). At 45 deg with the level views' 90 deg field of view their bottom rows meet
  /// straight down, so only the column straight under them is left unseen (the level views alone never see
  /// the floor within camera_height / tan(vfov / 2) of their foot: their blind region). On by
  /// default (config sim.floor_cameras); AO-Planner itself has only the level views.
  bool floor_cameras = true;
  double floor_camera_pitch = kPi / 4;  ///< (rad) below the horizontal, in (0, pi/2]
  int floor_camera_size = 128;          ///< square (px), in [16, 2048]; depth only, same hfov

  /// @throws InvalidArgument naming the bad field ("sim.<field>").
  void validate() const;
};

}  // namespace aonav

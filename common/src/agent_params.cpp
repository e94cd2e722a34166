// SPDX-License-Identifier: Apache-2.0
#include "aonav/common/agent_params.hpp"

#include "aonav/common/errors.hpp"

namespace aonav {

void AgentParams::validate() const {
  requireParam(view_size >= 16 && view_size <= 2048, "sim.view_size", view_size, "must be in [16, 2048] px");
  requireParam(hfov > 0 && hfov < kPi, "sim.hfov", hfov, "must be in (0, pi) rad");
  requireParam(camera_height > 0 && camera_height <= 3, "sim.camera_height", camera_height, "must be in (0, 3] m");
  requireParam(forward_step > 0 && forward_step <= 2, "sim.forward_step", forward_step, "must be in (0, 2] m");
  requireParam(turn_angle > 0 && turn_angle <= kPi / 2, "sim.turn_angle", turn_angle, "must be in (0, pi/2] rad");
  requireParam(floor_camera_pitch > 0 && floor_camera_pitch <= kPi / 2, "sim.floor_camera_pitch_deg",
               floor_camera_pitch * 180 / kPi, "must be in (0, 90] deg");
  requireParam(floor_camera_size >= 16 && floor_camera_size <= 2048, "sim.floor_camera_size", floor_camera_size,
               "must be in [16, 2048] px");
  requireParam(max_steps >= 1 && max_steps <= 100000, "sim.max_steps", max_steps, "must be in [1, 100000]");
}

}  // namespace aonav

// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <string>

namespace aonav {

/// VLN-CE's discrete action space, with Habitat's ids.
enum class Action { kStop = 0, kForward = 1, kTurnLeft = 2, kTurnRight = 3 };

/// "STOP", "MOVE_FORWARD", "TURN_LEFT", "TURN_RIGHT".
inline const char* toString(Action action) {
  switch (action) {
    case Action::kStop: return "STOP";
    case Action::kForward: return "MOVE_FORWARD";
    case Action::kTurnLeft: return "TURN_LEFT";
    case Action::kTurnRight: return "TURN_RIGHT";
  }
  return "INVALID";
}

}  // namespace aonav

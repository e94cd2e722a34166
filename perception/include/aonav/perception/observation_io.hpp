// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <string>

#include "aonav/common/observation.hpp"

namespace aonav::perception {

/// Writes an observation folder: `{front,left,back,right}.rgb.png` (8-bit RGB),
/// `.depth.png` (uint16 millimetres, 0 where nothing was measured), `.semantic.png` (uint16 ids,
/// when present) and `observation.json` (format "aonav-observation-1": intrinsics, camera poses
/// X_WC as row-major 4x4 in W z up, the agent pose, the step). Map-only views (the floor cameras,
/// Observation::map_views) go to `floor_{view}.depth.png` and the list "map_views" beside "views".
/// Creates the folder.
/// @throws InvalidArgument naming the file that cannot be written.
void writeObservation(const Observation& observation, const std::string& directory);

/// Reads a folder written by writeObservation (or by hand in that layout). Depth 0 becomes +inf
/// (no return), as the writer stores +inf as 0. @throws InvalidArgument naming the file and field.
Observation readObservation(const std::string& directory);

}  // namespace aonav::perception

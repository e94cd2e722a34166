// SPDX-License-Identifier: Apache-2.0
#include "aonav/common/markers.hpp"

namespace aonav {

const Marker* ViewMarkers::find(int id) const {
  for (const Marker& m : markers) {
    if (m.id == id) return &m;
  }
  return nullptr;
}

}  // namespace aonav

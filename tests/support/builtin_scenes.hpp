// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <memory>
#include <string>

#include "aonav/sim/scene.hpp"

namespace aonav::testing {

/// The built-in apartment `k` (1..4), as `builtin:k` loads it.
inline std::shared_ptr<const sim::Scene> builtinScene(unsigned k) {
  return sim::Scene::load("builtin:" + std::to_string(k));
}

}  // namespace aonav::testing

// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <memory>
#include <optional>

#include <pybind11/pybind11.h>

#include "aonav/common/observation.hpp"
#include "aonav/sim/environment.hpp"

namespace aonav::python {

namespace py = pybind11;

/// The habitat-like dict of an observation; its arrays view `obs` (kept alive) unless depth is
/// normalised.
py::dict observationToDict(const std::shared_ptr<const Observation>& obs, bool normalize_depth, double min_depth,
                           double max_depth);

/// A SimEnvironment with its last observation and the episode it runs. Only its public methods
/// (reset, step, pose, trajectory) are used, so the Environment seam may move.
struct Environment {
  std::unique_ptr<sim::SimEnvironment> env;
  std::shared_ptr<sim::Scene> scene;
  std::optional<sim::Episode> episode;
  std::shared_ptr<Observation> observation;
  bool done = false;
  bool collided = false;
  bool normalize_depth = false;
  double min_depth = 0.0;
  double max_depth = 10.0;
  py::dict dict() const;
};

}  // namespace aonav::python

// SPDX-License-Identifier: Apache-2.0
// An observation as Habitat's dict, shared by the binding files that hand observations out.
#pragma once

#include <memory>

#include <pybind11/pybind11.h>

#include "aonav/common/observation.hpp"

namespace aonav::python {

namespace py = pybind11;

/// The habitat-like dict of an observation; its arrays view `obs` (kept alive) unless depth is
/// normalised.
py::dict observationToDict(const std::shared_ptr<const Observation>& obs, bool normalize_depth, double min_depth,
                           double max_depth);

}  // namespace aonav::python

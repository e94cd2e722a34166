// SPDX-License-Identifier: Apache-2.0
// The Python-side owner of a path validator and the verdicts as dicts, shared by the binding files.
#pragma once

#include <memory>

#include <pybind11/pybind11.h>

#include "aonav/planning/execution_guard.hpp"
#include "aonav/planning/path_validator.hpp"

namespace aonav::python {

namespace py = pybind11;

struct PathValidator {
  std::shared_ptr<const planning::PathValidator> validator;
};

py::dict segmentToDict(const planning::SegmentVerdict& s);
/// The keys of the CLI's JSON answer (aonav check).
py::dict verdictToDict(const planning::PathVerdict& v);
py::dict guardToDict(const planning::GuardResult& r);

}  // namespace aonav::python

// SPDX-License-Identifier: Apache-2.0
// The Python-side owner of a path repairer and a repair as a dict, shared by the binding files.
#pragma once

#include <memory>

#include <pybind11/pybind11.h>

#include "aonav/planning/path_repairer.hpp"
#include "aonav/planning/path_validator.hpp"

namespace aonav::python {

namespace py = pybind11;

struct PathRepairer {
  std::shared_ptr<const planning::PathValidator> validator;  ///< kept alive for the repairer
  std::shared_ptr<planning::OmplPathRepairer> repairer;
};

/// The keys of the CLI's JSON answer (aonav repair).
py::dict repairToDict(const planning::RepairResult& r);

}  // namespace aonav::python

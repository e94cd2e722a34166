// SPDX-License-Identifier: Apache-2.0
// The aonav Python module: the safety layer, the map and the simulator (issue 15).
#include <pybind11/pybind11.h>

#include "aonav/common/errors.hpp"
#include "bindings.hpp"

#ifndef AONAV_VERSION_STRING
#define AONAV_VERSION_STRING "0.0.0"
#endif

PYBIND11_MODULE(_aonav, m) {
  m.doc() = "aonav: a safety layer for LLM navigation (OctoMap + FCL checks, OMPL repair, VLN-CE actions).";
  m.attr("__version__") = AONAV_VERSION_STRING;
  // Bad input keeps the C++ message ("field = value: why"); pybind11 maps other std exceptions.
  pybind11::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const aonav::InvalidArgument& e) {
      PyErr_SetString(PyExc_ValueError, e.what());
    }
  });
  aonav::python::bindFrames(m);
  aonav::python::bindCamera(m);
  aonav::python::bindMap(m);
  aonav::python::bindValidation(m);
  aonav::python::bindPathValidator(m);
  aonav::python::bindRepair(m);
  aonav::python::bindControl(m);
  aonav::python::bindObservation(m);
  aonav::python::bindScene(m);
  aonav::python::bindEpisodes(m);
  aonav::python::bindMetrics(m);
  aonav::python::bindEnvironment(m);
  aonav::python::bindConfig(m);
  aonav::python::bindProposals(m);
  aonav::python::bindProposalStep(m);
  aonav::python::bindRunEpisode(m);
}

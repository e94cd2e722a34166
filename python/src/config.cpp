// SPDX-License-Identifier: Apache-2.0
// Config: the effective configuration (config/default.yaml, a file and key=value overrides).
#include <string>
#include <vector>

#include <pybind11/stl.h>

#include "aonav/executive/config.hpp"
#include "bindings.hpp"
#include "config.hpp"

namespace aonav::python {

using namespace pybind11::literals;  // NOLINT(google-build-using-namespace)

namespace {

Config loadedConfig(const std::string& file, const std::vector<std::string>& sets) {
  Config c;
  c.file = file;
  c.sets = sets;
  c.config = executive::loadConfig(file, sets);
  return c;
}

}  // namespace

void bindConfig(py::module_& m) {
  py::class_<Config>(m, "Config",
                     "The effective configuration (config/default.yaml merged with a file and key=value overrides).")
      .def(py::init(&loadedConfig),
           "file"_a = "", "sets"_a = std::vector<std::string>{},
           "Loads the built-in default, merges `file` (if given) and applies `sets` (\"key.path=value\", YAML values). "
           "ValueError names the file, key and value.")
      .def_static("load", &loadedConfig,
          "file"_a = "", "sets"_a = std::vector<std::string>{}, "Same as the constructor.")
      .def(
          "set",
          [](Config& self, const std::string& assignment) {
            auto sets = self.sets;
            sets.push_back(assignment);
            self.config = executive::loadConfig(self.file, sets);
            self.sets = sets;
          },
          "assignment"_a, "Applies one \"key.path=value\" override (as --set) and validates the whole configuration.")
      .def_property_readonly("yaml", [](const Config& c) { return c.config.effective_yaml; },
                             "the merged configuration as YAML (aonav config --print)")
      .def("__str__", [](const Config& c) { return c.config.effective_yaml; })
      .def_property_readonly("file", [](const Config& c) { return c.file; })
      .def_property_readonly("sets", [](const Config& c) { return c.sets; })
      .def_property_readonly("map", [](const Config& c) { return c.config.map; }, "OccupancyMapParams (a copy)")
      .def_property_readonly("validator", [](const Config& c) { return c.config.validator; }, "ValidatorParams (a copy)")
      .def_property_readonly("repair", [](const Config& c) { return c.config.repair; }, "RepairParams (a copy)")
      .def_property_readonly("control", [](const Config& c) { return c.config.control; }, "ControllerParams (a copy)")
      .def_property_readonly("sim", [](const Config& c) { return c.config.sim; }, "SimParams (a copy)")
      .def_property_readonly("safety", [](const Config& c) { return executive::toString(c.config.safety); })
      .def_property_readonly("guard_padding", [](const Config& c) { return c.config.guard_padding; },
                             "executive.guard_padding: extra radius of the execution guard's check (m)")
      .def_property_readonly("scene", [](const Config& c) { return c.config.scene; })
      .def_property_readonly("low_provider", [](const Config& c) { return c.config.low.provider; })
      .def_property_readonly("high_provider", [](const Config& c) { return c.config.high.provider; });
}

}  // namespace aonav::python

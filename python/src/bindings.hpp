// SPDX-License-Identifier: Apache-2.0
// Helpers shared by the translation units of the aonav Python module.
#pragma once

#include <string>

#include <pybind11/pybind11.h>

#include "convert.hpp"

namespace aonav::python {

/// Sets each keyword argument as an attribute of `self` (a bound parameter struct); an unknown
/// name is a TypeError naming it, as Python's own keyword arguments are.
void applyKeywords(py::object self, const py::kwargs& keywords, const std::string& type);

/// The fields of a parameter object as "Name(a=1, b=2)", for __repr__ and docstrings.
std::string reprFields(const py::object& self, const std::string& type);

/// Binds `cls` with a keyword constructor: every field starts at the C++ default, keywords override
/// it, then `validate()` runs (an InvalidArgument becomes ValueError with the C++ message).
template <typename T, typename Class>
void addKeywordConstructor(Class& cls, const std::string& type) {
  cls.def(py::init([type](const py::kwargs& keywords) {
            py::object self = py::cast(T{});
            applyKeywords(self, keywords, type);
            T value = self.cast<T>();
            value.validate();
            return value;
          }),
          "Every field starts at the C++ default; keyword arguments override them and the result is "
          "validated (ValueError naming the field).");
  cls.def("__repr__", [type](const py::object& self) { return reprFields(self, type); });
  cls.def("validate", &T::validate, "Raises ValueError naming the bad field.");
}

void bindCore(py::module_& m);
void bindSim(py::module_& m);
void bindExecutive(py::module_& m);

}  // namespace aonav::python

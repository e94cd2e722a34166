// SPDX-License-Identifier: Apache-2.0
// Helpers shared by the binding files: keyword arguments, reprs, actions and view names.
#include <cstdlib>
#include <optional>
#include <string>

#include "aonav/common/action.hpp"
#include "aonav/common/camera_model.hpp"
#include "bindings.hpp"

namespace aonav::python {

void applyKeywords(py::object self, const py::kwargs& keywords, const std::string& type) {
  const py::object cls = py::reinterpret_borrow<py::object>(py::type::handle_of(self));
  for (const auto& item : keywords) {
    const std::string key = py::str(item.first);
    if (key.empty() || key[0] == '_' || !py::hasattr(cls, key.c_str()) ||
        !py::isinstance(cls.attr(key.c_str()), py::module_::import("builtins").attr("property"))) {
      throw py::type_error(type + "() got an unexpected keyword argument '" + key + "'");
    }
    py::setattr(self, key.c_str(), item.second);
  }
}

std::string reprFields(const py::object& self, const std::string& type) {
  const py::object cls = py::reinterpret_borrow<py::object>(py::type::handle_of(self));
  const py::object property = py::module_::import("builtins").attr("property");
  std::string out = type + "(";
  bool first = true;
  for (const auto& name_handle : py::module_::import("builtins").attr("dir")(cls)) {
    const std::string name = py::str(name_handle);
    if (name[0] == '_' || !py::isinstance(cls.attr(name.c_str()), property)) continue;
    out += (first ? "" : ", ") + name + "=" + std::string(py::repr(self.attr(name.c_str())));
    first = false;
  }
  return out + ")";
}

ViewDirection viewFromName(const std::string& name) {
  for (ViewDirection v : kAllViews) {
    if (name == viewName(v)) return v;
  }
  throw py::value_error("view = \"" + name + "\": expected one of front, left, back, right");
}

Action actionFromPython(const py::handle& action) {
  // Python ints, and NumPy's integer scalars (an element of ControlPlan.action_ids), are ids.
  const bool integer = py::isinstance<py::int_>(action) ||
                       (!py::isinstance<py::str>(action) && !py::isinstance<py::float_>(action) &&
                        py::hasattr(action, "__index__"));
  if (integer) {
    const int id = py::int_(py::reinterpret_borrow<py::object>(action)).cast<int>();
    if (id < 0 || id > 3) throw py::value_error("action = " + std::to_string(id) + ": expected 0..3 (Habitat's ids)");
    return static_cast<Action>(id);
  }
  const std::string name = py::str(action);
  for (int id = 0; id < 4; ++id) {
    if (name == toString(static_cast<Action>(id))) return static_cast<Action>(id);
  }
  throw py::value_error("action = \"" + name + "\": expected STOP, MOVE_FORWARD, TURN_LEFT, TURN_RIGHT or 0..3");
}

std::optional<std::string> environmentVariable(const std::string& name) {
  const char* value = std::getenv(name.c_str());
  if (value == nullptr) return std::nullopt;
  return std::string(value);
}

}  // namespace aonav::python

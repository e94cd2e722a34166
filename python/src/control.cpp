// SPDX-License-Identifier: Apache-2.0
// The rotate-then-forward controller: ControllerParams, ControlPlan, Controller and apply_action.
#include <cstdint>
#include <string>

#include <pybind11/stl.h>

#include "aonav/common/action.hpp"
#include "aonav/control/rotate_then_forward_controller.hpp"
#include "bindings.hpp"

namespace aonav::python {

using namespace pybind11::literals;  // NOLINT(google-build-using-namespace)

void bindControl(py::module_& m) {
  py::class_<control::ControllerParams> cparams(m, "ControllerParams", "Rotate-then-forward controller (config control.*).");
  cparams.def_readwrite("forward_step", &control::ControllerParams::forward_step, "FORWARD length (m)")
      .def_readwrite("turn_angle", &control::ControllerParams::turn_angle, "TURN angle (rad)")
      .def_property(
          "mode", [](const control::ControllerParams& p) { return control::toString(p.mode); },
          [](control::ControllerParams& p, const std::string& v) { p.mode = control::parseControllerMode(v); },
          "reached_pose | etpnav")
      .def_readwrite("goal_tolerance", &control::ControllerParams::goal_tolerance)
      .def_readwrite("max_forward_run", &control::ControllerParams::max_forward_run)
      .def_readwrite("max_actions", &control::ControllerParams::max_actions)
      .def_readwrite("stop_at_end", &control::ControllerParams::stop_at_end);
  addKeywordConstructor<control::ControllerParams>(cparams, "ControllerParams");

  py::class_<control::ControlPlan>(m, "ControlPlan", "VLN-CE actions and the ideal poses after each.")
      .def_property_readonly("actions", [](const control::ControlPlan& p) {
        py::list names;
        for (Action a : p.actions) names.append(toString(a));
        return names;
      }, "action names (STOP, MOVE_FORWARD, TURN_LEFT, TURN_RIGHT)")
      .def_property_readonly("action_ids", [](const control::ControlPlan& p) {
        py::array_t<std::int64_t> ids(static_cast<py::ssize_t>(p.actions.size()));
        for (size_t i = 0; i < p.actions.size(); ++i) ids.mutable_at(i) = static_cast<int>(p.actions[i]);
        return ids;
      }, "Habitat action ids (0 STOP, 1 MOVE_FORWARD, 2 TURN_LEFT, 3 TURN_RIGHT)")
      .def_readonly("poses", &control::ControlPlan::poses)
      .def_readonly("truncated", &control::ControlPlan::truncated)
      .def_readonly("end_distance", &control::ControlPlan::end_distance);

  py::class_<control::RotateThenForwardController>(
      m, "Controller", "Converts a path into VLN-CE actions (RotateThenForwardController); keywords are ControllerParams fields.")
      .def(py::init([](const py::object& params, const py::kwargs& keywords) {
             return control::RotateThenForwardController(
                 paramsWith<control::ControllerParams>(params, keywords, "ControllerParams"));
           }),
           "params"_a = py::none())
      .def(
          "plan",
          [](const control::RotateThenForwardController& c, const py::object& path, const py::object& start) {
            const Path3 p = pathFromNumpy(path, "path");
            const AgentPose s = agentPoseFromPython(start, "start");
            py::gil_scoped_release release;
            return c.plan(p, s);
          },
          "path"_a, "start"_a, "Actions from `start` (AgentPose or (x, y, z, yaw)) along an N x 3 path.")
      .def_property_readonly("params", &control::RotateThenForwardController::params);
  m.def("apply_action",
        [](const py::object& pose, const py::object& action, const control::ControllerParams& params) {
          return control::applyAction(agentPoseFromPython(pose, "pose"), actionFromPython(action), params);
        },
        "pose"_a, "action"_a, "params"_a = control::ControllerParams{},
        "The pose after one action on an ideal kinematic model.");
}

}  // namespace aonav::python

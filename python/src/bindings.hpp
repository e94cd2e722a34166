// SPDX-License-Identifier: Apache-2.0
// Helpers shared by the translation units of the aonav Python module.
#pragma once

#include <optional>
#include <string>

#include <pybind11/pybind11.h>

#include "aonav/common/action.hpp"
#include "aonav/common/camera_model.hpp"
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

/// A parameter struct T from `params` (None: the C++ default) with keyword overrides, validated.
template <typename T>
T paramsWith(const py::object& params, const py::kwargs& keywords, const std::string& type) {
  py::object p = params.is_none() ? py::cast(T{}) : py::cast(params.cast<T>());
  applyKeywords(p, keywords, type);
  T value = p.cast<T>();
  value.validate();
  return value;
}

/// An action from a Habitat id (0..3) or a name ("MOVE_FORWARD"). @throws ValueError.
Action actionFromPython(const py::handle& action);
/// "front" | "left" | "back" | "right". @throws ValueError.
ViewDirection viewFromName(const std::string& name);
/// The process environment's variable `name` (the providers' API keys), or nullopt.
std::optional<std::string> environmentVariable(const std::string& name);

// One function per bound class family, called in this order by module.cpp (a signature names a
// class by its Python name only when that class is already bound).
void bindFrames(py::module_& m);         // camera.cpp: AgentPose, y_up_to_z_up, wrap_to_pi, path_length
void bindCamera(py::module_& m);         // camera.cpp: CameraIntrinsics, CameraModel, camera poses
void bindMap(py::module_& m);            // map.cpp: OccupancyMapParams, OccupancyMap, InsertStats
void bindValidation(py::module_& m);     // validation.cpp: RobotShape, ValidatorParams, verdicts
void bindPathValidator(py::module_& m);  // validation.cpp: PathValidator
void bindRepair(py::module_& m);         // repair.cpp: RepairParams, RepairResult, PathRepairer
void bindControl(py::module_& m);        // control.cpp: ControllerParams, ControlPlan, Controller
void bindObservation(py::module_& m);    // observation.cpp: ObservationView, Observation
void bindScene(py::module_& m);          // scene.cpp: SimParams, Scene
void bindEpisodes(py::module_& m);       // episodes.cpp: EpisodeGoal, Episode, episode files, rotations
void bindMetrics(py::module_& m);        // metrics.cpp: Trajectory, compute_metrics, average_metrics, dtw
void bindEnvironment(py::module_& m);    // environment.cpp: Environment
void bindConfig(py::module_& m);         // config.cpp: Config
void bindProposals(py::module_& m);      // proposal.cpp: ProposalCandidate, StepProposal
void bindProposalStep(py::module_& m);   // proposal.cpp: ProposalStep
void bindRunEpisode(py::module_& m);     // executive.cpp: validator_params_for, run_episode

}  // namespace aonav::python

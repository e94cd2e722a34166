// SPDX-License-Identifier: Apache-2.0
// The in-process VLN-CE environment (SimEnvironment) with habitat-like observation dicts.
#include <memory>
#include <optional>
#include <string>

#include <pybind11/stl.h>

#include "aonav/common/observation.hpp"
#include "aonav/sim/environment.hpp"
#include "aonav/sim/metrics.hpp"
#include "bindings.hpp"
#include "observation.hpp"

namespace aonav::python {

using namespace pybind11::literals;  // NOLINT(google-build-using-namespace)

namespace {

// A SimEnvironment with its last observation and the episode it runs. Only its public methods
// (reset, step, pose, trajectory) are used, so the Environment seam may move.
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

  py::dict dict() const {
    py::dict d = observationToDict(observation, normalize_depth, min_depth, max_depth);
    if (episode) d["instruction"] = py::dict("text"_a = episode->instruction, "tokens"_a = episode->instruction_tokens);
    return d;
  }
};

}  // namespace

void bindEnvironment(py::module_& m) {
  py::class_<Environment>(
      m, "Environment",
      "The in-process VLN-CE environment (SimEnvironment): reset/step return habitat-like observation dicts "
      "(rgb, depth H x W x 1 float32, semantic; suffixes '' front, _90 left, _180 back, _270 right; instruction). "
      "Depth is in metres unless normalize_depth (Habitat's NORMALIZE_DEPTH with min_depth, max_depth). "
      "Keyword arguments are SimParams fields. Not thread-safe.")
      .def(py::init([](const std::shared_ptr<sim::Scene>& scene, bool normalize_depth, double min_depth,
                       double max_depth, const py::object& params, const py::kwargs& keywords) {
             if (!scene) throw py::value_error("scene: None");
             if (!(max_depth > min_depth) || !(min_depth >= 0)) {
               throw py::value_error("max_depth must exceed min_depth >= 0");
             }
             py::object p = params.is_none() ? py::cast(sim::SimParams{}) : py::cast(params.cast<sim::SimParams>());
             applyKeywords(p, keywords, "SimParams");
             Environment e;
             e.env = std::make_unique<sim::SimEnvironment>(scene, p.cast<sim::SimParams>());
             e.scene = scene;
             e.normalize_depth = normalize_depth;
             e.min_depth = min_depth;
             e.max_depth = max_depth;
             return e;
           }),
           "scene"_a, "normalize_depth"_a = false, "min_depth"_a = 0.0, "max_depth"_a = 10.0, "params"_a = py::none())
      .def(
          "reset",
          [](Environment& self, const sim::Episode& episode) {
            Observation obs;
            {
              py::gil_scoped_release release;
              obs = self.env->reset(episode);
            }
            self.episode = episode;
            self.observation = std::make_shared<Observation>(std::move(obs));
            self.done = false;
            self.collided = false;
            return self.dict();
          },
          "episode"_a, "Places the agent at the episode's start; returns the observation dict.")
      .def(
          "step",
          [](Environment& self, const py::object& action) {
            if (!self.observation) throw py::value_error("step: call reset(episode) first");
            const Action a = actionFromPython(action);
            sim::StepResult r;
            {
              py::gil_scoped_release release;
              r = self.env->step(a);
            }
            self.observation = std::make_shared<Observation>(std::move(r.observation));
            self.done = r.done;
            self.collided = r.collided;
            return self.dict();
          },
          "action"_a, "One action (Habitat id 0..3 or name); returns the observation dict.")
      .def_property_readonly("observation", [](const Environment& self) { return self.observation; },
                             "the last observation as an aonav.Observation (for ProposalStep and OccupancyMap)")
      .def_property_readonly("episode_over", [](const Environment& self) { return self.done; })
      .def_property_readonly("collided", [](const Environment& self) { return self.collided; },
                             "the last forward move was shortened by the navmesh (Habitat's rule)")
      .def_property_readonly("pose", [](const Environment& self) { return self.env->pose(); })
      .def("agent_state", [](const Environment& self) {
        const AgentPose p = self.env->pose();
        return py::dict("position"_a = vector3ToNumpy(zUpToYUp(p.p_WB)),
                        "rotation"_a = vector4ToNumpy(sim::yawToHabitatRotation(p.yaw)));
      }, "Habitat's agent state: position (y up) and rotation [x, y, z, w].")
      .def_property_readonly("trajectory", [](const Environment& self) { return self.env->trajectory(); })
      .def_property_readonly("scene", [](const Environment& self) { return self.scene; })
      .def_property_readonly("params", [](const Environment& self) { return self.env->params(); })
      .def("get_metrics", [](const Environment& self) {
        if (!self.episode) throw py::value_error("get_metrics: no episode (call reset first)");
        const auto scene = self.scene;
        sim::GeodesicFn geodesic = [scene](const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
          return scene->navmesh().geodesicDistance(a, b);
        };
        const double success = self.episode->goals.empty() ? 3.0 : self.episode->goals.front().radius;
        return metricsToDict(sim::computeMetrics(*self.episode, self.env->trajectory(), self.episode->reference_path,
                                                 geodesic, success));
      }, "VLN-CE's metrics of the episode so far (geodesic on the navmesh).");
}

}  // namespace aonav::python

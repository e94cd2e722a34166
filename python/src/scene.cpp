// SPDX-License-Identifier: Apache-2.0
// The simulator's scenes: SimParams and Scene (mesh, renderer, navmesh, collision oracle).
#include <memory>
#include <random>
#include <string>

#include <pybind11/stl.h>

#include "aonav/common/observation.hpp"
#include "aonav/sim/environment.hpp"
#include "aonav/sim/scene.hpp"
#include "bindings.hpp"

namespace aonav::python {

using namespace pybind11::literals;  // NOLINT(google-build-using-namespace)

namespace {

// The CLI's bound on Scene.load's threads (map.threads).
constexpr int kMaxThreads = 64;

}  // namespace

void bindScene(py::module_& m) {
  py::class_<sim::SimParams> sparams(m, "SimParams", "The simulated agent and its cameras (config sim.*).");
  sparams.def_readwrite("view_size", &sim::SimParams::view_size)
      .def_readwrite("hfov", &sim::SimParams::hfov, "(rad)")
      .def_readwrite("camera_height", &sim::SimParams::camera_height, "(m)")
      .def_readwrite("forward_step", &sim::SimParams::forward_step, "(m)")
      .def_readwrite("turn_angle", &sim::SimParams::turn_angle, "(rad)")
      .def_readwrite("allow_sliding", &sim::SimParams::allow_sliding)
      .def_readwrite("max_steps", &sim::SimParams::max_steps)
      .def_readwrite("render_semantic", &sim::SimParams::render_semantic)
      .def_readwrite("floor_cameras", &sim::SimParams::floor_cameras,
                     "four depth-only cameras tilted toward the floor, for the map alone (Observation.map_views)")
      .def_readwrite("floor_camera_pitch", &sim::SimParams::floor_camera_pitch, "(rad) below the horizontal")
      .def_readwrite("floor_camera_size", &sim::SimParams::floor_camera_size, "(px) square");
  addKeywordConstructor<sim::SimParams>(sparams, "SimParams");

  py::class_<sim::Scene, std::shared_ptr<sim::Scene>>(m, "Scene",
                                                      "A loaded scene: mesh, renderer, navmesh and collision oracle.")
      .def_static(
          "load",
          [](const std::string& source, const std::string& up, double scale, int threads) {
            // The CLI's bound on threads (map.threads): 100000 threads took over a minute to start.
            if (threads < 1 || threads > kMaxThreads) {
              throw py::value_error("threads = " + std::to_string(threads) + ": must be in [1, " +
                                    std::to_string(kMaxThreads) + "] (as map.threads)");
            }
            sim::MeshLoadParams load;
            load.up = sim::parseUpAxis(up);
            load.scale = scale;
            load.validate();
            py::gil_scoped_release release;
            return std::const_pointer_cast<sim::Scene>(sim::Scene::load(source, load, {}, threads));
          },
          "source"_a = "builtin:1", "up"_a = "z", "scale"_a = 1.0, "threads"_a = 2,
          "A mesh file (up: y for Habitat / MP3D GLB, z otherwise) or builtin:K (the generated apartment K).")
      .def_property_readonly("id", &sim::Scene::id)
      .def(
          "geodesic_distance",
          [](const sim::Scene& s, const py::object& a, const py::object& b) {
            return s.navmesh().geodesicDistance(vector3FromPython(a, "a"), vector3FromPython(b, "b"));
          },
          "a"_a, "b"_a, "Distance along the navmesh (m), inf when unreachable.")
      .def(
          "shortest_path",
          [](const sim::Scene& s, const py::object& a, const py::object& b) -> py::object {
            const auto p = s.navmesh().shortestPath(vector3FromPython(a, "a"), vector3FromPython(b, "b"));
            if (!p) return py::none();
            return pathToNumpy(*p);
          },
          "a"_a, "b"_a, "Navmesh shortest path corners (N x 3), or None.")
      .def(
          "is_navigable", [](const sim::Scene& s, const py::object& p) { return s.navmesh().isNavigable(vector3FromPython(p, "p")); },
          "p"_a)
      .def(
          "on_surface", [](const sim::Scene& s, const py::object& p) { return vector3ToNumpy(s.onSurface(vector3FromPython(p, "p"))); },
          "p"_a, "p moved onto the mesh surface below it.")
      .def(
          "random_agent_pose",
          [](const sim::Scene& s, unsigned seed) {
            std::mt19937 rng(seed);
            return s.randomAgentPose(rng);
          },
          "seed"_a = 1, "A random navigable foot point with a random yaw (seeded).")
      .def(
          "room_at", [](const sim::Scene& s, const py::object& p) { return s.roomAt(vector3FromPython(p, "p")); },
          "p"_a)
      .def(
          "render",
          [](const sim::Scene& s, const py::object& agent, const sim::SimParams& params) {
            const AgentPose a = agentPoseFromPython(agent, "agent");
            Observation obs;
            {
              py::gil_scoped_release release;
              obs = sim::renderObservation(s, a, params);
            }
            return std::make_shared<Observation>(std::move(obs));
          },
          "agent"_a, "params"_a = sim::SimParams{},
          "The four views seen from an agent pose (and, with params.floor_cameras, the floor cameras as map_views).");
}

}  // namespace aonav::python

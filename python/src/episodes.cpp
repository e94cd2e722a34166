// SPDX-License-Identifier: Apache-2.0
// Episodes: EpisodeGoal, Episode, R2R-CE / RxR-CE file I/O, generation and Habitat's rotations.
#include <cstdint>
#include <string>
#include <vector>

#include <pybind11/stl.h>

#include "aonav/sim/environment.hpp"
#include "aonav/sim/episode.hpp"
#include "aonav/sim/episode_generator.hpp"
#include "aonav/sim/scene.hpp"
#include "bindings.hpp"

namespace aonav::python {

using namespace pybind11::literals;  // NOLINT(google-build-using-namespace)

void bindEpisodes(py::module_& m) {
  py::class_<sim::EpisodeGoal>(m, "EpisodeGoal")
      .def(py::init([](const py::object& position, double radius) {
             sim::EpisodeGoal g;
             g.position = vector3FromPython(position, "position");
             g.radius = radius;
             return g;
           }),
           "position"_a, "radius"_a = 3.0)
      .def_property(
          "position", [](const sim::EpisodeGoal& g) { return vector3ToNumpy(g.position); },
          [](sim::EpisodeGoal& g, const py::object& p) { g.position = vector3FromPython(p, "position"); }, "(m, W)")
      .def_readwrite("radius", &sim::EpisodeGoal::radius, "success radius (m)");

  py::class_<sim::Episode>(m, "Episode", "An R2R-CE episode in W (z up): converted from Habitat's y-up frame on reading.")
      .def(py::init<>())
      .def_readwrite("episode_id", &sim::Episode::episode_id)
      .def_readwrite("trajectory_id", &sim::Episode::trajectory_id)
      .def_readwrite("scene_id", &sim::Episode::scene_id)
      .def_readwrite("start", &sim::Episode::start)
      .def_readwrite("goals", &sim::Episode::goals)
      .def_property(
          "reference_path", [](const sim::Episode& e) { return pathToNumpy(e.reference_path); },
          [](sim::Episode& e, const py::object& p) { e.reference_path = pathFromNumpy(p, "reference_path"); })
      .def_readwrite("instruction", &sim::Episode::instruction)
      .def_readwrite("instruction_tokens", &sim::Episode::instruction_tokens)
      .def_readwrite("language", &sim::Episode::language)
      .def_readwrite("geodesic_distance", &sim::Episode::geodesic_distance)
      .def("__repr__", [](const sim::Episode& e) {
        return "Episode(episode_id=" + e.episode_id + ", scene_id=" + e.scene_id + ")";
      });

  m.def(
      "read_episodes",
      [](const std::string& filename, std::uint64_t max_bytes) {
        py::gil_scoped_release release;
        return sim::readEpisodes(filename, max_bytes).episodes;
      },
      "filename"_a, "max_bytes"_a = sim::kDefaultMaxEpisodeFileBytes,
      "Reads an R2R-CE / RxR-CE episode file (.json or .json.gz) into a list of Episode (W, z up).");
  m.def(
      "write_episodes",
      [](const std::vector<sim::Episode>& episodes, const std::string& filename) {
        sim::EpisodeSet set;
        set.episodes = episodes;
        py::gil_scoped_release release;
        sim::writeEpisodes(set, filename);
      },
      "episodes"_a, "filename"_a, "Writes episodes as R2R-CE (Habitat's y-up frame); gzip when the name ends in .gz.");
  m.def(
      "generate_episodes",
      [](const sim::Scene& scene, const py::kwargs& keywords) {
        const auto params = paramsWith<sim::EpisodeGenParams>(py::none(), keywords, "EpisodeGenParams");
        py::gil_scoped_release release;
        return sim::generateEpisodes(scene, params);
      },
      "scene"_a, "Samples episodes on a scene (keywords: count, seed, min_geodesic, max_geodesic, waypoint_spacing, "
                 "goal_radius, max_attempts).");
  py::class_<sim::EpisodeGenParams>(m, "EpisodeGenParams")
      .def_readwrite("count", &sim::EpisodeGenParams::count)
      .def_readwrite("seed", &sim::EpisodeGenParams::seed)
      .def_readwrite("min_geodesic", &sim::EpisodeGenParams::min_geodesic)
      .def_readwrite("max_geodesic", &sim::EpisodeGenParams::max_geodesic)
      .def_readwrite("waypoint_spacing", &sim::EpisodeGenParams::waypoint_spacing)
      .def_readwrite("goal_radius", &sim::EpisodeGenParams::goal_radius)
      .def_readwrite("max_attempts", &sim::EpisodeGenParams::max_attempts);
  m.def("habitat_rotation_to_yaw", [](const py::object& q) {
    const py::array a = py::array_t<double, py::array::forcecast>::ensure(q);
    if (!a || a.ndim() != 1 || a.shape(0) != 4) throw py::value_error("rotation: expected four numbers [x, y, z, w]");
    const auto d = py::array_t<double, py::array::forcecast>::ensure(a);
    return sim::habitatRotationToYaw(Eigen::Vector4d(d.at(0), d.at(1), d.at(2), d.at(3)));
  }, "rotation"_a, "Habitat quaternion [x, y, z, w] (y up) to yaw about +z in W (C++ habitatRotationToYaw).");
  m.def("yaw_to_habitat_rotation", [](double yaw) { return vector4ToNumpy(sim::yawToHabitatRotation(yaw)); },
        "yaw"_a, "Yaw about +z in W to Habitat's quaternion [x, y, z, w].");
}

}  // namespace aonav::python

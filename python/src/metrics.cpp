// SPDX-License-Identifier: Apache-2.0
// VLN-CE's metrics: Trajectory, compute_metrics, average_metrics and dtw.
#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include <pybind11/stl.h>

#include "aonav/sim/episode.hpp"
#include "aonav/sim/metrics.hpp"
#include "aonav/sim/scene.hpp"
#include "bindings.hpp"

namespace aonav::python {

using namespace pybind11::literals;  // NOLINT(google-build-using-namespace)

namespace {

// The bound on DTW's table (|a| x |b| cells, O(|a| |b|) time): 10^9 cells, a few seconds (the CLI's
// trajectories end at --max-steps: a 500-step trajectory against a 100-point reference is 5 x 10^4;
// 10^6 points each would be hours).
constexpr double kMaxDtwCells = 1e9;

void requireDtwSize(size_t n, size_t m, const std::string& a, const std::string& b) {
  if (static_cast<double>(n) * static_cast<double>(m) > kMaxDtwCells) {
    throw py::value_error("dtw: " + a + " has " + std::to_string(n) + " points and " + b + " " + std::to_string(m) +
                          ": more than 10^9 pairs (the bound on DTW's table)");
  }
}

// A trajectory's positions may have been set element-wise: checked again where they are used.
void requireFinitePoints(const Path3& points, const std::string& name) {
  for (size_t i = 0; i < points.size(); ++i) {
    if (!points[i].allFinite()) throw py::value_error(name + "[" + std::to_string(i) + "]: not a finite point");
  }
}

sim::Trajectory trajectoryFrom(const py::handle& object) {
  if (py::isinstance<sim::Trajectory>(object)) return object.cast<sim::Trajectory>();
  throw py::value_error("trajectory: expected an aonav.Trajectory");
}

}  // namespace

void bindMetrics(py::module_& m) {
  py::class_<sim::Trajectory>(m, "Trajectory", "What the agent did in one episode.")
      .def(py::init<>())
      .def_property(
          "positions", [](const sim::Trajectory& t) { return pathToNumpy(t.positions); },
          [](sim::Trajectory& t, const py::object& p) { t.positions = pathFromNumpy(p, "positions"); }, "(N x 3, W)")
      .def_readwrite("called_stop", &sim::Trajectory::called_stop)
      .def_readwrite("collisions", &sim::Trajectory::collisions)
      .def_readwrite("steps", &sim::Trajectory::steps);

  m.def(
      "compute_metrics",
      [](const sim::Episode& episode, const py::object& trajectory, const py::object& reference,
         const std::shared_ptr<sim::Scene>& scene, double success_distance) {
        const sim::Trajectory t = trajectoryFrom(trajectory);
        const Path3 ref = reference.is_none() ? episode.reference_path : pathFromNumpy(reference, "reference");
        if (t.positions.empty()) throw py::value_error("trajectory.positions: empty");
        if (ref.empty()) throw py::value_error("reference: empty (the episode has no reference_path)");
        requireFinitePoints(t.positions, "trajectory.positions");
        requireFinitePoints(ref, "reference");
        for (const sim::EpisodeGoal& g : episode.goals) {
          if (!g.position.allFinite() || !std::isfinite(g.radius)) {
            throw py::value_error("episode " + episode.episode_id + ": a goal's position or radius is not finite");
          }
        }
        if (!(success_distance > 0) || !std::isfinite(success_distance)) {
          throw py::value_error("success_distance = " + std::to_string(success_distance) + ": must be finite and > 0");
        }
        requireDtwSize(t.positions.size(), ref.size(), "trajectory.positions", "reference");
        sim::GeodesicFn geodesic = sim::euclideanDistance;
        if (scene) {
          geodesic = [scene](const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
            return scene->navmesh().geodesicDistance(a, b);
          };
        }
        sim::EpisodeMetrics metrics;
        {
          py::gil_scoped_release release;
          metrics = sim::computeMetrics(episode, t, ref, geodesic, success_distance);
        }
        return metricsToDict(metrics);
      },
      "episode"_a, "trajectory"_a, "reference"_a = py::none(), "scene"_a = py::none(), "success_distance"_a = 3.0,
      "VLN-CE's metrics of one episode (NE, SR, OSR, SPL, nDTW, SDTW...): geodesic on the scene's navmesh, or "
      "straight-line distance without a scene. reference defaults to the episode's reference_path.");
  m.def(
      "average_metrics",
      [](const std::vector<py::dict>& all) {
        std::vector<sim::EpisodeMetrics> v;
        for (const auto& d : all) {
          sim::EpisodeMetrics e;
          e.navigation_error = d["navigation_error"].cast<double>();
          e.success = d["success"].cast<double>();
          e.success_without_stop = d["success_without_stop"].cast<double>();
          e.oracle_success = d["oracle_success"].cast<double>();
          e.spl = d["spl"].cast<double>();
          e.ndtw = d["ndtw"].cast<double>();
          e.sdtw = d["sdtw"].cast<double>();
          e.path_length = d["path_length"].cast<double>();
          e.collisions = d["collisions"].cast<double>();
          e.collision_rate = d["collision_rate"].cast<double>();
          e.steps = d["steps"].cast<double>();
          v.push_back(e);
        }
        return metricsToDict(sim::averageMetrics(v));
      },
      "metrics"_a, "Means over episodes of compute_metrics dicts.");
  m.def("dtw", [](const py::object& a, const py::object& b) {
    const Path3 pa = pathFromNumpy(a, "a"), pb = pathFromNumpy(b, "b");
    requireDtwSize(pa.size(), pb.size(), "a", "b");
    return sim::dtw(pa, pb);  // holds the GIL (a short metric; test_gil's control)
  }, "a"_a, "b"_a, "Dynamic time warping cost (3D Euclidean); len(a) * len(b) at most 10^9 (ValueError).");
}

}  // namespace aonav::python

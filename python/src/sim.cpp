// SPDX-License-Identifier: Apache-2.0
// Observations, the simulator (Scene, Environment), episodes and metrics.
#include <cmath>
#include <functional>
#include <limits>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include <pybind11/stl.h>

#include "aonav/common/errors.hpp"
#include "aonav/common/observation.hpp"
#include "aonav/sim/environment.hpp"
#include "aonav/sim/episode.hpp"
#include "aonav/sim/episode_generator.hpp"
#include "aonav/sim/metrics.hpp"
#include "aonav/sim/scene.hpp"
#include "bindings.hpp"
#include "sim.hpp"

namespace aonav::python {

using namespace pybind11::literals;  // NOLINT(google-build-using-namespace)

namespace {

// Habitat's sensor suffixes of the four views: "depth" (front), "depth_90" (left, +90 deg about
// y), "depth_180" (back), "depth_270" (right), as ETPNav / AO-Planner name their 30-degree views.
const char* habitatSuffix(ViewDirection v) {
  switch (v) {
    case ViewDirection::kFront: return "";
    case ViewDirection::kLeft: return "_90";
    case ViewDirection::kBack: return "_180";
    case ViewDirection::kRight: return "_270";
  }
  return "";
}

py::dict metricsToDict(const sim::EpisodeMetrics& e) {
  return py::dict("navigation_error"_a = e.navigation_error, "success"_a = e.success,
                  "success_without_stop"_a = e.success_without_stop, "oracle_success"_a = e.oracle_success,
                  "spl"_a = e.spl, "ndtw"_a = e.ndtw, "sdtw"_a = e.sdtw, "path_length"_a = e.path_length,
                  "collisions"_a = e.collisions, "collision_rate"_a = e.collision_rate, "steps"_a = e.steps);
}

// Bounds of the Python API: threads as the CLI's map.threads, and DTW's table (|a| x |b| cells,
// O(|a| |b|) time) at 10^9 cells, a few seconds (the CLI's trajectories end at --max-steps: a
// 500-step trajectory against a 100-point reference is 5 x 10^4; 10^6 points each would be hours).
constexpr int kMaxThreads = 64;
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

py::dict observationToDict(const std::shared_ptr<const Observation>& obs, bool normalize_depth, double min_depth,
                           double max_depth) {
  py::dict out;
  for (const ObservationView& view : obs->views) {
    const std::string suffix = habitatSuffix(view.direction);
    const std::shared_ptr<const void> owner = obs;
    if (!view.rgb.empty()) out[("rgb" + suffix).c_str()] = imageView(view.rgb, owner);
    if (!view.depth.empty()) {
      if (normalize_depth) {
        // Habitat's NORMALIZE_DEPTH: clip to [min, max], then (d - min) / (max - min); a copy.
        DepthImage d = view.depth;
        for (float& v : d.data) {
          const double clipped = std::isnan(v) ? min_depth : std::min(max_depth, std::max(min_depth, double(v)));
          v = static_cast<float>((clipped - min_depth) / (max_depth - min_depth));
        }
        out[("depth" + suffix).c_str()] = imageToNumpy(std::move(d), true);
      } else {
        out[("depth" + suffix).c_str()] = imageView(view.depth, owner, true);
      }
    }
    if (!view.semantic.empty()) out[("semantic" + suffix).c_str()] = imageView(view.semantic, owner);
  }
  return out;
}

namespace {

// The views of depth images {"front": HxW, ...} (an unknown view's name is refused by name), each
// with the intrinsics of `hfov` at the image's size and the pose `pose(view)`.
std::vector<ObservationView> depthViews(const py::dict& images, const char* field, double hfov,
                                        const std::function<Eigen::Isometry3d(ViewDirection)>& pose) {
  for (const auto& item : images) (void)viewFromName(py::str(item.first));
  std::vector<ObservationView> views;
  for (ViewDirection v : kAllViews) {
    const char* name = viewName(v);
    if (!images.contains(name)) continue;
    ObservationView view;
    view.direction = v;
    view.depth = depthFromNumpy(images[name], std::string(field) + "[\"" + name + "\"]");
    view.intrinsics = CameraIntrinsics::fromHfov(view.depth.width, view.depth.height, hfov);
    view.intrinsics.validate();
    view.X_WC = pose(v);
    views.push_back(std::move(view));
  }
  return views;
}

}  // namespace

void bindSim(py::module_& m) {
  py::class_<ObservationView, std::shared_ptr<ObservationView>>(m, "ObservationView", "One camera of an observation.")
      .def_property_readonly("direction", [](const ObservationView& v) { return viewName(v.direction); })
      .def_property_readonly("intrinsics", [](const ObservationView& v) { return v.intrinsics; })
      .def_property_readonly("camera", [](const ObservationView& v) { return CameraModel(v.intrinsics); })
      .def_property_readonly("X_WC", [](const ObservationView& v) { return poseToNumpy(v.X_WC); }, "camera pose (4 x 4)")
      .def_property_readonly("rgb", [](const std::shared_ptr<ObservationView>& v) -> py::object {
        if (v->rgb.empty()) return py::none();
        return imageView(v->rgb, v);
      }, "H x W x 3 uint8 (a read-only view, no copy), or None")
      .def_property_readonly("depth", [](const std::shared_ptr<ObservationView>& v) -> py::object {
        if (v->depth.empty()) return py::none();
        return imageView(v->depth, v);
      }, "H x W float32 planar depth (m; a read-only view), or None");

  py::class_<Observation, std::shared_ptr<Observation>>(
      m, "Observation", "What the agent perceives at one step: four views (front, left, back, right) and its pose.")
      .def(py::init([](const py::dict& depth, const py::object& agent, const py::object& rgb, double hfov,
                       double camera_height, int step, const py::object& floor_depth, double floor_pitch_deg) {
             auto obs = std::make_shared<Observation>();
             obs->agent = agentPoseFromPython(agent, "agent");
             obs->step = step;
             obs->views = depthViews(depth, "depth", hfov,
                                     [&](ViewDirection v) { return cameraPoseForView(obs->agent, camera_height, v); });
             for (ObservationView& view : obs->views) {
               const char* name = viewName(view.direction);
               if (rgb.is_none() || !rgb.cast<py::dict>().contains(name)) continue;
               view.rgb = rgbFromNumpy(rgb.cast<py::dict>()[name], std::string("rgb[\"") + name + "\"]");
               if (view.rgb.width != view.depth.width || view.rgb.height != view.depth.height) {
                 throw py::value_error(std::string("rgb[\"") + name + "\"]: its size differs from the depth image's");
               }
             }
             if (obs->views.empty()) throw py::value_error("depth: give at least one of front, left, back, right");
             if (!floor_depth.is_none()) {
               if (!std::isfinite(floor_pitch_deg) || floor_pitch_deg <= 0.0 || floor_pitch_deg > 90.0) {
                 throw py::value_error("floor_pitch_deg = " + std::to_string(floor_pitch_deg) + ": must be in (0, 90]");
               }
               obs->map_views = depthViews(floor_depth.cast<py::dict>(), "floor_depth", hfov, [&](ViewDirection v) {
                 return floorCameraPoseForView(obs->agent, camera_height, v, floor_pitch_deg * kPi / 180.0);
               });
             }
             return obs;
           }),
           "depth"_a, "agent"_a, "rgb"_a = py::none(), "hfov"_a = kPi / 2, "camera_height"_a = 1.25, "step"_a = 0,
           "floor_depth"_a = py::none(), "floor_pitch_deg"_a = 45.0,
           "Views from depth images {\"front\": HxW, ...} (float32 m or uint16 mm) of level cameras camera_height above "
           "the agent's foot point (AgentPose or (x, y, z, yaw)), facing front/left/back/right, with an optional "
           "rgb {view: HxWx3 uint8}. floor_depth {view: HxW}: floor cameras at the same place and heading tilted "
           "floor_pitch_deg toward the floor (a Habitat depth sensor with orientation [-pitch, 0, 0]), for the map "
           "alone (map_views): they see the floor the level views cannot; aonav.validator_params_for(params, obs) "
           "gives the validator the blind region of all the cameras (what no camera sees).")
      .def_property_readonly("views", [](const std::shared_ptr<Observation>& o) {
        py::list views;
        for (auto& v : o->views) views.append(std::shared_ptr<ObservationView>(o, &v));
        return views;
      })
      .def_property_readonly("map_views", [](const std::shared_ptr<Observation>& o) {
        py::list views;
        for (auto& v : o->map_views) views.append(std::shared_ptr<ObservationView>(o, &v));
        return views;
      }, "the floor cameras' depth views, for the map alone (empty without them)")
      .def_property_readonly("agent", [](const Observation& o) { return o.agent; })
      .def_readonly("step", &Observation::step)
      .def(
          "to_habitat",
          [](const std::shared_ptr<Observation>& o, bool normalize_depth, double min_depth, double max_depth) {
            return observationToDict(o, normalize_depth, min_depth, max_depth);
          },
          "normalize_depth"_a = false, "min_depth"_a = 0.0, "max_depth"_a = 10.0,
          "A habitat-like dict: rgb, depth (H x W x 1), semantic; suffixes '' (front), _90 (left), _180 (back), _270 "
          "(right). Views of the C++ buffers (no copy) unless depth is normalised.");

  // --- scenes ---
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


  // --- episodes ---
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
        py::object p = py::cast(sim::EpisodeGenParams{});
        applyKeywords(p, keywords, "EpisodeGenParams");
        const auto params = p.cast<sim::EpisodeGenParams>();
        params.validate();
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
  m.def("yaw_to_habitat_rotation", [](double yaw) {
    const Eigen::Vector4d q = sim::yawToHabitatRotation(yaw);
    py::array_t<double> out(4);
    for (int i = 0; i < 4; ++i) out.mutable_at(i) = q[i];
    return out;
  }, "yaw"_a, "Yaw about +z in W to Habitat's quaternion [x, y, z, w].");

  // --- metrics ---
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

  // --- the environment ---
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
        const Eigen::Vector4d q = sim::yawToHabitatRotation(p.yaw);
        py::array_t<double> rotation(4);
        for (int i = 0; i < 4; ++i) rotation.mutable_at(i) = q[i];
        return py::dict("position"_a = vector3ToNumpy(zUpToYUp(p.p_WB)), "rotation"_a = rotation);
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

py::dict Environment::dict() const {
  py::dict d = observationToDict(observation, normalize_depth, min_depth, max_depth);
  if (episode) d["instruction"] = py::dict("text"_a = episode->instruction, "tokens"_a = episode->instruction_tokens);
  return d;
}

}  // namespace aonav::python

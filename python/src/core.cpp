// SPDX-License-Identifier: Apache-2.0
// The safety layer: camera model, occupancy map, path validator, repairer and controller.
#include <cmath>
#include <memory>
#include <mutex>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include <octomap/OcTree.h>
#include <pybind11/stl.h>

#include "aonav/common/action.hpp"
#include "aonav/common/camera_model.hpp"
#include "aonav/common/errors.hpp"
#include "aonav/common/frames.hpp"
#include "aonav/common/observation.hpp"
#include "aonav/control/rotate_then_forward_controller.hpp"
#include "aonav/perception/depth_view.hpp"
#include "aonav/perception/map_io.hpp"
#include "aonav/perception/occupancy_map_builder.hpp"
#include "aonav/planning/path_repairer.hpp"
#include "aonav/planning/path_validator.hpp"
#include "bindings.hpp"
#include "core.hpp"

namespace aonav::python {

using namespace pybind11::literals;  // NOLINT(google-build-using-namespace)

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

// ---------------------------------------------------------------------------------------------
// Verdicts as Python objects and dicts.

py::dict segmentToDict(const planning::SegmentVerdict& s) {
  py::dict d("index"_a = s.index, "status"_a = planning::toString(s.status));
  d["first_hit"] = s.first_hit ? py::object(vector3ToNumpy(*s.first_hit).attr("tolist")()) : py::object(py::none());
  return d;
}

py::dict verdictToDict(const planning::PathVerdict& v) {
  py::list segments;
  for (const auto& s : v.segments) segments.append(segmentToDict(s));
  // The keys of the CLI's JSON answer (aonav check).
  py::dict d("collision_free"_a = v.collision_free, "segments"_a = segments);
  const auto blocked = v.firstBlocked();
  d["first_blocked_segment"] = blocked ? py::object(py::int_(*blocked)) : py::object(py::none());
  d["check_ms"] = v.check_seconds * 1e3;
  return d;
}

py::dict guardToDict(const planning::GuardResult& r) {
  py::list ids;
  py::list poses;
  for (size_t i = 0; i < r.actions.size(); ++i) {
    ids.append(static_cast<int>(r.actions[i]));
    poses.append(r.poses[i]);
  }
  py::object stop = py::none();
  if (r.stop) {
    stop = py::dict("index"_a = *r.stop_index, "action"_a = toString(r.stop->action),
                    "status"_a = planning::toString(r.stop->status),
                    "first_hit"_a = r.stop->first_hit ? py::object(vector3ToNumpy(*r.stop->first_hit)) : py::object(py::none()),
                    "from"_a = r.stop->from);
  }
  return py::dict("action_ids"_a = ids, "poses"_a = poses, "guarded_steps"_a = r.checked, "stopped"_a = r.stop.has_value(),
                  "stop"_a = stop);
}

py::dict repairToDict(const planning::RepairResult& r) {
  py::list spans;
  for (const auto& s : r.spans) {
    spans.append(py::dict("first_segment"_a = s.first_segment, "last_segment"_a = s.last_segment, "solved"_a = s.solved,
                          "goal_moved"_a = s.goal_moved, "time_capped"_a = s.time_capped,
                          "approached"_a = s.approached, "approach_gain_m"_a = s.approach_gain_m,
                          "planning_ms"_a = s.planning_ms, "added_length_m"_a = s.added_length_m));
  }
  // The keys of the CLI's JSON answer (aonav repair).
  py::dict d("status"_a = planning::toString(r.status), "points"_a = pathToNumpy(r.points).attr("tolist")(),
             "repaired_segments"_a = r.repaired_segments, "added_length_m"_a = r.added_length_m,
             "planning_ms"_a = r.planning_ms, "spans"_a = spans, "output_verdict"_a = verdictToDict(r.verdict));
  if (r.status == planning::RepairStatus::kFailed) {
    d["failure_outcome"] = r.failure_outcome;
    d["message"] = r.message;
  }
  return d;
}

// ---------------------------------------------------------------------------------------------
// The occupancy map: an OccupancyMapBuilder behind a mutex, so that Python threads (which run
// its long calls without the GIL) never read it during an insertion.

std::shared_ptr<const octomap::OcTree> OccupancyMap::snapshot() const {
  std::lock_guard<std::mutex> lock(mutex);
  return builder->snapshot();
}

std::pair<std::shared_ptr<const octomap::OcTree>, std::shared_ptr<const SubVoxelEvidence>>
OccupancyMap::snapshotWithEvidence() const {
  std::lock_guard<std::mutex> lock(mutex);
  const auto evidence = builder->evidence();
  return {builder->snapshot(), evidence ? std::make_shared<const SubVoxelEvidence>(*evidence) : nullptr};
}

namespace {

const char* zeroDepthName(perception::ZeroDepth z) {
  return z == perception::ZeroDepth::kInvalid ? "invalid" : "no_return";
}
const char* failurePolicyName(planning::RepairFailurePolicy p) {
  return p == planning::RepairFailurePolicy::kTruncate ? "truncate" : "reject";
}
const char* conventionName(PixelConvention c) {
  return c == PixelConvention::kPixelCentre ? "pixel_centre" : "ao_planner";
}

ViewDirection parseView(const std::string& name) {
  for (ViewDirection v : kAllViews) {
    if (name == viewName(v)) return v;
  }
  throw py::value_error("view = \"" + name + "\": expected one of front, left, back, right");
}

perception::DepthView makeDepthView(const py::handle& depth, const CameraModel& camera, const py::handle& X_WC,
                                    const std::string& name) {
  perception::DepthView view;
  view.depth = depthFromNumpy(depth, name + ".depth");
  view.camera = camera;
  view.X_WC = poseFromNumpy(X_WC, name + ".X_WC");
  if (view.depth.width != camera.intrinsics().width || view.depth.height != camera.intrinsics().height) {
    throw py::value_error(name + ".depth: the image is " + std::to_string(view.depth.width) + " x " +
                          std::to_string(view.depth.height) + " (W x H) but the camera is " +
                          std::to_string(camera.intrinsics().width) + " x " +
                          std::to_string(camera.intrinsics().height));
  }
  return view;
}

py::dict insertStatsToDict(const perception::InsertStats& s) {
  const auto& d = s.depth;
  return py::dict("pixels"_a = d.pixels, "hits"_a = d.hits, "beyond_max_range"_a = d.beyond_max_range,
                  "positive_infinity"_a = d.positive_infinity, "zero"_a = d.zero, "nan"_a = d.nan,
                  "negative"_a = d.negative, "below_min_range"_a = d.below_min_range, "out_of_map"_a = d.out_of_map,
                  "rays"_a = s.rays, "occupied_updates"_a = s.occupied_updates, "free_updates"_a = s.free_updates,
                  "skipped_clamped"_a = s.skipped_clamped, "seconds"_a = s.seconds);
}

perception::OccupancyMapParams mapParams(const py::object& params, const py::kwargs& keywords) {
  py::object p = params.is_none() ? py::cast(perception::OccupancyMapParams{}) : py::cast(params.cast<perception::OccupancyMapParams>());
  applyKeywords(p, keywords, "OccupancyMapParams");
  auto value = p.cast<perception::OccupancyMapParams>();
  value.validate();
  return value;
}

// OccupancyMap.load: the file fixes the voxel size. A resolution the caller gives (the keyword, or a
// params object's other than the default) must be the file's; otherwise the file's is taken, and
// every other field comes from params and the keywords.
perception::OccupancyMapParams loadedMapParams(perception::OccupancyMapParams params, bool resolution_given,
                                               double file_resolution, const std::string& filename) {
  if (resolution_given && std::fabs(params.resolution - file_resolution) > 1e-9) {
    std::ostringstream message;
    message << filename << ": resolution = " << params.resolution << " differs from the map file's resolution "
            << file_resolution << " (leave resolution out to take the file's)";
    throw InvalidArgument(message.str());
  }
  params.resolution = file_resolution;
  params.validate();
  return params;
}

// Robot fields may be given to the validator directly (radius=0.2) as well as through robot=.
planning::ValidatorParams validatorParams(const py::object& params, const py::kwargs& keywords) {
  py::object p = params.is_none() ? py::cast(planning::ValidatorParams{}) : py::cast(params.cast<planning::ValidatorParams>());
  py::kwargs rest;
  py::object robot = p.attr("robot");
  py::kwargs robot_keys;
  for (const auto& item : keywords) {
    const std::string key = py::str(item.first);
    if (key == "radius" || key == "height" || key == "ground_clearance" || key == "padding") {
      robot_keys[item.first] = item.second;
    } else {
      rest[item.first] = item.second;
    }
  }
  applyKeywords(robot, robot_keys, "RobotShape");
  p.attr("robot") = robot;
  applyKeywords(p, rest, "ValidatorParams");
  auto value = p.cast<planning::ValidatorParams>();
  value.validate();
  return value;
}

template <typename T>
T paramsWith(const py::object& params, const py::kwargs& keywords, const std::string& type) {
  py::object p = params.is_none() ? py::cast(T{}) : py::cast(params.cast<T>());
  applyKeywords(p, keywords, type);
  T value = p.cast<T>();
  value.validate();
  return value;
}

Action parseAction(const py::handle& action) {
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

}  // namespace

Action actionFromPython(const py::handle& action) { return parseAction(action); }
ViewDirection viewFromName(const std::string& name) { return parseView(name); }

void bindCore(py::module_& m) {
  // --- frames and the camera ---
  py::class_<AgentPose>(m, "AgentPose", "Planar pose of the agent: foot point p_WB (m, W, z up) and yaw (rad, CCW about +z from +x).")
      .def(py::init([](const py::object& p_WB, double yaw) {
             AgentPose pose;
             pose.p_WB = vector3FromPython(p_WB, "p_WB");
             pose.yaw = yaw;
             return pose;
           }),
           "p_WB"_a = py::make_tuple(0.0, 0.0, 0.0), "yaw"_a = 0.0)
      .def_property(
          "p_WB", [](const AgentPose& a) { return vector3ToNumpy(a.p_WB); },
          [](AgentPose& a, const py::object& v) { a.p_WB = vector3FromPython(v, "p_WB"); }, "foot point (m, W)")
      .def_readwrite("yaw", &AgentPose::yaw, "heading (rad, CCW about +z from +x)")
      .def("__repr__", [](const AgentPose& a) {
        return "AgentPose(p_WB=[" + std::to_string(a.p_WB.x()) + ", " + std::to_string(a.p_WB.y()) + ", " +
               std::to_string(a.p_WB.z()) + "], yaw=" + std::to_string(a.yaw) + ")";
      });

  m.def("y_up_to_z_up", [](const py::object& p) { return vector3ToNumpy(yUpToZUp(vector3FromPython(p, "p"))); }, "p"_a,
        "Habitat / glTF y-up point (x, y, z) to W (z up): (x, -z, y), C++ yUpToZUp.");
  m.def("z_up_to_y_up", [](const py::object& p) { return vector3ToNumpy(zUpToYUp(vector3FromPython(p, "p"))); }, "p"_a,
        "Inverse of y_up_to_z_up: (x, y, z) -> (x, z, -y).");
  m.def("wrap_to_pi", &wrapToPi, "angle"_a, "Wraps an angle (rad) to (-pi, pi].");
  m.def("path_length", [](const py::object& path) { return pathLength(pathFromNumpy(path, "path")); }, "path"_a,
        "Sum of the Euclidean lengths of an N x 3 path's segments (m).");

  py::class_<CameraIntrinsics> intrinsics(m, "CameraIntrinsics",
                                          "Pinhole intrinsics in pixels (OpenCV: integer pixel coordinates are centres).");
  intrinsics.def_readwrite("fx", &CameraIntrinsics::fx, "focal length along u (px)")
      .def_readwrite("fy", &CameraIntrinsics::fy, "focal length along v (px)")
      .def_readwrite("cx", &CameraIntrinsics::cx, "principal point u (px)")
      .def_readwrite("cy", &CameraIntrinsics::cy, "principal point v (px)")
      .def_readwrite("width", &CameraIntrinsics::width, "image width (px)")
      .def_readwrite("height", &CameraIntrinsics::height, "image height (px)")
      .def_static("from_hfov", &CameraIntrinsics::fromHfov, "width"_a, "height"_a, "hfov"_a,
                  "Centred pinhole with horizontal field of view hfov (rad) and square pixels.")
      .def_property_readonly("hfov", &CameraIntrinsics::hfov, "horizontal field of view (rad)");
  addKeywordConstructor<CameraIntrinsics>(intrinsics, "CameraIntrinsics");

  py::class_<CameraModel>(m, "CameraModel", "A pinhole camera; unprojects pixels with planar z-depth into C (OpenCV axes).")
      .def(py::init([](const CameraIntrinsics& i, const std::string& convention) {
             i.validate();
             return CameraModel(i, parsePixelConvention(convention));
           }),
           "intrinsics"_a = CameraIntrinsics{}, "convention"_a = "pixel_centre",
           "convention: pixel_centre (OpenCV) | ao_planner (AO-Planner's formula, no half-pixel offset).")
      .def_static(
          "from_hfov",
          [](int width, int height, double hfov, const std::string& convention) {
            const auto i = CameraIntrinsics::fromHfov(width, height, hfov);
            i.validate();
            return CameraModel(i, parsePixelConvention(convention));
          },
          "width"_a = 512, "height"_a = 512, "hfov"_a = kPi / 2, "convention"_a = "pixel_centre",
          "A centred camera of horizontal field of view hfov (rad).")
      .def_property_readonly("intrinsics", &CameraModel::intrinsics)
      .def_property_readonly("convention", [](const CameraModel& c) { return conventionName(c.convention()); })
      .def(
          "unproject", [](const CameraModel& c, double u, double v, double d) { return vector3ToNumpy(c.unproject(u, v, d)); },
          "u"_a, "v"_a, "depth"_a, "Camera-frame point p_C (m) of pixel (u, v) at planar depth (m).")
      .def(
          "ray_direction", [](const CameraModel& c, double u, double v) { return vector3ToNumpy(c.rayDirection(u, v)); },
          "u"_a, "v"_a, "Unit ray direction in C through pixel (u, v).")
      .def(
          "project",
          [](const CameraModel& c, const py::object& p_C) -> py::object {
            const auto uv = c.project(vector3FromPython(p_C, "p_C"));
            if (!uv) return py::none();
            return py::make_tuple(uv->x(), uv->y());
          },
          "p_C"_a, "Pixel (u, v) of a camera-frame point, or None behind the camera.");

  m.def("camera_pose_for_view",
        [](const py::object& agent, double camera_height, const std::string& view) {
          return poseToNumpy(cameraPoseForView(agentPoseFromPython(agent, "agent"), camera_height, parseView(view)));
        },
        "agent"_a, "camera_height"_a = 1.25, "view"_a = "front",
        "X_WC (4 x 4) of a level camera camera_height above the agent's foot point, facing front | left | back | "
        "right.");
  m.def("level_camera_pose", [](const py::object& p_WC, double yaw) {
    return poseToNumpy(levelCameraPose(vector3FromPython(p_WC, "p_WC"), yaw));
  }, "p_WC"_a, "yaw"_a, "X_WC (4 x 4) of a level camera at p_WC looking along yaw (rad) in W.");

  // --- the occupancy map ---
  py::class_<perception::OccupancyMapParams> map_params(m, "OccupancyMapParams",
                                                        "OctoMap's sensor model and depth insertion (config map.*).");
  map_params.def_readwrite("resolution", &perception::OccupancyMapParams::resolution, "voxel edge (m)")
      .def_readwrite("prob_hit", &perception::OccupancyMapParams::prob_hit)
      .def_readwrite("prob_miss", &perception::OccupancyMapParams::prob_miss)
      .def_readwrite("clamping_min", &perception::OccupancyMapParams::clamping_min)
      .def_readwrite("clamping_max", &perception::OccupancyMapParams::clamping_max)
      .def_readwrite("occupancy_threshold", &perception::OccupancyMapParams::occupancy_threshold)
      .def_readwrite("max_range", &perception::OccupancyMapParams::max_range, "sensor range along the ray (m)")
      .def_readwrite("min_range", &perception::OccupancyMapParams::min_range, "closer returns ignored (m)")
      .def_property(
          "zero_depth", [](const perception::OccupancyMapParams& p) { return zeroDepthName(p.zero_depth); },
          [](perception::OccupancyMapParams& p, const std::string& v) { p.zero_depth = perception::parseZeroDepth(v); },
          "meaning of a depth of exactly 0: invalid | no_return")
      .def_readwrite("threads", &perception::OccupancyMapParams::threads, "ray traversal threads")
      .def_readwrite("subvoxel_evidence", &perception::OccupancyMapParams::subvoxel_evidence,
                     "keep per voxel the box of the surface its returns stand for (validators check against it)")
      .def_readwrite("evidence_noise", &perception::OccupancyMapParams::evidence_noise,
                     "depth noise the evidence boxes assume (m)");
  addKeywordConstructor<perception::OccupancyMapParams>(map_params, "OccupancyMapParams");

  py::class_<OccupancyMap, std::shared_ptr<OccupancyMap>>(
      m, "OccupancyMap",
      "An OctoMap built from depth views (OccupancyMapBuilder). Keyword arguments are OccupancyMapParams fields. "
      "Insertions release the GIL; calls on one map are serialised.")
      .def(py::init([](const py::object& params, const py::kwargs& keywords) {
             auto map = std::make_shared<OccupancyMap>();
             map->builder = std::make_unique<perception::OccupancyMapBuilder>(mapParams(params, keywords));
             return map;
           }),
           "params"_a = py::none())
      .def_static(
          "load",
          [](const std::string& filename, const py::object& params, const py::kwargs& keywords) {
            const auto given = mapParams(params, keywords);  // a misspelt keyword fails before the read
            const bool resolution_given =
                keywords.contains("resolution") ||
                (!params.is_none() && given.resolution != perception::OccupancyMapParams{}.resolution);
            std::shared_ptr<octomap::OcTree> tree;
            {
              py::gil_scoped_release release;
              tree = perception::readOcTree(filename);
            }
            const auto p = loadedMapParams(given, resolution_given, tree->getResolution(), filename);
            auto map = std::make_shared<OccupancyMap>();
            map->builder = std::make_unique<perception::OccupancyMapBuilder>(p, tree);
            return map;
          },
          "filename"_a, "params"_a = py::none(),
          "Reads a .bt or .ot file (checked as the CLI does) at the file's resolution; the other fields come from "
          "params and the keywords. A resolution given (the keyword, or set in params to other than the default) "
          "must be the file's. ValueError naming the file when it is not a sane map or the resolutions differ.")
      .def(
          "save",
          [](OccupancyMap& self, const std::string& filename) {
            py::gil_scoped_release release;
            std::lock_guard<std::mutex> lock(self.mutex);
            perception::writeOcTree(self.builder->tree(), filename);
          },
          "filename"_a, "Writes .bt (maximum likelihood) or .ot (full probabilities), by extension.")
      .def(
          "insert_depth",
          [](OccupancyMap& self, const py::object& depth, const CameraModel& camera, const py::object& X_WC) {
            std::vector<perception::DepthView> views{makeDepthView(depth, camera, X_WC, "view")};
            py::gil_scoped_release release;
            std::lock_guard<std::mutex> lock(self.mutex);
            return self.builder->insertViews(views);
          },
          "depth"_a, "camera"_a, "X_WC"_a,
          "Inserts one depth image (float32 m or uint16 mm, H x W) seen by `camera` at pose X_WC (4 x 4, OpenCV axes).")
      .def(
          "insert_views",
          [](OccupancyMap& self, const py::list& views) {
            std::vector<perception::DepthView> converted;
            for (size_t i = 0; i < views.size(); ++i) {
              const py::object v = views[i];
              const std::string name = "views[" + std::to_string(i) + "]";
              if (!py::isinstance<py::tuple>(v) || py::len(v) != 3) {
                throw py::value_error(name + ": expected a tuple (depth, camera, X_WC)");
              }
              const py::tuple t = v.cast<py::tuple>();
              converted.push_back(makeDepthView(t[0], t[1].cast<CameraModel>(), t[2], name));
            }
            py::gil_scoped_release release;
            std::lock_guard<std::mutex> lock(self.mutex);
            return self.builder->insertViews(converted);
          },
          "views"_a,
          "Inserts several (depth, camera, X_WC) views; views sharing a camera origin are merged into one update.")
      .def(
          "insert_observation",
          [](OccupancyMap& self, const std::shared_ptr<Observation>& observation, const py::object& robot) {
            if (!observation) throw py::value_error("observation: None");
            std::optional<planning::RobotShape> shape;
            if (!robot.is_none()) shape = robot.cast<planning::RobotShape>();
            const std::vector<perception::DepthView> views = perception::depthViewsOf(*observation);
            py::gil_scoped_release release;
            std::lock_guard<std::mutex> lock(self.mutex);
            const perception::InsertStats stats = self.builder->insertViews(views);
            if (shape) {
              self.builder->clearCylinder(observation->agent.p_WB, shape->checkedRadius(), shape->checkedBottom(),
                                          shape->checkedTop());
            }
            return stats;
          },
          "observation"_a, "robot"_a = py::none(),
          "Inserts an Observation's depth views. With a RobotShape, then clears the robot's own cylinder at the "
          "agent's foot point (spurious returns where it stands), as the executive does after every update "
          "(executive.clear_footprint).")
      .def(
          "insert_point_cloud",
          [](OccupancyMap& self, const py::object& points, const py::object& origin) {
            const Path3 p = pathFromNumpy(points, "points");
            std::vector<Eigen::Vector3f> cloud;
            cloud.reserve(p.size());
            for (const auto& q : p) cloud.push_back(q.cast<float>());
            const Eigen::Vector3d o = vector3FromPython(origin, "origin");
            py::gil_scoped_release release;
            std::lock_guard<std::mutex> lock(self.mutex);
            return self.builder->insertPointCloud(cloud, o);
          },
          "points"_a, "origin"_a, "Inserts an N x 3 point cloud (W, m) seen from `origin`.")
      .def(
          "clear_cylinder",
          [](OccupancyMap& self, const py::object& foot, double radius, double z_lo, double z_hi) {
            const Eigen::Vector3d f = vector3FromPython(foot, "foot");
            py::gil_scoped_release release;
            std::lock_guard<std::mutex> lock(self.mutex);
            return self.builder->clearCylinder(f, radius, z_lo, z_hi);
          },
          "foot"_a, "radius"_a, "z_lo"_a, "z_hi"_a,
          "Footprint clearing: occupied voxels lying wholly inside the robot's cylinder (the whole voxel square within "
          "`radius` of the axis, the whole voxel height within [z_lo, z_hi] above `foot`) are lowered to just below the "
          "occupancy threshold; voxels that only reach into it are kept. Returns the count.")
      .def(
          "clear",
          [](OccupancyMap& self) {
            std::lock_guard<std::mutex> lock(self.mutex);
            self.builder->clear();
          },
          "Empties the map.")
      .def(
          "query",
          [](OccupancyMap& self, const py::object& points) {
            const py::array a = py::array::ensure(points);
            const bool single = a && a.ndim() == 1;
            const Path3 p = single ? Path3{vector3FromPython(points, "points")} : pathFromNumpy(points, "points");
            py::array_t<std::int8_t> out(static_cast<py::ssize_t>(p.size()));
            auto* o = out.mutable_data();
            {
              py::gil_scoped_release release;
              std::lock_guard<std::mutex> lock(self.mutex);
              const octomap::OcTree& tree = self.builder->tree();
              for (size_t i = 0; i < p.size(); ++i) {
                o[i] = -1;
                if (!p[i].allFinite()) continue;
                octomap::OcTreeKey key;
                if (!tree.coordToKeyChecked(p[i].x(), p[i].y(), p[i].z(), key)) continue;
                const octomap::OcTreeNode* node = tree.search(key);
                if (node != nullptr) o[i] = tree.isNodeOccupied(node) ? 1 : 0;
              }
            }
            if (single) return py::object(py::int_(o[0]));
            return py::object(out);
          },
          "points"_a,
          "Occupancy at a point (3,) or points (N, 3): 1 occupied, 0 free, -1 unknown (never observed or outside).")
      .def_property_readonly("resolution", [](OccupancyMap& self) {
        std::lock_guard<std::mutex> lock(self.mutex);
        return self.builder->tree().getResolution();
      })
      .def_property_readonly("leaf_count", [](OccupancyMap& self) {
        std::lock_guard<std::mutex> lock(self.mutex);
        return self.builder->tree().getNumLeafNodes();
      }, "number of leaves of the octree")
      .def_property_readonly("bounds", [](OccupancyMap& self) -> py::object {
        std::lock_guard<std::mutex> lock(self.mutex);
        const octomap::OcTree& tree = self.builder->tree();
        if (tree.size() == 0) return py::none();
        double x0, y0, z0, x1, y1, z1;
        tree.getMetricMin(x0, y0, z0);
        tree.getMetricMax(x1, y1, z1);
        return py::make_tuple(vector3ToNumpy({x0, y0, z0}), vector3ToNumpy({x1, y1, z1}));
      }, "(min, max) of the known space (m, W), or None for an empty map")
      .def_property_readonly("params", [](OccupancyMap& self) { return self.builder->params(); });

  py::class_<perception::InsertStats>(m, "InsertStats", "What one insertion did.")
      .def_readonly("rays", &perception::InsertStats::rays)
      .def_readonly("occupied_updates", &perception::InsertStats::occupied_updates)
      .def_readonly("free_updates", &perception::InsertStats::free_updates)
      .def_readonly("skipped_clamped", &perception::InsertStats::skipped_clamped)
      .def_readonly("seconds", &perception::InsertStats::seconds)
      .def_property_readonly("hits", [](const perception::InsertStats& s) { return s.depth.hits; })
      .def_property_readonly("pixels", [](const perception::InsertStats& s) { return s.depth.pixels; })
      .def("to_dict", &insertStatsToDict)
      .def("__repr__", [](const perception::InsertStats& s) { return std::string(py::repr(insertStatsToDict(s))); });

  // --- validation ---
  py::class_<planning::RobotShape> robot(m, "RobotShape", "The robot as a vertical cylinder on its foot point (m).");
  robot.def_readwrite("radius", &planning::RobotShape::radius)
      .def_readwrite("height", &planning::RobotShape::height)
      .def_readwrite("ground_clearance", &planning::RobotShape::ground_clearance)
      .def_readwrite("padding", &planning::RobotShape::padding);
  addKeywordConstructor<planning::RobotShape>(robot, "RobotShape");

  py::class_<planning::ValidatorParams> vparams(m, "ValidatorParams", "Parameters of path validation (config validator.*).");
  vparams.def_readwrite("robot", &planning::ValidatorParams::robot)
      .def_property(
          "unknown", [](const planning::ValidatorParams& p) { return planning::toString(p.unknown); },
          [](planning::ValidatorParams& p, const std::string& v) { p.unknown = planning::parseUnknownSpace(v); },
          "unknown space: blind_region | occupied | free")
      .def_readwrite("max_floor_deviation", &planning::ValidatorParams::max_floor_deviation)
      .def_readwrite("max_piece_rise", &planning::ValidatorParams::max_piece_rise)
      .def_readwrite("first_hit_tolerance", &planning::ValidatorParams::first_hit_tolerance)
      .def_readwrite("floor_band", &planning::ValidatorParams::floor_band)
      .def_readwrite("floor_check", &planning::ValidatorParams::floor_check)
      .def_readwrite("camera_height", &planning::ValidatorParams::camera_height)
      .def_readwrite("camera_vfov_deg", &planning::ValidatorParams::camera_vfov_deg)
      .def_readwrite("camera_steepest_deg", &planning::ValidatorParams::camera_steepest_deg,
                     "the steepest downward ray any camera saw (deg; floor cameras), or None for the level views "
                     "alone; aonav.validator_params_for(params, observation) sets it with the viewpoint")
      .def_property(
          "viewpoint",
          [](const planning::ValidatorParams& p) -> py::object {
            if (!p.viewpoint) return py::none();
            if (!p.viewpoint->yaw) return py::make_tuple(p.viewpoint->foot.x(), p.viewpoint->foot.y(), p.viewpoint->foot.z());
            return py::make_tuple(p.viewpoint->foot.x(), p.viewpoint->foot.y(), p.viewpoint->foot.z(), *p.viewpoint->yaw);
          },
          [](planning::ValidatorParams& p, const py::object& v) {
            if (v.is_none()) {
              p.viewpoint.reset();
              return;
            }
            const py::array a = py::array::ensure(v);
            if (!a || a.ndim() != 1 || (a.shape(0) != 3 && a.shape(0) != 4)) {
              throw py::value_error("viewpoint: expected None, (x, y, z) or (x, y, z, yaw)");
            }
            const auto d = py::array_t<double, py::array::forcecast>::ensure(a);
            planning::Viewpoint vp;
            vp.foot = Eigen::Vector3d(d.at(0), d.at(1), d.at(2));
            if (a.shape(0) == 4) vp.yaw = d.at(3);
            p.viewpoint = vp;
          },
          "where the cameras stood for the blind region: None (the path's first point), (x, y, z) or (x, y, z, yaw)");
  addKeywordConstructor<planning::ValidatorParams>(vparams, "ValidatorParams");
  m.def("describe_policy", &planning::describePolicy, "params"_a, "The policy a verdict was reached under.");

  py::class_<planning::SegmentVerdict>(m, "SegmentVerdict", "Verdict on one straight segment (i joins points i and i+1).")
      .def_readonly("index", &planning::SegmentVerdict::index)
      .def_property_readonly("status", [](const planning::SegmentVerdict& s) { return planning::toString(s.status); },
                             "free | collision | unknown | unsupported")
      .def_property_readonly("first_hit", [](const planning::SegmentVerdict& s) -> py::object {
        if (!s.first_hit) return py::none();
        return vector3ToNumpy(*s.first_hit);
      }, "first blocked foot point along the segment (m, W), or None when free")
      .def("to_dict", &segmentToDict)
      .def("__repr__", [](const planning::SegmentVerdict& s) { return std::string(py::repr(segmentToDict(s))); });

  py::class_<planning::PathVerdict>(m, "PathVerdict", "Per-segment verdicts of a path.")
      .def_readonly("collision_free", &planning::PathVerdict::collision_free)
      .def_readonly("segments", &planning::PathVerdict::segments)
      .def_readonly("check_seconds", &planning::PathVerdict::check_seconds)
      .def_property_readonly("first_blocked", &planning::PathVerdict::firstBlocked, "first segment that is not free, or None")
      .def("__bool__", [](const planning::PathVerdict& v) { return v.collision_free; })
      .def("to_dict", &verdictToDict)
      .def("__repr__", [](const planning::PathVerdict& v) { return std::string(py::repr(verdictToDict(v))); });

  py::class_<PathValidator, std::shared_ptr<PathValidator>>(
      m, "PathValidator",
      "Exact swept-volume validation of a path against a map (OctreePathValidator). It checks a snapshot of the map "
      "taken when it is made, so the map may keep growing. Keyword arguments are ValidatorParams fields and the "
      "robot's (radius, height, ground_clearance, padding). All checks release the GIL and are thread-safe.")
      .def(py::init([](const OccupancyMap& map, const py::object& params, const py::kwargs& keywords) {
             auto p = validatorParams(params, keywords);
             auto v = std::make_shared<PathValidator>();
             // The map and its sub-voxel evidence as they stand now (copies: the map may keep growing).
             auto [snapshot, evidence] = map.snapshotWithEvidence();
             v->validator = std::make_shared<planning::OctreePathValidator>(snapshot, p, evidence);
             return v;
           }),
           "map"_a, "params"_a = py::none())
      .def(
          "check",
          [](const PathValidator& self, const py::object& path) {
            const Path3 p = pathFromNumpy(path, "path");
            py::gil_scoped_release release;
            return self.validator->validate(p);
          },
          "path"_a, "Checks every segment of an N x 3 path (the first point is the floor the robot stands on).")
      .def(
          "check_segment",
          [](const PathValidator& self, const py::object& a, const py::object& b) {
            const auto pa = vector3FromPython(a, "a");
            const auto pb = vector3FromPython(b, "b");
            py::gil_scoped_release release;
            return self.validator->checkSegment(pa, pb);
          },
          "a"_a, "b"_a, "Checks the sweep a -> b (collisions, unknown space, floor support).")
      .def(
          "is_segment_free",
          [](const PathValidator& self, const py::object& a, const py::object& b) {
            const auto pa = vector3FromPython(a, "a");
            const auto pb = vector3FromPython(b, "b");
            py::gil_scoped_release release;
            return self.validator->isSegmentFree(pa, pb);
          },
          "a"_a, "b"_a)
      .def(
          "free_fraction",
          [](const PathValidator& self, const py::object& a, const py::object& b) {
            const auto pa = vector3FromPython(a, "a");
            const auto pb = vector3FromPython(b, "b");
            py::gil_scoped_release release;
            return self.validator->freeFraction(pa, pb);
          },
          "a"_a, "b"_a, "Largest t in [0, 1] with the sweep a -> a + t (b - a) free.")
      .def(
          "is_point_free",
          [](const PathValidator& self, const py::object& p) {
            const auto pp = vector3FromPython(p, "p");
            py::gil_scoped_release release;
            return self.validator->isPointFree(pp);
          },
          "p"_a, "True when the robot standing at foot point p is free.")
      .def(
          "floor_height",
          [](const PathValidator& self, const py::object& p) -> py::object {
            const auto pp = vector3FromPython(p, "p");
            std::optional<double> h;
            {
              py::gil_scoped_release release;
              h = self.validator->floorHeight(pp);
            }
            return h ? py::object(py::float_(*h)) : py::object(py::none());
          },
          "p"_a, "The height (m, W) of foot point p standing on the observed floor: p's z when it lies within the "
                 "floor voxel under it, else the nearest height of that floor; None without observed floor.")
      .def(
          "guard",
          [](const PathValidator& self, const py::object& start, const py::object& actions, double forward_step,
             double turn_angle, double padding) {
            const AgentPose s = agentPoseFromPython(start, "start");
            if (!s.p_WB.allFinite() || !std::isfinite(s.yaw)) throw py::value_error("start: the pose must be finite");
            (void)self.validator->floorHeight(s.p_WB);  // a start the map cannot judge is an error (ValueError)
            std::vector<Action> list;
            for (const py::handle& a : actions) list.push_back(actionFromPython(a));
            planning::GuardParams gp;
            gp.forward_step = forward_step;
            gp.turn_angle = turn_angle;
            gp.padding = padding;
            planning::GuardResult r;
            {
              py::gil_scoped_release release;
              const planning::ExecutionGuard guard(*self.validator, gp);
              r = guard.guard(s, list);
            }
            return guardToDict(r);
          },
          "start"_a, "actions"_a, "forward_step"_a = 0.25, "turn_angle"_a = 15.0 * kPi / 180.0, "padding"_a = 0.0,
          "The execution guard (planning::ExecutionGuard) on a plan of actions (Habitat ids or names) from `start` "
          "(AgentPose or (x, y, z, yaw)): each FORWARD's sweep from the pose the robot really reaches, each TURN in "
          "place. Returns {'action_ids': the proven prefix, 'poses', 'guarded_steps', 'stopped', 'stop': None or "
          "{'index', 'action', 'status', 'first_hit'}}.")
      .def_property_readonly("effective_unknown", [](const PathValidator& self) {
        return planning::toString(planning::effectiveUnknown(self.validator->params()));
      }, "the unknown-space policy really applied (blind_region without a viewpoint answers as occupied)")
      .def_property_readonly("support_rule", [](const PathValidator& self) {
        return planning::describeSupportRule(self.validator->params());
      })
      .def(
          "with_params",
          [](const PathValidator& self, const py::kwargs& keywords) {
            auto p = validatorParams(py::cast(self.validator->params()), keywords);
            auto v = std::make_shared<PathValidator>();
            v->validator = std::shared_ptr<const planning::PathValidator>(self.validator->withParams(p));
            return v;
          },
          "The same map with some parameters changed (keywords as in the constructor).")
      .def_property_readonly("params", [](const PathValidator& self) { return self.validator->params(); })
      .def_property_readonly("policy", [](const PathValidator& self) { return planning::describePolicy(self.validator->params()); });

  // --- repair ---
  py::class_<planning::RepairParams> rparams(m, "RepairParams", "Parameters of OMPL repair (config repair.*).");
  rparams.def_readwrite("time_budget", &planning::RepairParams::time_budget, "wall-time cap per failing span (s)")
      .def_readwrite("search_margin", &planning::RepairParams::search_margin)
      .def_readwrite("goal_search_radius", &planning::RepairParams::goal_search_radius)
      .def_readwrite("range", &planning::RepairParams::range)
      .def_property(
          "on_failure", [](const planning::RepairParams& p) { return failurePolicyName(p.on_failure); },
          [](planning::RepairParams& p, const std::string& v) { p.on_failure = planning::parseRepairFailurePolicy(v); },
          "truncate | reject")
      .def_readwrite("detour_clearance", &planning::RepairParams::detour_clearance)
      .def_readwrite("max_iterations", &planning::RepairParams::max_iterations)
      .def_readwrite("prefix_min_length", &planning::RepairParams::prefix_min_length,
                     "receding horizon (m; 0 = off): a failed repair's proven prefix this long is offered")
      .def_readwrite("approach", &planning::RepairParams::approach,
                     "a span no detour reaches ends at the proven point nearest its goal (OMPL RRT's approximate "
                     "solution) when >= 0.25 m closer; False = it ends at the span's start");
  addKeywordConstructor<planning::RepairParams>(rparams, "RepairParams");

  py::class_<planning::RepairedSpan>(m, "RepairedSpan")
      .def_readonly("first_segment", &planning::RepairedSpan::first_segment)
      .def_readonly("last_segment", &planning::RepairedSpan::last_segment)
      .def_readonly("solved", &planning::RepairedSpan::solved)
      .def_readonly("goal_moved", &planning::RepairedSpan::goal_moved)
      .def_readonly("time_capped", &planning::RepairedSpan::time_capped)
      .def_readonly("approached", &planning::RepairedSpan::approached)
      .def_readonly("approach_gain_m", &planning::RepairedSpan::approach_gain_m)
      .def_readonly("planning_ms", &planning::RepairedSpan::planning_ms)
      .def_readonly("added_length_m", &planning::RepairedSpan::added_length_m);

  py::class_<planning::RepairResult>(m, "RepairResult", "A repaired path, re-checked by the validator.")
      .def_property_readonly("status", [](const planning::RepairResult& r) { return planning::toString(r.status); },
                             "unchanged | repaired | failed")
      .def_property_readonly("points", [](const planning::RepairResult& r) { return pathToNumpy(r.points); },
                             "the path to follow (N x 3)")
      .def_readonly("verdict", &planning::RepairResult::verdict)
      .def_readonly("repaired_segments", &planning::RepairResult::repaired_segments)
      .def_readonly("spans", &planning::RepairResult::spans)
      .def_readonly("added_length_m", &planning::RepairResult::added_length_m)
      .def_readonly("planning_ms", &planning::RepairResult::planning_ms)
      .def_readonly("failure_outcome", &planning::RepairResult::failure_outcome)
      .def_readonly("message", &planning::RepairResult::message)
      .def_property_readonly("usable", [](const planning::RepairResult& r) {
        return r.status != planning::RepairStatus::kFailed && r.verdict.collision_free;
      }, "unchanged or repaired, and the validator passed the output")
      .def("to_dict", &repairToDict)
      .def("__repr__", [](const planning::RepairResult& r) { return std::string(py::repr(repairToDict(r))); });

  py::class_<PathRepairer>(m, "PathRepairer",
                           "Repairs failing spans with OMPL (OmplPathRepairer); keyword arguments are RepairParams fields. "
                           "repair() releases the GIL; thread-safe.")
      .def(py::init([](std::shared_ptr<PathValidator> validator, const py::object& params, const py::kwargs& keywords) {
             PathRepairer r;
             r.validator = validator->validator;
             r.repairer = std::make_shared<planning::OmplPathRepairer>(*r.validator,
                                                                        paramsWith<planning::RepairParams>(params, keywords, "RepairParams"));
             return r;
           }),
           "validator"_a, "params"_a = py::none())
      .def(
          "repair",
          [](const PathRepairer& self, const py::object& path, const py::object& verdict) {
            const Path3 p = pathFromNumpy(path, "path");
            std::optional<planning::PathVerdict> given;
            if (!verdict.is_none()) given = verdict.cast<planning::PathVerdict>();
            py::gil_scoped_release release;
            const planning::PathVerdict v = given ? *given : self.validator->validate(p);
            if (v.segments.size() != std::max<size_t>(1, p.size() - 1)) {
              throw InvalidArgument("verdict: it has " + std::to_string(v.segments.size()) +
                                    " segments, the path " + std::to_string(std::max<size_t>(1, p.size() - 1)) +
                                    " (pass the verdict of this path, or none)");
            }
            return self.repairer->repair(p, v);
          },
          "path"_a, "verdict"_a = py::none(),
          "Repairs an N x 3 path given its verdict from the same validator (checked here when not given).")
      .def_property_readonly("params", [](const PathRepairer& self) { return self.repairer->params(); });
  m.def("set_planner_seed", &planning::setPlannerSeed, "seed"_a, "Seeds OMPL's global generator (once per process).");

  // --- control ---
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
          return control::applyAction(agentPoseFromPython(pose, "pose"), parseAction(action), params);
        },
        "pose"_a, "action"_a, "params"_a = control::ControllerParams{},
        "The pose after one action on an ideal kinematic model.");
}

}  // namespace aonav::python

// SPDX-License-Identifier: Apache-2.0
// Path validation: RobotShape, ValidatorParams, the verdicts and PathValidator (with the execution guard).
#include <cmath>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <pybind11/stl.h>

#include "aonav/common/action.hpp"
#include "aonav/common/errors.hpp"
#include "aonav/planning/execution_guard.hpp"
#include "aonav/planning/path_validator.hpp"
#include "bindings.hpp"
#include "map.hpp"
#include "validation.hpp"

namespace aonav::python {

using namespace pybind11::literals;  // NOLINT(google-build-using-namespace)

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

namespace {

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

// PathValidator.guard: the execution guard on a plan of actions from a start pose.
py::dict guardPlan(const PathValidator& self, const py::object& start, const py::object& actions, double forward_step,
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
}

// A PathValidator method on the sweep a -> b, taking Python points, run without the GIL.
template <typename Answer>
auto segmentQuery(Answer (planning::PathValidator::*query)(const Eigen::Vector3d&, const Eigen::Vector3d&) const) {
  return [query](const PathValidator& self, const py::object& a, const py::object& b) {
    const auto pa = vector3FromPython(a, "a");
    const auto pb = vector3FromPython(b, "b");
    py::gil_scoped_release release;
    return (self.validator.get()->*query)(pa, pb);
  };
}

}  // namespace

void bindValidation(py::module_& m) {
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
}

void bindPathValidator(py::module_& m) {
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
      .def("check_segment", segmentQuery(&planning::PathValidator::checkSegment), "a"_a, "b"_a,
           "Checks the sweep a -> b (collisions, unknown space, floor support).")
      .def("is_segment_free", segmentQuery(&planning::PathValidator::isSegmentFree), "a"_a, "b"_a)
      .def("free_fraction", segmentQuery(&planning::PathValidator::freeFraction), "a"_a, "b"_a,
           "Largest t in [0, 1] with the sweep a -> a + t (b - a) free.")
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
          "guard", &guardPlan,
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
}

}  // namespace aonav::python

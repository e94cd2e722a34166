// SPDX-License-Identifier: Apache-2.0
// OMPL repair: RepairParams, the results and PathRepairer.
#include <algorithm>
#include <memory>
#include <optional>
#include <string>

#include <pybind11/stl.h>

#include "aonav/common/errors.hpp"
#include "aonav/planning/path_repairer.hpp"
#include "aonav/planning/path_validator.hpp"
#include "bindings.hpp"
#include "repair.hpp"
#include "validation.hpp"

namespace aonav::python {

using namespace pybind11::literals;  // NOLINT(google-build-using-namespace)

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

namespace {

const char* failurePolicyName(planning::RepairFailurePolicy p) {
  return p == planning::RepairFailurePolicy::kTruncate ? "truncate" : "reject";
}

}  // namespace

void bindRepair(py::module_& m) {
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
}

}  // namespace aonav::python

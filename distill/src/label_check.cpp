// SPDX-License-Identifier: Apache-2.0
#include "aonav/distill/label_check.hpp"

#include <algorithm>
#include <cmath>
#include <exception>
#include <optional>
#include <utility>

#include "aonav/perception/depth_view.hpp"
#include "aonav/perception/occupancy_map_builder.hpp"
#include "aonav/planning/path_validator.hpp"
#include "aonav/sim/environment.hpp"
#include "json_points.hpp"

namespace aonav::distill {

std::string labelGuarantee() {
  return "a safe label is a candidate the run's validator proved free (or that was repaired and "
         "re-validated) under "
         "\"policy\", whose path then also passed the label check: the validator again on a map "
         "from the location's "
         "views, views along the path and up to 6 neighbours' views (rays to 7 m), with unknown "
         "space an obstacle except "
         "the cone from the camera to the robot's footprint at the agent; everything else is "
         "rejected with why. "
         "--evaluate measures the labels against the scene mesh";
}

std::map<int, std::string> observedPathCheck(const sim::Scene& scene,
                                             const executive::AonavConfig& config,
                                             const Observation& start, const AgentPose& pose,
                                             const std::vector<AgentPose>& locations,
                                             const executive::StepProposal& step) {
  std::map<int, std::string> failed;
  std::vector<const executive::ProposalCandidate*> usable;
  for (const executive::ProposalCandidate& c : step.candidates) {
    if (c.usable && c.path.size() >= 2) usable.push_back(&c);
  }
  if (usable.empty()) return failed;
  try {
    // Rays are traced to kAuditRange at most: the farthest point of a label within 3.25 m of the
    // agent, from a camera 3 m from the agent on the other side (robot radius, floor band and
    // camera height included), is 6.5 m away with the shipped robot. Views from within
    // kAuditSpacing of a place already looked from are skipped (they would see almost the same).
    // Both only leave out rays: they never add free space, but with OctoMap's log-odds a left-out
    // hit can no longer outvote another view's miss in the same voxel, so they are not proven to
    // reject only more; the mesh oracle measures what passes (README, "Waypoint distillation").
    perception::OccupancyMapParams audit_params = config.map;
    if (audit_params.min_range < kAuditRange)
      audit_params.max_range = std::min(audit_params.max_range, kAuditRange);
    perception::OccupancyMapBuilder audit(audit_params);
    audit.insertViews(perception::depthViewsOf(start));
    std::vector<Eigen::Vector3d> looked = {pose.p_WB};
    auto look = [&](const Eigen::Vector3d& p) {
      for (const Eigen::Vector3d& q : looked) {
        if ((q - p).norm() < kAuditSpacing) return;
      }
      looked.push_back(p);
      AgentPose there = pose;
      there.p_WB = p;
      audit.insertViews(perception::depthViewsOf(sim::renderObservation(scene, there, config.sim)));
    };
    std::vector<std::pair<double, Eigen::Vector3d>> near;
    for (const AgentPose& l : locations) {
      const double d = (l.p_WB - pose.p_WB).head<2>().norm();
      if (d < 1.3 || d > 3.0 || std::fabs(l.p_WB.z() - pose.p_WB.z()) > 0.2) continue;
      bool seen = false;  // the sampled headings repeat each point
      for (const auto& q : near) seen = seen || (q.second - l.p_WB).norm() < 1e-6;
      if (!seen) near.emplace_back(d, l.p_WB);
    }
    std::sort(near.begin(), near.end(),
              [](const auto& x, const auto& y) { return x.first < y.first; });
    for (size_t k = 0; k < near.size() && k < kAuditNeighbours; ++k) look(near[k].second);
    for (const executive::ProposalCandidate* c : usable) {
      for (size_t k = 1; k < c->path.size(); ++k) look(c->path[k]);
    }
    // Unknown space is an obstacle except in the cone from the camera to the robot's own footprint
    // disc on the floor (the space it stands in, free and supported because it stands there): the
    // validator's blind region with the field of view widened until the region is that cone; with
    // floor cameras the step's camera_steepest_deg narrows it below the cameras further still.
    planning::ValidatorParams strict = step.validator;
    strict.unknown = planning::UnknownSpace::kBlindRegion;
    strict.viewpoint = planning::Viewpoint{pose.p_WB, std::nullopt};
    strict.camera_vfov_deg = 360.0 / kPi * std::atan(strict.camera_height / strict.robot.radius);
    const planning::OctreePathValidator validator(audit.shared(), strict);
    for (const executive::ProposalCandidate* c : usable) {
      const planning::PathVerdict v = validator.validate(c->path);
      if (const auto b = v.firstBlocked()) {
        const planning::SegmentVerdict& s = v.segments[*b];
        failed[c->id] =
            std::string("not proven free in observed space (label check): segment ") +
            std::to_string(*b) + " " + planning::toString(s.status) +
            (s.first_hit ? " at " + internal::pointToJson(*s.first_hit).dump() : std::string());
      }
    }
  } catch (const std::exception& e) {
    for (const executive::ProposalCandidate* c : usable)
      failed[c->id] = std::string("label check failed: ") + e.what();
  }
  return failed;
}

}  // namespace aonav::distill

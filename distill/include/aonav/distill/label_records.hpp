// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <cstddef>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <ostream>
#include <string>
#include <vector>

#include "aonav/common/errors.hpp"
#include "aonav/common/frames.hpp"
#include "aonav/executive/config.hpp"
#include "aonav/executive/proposal_step.hpp"
#include "aonav/sim/reference_waypoints.hpp"
#include "aonav/sim/scene.hpp"

namespace octomap {
class OcTree;
}

namespace aonav::distill {

/// A scene that cannot hold the asked locations (its navmesh island is too small): a dataset run
/// names it and goes on with the other scenes.
class SceneCannotHoldLocations : public InvalidArgument {
 public:
  using InvalidArgument::InvalidArgument;
};

/// The id of location `index`: six digits, zero-padded ("000042"); it names the location's files.
std::string locationId(std::size_t index);

/// {"position": [x, y, z], "yaw": rad} (W, m).
nlohmann::json poseJson(const AgentPose& pose);

/// [x, y, z] read back. @throws InvalidArgument "<where>: expected [x, y, z]".
Eigen::Vector3d pointFrom(const nlohmann::json& j, const std::string& where);

/// A pose written by poseJson read back. @throws InvalidArgument naming `where`.
AgentPose poseFrom(const nlohmann::json& j, const std::string& where);

/// A waypoint of a label set: polar from `agent` ("angle" rad clockwise from the heading,
/// "distance" m), "world" (the path's last point) and the "path" it was checked along.
nlohmann::json waypointJson(const AgentPose& agent, const Path3& path);

/// One location's record (a line of labels.jsonl): the pose, every candidate's waypoint raw and
/// after the safety layer with its verdict ("free", "repaired" or "rejected", with why; fail
/// closed: only a usable candidate is a label, and one the label check failed in `unobserved` is
/// rejected with its reason, the run's verdict kept as "run_verdict"), each label's ground truth
/// against `truth`'s mesh as `aonav run` judges proposals, the model's raw answers, the cost, the
/// navmesh's `reference` waypoints, "status" and "seconds". `map` is the location's map (for the
/// unobserved space test of a truly unsafe label).
nlohmann::json locationRecord(const std::string& id, const std::string& scene,
                              const AgentPose& pose, const executive::StepProposal& step,
                              const std::vector<Eigen::Vector3d>& reference,
                              const sim::Scene& truth, const executive::AonavConfig& config,
                              std::shared_ptr<const octomap::OcTree> map,
                              const std::map<int, std::string>& unobserved);

/// A JSON file `aonav pseudolabels` writes (locations.json, scenes.json, builds.json): a regular
/// file of at most 1 GiB, nesting bounded; anything else is a discarded value (is_discarded(); the
/// callers name the file). @throws InvalidArgument for a file that cannot be read or nests too
/// deep.
nlohmann::json readSmallJson(const std::string& file);

/// The complete records of a labels file by location id; an absent file has none. Torn, unreadable
/// and repeated lines are left out (their locations are labelled again; the first record of a
/// location counts), each named on `report` when it is not null. With `by_scene` the key is the
/// record's scene file (links and ".." resolved, so "ds/a.ply" and "/abs/ds/a.ply" are one scene),
/// a newline and its location id (location ids repeat across scenes).
/// @throws InvalidArgument for a location id that is not a plain file name (it names export files).
std::map<std::string, nlohmann::json> readRecords(const std::string& file, std::ostream* report,
                                                  bool by_scene = false);

/// The poses of FOLDER/locations.json, sampled from `scene` (sim::sampleLabelLocations) and written
/// there the first time, with what they were sampled from and `scene_setup` ({scene_sha256, scale,
/// up}). A rerun with other parameters in the same folder is refused (its records would mix two
/// location sets); `scene_setup` is compared only where the saved file has its keys (files written
/// before they were recorded have not). @throws SceneCannotHoldLocations when the scene cannot hold
/// `params.count` locations; InvalidArgument naming the file and key otherwise.
std::vector<AgentPose> locationsFor(const sim::Scene& scene, const std::string& source,
                                    const sim::LabelLocationParams& params,
                                    const std::string& folder, const nlohmann::json& scene_setup);

}  // namespace aonav::distill

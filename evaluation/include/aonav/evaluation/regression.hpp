// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "aonav/common/camera_model.hpp"
#include "aonav/common/frames.hpp"
#include "aonav/common/observation.hpp"
#include "aonav/executive/config.hpp"
#include "aonav/sim/mesh_collision_oracle.hpp"
#include "aonav/sim/mesh_loader.hpp"
#include "aonav/sim/triangle_mesh.hpp"

namespace octomap {
class OcTree;
}

namespace aonav::evaluation {

/// The robot as ground truth sees it: the bare cylinder (radius, ground clearance, height), never
/// the validator's padding. The one place where judging builds it.
sim::OracleRobot groundTruthRobot(const planning::RobotShape& robot);

/// Ground truth of one path: it collides with the scene mesh, or has no mesh floor within
/// `floor_band` under the footprint somewhere (the oracle, no validator code).
bool trulyUnsafe(const sim::MeshCollisionOracle& oracle, const sim::OracleRobot& robot, double floor_band,
                 const Path3& path);

/// True when `path` stands on the mesh floor all along (the oracle's support rule within
/// `floor_band`) and every pose along it (every centimetre) at which the robot truly touches the
/// mesh is one the validator passes, but the same robot grown by one voxel (`voxel`, the map's
/// resolution) collides with an occupied voxel: each contact is with a surface within a voxel of an
/// observed one, in space the map holds as observed free (a thin surface inside a voxel that passing
/// rays carved free). Nothing is proven about geometry the map does not hold; runs count these apart
/// (never as validator misses).
bool contactLiesWithinAVoxelOfTheMap(const sim::MeshCollisionOracle& oracle, const sim::OracleRobot& robot,
                                     double floor_band, const planning::PathValidator& validator, double voxel,
                                     const Path3& path);

bool failureLiesInUnobservedSpace(const sim::MeshCollisionOracle& oracle, const sim::OracleRobot& robot,
                                  double floor_band, const planning::PathValidator& validator, const Path3& path);

/// One proposal of a regression case: a 3D path of foot points, or a pixel path on one view of the
/// case's observation (as the model gave it; the agent's foot point is put in front of it).
struct CaseProposal {
  int id = 0;
  std::optional<ViewDirection> view;    ///< the view of a pixel path
  std::vector<Eigen::Vector2d> pixels;  ///< (u, v) of each waypoint after the foot point
  std::vector<int> markers;             ///< the model's marker chain (informational)
  Path3 points;                         ///< foot points in W; used instead of pixels when given
  std::string note;
};

/// What one proposal must give. Every field is optional: a missing one is not checked.
struct ProposalExpectation {
  int id = 0;
  /// free | collision | unknown | unsupported (the first failing segment's status), or
  /// "blocked" for any status but free (captured cases whose exact status is not known).
  std::string verdict;
  std::optional<long> first_failing_segment;  ///< -1 for none (free)
  std::string repair;                         ///< unchanged | repaired | failed
  std::optional<double> max_added_length_m;   ///< bound on the repair's added length
  std::optional<bool> truly_collides;         ///< the raw path against the scene mesh
};

/// A regression case folder (see tests/regression/README.md for the format).
struct RegressionCase {
  std::string directory;
  std::string name;
  std::string description;
  std::string source;                   ///< how it was made ("aonav corpus", "captured from ...")
  std::vector<std::string> tags;
  std::string config_yaml;              ///< the case's `config:` section, as written
  executive::AonavConfig config;        ///< the default merged with that section
  std::string map_file;                 ///< resolved path of an OctoMap, or empty
  std::string observation_dir;          ///< resolved path of the views, or empty
  /// `viewpoint: [x, y, z, yaw]`: where the cameras stood when the map was made, for the blind
  /// region of a case without views (views give their own). Neither: no blind region.
  std::optional<planning::Viewpoint> viewpoint;
  /// `camera_steepest_deg`: with `viewpoint`, the steepest ray the cameras saw (floor cameras; see
  /// planning::ValidatorParams::camera_steepest_deg); absent: the level views alone. Refused with
  /// `observation` (the views give their own).
  std::optional<double> camera_steepest_deg;
  std::string scene;                    ///< resolved mesh path or builtin:K, or empty (no ground truth)
  std::string scene_entry;              ///< `scene` as written in case.yaml
  sim::MeshLoadParams scene_load;
  std::vector<CaseProposal> proposals;
  std::vector<ProposalExpectation> expectations;  ///< from expect.yaml (empty when it is missing)
  bool has_expectations = false;
};

/// Reads DIR/case.yaml, DIR/proposals.json and DIR/expect.yaml (optional).
/// @throws InvalidArgument naming the file, the field and the value.
RegressionCase readCase(const std::string& directory);

/// Case folders (those holding case.yaml) at or under each path, sorted, each once.
/// @throws InvalidArgument naming a path that does not exist or holds no case.
std::vector<std::string> findCases(const std::vector<std::string>& paths);

/// What became of one proposal.
struct ProposalResult {
  int id = 0;
  Path3 raw;
  std::string verdict;                  ///< free | collision | unknown | unsupported
  long first_failing_segment = -1;
  std::string repair;                   ///< unchanged | repaired | failed
  std::string repair_outcome;           ///< "truncated" / "rejected" for failed repairs
  double added_length_m = 0.0;
  Path3 followed;                       ///< what the robot would follow in repair mode (may be empty)
  std::optional<bool> raw_truly_collides;       ///< with a scene
  std::optional<bool> followed_truly_collides;  ///< with a scene
  std::optional<bool> raw_truly_unsupported;    ///< with a scene: no mesh floor under the footprint somewhere
  std::optional<bool> followed_truly_unsupported;
  std::vector<std::string> failures;    ///< each broken expectation or safety rule
  std::vector<std::string> improvements;  ///< better than expected (e.g. repaired where it failed)
  /// Contacts the stated policy cannot prove (inside the cameras' blind region): reported, not failed.
  std::vector<std::string> policy_notes;
};

/// The result of one case.
struct CaseResult {
  std::string name;
  std::string directory;
  std::string status;  ///< pass | fail | error | new (no expect.yaml yet)
  std::string error;   ///< for error: why the case could not run
  std::vector<ProposalResult> proposals;
  double seconds = 0.0;
};

/// Runs a case: loads the map (or builds it from the views with the case's map settings),
/// unprojects pixel paths with the view's depth and intrinsics, validates and repairs every
/// proposal with the case's robot, validator and repair settings, judges raw and followed paths
/// against the scene mesh when there is one, and compares with the expectations. Safety rules hold
/// whatever expect.yaml says: the validator must not pass a path that truly collides or has no
/// floor under it (the mesh oracle), a repaired or truncated path must be neither, and a path the
/// repairer calls unchanged or repaired must pass the validator again. A case whose config sets
/// another validator.unknown policy than the shipped one is also run under the shipped policy,
/// with the safety rules only (failures marked "[shipped policy]"). Errors are reported, never thrown.
CaseResult runCase(const RegressionCase& c);

/// Rewrites DIR/expect.yaml (atomically) from a result: verdicts, first failing segments, repair
/// statuses, ground truth and a bound on added length (1.25 x the measured detour + 0.1 m).
/// Safety rules stay in force: a case that breaks one still fails after an update.
void updateExpectations(const RegressionCase& c, const CaseResult& result);

/// What to write as a case.
struct CaseSpec {
  std::string name;
  std::string description;
  std::string source;
  std::vector<std::string> tags;
  std::string config_yaml;                     ///< YAML of the `config:` section (may be empty)
  std::shared_ptr<const octomap::OcTree> map;  ///< written as map.bt (or null)
  std::optional<Observation> observation;      ///< written under views/ (or none)
  std::optional<planning::Viewpoint> viewpoint;  ///< written as `viewpoint:` (the views' own otherwise)
  std::optional<double> camera_steepest_deg;     ///< written as `camera_steepest_deg:` with the viewpoint, not with views
  const sim::TriangleMesh* scene_mesh = nullptr;  ///< written as scene.obj (or null)
  std::string scene_reference;                 ///< else a scene source to name (builtin:K or a path)
  sim::MeshLoadParams scene_load;              ///< how to load scene_reference when it is a file
  std::vector<CaseProposal> proposals;
  /// Expectations to write; when empty, they are recorded by running the new case.
  std::vector<ProposalExpectation> expectations;
};

/// Writes a case folder (creating it; an existing case.yaml there is an error, nothing is
/// overwritten) and returns the case as read back. @throws InvalidArgument naming the file.
RegressionCase writeCase(const std::string& directory, const CaseSpec& spec);

}  // namespace aonav::evaluation

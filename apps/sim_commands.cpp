// SPDX-License-Identifier: Apache-2.0
#include "sim_commands.hpp"

#include <algorithm>
#include <filesystem>
#include <iostream>
#include <fstream>
#include <map>
#include <optional>
#include <random>
#include <sstream>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "aonav/common/errors.hpp"
#include "aonav/common/text.hpp"
#include "aonav/perception/annotation.hpp"
#include "aonav/perception/frame_sequence.hpp"
#include "aonav/perception/observation_io.hpp"
#include "aonav/sim/metrics.hpp"
#include "commands.hpp"
#include "json_output.hpp"

namespace aonav::apps {

using nlohmann::json;

namespace {


std::shared_ptr<const sim::Scene> loadScene(const std::string& source, const sim::MeshLoadParams& load) {
  if (source.empty()) throw InvalidArgument("--scene: required (a mesh file or builtin:K)");
  return sim::Scene::load(source, load);
}

}  // namespace

int runRender(const RenderOptions& o) {
  const bool single = !o.intrinsics.empty() || !o.pose_file.empty() || !o.depth_out.empty();
  if (single) {
    if (o.intrinsics.empty() || o.pose_file.empty() || o.depth_out.empty()) {
      throw InvalidArgument("render: one camera needs --intrinsics, --pose-file and --depth-out together");
    }
    if (!o.out.empty() || !o.agent_pose.empty()) {
      throw InvalidArgument("render: --out/--agent-pose (four views) cannot be combined with --intrinsics");
    }
    requireOutputFile(o.depth_out, "--depth-out", {".png"});
    if (!o.rgb_out.empty()) requireOutputFile(o.rgb_out, "--rgb-out", {".png"});
    const auto k = parseNumbers(o.intrinsics, "--intrinsics \"fx fy cx cy W H\"", 6);
    // W and H are checked as doubles first: casting 1e10 to int is undefined.
    for (const double size : {k[4], k[5]}) {
      if (!(size >= 1.0 && size <= static_cast<double>(kMaxCameraSide) && size == std::floor(size))) {
        throwInvalid("--intrinsics", "\"" + shortPrefix(o.intrinsics) + "\"",
                     "W and H must be whole numbers in [1, " + std::to_string(kMaxCameraSide) + "]");
      }
    }
    CameraIntrinsics intrinsics;
    intrinsics.fx = k[0];
    intrinsics.fy = k[1];
    intrinsics.cx = k[2];
    intrinsics.cy = k[3];
    intrinsics.width = static_cast<int>(k[4]);
    intrinsics.height = static_cast<int>(k[5]);
    try {
      intrinsics.validate();
    } catch (const InvalidArgument& e) {
      throw InvalidArgument("--intrinsics \"" + shortPrefix(o.intrinsics) + "\": " + e.what());
    }
    const Eigen::Isometry3d X_file_C = perception::readPoseMatrix(o.pose_file);
    const auto scene = loadScene(o.scene, o.load);
    const Eigen::Affine3d T = sim::fileToWorld(o.load);
    sim::CameraShot shot;
    shot.camera = CameraModel(intrinsics);
    shot.X_WC.linear() = T.linear() / o.load.scale * X_file_C.linear();
    shot.X_WC.translation() = T * X_file_C.translation();
    const sim::RenderedView view = scene->renderer().render(shot);
    perception::writeDepthPng(view.depth, o.depth_out, 0.001);
    if (!o.rgb_out.empty()) perception::writeRgbPng(view.rgb, o.rgb_out);
    size_t hit = 0;
    for (float d : view.depth.data) hit += std::isfinite(d);
    std::cout << dumpAnswer(json{{"depth", o.depth_out}, {"rgb", o.rgb_out}, {"pixels_with_surface", hit},
                                 {"pixels", view.depth.data.size()}})
              << "\n";
    return 0;
  }
  if (o.out.empty()) throw InvalidArgument("render: give --out DIR (four views) or --intrinsics/--pose-file/--depth-out");
  requireOutputDirectory(o.out, "--out");
  // Options first, then the scene: a bad pose is refused before the mesh is loaded.
  const std::optional<AgentPose> given =
      o.agent_pose.empty() ? std::nullopt : std::optional<AgentPose>(parseAgentPose(o.agent_pose, "--agent-pose"));
  const auto scene = loadScene(o.scene, o.load);
  AgentPose agent;
  if (given) {
    agent = *given;
  } else {
    std::mt19937 rng(o.seed);
    agent = scene->randomAgentPose(rng);
  }
  sim::SimParams params;
  params.view_size = o.view_size;
  params.validate();
  const Observation obs = sim::renderObservation(*scene, agent, params);
  perception::writeObservation(obs, o.out);
  std::cout << dumpAnswer(json{{"out", o.out},
                               {"agent", {agent.p_WB.x(), agent.p_WB.y(), agent.p_WB.z(), agent.yaw}},
                               {"views", {"front", "left", "back", "right"}},
                               {"view_size", o.view_size}})
            << "\n";
  return 0;
}

int runEpisodes(const EpisodesOptions& o) {
  if (!o.info.empty()) {
    const sim::EpisodeSet set = sim::readEpisodes(o.info);
    std::map<std::string, int> scenes;
    std::vector<double> geodesics;
    for (const auto& e : set.episodes) {
      ++scenes[e.scene_id];
      geodesics.push_back(e.geodesic_distance);
    }
    std::sort(geodesics.begin(), geodesics.end());
    double mean = 0;
    for (double g : geodesics) mean += g;
    json info = {{"file", o.info}, {"episodes", set.episodes.size()}, {"scenes", scenes.size()}};
    if (!geodesics.empty()) {
      info["geodesic_m"] = {{"min", geodesics.front()}, {"median", geodesics[geodesics.size() / 2]},
                            {"mean", mean / geodesics.size()}, {"max", geodesics.back()}};
      const auto& first = set.episodes.front();
      info["first"] = {{"episode_id", first.episode_id}, {"scene_id", first.scene_id},
                       {"instruction", first.instruction},
                       {"start", {first.start.p_WB.x(), first.start.p_WB.y(), first.start.p_WB.z(), first.start.yaw}}};
    }
    std::cout << dumpAnswer(info) << "\n";
    return 0;
  }
  if (o.out.empty()) throw InvalidArgument("episodes: give --out E.json.gz to generate, or --info E.json.gz");
  const auto scene = loadScene(o.scene, o.load);
  sim::EpisodeSet set;
  set.episodes = sim::generateEpisodes(*scene, o.gen);
  const std::string ground_truth = sim::writeGeneratedSplit(set, o.out);
  const std::string warning = sim::shortRoutesWarning(set.episodes);
  if (!warning.empty()) std::cerr << "aonav episodes: warning: " << warning << "\n";
  json summary = {{"out", o.out},
                  {"ground_truth", ground_truth},
                  {"episodes", set.episodes.size()},
                  {"scene", scene->id()},
                  {"goal_radius", o.gen.goal_radius},
                  {"short_routes", sim::countShortRoutes(set.episodes)},
                  {"vocabulary_words", sim::InstructionVocabulary::fromSetJson(set.extra_json, o.out)->words().size()}};
  json examples = json::array();
  for (size_t i = 0; i < std::min<size_t>(3, set.episodes.size()); ++i) {
    examples.push_back({{"episode_id", set.episodes[i].episode_id},
                        {"geodesic_distance", set.episodes[i].geodesic_distance},
                        {"instruction", set.episodes[i].instruction}});
  }
  summary["examples"] = examples;
  std::cout << dumpAnswer(summary) << "\n";
  return 0;
}

namespace {
// How far a prediction's first step may lie from the episode's start (m): the agent is placed there.
constexpr double kMaxStartOffset = 0.5;

json metricsJson(const sim::EpisodeMetrics& m) {
  return {{"ne", m.navigation_error}, {"sr", m.success}, {"sr_without_stop", m.success_without_stop},
          {"osr", m.oracle_success}, {"spl", m.spl}, {"ndtw", m.ndtw}, {"sdtw", m.sdtw},
          {"path_length", m.path_length}, {"collisions", m.collisions},
          {"collision_rate", m.collision_rate}, {"steps", m.steps}};
}
}  // namespace

int runMetrics(const MetricsOptions& o) {
  const sim::EpisodeSet set = sim::readEpisodes(o.episodes);
  const std::map<std::string, sim::Trajectory> predictions = sim::readPredictions(o.predictions);
  // Means over no episode would read as SR 0: nothing was measured.
  if (predictions.empty()) throw InvalidArgument(o.predictions + ": no episode (expected {episode_id: [steps...]})");
  std::map<std::string, sim::GroundTruth> gt;
  if (!o.ground_truth.empty()) gt = sim::readGroundTruth(o.ground_truth);
  const auto scene = loadScene(o.scene, o.load);
  const sim::GeodesicFn geodesic = [&](const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
    return scene->navmesh().geodesicDistance(a, b);
  };
  json per_episode = json::object();
  std::vector<sim::EpisodeMetrics> all;
  for (const auto& [id, t] : predictions) {
    const std::string where = o.predictions + ": \"" + shortPrefix(id) + "\"";
    const sim::Episode* episode = set.find(id);
    if (episode == nullptr) throw InvalidArgument(where + ": no such episode in " + o.episodes);
    // VLN-CE's inference records the start pose as the first step: a trajectory that begins
    // elsewhere is another episode's, or was cut, and would be scored as a teleport.
    const double offset = (t.positions.front() - episode->start.p_WB).norm();
    if (offset > kMaxStartOffset) {
      throw InvalidArgument(where + "[0].position: " + std::to_string(offset) + " m from the episode's start (at most " +
                            std::to_string(kMaxStartOffset) + " m: the first step is the start pose)");
    }
    const auto g = gt.find(id);
    const Path3& reference = g != gt.end() ? g->second.locations : episode->reference_path;
    const sim::EpisodeMetrics m = sim::computeMetrics(*episode, t, reference, geodesic);
    // NE is a geodesic distance: a final position the navmesh cannot reach has none, and a JSON
    // answer never holds NaN or null for a number.
    if (!std::isfinite(m.navigation_error)) {
      const Eigen::Vector3d last = zUpToYUp(t.positions.back());
      throw InvalidArgument(where + "[" + std::to_string(t.positions.size() - 1) + "].position = [" +
                            std::to_string(last.x()) + ", " + std::to_string(last.y()) + ", " +
                            std::to_string(last.z()) + "]: no navmesh path from it to the goal of " + o.scene +
                            " (navigation error undefined)");
    }
    const json episode_metrics = metricsJson(m);
    for (const auto& [name, value] : episode_metrics.items()) {
      if (!value.is_number() || !std::isfinite(value.get<double>())) {
        throw InvalidArgument(where + ": metric " + name + " is not finite (" + value.dump() + ")");
      }
    }
    per_episode[id] = episode_metrics;
    all.push_back(m);
  }
  json out = {{"episodes", all.size()},
              {"aggregate", metricsJson(sim::averageMetrics(all))},
              {"per_episode", per_episode},
              {"definitions",
               {{"sr", "STOP called and NE < goal radius (VLN-CE online)"},
                {"sr_without_stop", "NE <= goal radius, no STOP check (VLN-CE offline scripts)"},
                {"ndtw_reference", o.ground_truth.empty() ? "episode reference_path" : "ground-truth locations"}}}};
  std::cout << dumpAnswer(out) << "\n";
  return 0;
}

}  // namespace aonav::apps

// SPDX-License-Identifier: Apache-2.0
#include "sim_commands.hpp"

#include <algorithm>
#include <filesystem>
#include <iostream>
#include <fstream>
#include <map>
#include <optional>
#include <random>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "aonav/common/errors.hpp"
#include "aonav/common/text.hpp"
#include "aonav/evaluation/prediction_metrics.hpp"
#include "aonav/perception/annotation.hpp"
#include "aonav/perception/frame_sequence.hpp"
#include "aonav/perception/observation_io.hpp"
#include "aonav/sim/episode_ids.hpp"
#include "aonav/sim/metrics.hpp"
#include "aonav/sim/scene_catalog.hpp"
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
    std::map<std::string, int> languages;  // RxR-CE's instruction.language; R2R-CE files have none
    for (const auto& e : set.episodes) {
      if (!e.language.empty()) ++languages[e.language];
    }
    if (!languages.empty()) info["languages"] = languages;
    if (!geodesics.empty()) {
      info["geodesic_m"] = {{"min", geodesics.front()}, {"median", geodesics[geodesics.size() / 2]},
                            {"mean", mean / geodesics.size()}, {"max", geodesics.back()}};
      const auto& first = set.episodes.front();
      info["first"] = {{"episode_id", first.episode_id}, {"scene_id", first.scene_id},
                       {"instruction", first.instruction}, {"language", first.language},
                       {"start", {first.start.p_WB.x(), first.start.p_WB.y(), first.start.p_WB.z(), first.start.yaw}}};
    }
    std::cout << dumpAnswer(info) << "\n";
    return 0;
  }
  if (o.out.empty()) throw InvalidArgument("episodes: give --out E.json.gz to generate, or --info E.json.gz");
  const auto scene = loadScene(o.scene, o.load);
  sim::EpisodeSet set;
  set.episodes = sim::generateEpisodes(*scene, o.gen);
  sim::setSceneFrame(set, scene->id(), sim::sceneFrameOf(o.scene, o.load));  // the file says how its scene was loaded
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

int runMetrics(const MetricsOptions& o) {
  std::cout << dumpAnswer(evaluation::scorePredictions(o)) << "\n";
  return 0;
}

}  // namespace aonav::apps

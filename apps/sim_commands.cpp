// SPDX-License-Identifier: Apache-2.0
#include "sim_commands.hpp"

#include <algorithm>
#include <filesystem>
#include <iostream>
#include <fstream>
#include <map>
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
    const auto k = parseNumbers(o.intrinsics, "--intrinsics", 6);
    CameraIntrinsics intrinsics;
    intrinsics.fx = k[0];
    intrinsics.fy = k[1];
    intrinsics.cx = k[2];
    intrinsics.cy = k[3];
    intrinsics.width = static_cast<int>(k[4]);
    intrinsics.height = static_cast<int>(k[5]);
    if (k[4] != intrinsics.width || k[5] != intrinsics.height) {
      throwInvalid("--intrinsics", o.intrinsics, "W and H must be whole numbers");
    }
    intrinsics.validate();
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
    std::cout << json{{"depth", o.depth_out}, {"rgb", o.rgb_out}, {"pixels_with_surface", hit},
                      {"pixels", view.depth.data.size()}}
                     .dump(2)
              << "\n";
    return 0;
  }
  if (o.out.empty()) throw InvalidArgument("render: give --out DIR (four views) or --intrinsics/--pose-file/--depth-out");
  const auto scene = loadScene(o.scene, o.load);
  AgentPose agent;
  if (!o.agent_pose.empty()) {
    const auto p = parseNumbers(o.agent_pose, "--agent-pose", 4);
    agent.p_WB = Eigen::Vector3d(p[0], p[1], p[2]);
    agent.yaw = p[3];
  } else {
    std::mt19937 rng(o.seed);
    agent = scene->randomAgentPose(rng);
  }
  sim::SimParams params;
  params.view_size = o.view_size;
  params.validate();
  const Observation obs = sim::renderObservation(*scene, agent, params);
  perception::writeObservation(obs, o.out);
  std::cout << json{{"out", o.out},
                    {"agent", {agent.p_WB.x(), agent.p_WB.y(), agent.p_WB.z(), agent.yaw}},
                    {"views", {"front", "left", "back", "right"}},
                    {"view_size", o.view_size}}
                   .dump(2)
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
    std::cout << info.dump(2) << "\n";
    return 0;
  }
  if (o.out.empty()) throw InvalidArgument("episodes: give --out E.json.gz to generate, or --info E.json.gz");
  const auto scene = loadScene(o.scene, o.load);
  sim::EpisodeSet set;
  set.episodes = sim::generateEpisodes(*scene, o.gen);
  sim::writeEpisodes(set, o.out);
  json summary = {{"out", o.out}, {"episodes", set.episodes.size()}, {"scene", scene->id()}};
  json examples = json::array();
  for (size_t i = 0; i < std::min<size_t>(3, set.episodes.size()); ++i) {
    examples.push_back({{"episode_id", set.episodes[i].episode_id},
                        {"geodesic_distance", set.episodes[i].geodesic_distance},
                        {"instruction", set.episodes[i].instruction}});
  }
  summary["examples"] = examples;
  std::cout << summary.dump(2) << "\n";
  return 0;
}

namespace {
json metricsJson(const sim::EpisodeMetrics& m) {
  return {{"ne", m.navigation_error}, {"sr", m.success}, {"sr_without_stop", m.success_without_stop},
          {"osr", m.oracle_success}, {"spl", m.spl}, {"ndtw", m.ndtw}, {"sdtw", m.sdtw},
          {"path_length", m.path_length}, {"collisions", m.collisions},
          {"collision_rate", m.collision_rate}, {"steps", m.steps}};
}
}  // namespace

int runMetrics(const MetricsOptions& o) {
  const sim::EpisodeSet set = sim::readEpisodes(o.episodes);
  json pred;
  {
    std::ifstream in(o.predictions);
    if (!in) throw InvalidArgument(o.predictions + ": cannot open predictions");
    try {
      in >> pred;
    } catch (const json::exception& e) {
      throw InvalidArgument(o.predictions + ": not valid JSON: " + e.what());
    }
  }
  if (!pred.is_object()) throw InvalidArgument(o.predictions + ": expected {episode_id: [steps...]}");
  std::map<std::string, sim::GroundTruth> gt;
  if (!o.ground_truth.empty()) gt = sim::readGroundTruth(o.ground_truth);
  const auto scene = loadScene(o.scene, o.load);
  const sim::GeodesicFn geodesic = [&](const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
    return scene->navmesh().geodesicDistance(a, b);
  };
  json per_episode = json::object();
  std::vector<sim::EpisodeMetrics> all;
  for (const auto& [id, steps] : pred.items()) {
    const std::string where = o.predictions + ": \"" + id + "\"";
    const sim::Episode* episode = set.find(id);
    if (episode == nullptr) throw InvalidArgument(where + ": no such episode in " + o.episodes);
    if (!steps.is_array() || steps.empty()) throw InvalidArgument(where + ": expected a non-empty list of steps");
    sim::Trajectory t;
    for (size_t i = 0; i < steps.size(); ++i) {
      const json& s = steps[i];
      if (!s.contains("position") || !s["position"].is_array() || s["position"].size() != 3) {
        throw InvalidArgument(where + "[" + std::to_string(i) + "].position: expected [x, y, z]");
      }
      t.positions.push_back(yUpToZUp({s["position"][0].get<double>(), s["position"][1].get<double>(),
                                      s["position"][2].get<double>()}));
      if (s.value("stop", false)) t.called_stop = true;
      if (s.value("collided", false)) ++t.collisions;
    }
    t.steps = static_cast<int>(steps.size()) - 1;
    const auto g = gt.find(id);
    const Path3& reference = g != gt.end() ? g->second.locations : episode->reference_path;
    const sim::EpisodeMetrics m = sim::computeMetrics(*episode, t, reference, geodesic);
    per_episode[id] = metricsJson(m);
    all.push_back(m);
  }
  json out = {{"episodes", all.size()},
              {"aggregate", metricsJson(sim::averageMetrics(all))},
              {"per_episode", per_episode},
              {"definitions",
               {{"sr", "STOP called and NE < goal radius (VLN-CE online)"},
                {"sr_without_stop", "NE <= goal radius, no STOP check (VLN-CE offline scripts)"},
                {"ndtw_reference", o.ground_truth.empty() ? "episode reference_path" : "ground-truth locations"}}}};
  std::cout << out.dump(2) << "\n";
  return 0;
}

}  // namespace aonav::apps

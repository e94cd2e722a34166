// SPDX-License-Identifier: Apache-2.0
#include <algorithm>
#include <chrono>
#include <cmath>
#include <iomanip>
#include <iostream>
#include <random>
#include <unordered_map>

#include <octomap/OcTree.h>

#include "commands.hpp"
#include <thread>

#include <httplib.h>

#include "aonav/executive/components.hpp"
#include "aonav/executive/proposal_step.hpp"
#include "aonav/llm/llm_client.hpp"
#include "aonav/sim/embree_renderer.hpp"
#include "aonav/sim/environment.hpp"
#include "demo_scene.hpp"
#include "json_output.hpp"

namespace aonav::apps {

namespace {

using Clock = std::chrono::steady_clock;

double msSince(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[v.size() / 2];
}

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const size_t i = static_cast<size_t>(std::ceil(q * static_cast<double>(v.size()))) - 1;
  return v[std::min(i, v.size() - 1)];
}

// Finest-level voxels of a tree: packed key -> occupied.
std::unordered_map<uint64_t, bool> voxels(const octomap::OcTree& tree) {
  std::unordered_map<uint64_t, bool> out;
  const unsigned depth = tree.getTreeDepth();
  for (auto it = tree.begin_leafs(), end = tree.end_leafs(); it != end; ++it) {
    const unsigned span = 1u << (depth - it.getDepth());
    const octomap::OcTreeKey k = it.getKey();
    const unsigned mask = ~(span - 1u);
    const bool occ = tree.isNodeOccupied(*it);
    for (unsigned dx = 0; dx < span; ++dx)
      for (unsigned dy = 0; dy < span; ++dy)
        for (unsigned dz = 0; dz < span; ++dz)
          out[(uint64_t{(k[0] & mask) + dx} << 32) | (uint64_t{(k[1] & mask) + dy} << 16) |
              ((k[2] & mask) + dz)] = occ;
  }
  return out;
}

// The apartment's triangles, each with its own three vertices, mapped onto four 2048^2 textures (one
// per object id modulo 4) by projection along each triangle's dominant normal axis, one image per 2 m:
// a stand-in for a scan's texture atlas. `textured` false gives the same geometry untextured.
sim::TriangleMesh benchTexturedMesh(const sim::TriangleMesh& mesh, bool textured, unsigned seed) {
  sim::TriangleMesh out;
  out.objects = mesh.objects;
  for (size_t t = 0; t < mesh.triangles.size(); ++t) {
    const auto& tri = mesh.triangles[t];
    const Eigen::Vector3f n =
        (mesh.vertices[tri[1]] - mesh.vertices[tri[0]]).cross(mesh.vertices[tri[2]] - mesh.vertices[tri[0]]);
    int axis = 0;
    n.cwiseAbs().maxCoeff(&axis);
    const auto base = static_cast<std::uint32_t>(out.vertices.size());
    for (const std::uint32_t v : tri) {
      const Eigen::Vector3f& p = mesh.vertices[v];
      out.vertices.push_back(p);
      out.colors.push_back(mesh.colors[v]);
      out.uvs.emplace_back(p[(axis + 1) % 3] / 2.0f, p[(axis + 2) % 3] / 2.0f);
    }
    out.triangles.push_back({base, base + 1, base + 2});
    out.triangle_object.push_back(mesh.triangle_object[t]);
    out.triangle_material.push_back(static_cast<std::int32_t>(mesh.triangle_object[t] % 4));
  }
  if (!textured) {
    out.uvs.clear();
    out.triangle_material.clear();
    return out;
  }
  std::mt19937 rng(seed);
  for (int m = 0; m < 4; ++m) {
    auto texture = std::make_shared<sim::Texture>();
    texture->width = texture->height = 2048;
    texture->rgb.resize(3ull * 2048 * 2048);
    for (auto& byte : texture->rgb) byte = static_cast<std::uint8_t>(rng());
    out.materials.push_back({std::move(texture), {1.0f, 1.0f, 1.0f}});
  }
  return out;
}

}  // namespace

int runBench(const BenchOptions& options) {
  const DemoScenario scenario = makeDemoScenario(options.seed);
  const auto views = renderDemoViews(scenario, 512);
  const Eigen::Vector3d origin = views[0].X_WC.translation();
  octomap::Pointcloud cloud;
  for (const auto& view : views) {
    for (int v = 0; v < 512; ++v) {
      for (int u = 0; u < 512; ++u) {
        const float d = view.depth.at(u, v);
        if (!std::isfinite(d) || d <= 0.0f) continue;
        const Eigen::Vector3d p = view.X_WC * view.camera.unproject(u, v, d);
        cloud.push_back(static_cast<float>(p.x()), static_cast<float>(p.y()),
                        static_cast<float>(p.z()));
      }
    }
  }
  const octomap::point3d o(static_cast<float>(origin.x()), static_cast<float>(origin.y()),
                           static_cast<float>(origin.z()));
  perception::OccupancyMapParams params;  // 5 cm, 10 m range, 2 threads
  std::cout << "aonav bench: 4 views of 512x512 (" << cloud.size() << " returns), map "
            << params.resolution << " m, max range " << params.max_range << " m\n";

  // Ours as an executive runs it: one builder per episode, cleared between episodes, so its
  // scratch buffers are warm (the first, cold insertion is reported too). OctoMap allocates its
  // key sets inside every call, so each of its runs is the same.
  std::vector<double> ours_ms, disc_ms;
  auto ours = std::make_unique<perception::OccupancyMapBuilder>(params);
  auto t_cold = Clock::now();
  ours->insertViews(views);
  const double cold_ms = msSince(t_cold);
  std::unique_ptr<octomap::OcTree> reference;
  for (int r = 0; r < options.repeats; ++r) {
    ours->clear();
    auto t0 = Clock::now();
    ours->insertViews(views);
    ours_ms.push_back(msSince(t0));
    auto tree = std::make_unique<octomap::OcTree>(params.resolution);
    t0 = Clock::now();
    tree->insertPointCloud(cloud, o, params.max_range, false, true);
    disc_ms.push_back(msSince(t0));
    reference = std::move(tree);
  }
  double plain_ms = 0.0;
  {
    octomap::OcTree tree(params.resolution);
    const auto t0 = Clock::now();
    tree.insertPointCloud(cloud, o, params.max_range, false, false);
    plain_ms = msSince(t0);
  }
  const auto va = voxels(*reference);
  const auto vb = voxels(ours->tree());
  size_t occ_ref = 0, occ_ours = 0, occ_both = 0, free_ref = 0, free_both = 0;
  for (const auto& [k, occ] : va) (occ ? occ_ref : free_ref)++;
  for (const auto& [k, occ] : vb) {
    if (occ) ++occ_ours;
    const auto it = va.find(k);
    if (it != va.end() && it->second == occ) (occ ? occ_both : free_both)++;
  }
  const double map_ms = median(ours_ms);
  const double disc = median(disc_ms);

  // Swept check against FCL cylinders sampled every 2 cm, on the map just built. Both judge
  // collisions only (unknown space free; ours also walks the floor under the footprint).
  planning::ValidatorParams vp;
  vp.unknown = planning::UnknownSpace::kFree;
  const planning::OctreePathValidator validator(ours->shared(), vp);
  const planning::SampledCylinderChecker sampled(ours->shared(), vp.robot, 0.02);
  std::mt19937 rng(options.seed);
  double x0, y0, z0, x1, y1, z1;
  ours->tree().getMetricMin(x0, y0, z0);
  ours->tree().getMetricMax(x1, y1, z1);
  std::uniform_real_distribution<double> ux(x0 + 0.3, x1 - 0.3), uy(y0 + 0.3, y1 - 0.3);
  std::uniform_real_distribution<double> angle(-kPi, kPi), length(0.5, 3.0);
  std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> segments;
  for (int i = 0; i < 1000; ++i) {
    const Eigen::Vector3d a(ux(rng), uy(rng), 0.0);
    const double th = angle(rng);
    segments.emplace_back(a, a + length(rng) * Eigen::Vector3d(std::cos(th), std::sin(th), 0));
  }
  int ours_hits = 0, sampled_hits = 0, sampled_missed = 0;
  auto t0 = Clock::now();
  std::vector<bool> exact(segments.size());
  for (size_t i = 0; i < segments.size(); ++i) {
    exact[i] = !validator.isSegmentFree(segments[i].first, segments[i].second);
    ours_hits += exact[i];
  }
  const double check_ms = msSince(t0);
  t0 = Clock::now();
  for (size_t i = 0; i < segments.size(); ++i) {
    const bool s = sampled.segmentCollides(segments[i].first, segments[i].second);
    sampled_hits += s;
    sampled_missed += exact[i] && !s;
  }
  const double sampled_ms = msSince(t0);

  // Repairs of straight segments that collide, between free points. The planner itself is measured
  // with unknown space free: this map was seen from one pose, so under the shipped blind_region
  // policy most of these random spans would be refused as unobserved.
  const planning::RepairParams bench_repair;
  const planning::OmplPathRepairer repairer(validator, bench_repair);
  std::vector<double> repair_ms;
  int attempted = 0, solved = 0;
  for (int i = 0; i < 4000 && attempted < 100; ++i) {
    const Eigen::Vector3d a(ux(rng), uy(rng), 0.0), b(ux(rng), uy(rng), 0.0);
    if (!validator.isPointFree(a) || !validator.isPointFree(b)) continue;
    const Path3 path{a, b};
    const planning::PathVerdict verdict = validator.validate(path);
    if (verdict.collision_free) continue;
    ++attempted;
    const planning::RepairResult r = repairer.repair(path, verdict);
    repair_ms.push_back(r.planning_ms);
    solved += r.status == planning::RepairStatus::kRepaired;
  }

  // Four 256x256 RGB-D views of a generated apartment (Embree, 2 threads).
  std::vector<double> render_ms;
  {
    const auto scene = sim::Scene::load("builtin:1");
    std::mt19937 pose_rng(options.seed);
    sim::SimParams sp;
    sp.view_size = 256;
    for (int i = 0; i < 30; ++i) {
      const AgentPose agent = scene->randomAgentPose(pose_rng);
      const auto t = Clock::now();
      const Observation obs = sim::renderObservation(*scene, agent, sp);
      render_ms.push_back(msSince(t));
    }
  }
  const double render_median = median(render_ms);

  // The same four 256^2 views of the apartment textured (bilinear samples of 4 x 2048^2 images) and
  // untextured (the anchor: the same triangles with vertex colours), poses alternating between the two.
  std::vector<double> textured_ms, untextured_ms;
  {
    const auto scene = sim::Scene::load("builtin:1");
    const sim::EmbreeRenderer textured(benchTexturedMesh(scene->mesh(), true, options.seed), 2);
    const sim::EmbreeRenderer untextured(benchTexturedMesh(scene->mesh(), false, options.seed), 2);
    std::mt19937 pose_rng(options.seed);
    const CameraIntrinsics k = CameraIntrinsics::fromHfov(256, 256, kPi / 2);
    for (int i = 0; i < 30; ++i) {
      const AgentPose agent = scene->randomAgentPose(pose_rng);
      std::vector<sim::CameraShot> shots;
      for (ViewDirection v : kAllViews) shots.push_back({CameraModel(k), cameraPoseForView(agent, 1.25, v)});
      auto t = Clock::now();
      textured.render(shots);
      textured_ms.push_back(msSince(t));
      t = Clock::now();
      untextured.render(shots);
      untextured_ms.push_back(msSince(t));
    }
  }
  const double textured_median = median(textured_ms), untextured_median = median(untextured_ms);

  // Four concurrent LLM calls to a local server that answers each in 300 ms.
  double llm_batch_ms = 0.0;
  {
    httplib::Server server;
    server.Post("/v1/chat/completions", [](const httplib::Request&, httplib::Response& res) {
      std::this_thread::sleep_for(std::chrono::milliseconds(300));
      res.set_content(R"({"choices": [{"message": {"content": "{}"}}], "usage": {"prompt_tokens": 1, "completion_tokens": 1}})",
                      "application/json");
    });
    const int port = server.bind_to_any_port("127.0.0.1");
    std::thread thread([&] { server.listen_after_bind(); });
    while (!server.is_running()) std::this_thread::yield();
    llm::ProviderConfig pc;
    pc.base_url = "http://127.0.0.1:" + std::to_string(port) + "/v1";
    pc.model = "bench";
    auto client = llm::makeHttpLlmClient(pc, "");
    std::vector<llm::LlmRequest> batch(4);
    std::vector<double> runs;
    for (int r = 0; r < 3; ++r) {
      const auto t = Clock::now();
      client->completeAll(batch);
      runs.push_back(msSince(t));
    }
    llm_batch_ms = median(runs);
    server.stop();
    thread.join();
  }

  // One proposal step at 4 x 256^2 with the offline proposers: the overhead aonav adds to a step
  // (map update, masks, markers, unprojection, validation, repair, drawing), no model time.
  // Decisions along routes, as in an episode: the first on a fresh map (only its own views),
  // the later ones on the map of every earlier view (the builder reused).
  std::vector<double> first_step_ms, step_ms, step_insert_ms, step_propose_ms;
  {
    const auto scene = sim::Scene::load("builtin:1");
    const executive::AonavConfig config = executive::loadConfig("", {});
    executive::Components parts =
        executive::makeComponents(config, [](const std::string&) { return std::optional<std::string>(); }, scene.get(), {});
    executive::ProposalStep step(*parts.segmenter, config.markers, *parts.low, *parts.high, config.validator,
                                 config.repair, config.safety);
    perception::OccupancyMapBuilder builder(config.map);
    std::mt19937 step_rng(options.seed);
    sim::SimParams sp;
    sp.view_size = 256;
    int route = 0;
    for (int attempt = 0; attempt < 100 && route < 4; ++attempt) {
      const Eigen::Vector3d a = scene->randomNavigablePoint(step_rng), b = scene->randomNavigablePoint(step_rng);
      const auto path = scene->navmesh().shortestPath(a, b);
      if (!path || path->size() < 2 || pathLength(*path) < 3.0) continue;
      ++route;
      builder.clear();
      double along = 0.0;
      for (size_t k = 0; k + 1 < path->size() && along < 6.0; ++k) {
        const Eigen::Vector3d d = (*path)[k + 1] - (*path)[k];
        for (double t = 0.0; t < d.norm(); t += 0.75, along += 0.75) {
          AgentPose agent;
          agent.p_WB = scene->onSurface((*path)[k] + t * d.normalized());
          agent.yaw = std::atan2(d.y(), d.x());
          const Observation obs = sim::renderObservation(*scene, agent, sp);
          const auto started = Clock::now();
          builder.insertViews(perception::depthViewsOf(obs));
          const double insert = msSince(started);
          const executive::StepProposal result = step.run(obs, builder.shared(), "Walk forward and stop.", {}, 0);
          const double ms = msSince(started) - result.llm_seconds * 1e3;
          const bool first = first_step_ms.size() < static_cast<size_t>(route);
          (first ? first_step_ms : step_ms).push_back(ms);
          if (!first) {
            step_insert_ms.push_back(insert);
            step_propose_ms.push_back(ms - insert);
          }
        }
      }
    }
  }
  const double step_median = median(step_ms);
  const double first_step_median = median(first_step_ms);

  const double speed_disc = disc / map_ms;
  const double speed_plain = plain_ms / map_ms;
  const double speed_check = sampled_ms / check_ms;
  std::cout << std::fixed << std::setprecision(2);
  std::cout << "\n| measurement                              | aonav      | anchor      | ratio  |\n"
            << "|------------------------------------------|------------|-------------|--------|\n";
  std::cout << "| map update, 4x512^2 (median of " << options.repeats
            << ", warm) | " << std::setw(7) << map_ms << " ms | " << std::setw(8) << disc
            << " ms | " << std::setw(5) << speed_disc << "x | discretize=true\n";
  std::cout << "| map update, cold (first use of a builder) | " << std::setw(7) << cold_ms
            << " ms | " << std::setw(8) << disc << " ms | " << std::setw(5) << disc / cold_ms
            << "x | discretize=true\n";
  std::cout << "| map update vs insertPointCloud plain     | " << std::setw(7) << map_ms
            << " ms | " << std::setw(8) << plain_ms << " ms | " << std::setw(5) << speed_plain
            << "x | discretize=false\n";
  std::cout << "| swept check, 1000 segments 0.5-3 m       | " << std::setw(7) << check_ms
            << " ms | " << std::setw(8) << sampled_ms << " ms | " << std::setw(5) << speed_check
            << "x | FCL cylinders every 2 cm\n";
  std::cout << "| render 4x256^2, textured vs untextured   | " << std::setw(7) << textured_median << " ms | "
            << std::setw(8) << untextured_median << " ms | " << std::setw(5) << textured_median / untextured_median
            << "x | slowdown; 4 x 2048^2 textures, bilinear\n";
  std::cout << "| repair, p95 per failing segment          | " << std::setw(7)
            << percentile(repair_ms, 0.95) << " ms |             |        | " << solved << "/"
            << attempted << " solved, median " << median(repair_ms) << " ms\n";
  std::cout << "| step overhead, 4x256^2, later decisions  | " << std::setw(7) << step_median
            << " ms |             |        | median of " << step_ms.size() << ": map update "
            << median(step_insert_ms) << " ms + proposal step " << median(step_propose_ms) << " ms\n";
  std::cout << "| step overhead, first decision (cold map) | " << std::setw(7) << first_step_median
            << " ms |             |        | median of " << first_step_ms.size() << "\n\n";
  std::cout << "map agreement with discretize=true: occupied " << occ_both << "/" << occ_ref
            << " (ours " << occ_ours << "), free " << std::setprecision(4)
            << 100.0 * static_cast<double>(free_both) / std::max<size_t>(1, free_ref) << " %\n";
  std::cout << "collisions found: exact sweep " << ours_hits << ", 2 cm samples " << sampled_hits
            << " (missed by samples: " << sampled_missed << ")\n";
  const nlohmann::json line = {
      {"map_ms", map_ms},
      {"map_octomap_discretize_ms", disc},
      {"map_cold_ms", cold_ms},
      {"map_cold_speedup_vs_octomap_discretize", disc / cold_ms},
      {"map_octomap_plain_ms", plain_ms},
      {"map_speedup_vs_octomap_discretize", speed_disc},
      {"map_speedup_vs_octomap_plain", speed_plain},
      {"map_occupied_agreement", static_cast<double>(occ_both) / std::max<size_t>(1, occ_ref)},
      {"map_free_agreement", static_cast<double>(free_both) / std::max<size_t>(1, free_ref)},
      {"check_ms_per_segment", check_ms / 1000.0},
      {"check_speedup_vs_sampled_fcl", speed_check},
      {"check_sampled_missed", sampled_missed},
      {"repair_p95_ms", percentile(repair_ms, 0.95)},
      {"repair_median_ms", median(repair_ms)},
      {"repair_solved_fraction", attempted ? static_cast<double>(solved) / attempted : 0.0},
      {"render_4x256_ms", render_median},
      {"render_textured_4x256_ms", textured_median},
      {"render_untextured_4x256_ms", untextured_median},
      {"render_textured_slowdown", textured_median / untextured_median},
      {"llm_4x300ms_batch_ms", llm_batch_ms},
      {"step_overhead_ms", step_median},
      {"step_overhead_first_decision_ms", first_step_median},
      {"step_map_update_ms", median(step_insert_ms)},
      {"step_proposal_ms", median(step_propose_ms)}};
  std::cout << line.dump() << "\n";
  return 0;
}

}  // namespace aonav::apps

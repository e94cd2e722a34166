// SPDX-License-Identifier: Apache-2.0
#include <random>

#include "aonav/benchmarks/measurements.hpp"
#include "aonav/benchmarks/statistics.hpp"
#include "aonav/llm/llm_client.hpp"
#include "aonav/sim/environment.hpp"
#include "aonav/sim/scene.hpp"
#include "loopback_llm_server.hpp"

namespace aonav::benchmarks {

namespace {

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

RenderFigures measureRendering(unsigned seed, int poses) {
  RenderFigures out;
  const auto scene = sim::Scene::load("builtin:1");
  std::vector<double> scene_ms, textured_ms, untextured_ms;
  {
    std::mt19937 pose_rng(seed);
    sim::SimParams sp;
    sp.view_size = 256;
    for (int i = 0; i < poses; ++i) {
      const AgentPose agent = scene->randomAgentPose(pose_rng);
      const auto t = Clock::now();
      const Observation obs = sim::renderObservation(*scene, agent, sp);
      scene_ms.push_back(msSince(t));
    }
  }
  // Poses alternate between the textured mesh and its untextured anchor.
  const sim::EmbreeRenderer textured(benchTexturedMesh(scene->mesh(), true, seed), 2);
  const sim::EmbreeRenderer untextured(benchTexturedMesh(scene->mesh(), false, seed), 2);
  std::mt19937 pose_rng(seed);
  const CameraIntrinsics k = CameraIntrinsics::fromHfov(256, 256, kPi / 2);
  for (int i = 0; i < poses; ++i) {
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
  out.scene_4x256_ms = median(scene_ms);
  out.textured_4x256_ms = median(textured_ms);
  out.untextured_4x256_ms = median(untextured_ms);
  return out;
}

double measureLlmBatch(int delay_ms, int repeats) {
  const internal::LoopbackLlmServer server(delay_ms, [](const std::string&) { return std::string("{}"); });
  llm::ProviderConfig pc;
  pc.base_url = server.url();
  pc.model = "bench";
  auto client = llm::makeHttpLlmClient(pc, "");
  std::vector<llm::LlmRequest> batch(4);
  std::vector<double> runs;
  for (int r = 0; r < repeats; ++r) {
    const auto t = Clock::now();
    client->completeAll(batch);
    runs.push_back(msSince(t));
  }
  return median(runs);
}

}  // namespace aonav::benchmarks

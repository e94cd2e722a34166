// SPDX-License-Identifier: Apache-2.0
#include "aonav/sim/embree_renderer.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

#include <embree3/rtcore.h>

#include "aonav/common/errors.hpp"
#include "aonav/common/thread_pool.hpp"

namespace aonav::sim {

struct EmbreeRenderer::Impl {
  RTCDevice device = nullptr;
  RTCScene scene = nullptr;
  TriangleMesh mesh;
  std::vector<Eigen::Vector3f> normals;  // unit face normals
  mutable ThreadPool pool;

  explicit Impl(int threads) : pool(threads) {}
  ~Impl() {
    if (scene) rtcReleaseScene(scene);
    if (device) rtcReleaseDevice(device);
  }

  static constexpr int kPacket = 16;

  void shade(const CameraShot& shot, RenderedView& out, int v, int u0, int count,
             const RTCRayHit16& rh) const {
    const CameraIntrinsics& k = shot.camera.intrinsics();
    const bool textured = !mesh.triangle_material.empty();
    for (int i = 0; i < count; ++i) {
      const size_t pixel = static_cast<size_t>(v) * k.width + u0 + i;
      if (rh.hit.geomID[i] == RTC_INVALID_GEOMETRY_ID) {
        out.depth.data[pixel] = std::numeric_limits<float>::infinity();
        out.semantic.data[pixel] = 0;
        for (int c = 0; c < 3; ++c) out.rgb.data[3 * pixel + c] = 0;
        continue;
      }
      // The ray direction is R_WC (x, y, 1): tfar is the camera-frame z, the planar depth.
      out.depth.data[pixel] = rh.ray.tfar[i];
      const unsigned prim = rh.hit.primID[i];
      out.semantic.data[pixel] = mesh.triangle_object[prim];
      const auto& tri = mesh.triangles[prim];
      const float bu = rh.hit.u[i];
      const float bv = rh.hit.v[i];
      const std::int32_t material = textured ? mesh.triangle_material[prim] : -1;
      if (material >= 0) {
        // Unlit, as Habitat renders scans (its default: no lights, flat shading): the texture holds the
        // light of the capture. Texel times the material's factor, at the hit's interpolated coordinates.
        const TexturedMaterial& m = mesh.materials[static_cast<size_t>(material)];
        const Eigen::Vector2f uv =
            (1.0f - bu - bv) * mesh.uvs[tri[0]] + bu * mesh.uvs[tri[1]] + bv * mesh.uvs[tri[2]];
        const Eigen::Vector3f texel = m.texture->sample(uv.x(), uv.y());
        for (int c = 0; c < 3; ++c) {  // rounded to the nearest level
          out.rgb.data[3 * pixel + c] = static_cast<std::uint8_t>(
              std::min(255.0f, std::max(0.0f, texel[c] * m.factor[static_cast<size_t>(c)])) + 0.5f);
        }
        continue;
      }
      const Eigen::Vector3f dir(rh.ray.dir_x[i], rh.ray.dir_y[i], rh.ray.dir_z[i]);
      const float light = 0.35f + 0.65f * std::fabs(normals[prim].dot(dir)) / dir.norm();
      for (int c = 0; c < 3; ++c) {
        const float colour = (1.0f - bu - bv) * mesh.colors[tri[0]][c] + bu * mesh.colors[tri[1]][c] +
                             bv * mesh.colors[tri[2]][c];
        out.rgb.data[3 * pixel + c] =
            static_cast<std::uint8_t>(std::min(255.0f, std::max(0.0f, colour * light)));
      }
    }
  }

  void renderRow(const CameraShot& shot, RenderedView& out, int v) const {
    const CameraIntrinsics& k = shot.camera.intrinsics();
    // d(u, v) = R (x(u), y(v), 1) = x(u) R e_x + R (0, y(v), 1): one column term per pixel.
    const Eigen::Vector3d p00 = shot.camera.unproject(0, v, 1.0);
    const Eigen::Vector3d p10 = shot.camera.unproject(1, v, 1.0);
    const Eigen::Matrix3d R = shot.X_WC.linear();
    const Eigen::Vector3f row = (R * p00).cast<float>();
    const Eigen::Vector3f per_u = (R * (p10 - p00)).cast<float>();
    const Eigen::Vector3f o = shot.X_WC.translation().cast<float>();
    RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    context.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
    for (int u0 = 0; u0 < k.width; u0 += kPacket) {
      const int count = std::min(kPacket, k.width - u0);
      alignas(64) int valid[kPacket];
      alignas(64) RTCRayHit16 rh;
      for (int i = 0; i < kPacket; ++i) {
        valid[i] = i < count ? -1 : 0;
        const Eigen::Vector3f d = row + static_cast<float>(u0 + std::min(i, count - 1)) * per_u;
        rh.ray.org_x[i] = o.x();
        rh.ray.org_y[i] = o.y();
        rh.ray.org_z[i] = o.z();
        rh.ray.dir_x[i] = d.x();
        rh.ray.dir_y[i] = d.y();
        rh.ray.dir_z[i] = d.z();
        rh.ray.tnear[i] = 0.0f;
        rh.ray.tfar[i] = std::numeric_limits<float>::infinity();
        rh.ray.time[i] = 0.0f;
        rh.ray.mask[i] = 0xFFFFFFFFu;
        rh.ray.id[i] = 0;
        rh.ray.flags[i] = 0;
        rh.hit.geomID[i] = RTC_INVALID_GEOMETRY_ID;
        rh.hit.instID[0][i] = RTC_INVALID_GEOMETRY_ID;
      }
      rtcIntersect16(valid, scene, &context, &rh);
      shade(shot, out, v, u0, count, rh);
    }
  }
};

EmbreeRenderer::EmbreeRenderer(const TriangleMesh& mesh, int threads)
    : impl_(std::make_unique<Impl>(threads)) {
  mesh.validate("scene mesh");
  impl_->mesh = mesh;
  impl_->device = rtcNewDevice("threads=1");
  if (impl_->device == nullptr) throw InvalidArgument("embree: cannot create a device");
  impl_->scene = rtcNewScene(impl_->device);
  rtcSetSceneFlags(impl_->scene, RTC_SCENE_FLAG_ROBUST);
  RTCGeometry geometry = rtcNewGeometry(impl_->device, RTC_GEOMETRY_TYPE_TRIANGLE);
  auto* vertices = static_cast<float*>(rtcSetNewGeometryBuffer(
      geometry, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), mesh.vertices.size()));
  for (size_t i = 0; i < mesh.vertices.size(); ++i) {
    std::memcpy(vertices + 3 * i, mesh.vertices[i].data(), 3 * sizeof(float));
  }
  auto* indices = static_cast<unsigned*>(rtcSetNewGeometryBuffer(
      geometry, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(unsigned), mesh.triangles.size()));
  impl_->normals.resize(mesh.triangles.size());
  for (size_t i = 0; i < mesh.triangles.size(); ++i) {
    const auto& t = mesh.triangles[i];
    std::memcpy(indices + 3 * i, t.data(), 3 * sizeof(unsigned));
    const Eigen::Vector3f n =
        (mesh.vertices[t[1]] - mesh.vertices[t[0]]).cross(mesh.vertices[t[2]] - mesh.vertices[t[0]]);
    impl_->normals[i] = n.norm() > 0 ? n.normalized() : Eigen::Vector3f::UnitZ();
  }
  rtcCommitGeometry(geometry);
  rtcAttachGeometry(impl_->scene, geometry);
  rtcReleaseGeometry(geometry);
  rtcCommitScene(impl_->scene);
}

EmbreeRenderer::~EmbreeRenderer() = default;

std::vector<RenderedView> EmbreeRenderer::render(const std::vector<CameraShot>& shots) const {
  std::vector<RenderedView> out(shots.size());
  std::vector<std::pair<size_t, int>> rows;
  for (size_t s = 0; s < shots.size(); ++s) {
    const CameraIntrinsics& k = shots[s].camera.intrinsics();
    out[s].rgb = RgbImage(k.width, k.height, 3, 0);
    out[s].depth = DepthImage(k.width, k.height, 1, 0.0f);
    out[s].semantic = Image<std::uint16_t>(k.width, k.height, 1, 0);
    for (int v = 0; v < k.height; v += 4) rows.emplace_back(s, v);
  }
  impl_->pool.parallelFor(rows.size(), [&](size_t i) {
    const auto [s, v0] = rows[i];
    const int height = shots[s].camera.intrinsics().height;
    for (int v = v0; v < std::min(v0 + 4, height); ++v) impl_->renderRow(shots[s], out[s], v);
  });
  return out;
}

RenderedView EmbreeRenderer::render(const CameraShot& shot) const {
  return std::move(render(std::vector<CameraShot>{shot})[0]);
}

double EmbreeRenderer::castRay(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction,
                               std::uint16_t* object) const {
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  RTCRayHit rh;
  rh.ray.org_x = static_cast<float>(origin.x());
  rh.ray.org_y = static_cast<float>(origin.y());
  rh.ray.org_z = static_cast<float>(origin.z());
  rh.ray.dir_x = static_cast<float>(direction.x());
  rh.ray.dir_y = static_cast<float>(direction.y());
  rh.ray.dir_z = static_cast<float>(direction.z());
  rh.ray.tnear = 0.0f;
  rh.ray.tfar = std::numeric_limits<float>::infinity();
  rh.ray.mask = 0xFFFFFFFFu;
  rh.ray.flags = 0;
  rh.ray.time = 0.0f;
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
  rtcIntersect1(impl_->scene, &context, &rh);
  if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) {
    if (object) *object = 0;
    return std::numeric_limits<double>::infinity();
  }
  if (object) *object = impl_->mesh.triangle_object[rh.hit.primID];
  return rh.ray.tfar * direction.norm();
}

}  // namespace aonav::sim

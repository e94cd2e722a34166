// SPDX-License-Identifier: Apache-2.0
#include "aonav/sim/nav_mesh.hpp"

#include <cmath>
#include <limits>
#include <algorithm>
#include <mutex>
#include <vector>

#include <recastnavigation/DetourNavMesh.h>
#include <recastnavigation/DetourNavMeshBuilder.h>
#include <recastnavigation/DetourNavMeshQuery.h>
#include <recastnavigation/Recast.h>

#include "aonav/common/demand.hpp"
#include "aonav/common/errors.hpp"

namespace aonav::sim {

void NavMeshParams::validate() const {
  requireParam(agent_radius > 0 && agent_radius <= 2, "navmesh.agent_radius", agent_radius, "must be in (0, 2] m");
  requireParam(agent_height > 0 && agent_height <= 5, "navmesh.agent_height", agent_height, "must be in (0, 5] m");
  requireParam(agent_max_climb >= 0 && agent_max_climb <= 2, "navmesh.agent_max_climb", agent_max_climb, "must be in [0, 2] m");
  requireParam(agent_max_slope_deg >= 0 && agent_max_slope_deg < 90, "navmesh.agent_max_slope_deg", agent_max_slope_deg, "must be in [0, 90) deg");
  requireParam(cell_size >= 0.01 && cell_size <= 1, "navmesh.cell_size", cell_size, "must be in [0.01, 1] m");
  requireParam(cell_height >= 0.01 && cell_height <= 1, "navmesh.cell_height", cell_height, "must be in [0.01, 1] m");
  requireParam(region_min_size >= 0, "navmesh.region_min_size", region_min_size, "must be >= 0");
  requireParam(region_merge_size >= 0, "navmesh.region_merge_size", region_merge_size, "must be >= 0");
  requireParam(edge_max_len > 0, "navmesh.edge_max_len", edge_max_len, "must be > 0");
  requireParam(edge_max_error > 0, "navmesh.edge_max_error", edge_max_error, "must be > 0");
}

namespace {

// Recast is y up: R = (x, z, -y) of W.
inline void toRecast(const Eigen::Vector3d& p, float* out) {
  const Eigen::Vector3d r = zUpToYUp(p);
  out[0] = static_cast<float>(r.x());
  out[1] = static_cast<float>(r.y());
  out[2] = static_cast<float>(r.z());
}
inline Eigen::Vector3d fromRecast(const float* r) {
  return yUpToZUp(Eigen::Vector3d(r[0], r[1], r[2]));
}

thread_local std::mt19937* t_rng = nullptr;
float randomUnit() {
  return std::uniform_real_distribution<float>(0.0f, 1.0f)(*t_rng);
}

constexpr int kMaxPolys = 4096;

}  // namespace

constexpr unsigned short kWalkable = 1;
constexpr unsigned short kMainIsland = 2;

struct NavMesh::Impl {
  dtNavMesh* nav = nullptr;
  dtNavMeshQuery* query = nullptr;
  dtQueryFilter filter;       // every walkable polygon
  dtQueryFilter main_filter;  // the largest connected island only (random sampling)

  // Flags the polygons of the largest connected island (by area): tops of tables, beds and roofs
  // are walkable islands that episodes must not start on.
  void markMainIsland() {
    std::vector<dtPolyRef> refs;
    std::vector<double> areas;
    const dtNavMesh* cnav = nav;
    for (int t = 0; t < cnav->getMaxTiles(); ++t) {
      const dtMeshTile* tile = cnav->getTile(t);
      if (tile == nullptr || tile->header == nullptr) continue;
      const dtPolyRef base = cnav->getPolyRefBase(tile);
      for (int i = 0; i < tile->header->polyCount; ++i) {
        const dtPoly& poly = tile->polys[i];
        double area = 0;
        for (int k = 2; k < poly.vertCount; ++k) {
          const float* a = &tile->verts[poly.verts[0] * 3];
          const float* b = &tile->verts[poly.verts[k - 1] * 3];
          const float* c = &tile->verts[poly.verts[k] * 3];
          area += 0.5 * std::fabs((b[0] - a[0]) * (c[2] - a[2]) - (c[0] - a[0]) * (b[2] - a[2]));
        }
        refs.push_back(base | static_cast<dtPolyRef>(i));
        areas.push_back(area);
      }
    }
    std::vector<int> island(refs.size(), -1);
    std::vector<double> island_area;
    auto indexOf = [&](dtPolyRef ref) {
      return static_cast<size_t>(std::lower_bound(refs.begin(), refs.end(), ref) - refs.begin());
    };
    for (size_t seed = 0; seed < refs.size(); ++seed) {
      if (island[seed] >= 0) continue;
      const int id = static_cast<int>(island_area.size());
      island_area.push_back(0.0);
      std::vector<size_t> stack{seed};
      island[seed] = id;
      while (!stack.empty()) {
        const size_t i = stack.back();
        stack.pop_back();
        island_area[static_cast<size_t>(id)] += areas[i];
        const dtMeshTile* tile = nullptr;
        const dtPoly* poly = nullptr;
        cnav->getTileAndPolyByRefUnsafe(refs[i], &tile, &poly);
        for (unsigned l = poly->firstLink; l != DT_NULL_LINK; l = tile->links[l].next) {
          const size_t j = indexOf(tile->links[l].ref);
          if (j < refs.size() && island[j] < 0) {
            island[j] = id;
            stack.push_back(j);
          }
        }
      }
    }
    const int main = static_cast<int>(std::max_element(island_area.begin(), island_area.end()) - island_area.begin());
    for (size_t i = 0; i < refs.size(); ++i) {
      unsigned short flags = 0;
      nav->getPolyFlags(refs[i], &flags);
      if (flags & kWalkable && island[i] == main) nav->setPolyFlags(refs[i], flags | kMainIsland);
    }
  }
  mutable std::mutex mutex;

  ~Impl() {
    dtFreeNavMeshQuery(query);
    dtFreeNavMesh(nav);
  }

  dtPolyRef nearest(const Eigen::Vector3d& p, double radius, float* snapped) const {
    float centre[3];
    toRecast(p, centre);
    const float extents[3] = {static_cast<float>(radius), 1.0f, static_cast<float>(radius)};
    dtPolyRef ref = 0;
    if (dtStatusFailed(query->findNearestPoly(centre, extents, &filter, &ref, snapped))) return 0;
    return ref;
  }
};

NavMesh::NavMesh(const TriangleMesh& mesh, const NavMeshParams& params)
    : params_(params), impl_(std::make_unique<Impl>()) {
  params_.validate();
  mesh.validate("scene mesh");
  std::vector<float> verts(mesh.vertices.size() * 3);
  for (size_t i = 0; i < mesh.vertices.size(); ++i) {
    toRecast(mesh.vertices[i].cast<double>(), &verts[3 * i]);
  }
  std::vector<int> tris(mesh.triangles.size() * 3);
  for (size_t i = 0; i < mesh.triangles.size(); ++i) {
    for (int k = 0; k < 3; ++k) tris[3 * i + k] = static_cast<int>(mesh.triangles[i][k]);
  }
  const int nv = static_cast<int>(mesh.vertices.size());
  const int nt = static_cast<int>(mesh.triangles.size());

  rcConfig cfg{};
  cfg.cs = static_cast<float>(params_.cell_size);
  cfg.ch = static_cast<float>(params_.cell_height);
  cfg.walkableSlopeAngle = static_cast<float>(params_.agent_max_slope_deg);
  cfg.walkableHeight = static_cast<int>(std::ceil(params_.agent_height / cfg.ch));
  cfg.walkableClimb = static_cast<int>(std::floor(params_.agent_max_climb / cfg.ch));
  cfg.walkableRadius = static_cast<int>(std::ceil(params_.agent_radius / cfg.cs));
  cfg.maxEdgeLen = static_cast<int>(params_.edge_max_len / cfg.cs);
  cfg.maxSimplificationError = static_cast<float>(params_.edge_max_error);
  cfg.minRegionArea = static_cast<int>(params_.region_min_size * params_.region_min_size);
  cfg.mergeRegionArea = static_cast<int>(params_.region_merge_size * params_.region_merge_size);
  cfg.maxVertsPerPoly = 6;
  cfg.detailSampleDist =
      params_.detail_sample_dist < 0.9 ? 0.0f : static_cast<float>(params_.cell_size * params_.detail_sample_dist);
  cfg.detailSampleMaxError = static_cast<float>(params_.cell_height * params_.detail_sample_max_error);
  rcCalcBounds(verts.data(), nv, cfg.bmin, cfg.bmax);
  rcCalcGridSize(cfg.bmin, cfg.bmax, cfg.cs, &cfg.width, &cfg.height);
  // A scene without horizontal extent (one wall, a vertical quad) gives a grid without cells, which
  // rcRasterizeTriangles writes past (a segfault): refused before Recast sees it.
  if (cfg.width < 1 || cfg.height < 1) {
    throw InvalidArgument("navmesh: the scene has no horizontal extent (its footprint is " +
                          std::to_string(cfg.bmax[0] - cfg.bmin[0]) + " x " + std::to_string(cfg.bmax[2] - cfg.bmin[2]) +
                          " m, less than one " + std::to_string(params_.cell_size) +
                          " m cell across; is it a walkable indoor mesh, with the right sim.up?)");
  }

  rcContext ctx(false);
  auto fail = [](const std::string& step) {
    throw InvalidArgument("navmesh: Recast failed to " + step +
                          " (is the scene a walkable indoor mesh in metres, z up?)");
  };
  std::unique_ptr<rcHeightfield, void (*)(rcHeightfield*)> solid(rcAllocHeightfield(), rcFreeHeightField);
  if (!rcCreateHeightfield(&ctx, *solid, cfg.width, cfg.height, cfg.bmin, cfg.bmax, cfg.cs, cfg.ch)) {
    fail("create the heightfield");
  }
  std::vector<unsigned char> areas(static_cast<size_t>(nt), 0);
  rcMarkWalkableTriangles(&ctx, cfg.walkableSlopeAngle, verts.data(), nv, tris.data(), nt, areas.data());
  if (!rcRasterizeTriangles(&ctx, verts.data(), nv, tris.data(), areas.data(), nt, *solid, cfg.walkableClimb)) {
    fail("rasterize the triangles");
  }
  rcFilterLowHangingWalkableObstacles(&ctx, cfg.walkableClimb, *solid);
  rcFilterLedgeSpans(&ctx, cfg.walkableHeight, cfg.walkableClimb, *solid);
  rcFilterWalkableLowHeightSpans(&ctx, cfg.walkableHeight, *solid);
  std::unique_ptr<rcCompactHeightfield, void (*)(rcCompactHeightfield*)> chf(rcAllocCompactHeightfield(), rcFreeCompactHeightfield);
  if (!rcBuildCompactHeightfield(&ctx, cfg.walkableHeight, cfg.walkableClimb, *solid, *chf)) {
    fail("build the compact heightfield");
  }
  if (!rcErodeWalkableArea(&ctx, cfg.walkableRadius, *chf)) fail("erode the walkable area");
  if (!rcBuildDistanceField(&ctx, *chf)) fail("build the distance field");
  if (!rcBuildRegions(&ctx, *chf, 0, cfg.minRegionArea, cfg.mergeRegionArea)) fail("build regions");
  std::unique_ptr<rcContourSet, void (*)(rcContourSet*)> cset(rcAllocContourSet(), rcFreeContourSet);
  if (!rcBuildContours(&ctx, *chf, cfg.maxSimplificationError, cfg.maxEdgeLen, *cset)) fail("build contours");
  std::unique_ptr<rcPolyMesh, void (*)(rcPolyMesh*)> pmesh(rcAllocPolyMesh(), rcFreePolyMesh);
  if (!rcBuildPolyMesh(&ctx, *cset, cfg.maxVertsPerPoly, *pmesh)) fail("build the polygon mesh");
  std::unique_ptr<rcPolyMeshDetail, void (*)(rcPolyMeshDetail*)> dmesh(rcAllocPolyMeshDetail(), rcFreePolyMeshDetail);
  if (!rcBuildPolyMeshDetail(&ctx, *pmesh, *chf, cfg.detailSampleDist, cfg.detailSampleMaxError, *dmesh)) {
    fail("build the detail mesh");
  }
  if (pmesh->npolys == 0) throw InvalidArgument("navmesh: the scene has no walkable surface for this agent");
  for (int i = 0; i < pmesh->npolys; ++i) {
    pmesh->flags[i] = pmesh->areas[i] == RC_WALKABLE_AREA ? kWalkable : 0;
  }
  dtNavMeshCreateParams p{};
  p.verts = pmesh->verts;
  p.vertCount = pmesh->nverts;
  p.polys = pmesh->polys;
  p.polyAreas = pmesh->areas;
  p.polyFlags = pmesh->flags;
  p.polyCount = pmesh->npolys;
  p.nvp = pmesh->nvp;
  p.detailMeshes = dmesh->meshes;
  p.detailVerts = dmesh->verts;
  p.detailVertsCount = dmesh->nverts;
  p.detailTris = dmesh->tris;
  p.detailTriCount = dmesh->ntris;
  p.walkableHeight = static_cast<float>(params_.agent_height);
  p.walkableRadius = static_cast<float>(params_.agent_radius);
  p.walkableClimb = static_cast<float>(params_.agent_max_climb);
  rcVcopy(p.bmin, pmesh->bmin);
  rcVcopy(p.bmax, pmesh->bmax);
  p.cs = cfg.cs;
  p.ch = cfg.ch;
  p.buildBvTree = true;
  unsigned char* data = nullptr;
  int size = 0;
  if (!dtCreateNavMeshData(&p, &data, &size)) fail("create Detour data (too many vertices?)");
  impl_->nav = dtAllocNavMesh();
  if (dtStatusFailed(impl_->nav->init(data, size, DT_TILE_FREE_DATA))) {
    dtFree(data);
    fail("initialise Detour");
  }
  impl_->query = dtAllocNavMeshQuery();
  if (dtStatusFailed(impl_->query->init(impl_->nav, 65535))) fail("initialise the Detour query");
  impl_->filter.setIncludeFlags(kWalkable);
  impl_->filter.setExcludeFlags(0);
  impl_->markMainIsland();
  impl_->main_filter.setIncludeFlags(kMainIsland);
  impl_->main_filter.setExcludeFlags(0);
}

NavMesh::~NavMesh() = default;

size_t NavMesh::polygonCount() const {
  const dtNavMesh* nav = impl_->nav;
  size_t count = 0;
  for (int i = 0; i < nav->getMaxTiles(); ++i) {
    const dtMeshTile* tile = nav->getTile(i);
    if (tile != nullptr && tile->header != nullptr) count += static_cast<size_t>(tile->header->polyCount);
  }
  return count;
}

std::optional<Eigen::Vector3d> NavMesh::snap(const Eigen::Vector3d& p, double radius) const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  float snapped[3];
  if (impl_->nearest(p, radius, snapped) == 0) return std::nullopt;
  return fromRecast(snapped);
}

bool NavMesh::isNavigable(const Eigen::Vector3d& p, double tolerance) const {
  const auto s = snap(p, tolerance);
  return s && (s->head<2>() - p.head<2>()).norm() <= tolerance && std::fabs(s->z() - p.z()) <= 0.5;
}

std::optional<Path3> NavMesh::shortestPath(const Eigen::Vector3d& a, const Eigen::Vector3d& b) const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  float sa[3], sb[3];
  const dtPolyRef ra = impl_->nearest(a, 0.5, sa);
  const dtPolyRef rb = impl_->nearest(b, 0.5, sb);
  if (ra == 0 || rb == 0) return std::nullopt;
  std::vector<dtPolyRef> polys(kMaxPolys);
  int count = 0;
  const dtStatus status = impl_->query->findPath(ra, rb, sa, sb, &impl_->filter, polys.data(), &count, kMaxPolys);
  if (dtStatusFailed(status) || count == 0 || (status & DT_PARTIAL_RESULT) || polys[static_cast<size_t>(count) - 1] != rb) {
    return std::nullopt;
  }
  std::vector<float> corners(static_cast<size_t>(kMaxPolys) * 3);
  int corner_count = 0;
  if (dtStatusFailed(impl_->query->findStraightPath(sa, sb, polys.data(), count, corners.data(), nullptr,
                                                    nullptr, &corner_count, kMaxPolys))) {
    return std::nullopt;
  }
  Path3 path;
  for (int i = 0; i < corner_count; ++i) path.push_back(fromRecast(&corners[3 * static_cast<size_t>(i)]));
  return path;
}

double NavMesh::geodesicDistance(const Eigen::Vector3d& a, const Eigen::Vector3d& b) const {
  const auto path = shortestPath(a, b);
  return path ? pathLength(*path) : std::numeric_limits<double>::infinity();
}

Eigen::Vector3d NavMesh::randomPoint(std::mt19937& rng) const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  t_rng = &rng;
  dtPolyRef ref = 0;
  float pt[3];
  const dtStatus status = impl_->query->findRandomPoint(&impl_->main_filter, randomUnit, &ref, pt);
  t_rng = nullptr;
  AONAV_DEMAND(!dtStatusFailed(status), "findRandomPoint on a non-empty navmesh");
  return fromRecast(pt);
}

MoveResult NavMesh::tryStep(const Eigen::Vector3d& from, const Eigen::Vector3d& to, bool allow_sliding) const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  MoveResult result;
  result.position = from;
  float start[3], end[3];
  const dtPolyRef ref = impl_->nearest(from, 0.5, start);
  toRecast(to, end);
  if (ref == 0) {
    result.collided = true;
    return result;
  }
  float out[3];
  dtPolyRef last = ref;
  if (allow_sliding) {
    dtPolyRef visited[16];
    int visited_count = 0;
    impl_->query->moveAlongSurface(ref, start, end, &impl_->filter, out, visited, &visited_count, 16);
    if (visited_count > 0) last = visited[visited_count - 1];
  } else {
    float t = 0.0f;
    float normal[3];
    dtPolyRef path[64];
    int path_count = 0;
    impl_->query->raycast(ref, start, end, &impl_->filter, &t, normal, path, &path_count, 64);
    if (t > 1.0f) t = 1.0f;  // FLT_MAX: no wall before the end
    for (int k = 0; k < 3; ++k) out[k] = start[k] + (end[k] - start[k]) * t;
    if (path_count > 0) last = path[path_count - 1];
  }
  float height = out[1];
  if (dtStatusSucceed(impl_->query->getPolyHeight(last, out, &height))) out[1] = height;
  result.position = fromRecast(out);
  // Horizontal displacements: the agent's z may sit on the true floor, a Recast cell below the
  // navmesh surface, and that offset must not hide a shortened move.
  const double wanted = (to - from).head<2>().squaredNorm();
  const double got = (result.position - from).head<2>().squaredNorm();
  result.collided = got + 1e-5 < wanted;
  return result;
}

}  // namespace aonav::sim

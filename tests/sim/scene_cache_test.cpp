// SPDX-License-Identifier: Apache-2.0
// Scenes loaded on demand, at most sim.max_cached_scenes held, least recently used dropped first.
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "aonav/common/errors.hpp"
#include "aonav/sim/scene_cache.hpp"

namespace aonav::sim {
namespace {

// A 2 m x 2 m floor slab: cheap to build, enough for a Scene.
std::shared_ptr<const Scene> slabScene(const std::string& id) {
  TriangleMesh mesh;
  const auto floor = mesh.addObject({"floor", "", {200, 200, 200}, {}});
  mesh.addBox({0, 0, -0.1}, {2, 2, 0}, floor, {200, 200, 200});
  return std::make_shared<const Scene>(id, std::move(mesh), NavMeshParams{}, 1);
}

// A loader that records every source it is asked for.
struct CountingLoader {
  std::vector<std::string> calls;
  SceneCache::Loader loader() {
    return [this](const std::string& source, const MeshLoadParams& load) {
      calls.push_back(source + (load.up == UpAxis::kY ? "@y" : "@z"));
      return slabScene(source);
    };
  }
};

TEST(SceneCache, LoadsEachSceneOnceWhileItStaysCached) {
  CountingLoader counter;
  SceneCache cache(2, counter.loader());
  const auto a = cache.get("a.glb", {});
  EXPECT_EQ(cache.get("a.glb", {}), a);
  EXPECT_EQ(cache.get("a.glb", {}), a);
  EXPECT_EQ(a->id(), "a.glb");
  EXPECT_EQ(cache.loads(), 1u);
  EXPECT_EQ(counter.calls, std::vector<std::string>{"a.glb@z"});
}

TEST(SceneCache, DropsTheLeastRecentlyUsedSceneWhenFull) {
  CountingLoader counter;
  SceneCache cache(2, counter.loader());
  cache.get("a", {});
  cache.get("b", {});
  cache.get("a", {});  // b is now the least recently used
  cache.get("c", {});  // evicts b
  EXPECT_EQ(cache.size(), 2u);
  cache.get("a", {});  // still cached
  cache.get("c", {});  // still cached
  EXPECT_EQ(cache.loads(), 3u);
  cache.get("b", {});  // loaded again, evicts a (least recently used of a, c)
  cache.get("c", {});
  EXPECT_EQ(cache.loads(), 4u);
  cache.get("a", {});
  EXPECT_EQ(counter.calls, (std::vector<std::string>{"a@z", "b@z", "c@z", "b@z", "a@z"}));
  EXPECT_EQ(cache.size(), 2u);
}

TEST(SceneCache, AOneSceneCacheReloadsOnEveryChangeOfScene) {
  CountingLoader counter;
  SceneCache cache(1, counter.loader());
  for (const char* source : {"a", "a", "b", "b", "a"}) cache.get(source, {});
  EXPECT_EQ(counter.calls, (std::vector<std::string>{"a@z", "b@z", "a@z"}));
  EXPECT_EQ(cache.size(), 1u);
}

TEST(SceneCache, TheSameFileWithAnotherUpAxisOrScaleIsAnotherScene) {
  CountingLoader counter;
  SceneCache cache(4, counter.loader());
  MeshLoadParams y;
  y.up = UpAxis::kY;
  MeshLoadParams inches;
  inches.scale = 0.0254;
  cache.get("a", {});
  cache.get("a", y);
  cache.get("a", inches);
  cache.get("a", y);
  EXPECT_EQ(counter.calls, (std::vector<std::string>{"a@z", "a@y", "a@z"}));
}

TEST(SceneCache, AFailedLoadPropagatesAndIsNotCached) {
  int attempts = 0;
  SceneCache cache(2, [&](const std::string& source, const MeshLoadParams&) -> std::shared_ptr<const Scene> {
    ++attempts;
    if (source == "broken") throw InvalidArgument("broken: not a mesh");
    return slabScene(source);
  });
  EXPECT_THROW(cache.get("broken", {}), InvalidArgument);
  EXPECT_THROW(cache.get("broken", {}), InvalidArgument);
  EXPECT_EQ(attempts, 2);
  EXPECT_EQ(cache.size(), 0u);
}

TEST(SceneCache, ASceneHeldByACallerOutlivesItsEviction) {
  CountingLoader counter;
  SceneCache cache(1, counter.loader());
  const auto a = cache.get("a", {});
  cache.get("b", {});
  EXPECT_EQ(a->id(), "a");  // still valid: the caller's reference keeps it
}

TEST(SceneCache, RefusesABoundOutsideOneToSixtyFourNamingTheKey) {
  for (const int bad : {0, -1, SceneCache::kMaxScenes + 1}) {
    try {
      SceneCache cache(bad);
      ADD_FAILURE() << bad << " accepted";
    } catch (const InvalidArgument& e) {
      EXPECT_NE(std::string(e.what()).find("sim.max_cached_scenes"), std::string::npos) << e.what();
    }
  }
  EXPECT_NO_THROW(SceneCache{SceneCache::kMaxScenes});  // braces: clang reads the parenthesised form as a declaration
}

}  // namespace
}  // namespace aonav::sim

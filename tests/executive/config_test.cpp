// SPDX-License-Identifier: Apache-2.0
#include "aonav/executive/config.hpp"

#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>

#include "aonav/common/errors.hpp"
#include "aonav/sim/environment.hpp"

namespace aonav::executive {
namespace {

namespace fs = std::filesystem;

std::string write(const std::string& name, const std::string& text) {
  const std::string file = (fs::temp_directory_path() / name).string();
  std::ofstream(file) << text;
  return file;
}

std::string errorOf(const std::string& file, const std::vector<std::string>& sets) {
  try {
    loadConfig(file, sets);
  } catch (const InvalidArgument& e) {
    return e.what();
  }
  return "";
}

TEST(Config, TheBuiltInDefaultLoadsWithDocumentedValues) {
  const AonavConfig c = loadConfig("", {});
  EXPECT_DOUBLE_EQ(c.map.resolution, 0.05);
  EXPECT_DOUBLE_EQ(c.validator.robot.radius, 0.1);
  EXPECT_EQ(c.low.provider, "heuristic");
  EXPECT_EQ(c.high.provider, "heuristic");
  EXPECT_EQ(c.safety, SafetyMode::kRepair);
  EXPECT_NE(c.prompts.low_system.find("{{max_waypoints}}"), std::string::npos);
  EXPECT_EQ(c.low.http.prices.count("gemini-1.5-pro"), 1u);
  EXPECT_NE(c.effective_yaml.find("resolution: 0.05"), std::string::npos);
}

TEST(Config, SimUpAutoLoadsHabitatDatasetIdsYUpAndEveryOtherSceneZUp) {
  const AonavConfig c = loadConfig("", {});
  EXPECT_TRUE(c.scene_up_auto);
  EXPECT_EQ(sceneLoadFor(c, "mp3d/17DRP5sb8fy/17DRP5sb8fy.glb").up, sim::UpAxis::kY);
  EXPECT_EQ(sceneLoadFor(c, "data/scene_datasets/hm3d/val/00800-TEEsavR23oF/TEEsavR23oF.basis.glb").up,
            sim::UpAxis::kY);
  EXPECT_EQ(sceneLoadFor(c, "gibson/Allensville.glb").up, sim::UpAxis::kY);
  EXPECT_EQ(sceneLoadFor(c, "/data/replica/room_0/mesh.ply").up, sim::UpAxis::kZ);
  EXPECT_EQ(sceneLoadFor(c, "builtin:1").up, sim::UpAxis::kZ);
  // Given explicitly, the axis holds for every scene, Habitat ids included.
  const AonavConfig z = loadConfig("", {"sim.up=z"});
  EXPECT_FALSE(z.scene_up_auto);
  EXPECT_EQ(sceneLoadFor(z, "mp3d/17DRP5sb8fy/17DRP5sb8fy.glb").up, sim::UpAxis::kZ);
  const AonavConfig y = loadConfig("", {"sim.up=y", "sim.scale=0.01"});
  EXPECT_EQ(sceneLoadFor(y, "/data/replica/room_0/mesh.ply").up, sim::UpAxis::kY);
  EXPECT_DOUBLE_EQ(sceneLoadFor(y, "mp3d/a/a.glb").scale, 0.01);
  const std::string why = errorOf("", {"sim.up=x"});
  EXPECT_NE(why.find("sim.up"), std::string::npos) << why;
  EXPECT_NE(why.find("auto, y or z"), std::string::npos) << why;
}

TEST(Config, ScenesDirAndTheSceneCacheBoundHaveDocumentedDefaultsAndAreChecked) {
  const AonavConfig c = loadConfig("", {});
  EXPECT_EQ(c.scenes_dir, "");
  EXPECT_EQ(c.max_cached_scenes, 2);
  const AonavConfig set = loadConfig("", {"sim.scenes_dir=/data/scene_datasets", "sim.max_cached_scenes=64"});
  EXPECT_EQ(set.scenes_dir, "/data/scene_datasets");
  EXPECT_EQ(set.max_cached_scenes, 64);
  for (const std::string bad : {"0", "65", "-1"}) {
    const std::string why = errorOf("", {"sim.max_cached_scenes=" + bad});
    EXPECT_NE(why.find("sim.max_cached_scenes"), std::string::npos) << bad << ": " << why;
  }
  EXPECT_NE(errorOf("", {"sim.max_cached_scenes=two"}).find("sim.max_cached_scenes"), std::string::npos);
}

// Issue 23: the floor cameras (map only) are on by default (the config's default and SimParams'
// agree); their tilt is given in degrees and checked by name.
TEST(Config, FloorCamerasAreOnByDefaultAndTheirKeysAreChecked) {
  const AonavConfig c = loadConfig("", {});
  EXPECT_TRUE(c.sim.floor_cameras);
  EXPECT_EQ(c.sim.floor_cameras, sim::SimParams{}.floor_cameras);
  EXPECT_NEAR(c.sim.floor_camera_pitch, kPi / 4, 1e-12);
  EXPECT_EQ(c.sim.floor_camera_size, 128);
  const AonavConfig on = loadConfig("", {"sim.floor_cameras=false", "sim.floor_camera_pitch_deg=60", "sim.floor_camera_size=64"});
  EXPECT_FALSE(on.sim.floor_cameras);
  EXPECT_NEAR(on.sim.floor_camera_pitch, kPi / 3, 1e-12);
  EXPECT_EQ(on.sim.floor_camera_size, 64);
  for (const std::string bad : {"sim.floor_camera_pitch_deg=0", "sim.floor_camera_pitch_deg=95", "sim.floor_camera_pitch_deg=nan",
                                "sim.floor_camera_size=8", "sim.floor_cameras=maybe"}) {
    const std::string key = bad.substr(0, bad.find('='));
    EXPECT_NE(errorOf("", {bad}).find(key), std::string::npos) << bad << ": " << errorOf("", {bad});
  }
}

// safety.provisional is off by default, and a provisional path is proven only by the execution
// guard: the setting without the guard is refused by name.
TEST(Config, ProvisionalPathsAreOffByDefaultAndNeedTheGuard) {
  EXPECT_FALSE(loadConfig("", {}).provisional);
  EXPECT_TRUE(loadConfig("", {"safety.provisional=true"}).provisional);
  const std::string e = errorOf("", {"safety.provisional=true", "executive.guard_forward=false"});
  EXPECT_NE(e.find("safety.provisional"), std::string::npos) << e;
  EXPECT_NE(e.find("executive.guard_forward"), std::string::npos) << e;
  EXPECT_NO_THROW(loadConfig("", {"executive.guard_forward=false"})) << "control: the guard alone may be off";
  EXPECT_NE(errorOf("", {"safety.provisional=maybe"}).find("safety.provisional"), std::string::npos);
}

// An unpriced call costs 0 in the accounts, so a cap on spending would never stop the run.
TEST(Config, ABudgetNeedsAPriceForEveryPaidModel) {
  const std::vector<std::string> openai = {"llm.high.provider=openai", "llm.high.base_url=http://127.0.0.1:9/v1",
                                           "llm.high.model=unpriced-model", "llm.budget_usd=5"};
  const std::string why = errorOf("", openai);
  EXPECT_NE(why.find("llm.budget_usd"), std::string::npos) << why;
  EXPECT_NE(why.find("llm.high.model \"unpriced-model\""), std::string::npos) << why;
  std::vector<std::string> priced = openai;
  priced.push_back("llm.prices.unpriced-model={input_per_mtok: 1, output_per_mtok: 2}");
  EXPECT_EQ(errorOf("", priced), "");
  std::vector<std::string> no_cap = openai;
  no_cap.back() = "llm.budget_usd=0";
  EXPECT_EQ(errorOf("", no_cap), "");
}

// Issue 27 item 3: every price is range-checked when the configuration is read, also a price for a
// model no level uses (config --print accepted -1 and 1e308 for one); a valid one still loads.
TEST(Config, EveryPriceIsCheckedEvenOneNoLevelUses) {
  for (const std::string bad : {"-1", "1e308", "1000001", ".nan", ".inf"}) {
    const std::string why = errorOf("", {"llm.prices.unused-model={input_per_mtok: " + bad + ", output_per_mtok: 1}"});
    EXPECT_NE(why.find("llm.prices[\"unused-model\"].input_per_mtok"), std::string::npos) << bad << ": " << why;
  }
  const AonavConfig ok = loadConfig("", {"llm.prices.unused-model={input_per_mtok: 0, output_per_mtok: 1e6}"});
  EXPECT_DOUBLE_EQ(ok.low.http.prices.at("unused-model").output_per_mtok, 1e6);
}

TEST(Config, FileAndSetOverrideInOrder) {
  const std::string file = write("aonav_cfg.yaml", "map:\n  resolution: 0.1\nllm:\n  low:\n    provider: openai\n    base_url: http://127.0.0.1:8000/v1\n");
  const AonavConfig c = loadConfig(file, {"map.resolution=0.08", "safety.mode=check", "llm.prices.my-model={input_per_mtok: 1, output_per_mtok: 2}"});
  EXPECT_DOUBLE_EQ(c.map.resolution, 0.08);
  EXPECT_EQ(c.low.provider, "openai");
  EXPECT_EQ(c.low.http.base_url, "http://127.0.0.1:8000/v1");
  EXPECT_EQ(c.safety, SafetyMode::kCheck);
  EXPECT_DOUBLE_EQ(c.low.http.prices.at("my-model").output_per_mtok, 2.0);
  EXPECT_NE(c.effective_yaml.find("0.08"), std::string::npos);
}

TEST(Config, UnknownKeysAndBadValuesNameTheKeyAndFile) {
  const std::string typo = write("aonav_typo.yaml", "map:\n  resolutoin: 0.1\n");
  const std::string e1 = errorOf(typo, {});
  EXPECT_NE(e1.find("aonav_typo.yaml"), std::string::npos) << e1;
  EXPECT_NE(e1.find("map.resolutoin"), std::string::npos) << e1;
  EXPECT_NE(errorOf("", {"robot.radius=-1"}).find("robot.radius"), std::string::npos);
  EXPECT_NE(errorOf("", {"map.threads=two"}).find("map.threads"), std::string::npos);
  EXPECT_NE(errorOf("", {"llm.low.provider=oracle"}).find("llm.low.provider"), std::string::npos);
  EXPECT_NE(errorOf("", {"nonsense"}).find("--set"), std::string::npos);
  EXPECT_NE(errorOf("", {"map=3"}).find("section"), std::string::npos);
  EXPECT_NE(errorOf("/nonexistent/c.yaml", {}).find("/nonexistent/c.yaml"), std::string::npos);
  const std::string bad = write("aonav_bad.yaml", "map: [1, 2\n");
  EXPECT_NE(errorOf(bad, {}).find("not valid YAML"), std::string::npos);
  EXPECT_NE(errorOf("", {"repair.detour_unknown=avoid"}).find("repair.detour_unknown"), std::string::npos)
      << "the old key is gone (detours follow validator.unknown), and saying so names it";
  EXPECT_NE(errorOf("", {"validator.unknown=sometimes"}).find("validator.unknown"), std::string::npos);
  // A key that is a list (found by aonav_config_yaml_fuzz) is a named error, not an abort.
  const std::string listkey = write("aonav_listkey.yaml", "{[a, b]: 1}\n");
  EXPECT_NE(errorOf(listkey, {}).find("plain text"), std::string::npos);
  EXPECT_NE(errorOf("", {"robot={[a]: 1}"}).find("plain text"), std::string::npos);
  EXPECT_NE(errorOf("", {"validator.floor_band=0"}).find("validator.floor_band"), std::string::npos);
  EXPECT_NE(errorOf("", {"repair.detour_clearance=3"}).find("repair.detour_clearance"), std::string::npos);
  EXPECT_NE(errorOf("", {"repair.max_iterations=-5"}).find("repair.max_iterations"), std::string::npos);
  EXPECT_NE(errorOf("", {"executive.clear_footprint=maybe"}).find("executive.clear_footprint"), std::string::npos);
}

// llm.protocol: aonav by default (the request layout before the key existed), ao-planner on request;
// any other value is refused naming the key and the value (aonav exits 2 with that message).
TEST(Config, TheProtocolIsAonavByDefaultAndABadValueNamesTheKeyAndValue) {
  const AonavConfig c = loadConfig("", {});
  EXPECT_EQ(c.prompts.protocol, llm::Protocol::kAonav);
  EXPECT_NE(c.effective_yaml.find("protocol: aonav"), std::string::npos);
  EXPECT_EQ(loadConfig("", {"llm.protocol=ao-planner"}).prompts.protocol, llm::Protocol::kAoPlanner);
  const std::string e = errorOf("", {"llm.protocol=foo"});
  EXPECT_NE(e.find("llm.protocol = foo: expected aonav or ao-planner"), std::string::npos) << e;
  const std::string long_value = errorOf("", {"llm.protocol=" + std::string(500, 'x')});
  EXPECT_NE(long_value.find("llm.protocol = "), std::string::npos) << long_value;
  EXPECT_LT(long_value.size(), 300u) << "a long value is quoted by a short prefix";
}

// A regression case's config section is checked like a file and names its source.
TEST(Config, YamlTextIsCheckedAndNamesItsSource) {
  const AonavConfig c = configFromYaml("robot: {padding: 0.05}\nvalidator: {unknown: occupied}", "case.yaml: config");
  EXPECT_DOUBLE_EQ(c.validator.robot.padding, 0.05);
  EXPECT_EQ(c.validator.unknown, planning::UnknownSpace::kOccupied);
  EXPECT_EQ(c.repair.max_iterations, 1000) << "the rest is the default";
  EXPECT_EQ(configFromYaml("", "empty").validator.unknown, planning::UnknownSpace::kBlindRegion)
      << "the shipped default fails closed outside the cameras' blind region";
  try {
    configFromYaml("robot: {wheels: 4}", "case.yaml: config");
    ADD_FAILURE() << "no error";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("case.yaml: config"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("robot.wheels"), std::string::npos) << e.what();
  }
}

// Files are bounded before parsing (yaml-cpp holds a node per list item: a 50 MB list took 5 GiB),
// and the limit is fixed because it cannot come from the file itself.
TEST(Config, AFileOverTheFixedSizeLimitIsRefusedBeforeParsingAndNamesTheLimit) {
  std::string list = "map:\n  resolution:\n";
  while (list.size() <= kMaxConfigFileBytes) list += "    - 1\n";
  const std::string big = write("aonav_big.yaml", list);
  const std::string e = errorOf(big, {});
  EXPECT_NE(e.find("aonav_big.yaml"), std::string::npos) << e;
  EXPECT_NE(e.find(std::to_string(kMaxConfigFileBytes)), std::string::npos) << e;
  EXPECT_NE(e.find("fixed"), std::string::npos) << e;
  EXPECT_LT(e.size(), 400u);
  fs::remove(big);
}

TEST(Config, ADirectoryOrADeviceIsRefusedByName) {
  const fs::path dir = fs::temp_directory_path() / "aonav_config_dir";
  fs::create_directories(dir);
  EXPECT_NE(errorOf(dir.string(), {}).find(dir.string()), std::string::npos);
  EXPECT_NE(errorOf("", {"executive.tree=" + dir.string()}).find("executive.tree"), std::string::npos);
  EXPECT_NE(errorOf("", {"llm.prompts.low_user=" + dir.string()}).find("llm.prompts.low_user"), std::string::npos);
  EXPECT_NE(errorOf("/dev/zero", {}).find("/dev/zero"), std::string::npos) << "not read forever";
  fs::remove_all(dir);
}

TEST(Config, BadValuesAreQuotedByAShortPrefixOnly) {
  const std::string huge(20000, 'v');
  for (const std::string& set : {"llm.low.provider=" + huge, "map.zero_depth=" + huge, "safety.mode=" + huge,
                                 "sim.scene=" + huge, "executive.fallback_provider=" + huge, "map." + huge + "=1", huge,
                                 "map.resolution=[" + std::string(5000, '1') + "]"}) {
    const std::string e = errorOf("", {set});
    EXPECT_FALSE(e.empty()) << set.substr(0, 40);
    EXPECT_LT(e.size(), 400u) << e.substr(0, 400);
  }
  std::string list = "[";
  for (int i = 0; i < 20000; ++i) list += "1, ";
  const std::string e = errorOf("", {"robot.radius=" + list + "1]"});
  EXPECT_NE(e.find("a list of 20001 items"), std::string::npos) << e.substr(0, 400);
}

TEST(Config, TheTreeBoundsHaveDocumentedDefaultsAndAreChecked) {
  const AonavConfig c = loadConfig("", {});
  EXPECT_EQ(c.max_ticks_per_step, 10000u);
  EXPECT_EQ(c.max_tree_nodes, 10000u);
  EXPECT_EQ(c.max_transition_log_bytes, 16u << 20);
  const AonavConfig d = loadConfig("", {"executive.max_ticks_per_step=50", "executive.max_tree_nodes=30",
                                        "executive.max_transition_log_bytes=0"});
  EXPECT_EQ(d.max_ticks_per_step, 50u);
  EXPECT_EQ(d.max_tree_nodes, 30u);
  EXPECT_EQ(d.max_transition_log_bytes, 0u);
  EXPECT_NE(errorOf("", {"executive.max_ticks_per_step=0"}).find("executive.max_ticks_per_step = 0"), std::string::npos);
  EXPECT_NE(errorOf("", {"executive.max_tree_nodes=-1"}).find("executive.max_tree_nodes = -1"), std::string::npos);
  EXPECT_NE(errorOf("", {"executive.max_transition_log_bytes=2e99"}).find("executive.max_transition_log_bytes"),
            std::string::npos);
}

}  // namespace
}  // namespace aonav::executive

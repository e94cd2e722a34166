// SPDX-License-Identifier: Apache-2.0
// `aonav propose` never prints or writes the key, whatever its shape, when the server echoes it in
// an error body in JSON escaping (issue 27: a key with '"' survived as `\"...` on stderr and in
// proposal.json). Runs the built aonav as a child against a server on 127.0.0.1.
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "robustness/command_runner.hpp"
#include "support/fake_llm_server.hpp"

namespace aonav {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using testing::CommandResult;
using testing::runAonav;
using testing::ScratchDirectory;

TEST(ProposeCommand, AKeyEchoedJsonEscapedByTheServerIsRedactedEverywhere) {
  ScratchDirectory dir;
  const CommandResult render = runAonav({"render", "--scene", "builtin:2", "--seed", "4", "--view-size", "64", "--out",
                                         dir / "obs"});
  ASSERT_EQ(render.exit_code, 0) << render.describe();
  for (const std::string& key : {std::string("ab\"cd\\ef/gh"), std::string("shortkey"), std::string("k y+z&w")}) {
    testing::FakeLlmServer server;
    server.failEveryRequest(401, json{{"error", {{"message", "invalid key " + key}}}}.dump());  // the key JSON-escaped
    const std::string out = dir / "proposal";
    fs::remove_all(out);
    const CommandResult r = runAonav({"propose", "--observation", dir / "obs", "--instruction", "Walk forward.",
                                      "--out", out, "--set", "llm.low.provider=openai",
                                      "--set", "llm.low.base_url=" + server.openaiUrl(),
                                      "--set", "llm.low.api_key_env=AONAV_TEST_KEY", "--set", "llm.retry.max_attempts=1"},
                                     {}, "", {{"AONAV_TEST_KEY", key}});
    ASSERT_GT(server.requests(), 0) << r.describe();
    EXPECT_NE(r.err.find("invalid key [REDACTED]"), std::string::npos) << "the echo reached stderr: " << r.describe();
    std::vector<std::pair<std::string, std::string>> outputs = {{"stdout", r.out}, {"stderr", r.err}};
    for (const auto& entry : fs::recursive_directory_iterator(out)) {
      if (entry.is_regular_file()) outputs.emplace_back(entry.path().string(), testing::readWholeFile(entry.path()));
    }
    const std::string once = json(key).dump(), twice = json(once).dump();
    for (const auto& [name, text] : outputs) {
      for (const std::string& form : {key, once.substr(1, once.size() - 2), twice.substr(3, twice.size() - 6)}) {
        EXPECT_EQ(text.find(form), std::string::npos) << "key " << key << " as " << form << " in " << name;
      }
    }
  }
}

// The step's validator keeps the map's depth proof, as an episode's does: with it, refusals that no
// depth return explains become provisional (the bound passes them); without it only refusals by
// unobserved space can be. builtin:1 at seeds 2 and 4 (256-px views) hold more provisional
// candidates with the proof than without (one more each: a path refused near a surface).
TEST(ProposeCommand, TheValidatorKeepsTheMapsDepthProof) {
  ScratchDirectory dir;
  for (const std::string seed : {"2", "4"}) {
    const std::string obs = dir / ("obs" + seed);
    const CommandResult render =
        runAonav({"render", "--scene", "builtin:1", "--seed", seed, "--view-size", "256", "--out", obs});
    ASSERT_EQ(render.exit_code, 0) << render.describe();
    int provisional[2] = {0, 0};
    for (const bool proof : {false, true}) {
      const std::string out = dir / ("proposal" + seed + (proof ? "p" : ""));
      const CommandResult r = runAonav({"propose", "--observation", obs, "--instruction", "Walk forward.", "--out", out,
                                        "--set", "safety.provisional=true", "--set",
                                        std::string("map.depth_proof=") + (proof ? "true" : "false")});
      ASSERT_EQ(r.exit_code, 0) << r.describe();
      const json answer = json::parse(testing::readWholeFile(fs::path(out) / "proposal.json"));
      for (const json& c : answer.at("candidates")) {
        provisional[proof] += c.at("provisional").get<bool>();
        if (c.at("provisional").get<bool>()) {
          EXPECT_EQ(c.at("safety"), "provisional");
          EXPECT_FALSE(c.at("raw_verdict").at("collision_free").get<bool>()) << "only a refused path is provisional";
          // config/default.yaml's repair.prefix_min_length: a shorter proven prefix is not offered.
          EXPECT_GE(c.at("proven_prefix_m").get<double>(), 0.5);
        }
      }
    }
    EXPECT_GT(provisional[1], provisional[0]) << "seed " << seed << ": the proof made no candidate provisional";
  }
  // The oracle arm needs the scene mesh's judge, which propose does not give the step: refused.
  const CommandResult oracle = runAonav({"propose", "--observation", dir / "obs2", "--instruction", "Walk forward.",
                                         "--out", dir / "oracle", "--set", "safety.mode=oracle"});
  EXPECT_EQ(oracle.exit_code, 2) << oracle.describe();
  EXPECT_NE(oracle.err.find("safety.mode"), std::string::npos) << oracle.describe();
}

}  // namespace
}  // namespace aonav

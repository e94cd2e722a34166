// SPDX-License-Identifier: Apache-2.0
#include "aonav/sim/episode_generator.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <limits>
#include <random>
#include <regex>
#include <set>
#include <sstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "aonav/common/action.hpp"
#include "aonav/common/errors.hpp"
#include "support/builtin_scenes.hpp"
#include "support/shared_data.hpp"

namespace aonav::sim {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using Words = std::vector<std::string>;
using aonav::testing::builtinScene;

std::set<std::string> keys(const json& object) {
  std::set<std::string> out;
  for (const auto& [key, value] : object.items()) out.insert(key);
  return out;
}

TEST(InstructionTokens, SplitAsHabitatsVocabDictDoes) {
  // Lower case, commas and question marks dropped, punctuation runs kept as tokens, '-' inside words.
  EXPECT_EQ(tokenizeInstruction("Walk down the stairs, turn right, and walk towards a rug. Wait near the S-E door?"),
            (Words{"walk", "down", "the", "stairs", "turn", "right", "and", "walk", "towards", "a", "rug", ".", "wait",
                   "near", "the", "s-e", "door"}));
  // "'s" gets a blank before it, then the apostrophe is a run of its own.
  EXPECT_EQ(tokenizeInstruction("Stop at the man's chair."),
            (Words{"stop", "at", "the", "man", "'", "s", "chair", "."}));
  // A run of punctuation with blanks inside stays one token, stripped at its ends.
  EXPECT_EQ(tokenizeInstruction("labeled \"315\". "), (Words{"labeled", "\"", "315", "\"."}));
  EXPECT_EQ(tokenizeInstruction("Wait . . here"), (Words{"wait", ". .", "here"}));
  EXPECT_TRUE(tokenizeInstruction("  , ? ").empty());
}

TEST(InstructionTokens, ReproduceEveryR2RCeValSeenInstructionsTokens) {
  AONAV_REQUIRE_SHARED_DATA(file, "r2r_ce/val_seen/val_seen.json.gz");
  const EpisodeSet set = readEpisodes(file);
  const auto vocabulary = InstructionVocabulary::fromSetJson(set.extra_json, file);
  ASSERT_TRUE(vocabulary.has_value());
  EXPECT_EQ(vocabulary->words().size(), 2711u);
  EXPECT_EQ(vocabulary->unknownIndex(), 1);
  EXPECT_EQ(vocabulary->padIndex(), 0);
  ASSERT_EQ(set.episodes.size(), 778u);
  for (const Episode& e : set.episodes) {
    ASSERT_EQ(vocabulary->tokens(e.instruction), e.instruction_tokens)
        << "episode " << e.episode_id << ": " << e.instruction;
  }
}

TEST(InstructionVocabulary, BuiltFromInstructionsHasR2RCesSpecialWordsThenTheWordsSorted) {
  const auto vocabulary = InstructionVocabulary::fromInstructions({"Walk past the sofa and stop.", "Turn left."});
  EXPECT_EQ(vocabulary.words(), (Words{"<pad>", "<unk>", "<s>", "</s>", ".", "and", "left", "past", "sofa", "stop",
                                       "the", "turn", "walk"}));
  EXPECT_EQ(vocabulary.tokens("Walk past the sofa and stop."), (std::vector<int>{12, 7, 10, 8, 5, 9, 4}));
  EXPECT_EQ(vocabulary.tokens("Walk into the kitchen"), (std::vector<int>{12, 1, 10, 1})) << "unknown words are <unk>";
  const json doc = json::parse(vocabulary.toJson());
  EXPECT_EQ(keys(doc), (std::set<std::string>{"word_list", "word2idx_dict", "itos", "stoi", "num_vocab", "UNK_INDEX",
                                              "PAD_INDEX"}));
  EXPECT_EQ(doc["num_vocab"], 13);
  EXPECT_EQ(doc["word2idx_dict"]["sofa"], 8);
  EXPECT_EQ(doc["stoi"], doc["word2idx_dict"]);
  EXPECT_EQ(doc["itos"], doc["word_list"]);
  EXPECT_EQ(doc["UNK_INDEX"], 1);
  EXPECT_EQ(doc["PAD_INDEX"], 0);
}

TEST(InstructionVocabulary, RefusesARepeatedWordOrMissingSpecialWordsNamingTheField) {
  try {
    InstructionVocabulary({"<pad>", "<unk>", "a", "a"}, "f.json: instruction_vocab");
    FAIL() << "a repeated word was accepted";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("f.json: instruction_vocab.word_list[3]"), std::string::npos) << e.what();
  }
  EXPECT_THROW(InstructionVocabulary({"<pad>", "a"}), InvalidArgument);
  EXPECT_THROW(InstructionVocabulary::fromSetJson(R"({"instruction_vocab": {"word_list": [1, 2]}})", "f"),
               InvalidArgument);
  EXPECT_FALSE(InstructionVocabulary::fromSetJson(R"({"other": 1})", "f").has_value());
}

// Replays Habitat's actions from a pose: the definition the ground truth must agree with.
Path3 replay(const AgentPose& start, const std::vector<int>& actions, const FollowerParams& params) {
  Path3 out{start.p_WB};
  Eigen::Vector3d p = start.p_WB;
  double yaw = start.yaw;
  for (int a : actions) {
    if (a == static_cast<int>(Action::kTurnLeft)) yaw += params.turn_angle;
    if (a == static_cast<int>(Action::kTurnRight)) yaw -= params.turn_angle;
    if (a == static_cast<int>(Action::kForward)) {
      p += params.forward_step * Eigen::Vector3d(std::cos(yaw), std::sin(yaw), 0);
      out.push_back(p);
    }
  }
  return out;
}

TEST(ReferencePathFollower, StepsAndTurnsAsHabitatAndReplaysToItsLocations) {
  Episode e;
  e.episode_id = "7";
  e.start.yaw = 0;
  e.reference_path = {{0, 0, 0}, {2, 0, 1}, {2, 2, 1}};
  const FollowerParams params;
  const GroundTruth gt = followReferencePath(e, params);
  // Along +x: seven 0.25 m steps reach x = 1.75, within one step of (2, 0). The next point lies at
  // atan2(2, 0.25) = 82.9 deg: six left turns of 15 deg leave 7.1 deg, five would leave 7.9 deg.
  const std::vector<int> first{1, 1, 1, 1, 1, 1, 1, 2, 2, 2, 2, 2, 2, 1};
  ASSERT_GT(gt.actions.size(), first.size());
  EXPECT_EQ(std::vector<int>(gt.actions.begin(), gt.actions.begin() + 14), first);
  EXPECT_EQ(gt.actions.back(), 0) << "ends with STOP";
  EXPECT_EQ(std::count(gt.actions.begin(), gt.actions.end(), 0), 1);
  EXPECT_EQ(gt.forward_steps, std::count(gt.actions.begin(), gt.actions.end(), 1));
  ASSERT_EQ(gt.locations.size(), static_cast<size_t>(gt.forward_steps) + 1) << "the start, then one per step";
  const Path3 replayed = replay(e.start, gt.actions, params);
  ASSERT_EQ(replayed.size(), gt.locations.size());
  for (size_t i = 0; i < replayed.size(); ++i) {
    EXPECT_NEAR((replayed[i] - gt.locations[i]).head<2>().norm(), 0.0, 1e-9) << "location " << i;
  }
  // The height follows the reference path: its first leg climbs 1 m over 2 m.
  EXPECT_NEAR(gt.locations[4].z(), 0.5, 1e-9);
  EXPECT_NEAR(gt.locations.back().z(), 1.0, 1e-9);
  const double stop_within = 0.25 / (2 * std::cos(7.5 * kPi / 180));
  EXPECT_LE((gt.locations.back() - Eigen::Vector3d(2, 2, 1)).head<2>().norm(), stop_within);
}

TEST(ReferencePathFollower, EndsNearTheGoalOfManyRandomRoutesFromAnyHeading) {
  std::mt19937 rng(12);
  std::uniform_real_distribution<double> coordinate(-6, 6), angle(-kPi, kPi);
  const double stop_within = 0.25 / (2 * std::cos(7.5 * kPi / 180));
  for (int sample = 0; sample < 200; ++sample) {
    Episode e;
    e.episode_id = std::to_string(sample);
    e.start.p_WB = {coordinate(rng), coordinate(rng), 0};
    e.start.yaw = angle(rng);
    e.reference_path = {e.start.p_WB};
    for (int k = 0; k < 4; ++k) e.reference_path.push_back({coordinate(rng), coordinate(rng), 0});
    const GroundTruth gt = followReferencePath(e);
    ASSERT_LE((gt.locations.back() - e.reference_path.back()).head<2>().norm(), stop_within) << "sample " << sample;
    const Path3 replayed = replay(e.start, gt.actions, FollowerParams{});
    ASSERT_EQ(replayed.size(), gt.locations.size());
    ASSERT_NEAR((replayed.back() - gt.locations.back()).head<2>().norm(), 0.0, 1e-6) << "sample " << sample;
    // Never more than 12 turns (180 deg) in a row: each aim takes the shorter way round.
    int run = 0;
    for (int a : gt.actions) {
      run = (a == 2 || a == 3) ? run + 1 : 0;
      ASSERT_LE(run, 12) << "sample " << sample;
    }
  }
}

TEST(ReferencePathFollower, RefusesANonFiniteStartOrBadActions) {
  Episode e;
  e.episode_id = "x";
  e.reference_path = {{0, 0, 0}, {1, 0, 0}};
  e.start.yaw = std::nan("");
  EXPECT_THROW(followReferencePath(e), InvalidArgument);
  e.start.yaw = 0;
  FollowerParams bad;
  bad.forward_step = 0;
  EXPECT_THROW(followReferencePath(e, bad), InvalidArgument);
  bad = FollowerParams{};
  bad.turn_angle = kPi;
  EXPECT_THROW(followReferencePath(e, bad), InvalidArgument);
}

TEST(ReferencePathFollower, OnR2RCeValSeenPassesEveryReferencePointAndEndsAtTheLast) {
  AONAV_REQUIRE_SHARED_DATA(file, "r2r_ce/val_seen/val_seen.json.gz");
  AONAV_REQUIRE_SHARED_DATA(gt_file, "r2r_ce/preprocessed_gt/val_seen_gt.json.gz");
  const EpisodeSet set = readEpisodes(file);
  const auto theirs = readGroundTruth(gt_file);
  const double stop_within = 0.25 / (2 * std::cos(7.5 * kPi / 180));
  std::vector<double> ratios;
  for (const Episode& e : set.episodes) {
    const GroundTruth ours = followReferencePath(e);
    ASSERT_LE((ours.locations.back() - e.reference_path.back()).head<2>().norm(), stop_within) << e.episode_id;
    // A point counts as passed once it is within one step.
    for (size_t i = 1; i + 1 < e.reference_path.size(); ++i) {
      double nearest = 1e9;
      for (const auto& p : ours.locations) nearest = std::min(nearest, (p - e.reference_path[i]).head<2>().norm());
      ASSERT_LE(nearest, 0.25 + 1e-9) << "episode " << e.episode_id << " reference_path[" << i << "]";
    }
    ASSERT_EQ(theirs.count(e.episode_id), 1u) << e.episode_id;
    ratios.push_back(static_cast<double>(ours.forward_steps) / theirs.at(e.episode_id).forward_steps);
  }
  // A figure, not a check: R2R-CE's follower passes its points within about 0.4 m and stops 0.3-0.5 m
  // from the goal, ours within 0.25 m and 0.126 m, so ours takes a few more steps.
  std::sort(ratios.begin(), ratios.end());
  std::cout << "forward steps, ours / R2R-CE's over " << ratios.size() << " episodes: min " << ratios.front()
            << ", median " << ratios[ratios.size() / 2] << ", max " << ratios.back() << "\n";
}

TEST(GeneratedSplit, GroundTruthFileIsNamedAsR2RCesBesideItsSplit) {
  EXPECT_EQ(groundTruthFilename("/d/val_seen.json.gz"), "/d/val_seen_gt.json.gz");
  EXPECT_EQ(groundTruthFilename("d/e.json"), "d/e_gt.json");
  EXPECT_EQ(groundTruthFilename("episodes"), "episodes_gt.json.gz");
}

// The keys habitat's VLNEpisode / InstructionData / NavigationGoal take in VLN-CE's VLNCEDatasetV1
// loader (an unknown key is a TypeError there), as R2R-CE's own files carry them.
const std::set<std::string> kEpisodeKeys{"episode_id",     "trajectory_id", "scene_id", "start_position",
                                         "start_rotation", "info",          "goals",    "instruction",
                                         "reference_path"};

TEST(GeneratedSplit, HasExactlyTheKeysVlnCeReadsTokensOfItsVocabularyAndGroundTruthBeside) {
  const auto scene = Scene::load("builtin:3");
  EpisodeGenParams gen;
  gen.count = 5;
  gen.seed = 4;
  EpisodeSet set;
  set.episodes = generateEpisodes(*scene, gen);
  const fs::path dir = fs::temp_directory_path() / "aonav_generated_split";
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string file = (dir / "gen.json.gz").string();
  const std::string gt_file = writeGeneratedSplit(set, file);
  EXPECT_EQ(gt_file, (dir / "gen_gt.json.gz").string());
  ASSERT_TRUE(fs::is_regular_file(gt_file));

  const json doc = json::parse(readMaybeGzip(file));
  EXPECT_EQ(keys(doc), (std::set<std::string>{"episodes", "instruction_vocab"}));
  const json& vocab = doc["instruction_vocab"];
  EXPECT_EQ(keys(vocab), (std::set<std::string>{"word_list", "word2idx_dict", "itos", "stoi", "num_vocab", "UNK_INDEX",
                                                "PAD_INDEX"}));
  const std::vector<std::string> words = vocab["word_list"].get<std::vector<std::string>>();
  EXPECT_EQ(vocab["num_vocab"].get<size_t>(), words.size());
  for (size_t i = 0; i < words.size(); ++i) EXPECT_EQ(vocab["word2idx_dict"][words[i]].get<size_t>(), i);
  ASSERT_EQ(doc["episodes"].size(), 5u);
  for (const json& e : doc["episodes"]) {
    EXPECT_EQ(keys(e), kEpisodeKeys);
    EXPECT_EQ(keys(e["instruction"]), (std::set<std::string>{"instruction_text", "instruction_tokens"}));
    for (const json& g : e["goals"]) EXPECT_EQ(keys(g), (std::set<std::string>{"position", "radius"}));
    // The tokens decode to the instruction's words: generated text is words, commas and a final
    // full stop, so its tokens are its lower-case words and ".".
    const std::string text = e["instruction"]["instruction_text"].get<std::string>();
    std::string spaced;
    for (char c : text) {
      if (c == ',') continue;
      if (c == '.') spaced += " ";
      spaced += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    }
    std::istringstream in(spaced);
    Words expected, decoded;
    for (std::string w; in >> w;) expected.push_back(w);
    for (const json& t : e["instruction"]["instruction_tokens"]) {
      const int index = t.get<int>();
      ASSERT_TRUE(index >= 4 && index < static_cast<int>(words.size())) << "token " << index << " of " << text;
      decoded.push_back(words[static_cast<size_t>(index)]);
    }
    EXPECT_EQ(decoded, expected) << text;
  }

  // The ground truth: R2R-CE's layout, read back, one entry per episode.
  const json gt_doc = json::parse(readMaybeGzip(gt_file));
  for (const auto& [id, entry] : gt_doc.items()) {
    EXPECT_EQ(keys(entry), (std::set<std::string>{"locations", "actions", "forward_steps"})) << id;
  }
  const auto gt = readGroundTruth(gt_file);
  ASSERT_EQ(gt.size(), 5u);
  for (const Episode& e : set.episodes) {
    ASSERT_EQ(gt.count(e.episode_id), 1u) << e.episode_id;
    const GroundTruth& g = gt.at(e.episode_id);
    EXPECT_NEAR((g.locations.front() - e.start.p_WB).norm(), 0.0, 1e-9);
    EXPECT_EQ(g.locations.size(), static_cast<size_t>(g.forward_steps) + 1);
    EXPECT_EQ(g.actions.back(), 0);
    for (size_t i = 1; i < g.locations.size(); ++i) {
      EXPECT_NEAR((g.locations[i] - g.locations[i - 1]).head<2>().norm(), 0.25, 1e-9);
    }
    EXPECT_LE((g.locations.back() - e.goals.front().position).head<2>().norm(), 0.127);
  }
  // The file's own vocabulary is kept, and its tokens come from it: a second write with a set that
  // already holds one reuses it.
  EpisodeSet again = readEpisodes(file);
  again.episodes.front().instruction = "Walk into the zebra.";
  writeGeneratedSplit(again, file);
  const EpisodeSet reread = readEpisodes(file);
  EXPECT_EQ(json::parse(reread.extra_json)["instruction_vocab"]["word_list"].get<Words>(), words);
  EXPECT_EQ(reread.episodes.front().instruction_tokens[3], 1) << "zebra is not in the generated vocabulary";
  fs::remove_all(dir);
}

TEST(GeneratedSplit, CountsRoutesShorterThanTwiceTheGoalRadius) {
  std::vector<Episode> hand(3);
  hand[0].geodesic_distance = 5.9;
  hand[1].geodesic_distance = 6.0;
  hand[2].geodesic_distance = 2.0;
  for (auto& e : hand) e.goals.push_back({Eigen::Vector3d::Zero(), 3.0});
  hand[2].goals.front().radius = 0.5;
  EXPECT_EQ(countShortRoutes(hand), 1u) << "5.9 < 6; 6.0 is not shorter; 2.0 >= 2 x 0.5";
  EXPECT_NE(shortRoutesWarning(hand).find("1 of 3 routes"), std::string::npos) << shortRoutesWarning(hand);

  const auto scene = Scene::load("builtin:3");
  EpisodeGenParams gen;
  gen.count = 6;
  gen.max_geodesic = 10.0;
  gen.goal_radius = 6.0;  // 2 x 6 m is longer than any route of at most 10 m
  const auto wide = generateEpisodes(*scene, gen);
  EXPECT_EQ(countShortRoutes(wide), 6u);
  for (const Episode& e : wide) EXPECT_EQ(e.goals.front().radius, 6.0);
  gen.goal_radius = 1.5;  // 2 x 1.5 m is shorter than any route of at least 4 m
  EXPECT_EQ(countShortRoutes(generateEpisodes(*scene, gen)), 0u);
  EXPECT_TRUE(shortRoutesWarning(generateEpisodes(*scene, gen)).empty());
  for (double bad : {0.0, -1.0, std::nan(""), std::numeric_limits<double>::infinity()}) {
    gen.goal_radius = bad;
    EXPECT_THROW(gen.validate(), InvalidArgument) << bad;
  }
}

TEST(RouteInstructions, CountMetresInTheSingularAndPlural) {
  // A scene without labels describes distances and turns.
  const auto labelled = Scene::load("builtin:1");
  const Scene plain("plain", labelled->mesh(), NavMeshParams{}, 1);
  ASSERT_FALSE(plain.labelled());
  EXPECT_EQ(describeRoute(plain, {{1, 1, 0}, {1.4, 1, 0}}), "Walk forward about 1 metre and stop.");
  EXPECT_EQ(describeRoute(plain, {{1, 1, 0}, {2.2, 1, 0}}), "Walk forward about 1 metre and stop.");
  EXPECT_EQ(describeRoute(plain, {{0, 0, 0}, {2, 0, 0}, {2, 1, 0}}),
            "Walk forward about 2 metres, turn left, walk forward about 1 metre and stop.");
  EXPECT_EQ(describeRoute(plain, {{0, 0, 0}, {3, 0, 0}, {3, -0.45, 0}}),
            "Walk forward about 3 metres, turn right, walk forward about 1 metre and stop.");
}

TEST(RouteInstructions, GeneratedInstructionsAreSentencesThatNameTheGoalObjectOnce) {
  const std::regex twice(R"(walk past the ([a-z ]+) and stop by the \1\.)");
  int to_goal = 0;
  for (unsigned k = 1; k <= 4; ++k) {
    const auto scene = builtinScene(k);
    EpisodeGenParams gen;
    gen.count = 10;
    gen.seed = k;
    for (const Episode& e : generateEpisodes(*scene, gen)) {
      const std::string& text = e.instruction;
      EXPECT_TRUE(std::isupper(static_cast<unsigned char>(text.front()))) << text;
      EXPECT_EQ(text.back(), '.') << text;
      EXPECT_EQ(std::count(text.begin(), text.end(), '.'), 1) << text;
      for (const char* bad : {"  ", " ,", ",,", "1 metres", " the the "}) {
        EXPECT_EQ(text.find(bad), std::string::npos) << "\"" << bad << "\" in " << text;
      }
      EXPECT_FALSE(std::regex_search(text, twice)) << text;
      to_goal += text.find(" and stop there.") != std::string::npos;
    }
  }
  EXPECT_GE(to_goal, 1) << "some route passes its goal object last";
}

TEST(EpisodeGenerator, EpisodesAreReachableInRangeAndDescribed) {
  const auto scene = builtinScene(3);
  EpisodeGenParams gen;
  gen.count = 8;
  gen.seed = 5;
  const auto episodes = generateEpisodes(*scene, gen);
  ASSERT_EQ(episodes.size(), 8u);
  int with_objects = 0;
  for (const Episode& e : episodes) {
    EXPECT_GE(e.geodesic_distance, gen.min_geodesic);
    EXPECT_LE(e.geodesic_distance, gen.max_geodesic);
    EXPECT_NEAR(scene->navmesh().geodesicDistance(e.start.p_WB, e.goals[0].position), e.geodesic_distance, 0.05);
    for (size_t i = 1; i < e.reference_path.size(); ++i) {
      EXPECT_LE((e.reference_path[i] - e.reference_path[i - 1]).norm(), gen.waypoint_spacing + 1e-9);
    }
    EXPECT_FALSE(e.instruction.empty());
    EXPECT_EQ(e.instruction.back(), '.');
    with_objects += e.instruction.find(" the ") != std::string::npos;
  }
  EXPECT_GE(with_objects, 4) << "labelled scenes name objects and rooms";
  // Same seed, same episodes.
  const auto again = generateEpisodes(*scene, gen);
  EXPECT_TRUE(again[3].start.p_WB.isApprox(episodes[3].start.p_WB));
  EXPECT_EQ(again[3].instruction, episodes[3].instruction);
}

TEST(EpisodeGenerator, DescribesTurnsAndObjects) {
  const auto scene = builtinScene(3);
  // A route with a clear left turn.
  const Path3 route{{1, 1, 0}, {4, 1, 0}, {4, 4, 0}};
  const std::string text = describeRoute(*scene, route);
  EXPECT_NE(text.find("turn left"), std::string::npos) << text;
  const Path3 right{{4, 4, 0}, {4, 1, 0}, {7, 1, 0}};
  EXPECT_NE(describeRoute(*scene, right).find("turn left"), std::string::npos);
  const Path3 rturn{{1, 1, 0}, {4, 1, 0}, {4, -2, 0}};
  EXPECT_NE(describeRoute(*scene, rturn).find("turn right"), std::string::npos);
}

}  // namespace
}  // namespace aonav::sim

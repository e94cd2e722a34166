// SPDX-License-Identifier: Apache-2.0
#include "aonav/llm/proposers.hpp"

#include <atomic>
#include <regex>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "aonav/common/errors.hpp"
#include "aonav/resources.hpp"
#include "support/fake_llm_server.hpp"
#include "support/local_provider.hpp"

namespace aonav::llm {
namespace {

using aonav::testing::FakeLlmServer;
using aonav::testing::localProvider;

PromptSet prompts() {
  return {"sys {{max_waypoints}}", "ins={{instruction}} view={{view}} ids={{marker_ids}} max={{max_waypoints}}",
          "high sys", "ins={{instruction}} d={{decision}} h={{history}} c={{candidates}}",
          "{{id}}: in the {{view}} view, ends {{distance_m}} m away at {{bearing_deg}} deg\n", "fix: {{error}}"};
}

// A 3 x 3 grid of floor markers on a 512 view (ids 1..9), marker 0 at the bottom centre.
ViewMarkers grid(ViewDirection view) {
  ViewMarkers vm;
  vm.view = view;
  vm.markers.push_back({0, {256, 511}, Eigen::Vector3d::Zero()});
  int id = 1;
  for (int row = 1; row <= 3; ++row) {
    for (int col = 4; col <= 6; ++col) {
      vm.markers.push_back({id++, Eigen::Vector2d(50 * col, 511 - 50 * row),
                            Eigen::Vector3d(row * 0.8, (5 - col) * 0.4, 0.0)});
    }
  }
  return vm;
}

TEST(LlmLowLevelProposer, AllViewsInOneBatchAndOneRetryWithTheErrorStated) {
  std::atomic<int> calls{0};
  FakeLlmServer server([&](const std::string& user) -> std::string {
    ++calls;
    if (user.find("view=left") != std::string::npos && user.find("fix:") == std::string::npos) {
      return "Sorry, I think the best is to go left.";  // unusable the first time
    }
    return "```json\n{\"Waypoints\": [8], \"Paths\": [[2, 5, 8]]}\n```";
  });
  auto client = makeHttpLlmClient(localProvider(server.openaiUrl(), "m"), "");
  LlmLowLevelProposer proposer(*client, prompts());
  const ViewMarkers front = grid(ViewDirection::kFront), left = grid(ViewDirection::kLeft);
  ViewMarkers back = grid(ViewDirection::kBack);
  back.skipped = true;
  back.skip_reason = "facing a wall";
  const auto results = proposer.propose({{nullptr, &front, nullptr, "png", "go"},
                                         {nullptr, &left, nullptr, "png", "go"},
                                         {nullptr, &back, nullptr, "png", "go"}});
  ASSERT_EQ(results.size(), 3u);
  ASSERT_TRUE(results[0].answer);
  EXPECT_EQ(results[0].answer->paths[0], (std::vector<int>{2, 5, 8}));
  EXPECT_EQ(results[0].account.calls, 1);
  ASSERT_TRUE(results[1].answer) << "recovered on the second request";
  EXPECT_EQ(results[1].account.calls, 2);
  EXPECT_FALSE(results[2].answer);
  EXPECT_EQ(results[2].answer.error().code, "view_skipped");
  EXPECT_EQ(calls.load(), 3);
  EXPECT_NE(server.bodiesSeen()[0].find("ids=1, 2, 3"), std::string::npos);
}

ObservationView viewFor(int size) {
  ObservationView v;
  v.intrinsics = CameraIntrinsics::fromHfov(size, size, kPi / 2);
  return v;
}

TEST(HeuristicLowLevelProposer, ChainsFromTheBottomRowAndInjectsTheConfiguredErrors) {
  const ObservationView view = viewFor(512);
  ViewMarkers vm = grid(ViewDirection::kFront);
  HeuristicProposerParams clean;
  clean.corner_cut_rate = clean.wall_hug_rate = clean.off_floor_rate = 0.0;
  HeuristicLowLevelProposer good(clean);
  const auto r = good.propose({{&view, &vm, nullptr, "", "go"}});
  ASSERT_TRUE(r[0].answer) << r[0].answer.error().message;
  ASSERT_FALSE(r[0].answer->paths.empty());
  for (const auto& path : r[0].answer->paths) {
    EXPECT_LE(path.front(), 3) << "starts on the bottom row";
    EXPECT_GE(path.size(), 2u);
  }
  HeuristicProposerParams sloppy = clean;
  sloppy.corner_cut_rate = 1.0;
  sloppy.off_floor_rate = 1.0;
  vm.markers.push_back({10, {300, 311}, Eigen::Vector3d(2.0, 0.0, 0.75)});  // a table top
  HeuristicLowLevelProposer bad(sloppy);
  const auto e = bad.propose({{&view, &vm, nullptr, "", "go"}});
  ASSERT_TRUE(e[0].answer);
  bool off_floor = false;
  for (int w : e[0].answer->waypoints) off_floor = off_floor || w == 10;
  EXPECT_TRUE(off_floor) << "the raised marker is chosen";
  for (const auto& path : e[0].answer->paths) EXPECT_LE(path.size(), 2u) << "corners cut";
  EXPECT_FALSE(e[0].answer->repairs.empty());
}

Candidate candidate(int id, ViewDirection view, Eigen::Vector3d end) {
  return {id, view, {Eigen::Vector3d::Zero(), end}, "free"};
}

TEST(OraclePathAgent, PicksTheCandidateClosestToTheGoalAndStopsThere) {
  const GeodesicFunction euclid = [](const Eigen::Vector3d& a, const Eigen::Vector3d& b) { return (a - b).norm(); };
  OraclePathAgent oracle(euclid, Eigen::Vector3d(5, 0, 0));
  PathAgentQuery q;
  q.candidates = {candidate(1, ViewDirection::kLeft, {0, 2, 0}), candidate(2, ViewDirection::kFront, {2, 0, 0})};
  const PathChoice c = oracle.choose(q);
  EXPECT_EQ(c.candidate, 2);
  EXPECT_NE(c.thought.find("oracle"), std::string::npos);
  q.agent.p_WB = Eigen::Vector3d(4.5, 0, 0);
  EXPECT_EQ(oracle.choose(q).candidate, -1);
  // Far from the goal with nothing that gets closer: recover, never stop there.
  q.agent.p_WB = Eigen::Vector3d(-5, 0, 0);
  q.candidates = {candidate(1, ViewDirection::kBack, {-8, 0, 0})};
  EXPECT_EQ(oracle.choose(q).candidate, kNoSafeCandidate);
  q.candidates.clear();
  EXPECT_EQ(oracle.choose(q).candidate, kNoSafeCandidate);
  // A detour is charged its extra length: a direct candidate 0.2 m short of a detour's end wins.
  q.agent.p_WB = Eigen::Vector3d::Zero();
  Candidate detour = candidate(1, ViewDirection::kFront, {2.2, 0, 0});
  detour.path = {Eigen::Vector3d::Zero(), {1.1, 1.0, 0}, {2.2, 0, 0}};
  q.candidates = {detour, candidate(2, ViewDirection::kFront, {2.0, 0, 0})};
  EXPECT_EQ(oracle.choose(q).candidate, 2);
  detour.path = {Eigen::Vector3d::Zero(), {1.1, 0.1, 0}, {2.2, 0, 0}};  // a 1 cm detour
  q.candidates = {detour, candidate(2, ViewDirection::kFront, {2.0, 0, 0})};
  EXPECT_EQ(oracle.choose(q).candidate, 1);
}

TEST(HeuristicPathAgent, FollowsTheInstructionsDirectionWords) {
  HeuristicPathAgent agent;
  PathAgentQuery q;
  q.instruction = "Walk past the sofa, turn left into the kitchen and stop by the fridge.";
  q.candidates = {candidate(1, ViewDirection::kFront, {3, 0, 0}), candidate(2, ViewDirection::kLeft, {0, 2, 0}),
                  candidate(3, ViewDirection::kLeft, {0, 1, 0})};
  q.decision = 0;
  EXPECT_EQ(agent.choose(q).candidate, 1);
  q.decision = 1;
  EXPECT_EQ(agent.choose(q).candidate, 2) << "the longest left candidate";
  q.decision = 2;
  EXPECT_EQ(agent.choose(q).candidate, -1);
}

// Found by the hostile-input campaign: "and", "then" or blanks alone left no clause and the agent
// read clauses[0] of an empty list (a segfault in propose and run).
TEST(HeuristicPathAgent, AnInstructionWithoutClausesGoesAheadOnceThenStops) {
  HeuristicPathAgent agent;
  PathAgentQuery q;
  q.candidates = {candidate(1, ViewDirection::kFront, {3, 0, 0}), candidate(2, ViewDirection::kLeft, {0, 2, 0})};
  for (const char* instruction : {"", " ", "\t", "and", "then", "and then"}) {
    q.instruction = instruction;
    q.decision = 0;
    EXPECT_EQ(agent.choose(q).candidate, 1) << "\"" << instruction << "\"";
    q.decision = 1;
    EXPECT_EQ(agent.choose(q).candidate, -1) << "\"" << instruction << "\"";
  }
}

TEST(LlmPathAgent, ParsesRetriesAndFallsBackByAoPlannersRules) {
  std::atomic<int> calls{0};
  std::string mode = "ok";
  FakeLlmServer server([&](const std::string&) -> std::string {
    ++calls;
    if (mode == "ok") return R"({"Thought": "kitchen ahead", "New Planning": "enter", "Action": 2})";
    if (mode == "unknown") return R"({"Thought": "?", "Action": 9})";
    return "I am not sure.";
  });
  auto client = makeHttpLlmClient(localProvider(server.openaiUrl(), "m"), "");
  LlmPathAgent agent(*client, prompts());
  PathAgentQuery q;
  q.instruction = "go to the kitchen";
  q.candidates = {candidate(1, ViewDirection::kFront, {1, 0, 0}), candidate(2, ViewDirection::kLeft, {0, 1, 0})};
  PathChoice c = agent.choose(q);
  EXPECT_EQ(c.candidate, 2);
  EXPECT_EQ(c.thought, "kitchen ahead");
  mode = "unknown";
  c = agent.choose(q);
  EXPECT_EQ(c.candidate, 1) << "an unknown id takes the first candidate";
  EXPECT_EQ(c.account.calls, 2) << "after one retry";
  mode = "prose";
  c = agent.choose(q);
  EXPECT_EQ(c.candidate, -1) << "an unparsable answer stops";
  EXPECT_FALSE(c.notes.empty());
}

// Issue 26: the model sees the candidates numbered 1..k whatever their ids (the executive's ids
// have gaps where the safety layer dropped candidates, which would tell the arms apart), and its
// number is mapped back to the id; a number past k is unknown even when it is some candidate's id.
TEST(LlmPathAgent, TheModelSeesCandidatesNumberedOneToKAndItsNumberIsMappedBackToTheId) {
  std::string action = "2";
  FakeLlmServer server([&](const std::string&) { return R"({"Thought": "t", "Action": )" + action + "}"; });
  auto client = makeHttpLlmClient(localProvider(server.openaiUrl(), "m"), "");
  LlmPathAgent agent(*client, prompts());
  PathAgentQuery q;
  q.instruction = "go to the kitchen";
  q.candidates = {candidate(4, ViewDirection::kFront, {1, 0, 0}), candidate(9, ViewDirection::kLeft, {0, 1, 0}),
                  candidate(17, ViewDirection::kBack, {-1, 0, 0})};
  EXPECT_EQ(agent.choose(q).candidate, 9) << "the second shown";
  const std::string body = server.bodiesSeen().back();
  // The body is JSON: the prompt's newlines are "\n" in it.
  for (const char* line : {"c=1: in the front view", "\\n2: in the left view", "\\n3: in the back view"}) {
    EXPECT_NE(body.find(line), std::string::npos) << line << "\n" << body;
  }
  for (const char* id : {"4: in the", "9: in the", "17: in the"}) EXPECT_EQ(body.find(id), std::string::npos) << id;
  action = "3";
  EXPECT_EQ(agent.choose(q).candidate, 17);
  action = "17";
  const PathChoice unknown = agent.choose(q);
  EXPECT_EQ(unknown.candidate, 4) << "an unknown number takes the first candidate";
  EXPECT_EQ(unknown.account.calls, 2) << "after one retry";
  action = "\"Stop\"";
  EXPECT_EQ(agent.choose(q).candidate, -1);
}

// Issue 26: an offline PathAgent's thought (kept in the history) names the chosen candidate by
// the number a model would be shown, not by its id.
TEST(PathAgents, ThoughtsNameTheShownNumberNotTheId) {
  PathAgentQuery q;
  q.instruction = "Turn left, then stop.";
  q.candidates = {candidate(4, ViewDirection::kFront, {3, 0, 0}), candidate(9, ViewDirection::kLeft, {0, 2, 0})};
  const PathChoice heuristic = HeuristicPathAgent().choose(q);
  EXPECT_EQ(heuristic.candidate, 9);
  EXPECT_NE(heuristic.thought.find("candidate 2"), std::string::npos) << heuristic.thought;
  const GeodesicFunction euclid = [](const Eigen::Vector3d& a, const Eigen::Vector3d& b) { return (a - b).norm(); };
  const PathChoice oracle = OraclePathAgent(euclid, Eigen::Vector3d(0, 5, 0)).choose(q);
  EXPECT_EQ(oracle.candidate, 9);
  EXPECT_NE(oracle.thought.find("candidate 2 leaves"), std::string::npos) << oracle.thought;
}

// Issue 11: a long answer is quoted short in the retry and kept short in the result; failed calls
// are counted with their errors; the query's deadline reaches the client.
TEST(LlmLowLevelProposer, ALongAnswerIsQuotedShortAndFailedCallsAreCounted) {
  FakeLlmServer server([](const std::string&) { return std::string(200000, 'p'); });
  auto client = makeHttpLlmClient(localProvider(server.openaiUrl(), "m"), "");
  LlmLowLevelProposer proposer(*client, prompts());
  const ViewMarkers front = grid(ViewDirection::kFront);
  const auto results = proposer.propose({{nullptr, &front, nullptr, "png", "go"}});
  ASSERT_FALSE(results[0].answer);
  EXPECT_EQ(results[0].answer.error().code, "answer_too_long");
  EXPECT_EQ(results[0].account.calls, 2) << "asked once more";
  ASSERT_EQ(server.bodiesSeen().size(), 2u);
  EXPECT_LT(server.bodiesSeen()[1].size(), 20000u) << "the retry quotes a short prefix";
  EXPECT_LT(results[0].raw_text.size(), kMaxStoredAnswerChars + 100);

  ProviderConfig dead = localProvider("http://127.0.0.1:9/v1", "m");
  dead.retry.max_attempts = 1;
  auto failing = makeHttpLlmClient(dead, "");
  LlmLowLevelProposer offline(*failing, prompts());
  const auto failed = offline.propose({{nullptr, &front, nullptr, "png", "go"}});
  EXPECT_EQ(failed[0].account.calls, 0);
  EXPECT_EQ(failed[0].account.failed_calls, 1);
  ASSERT_EQ(failed[0].account.errors.size(), 1u);
  EXPECT_EQ(failed[0].account.errors[0].rfind("low:front: ", 0), 0u) << failed[0].account.errors[0];
}

TEST(LlmPathAgent, APassedDeadlineMakesNoCallAndIsAFailedCall) {
  FakeLlmServer server([](const std::string&) { return R"({"Action": 1})"; });
  auto client = makeHttpLlmClient(localProvider(server.openaiUrl(), "m"), "");
  LlmPathAgent agent(*client, prompts());
  PathAgentQuery q;
  q.instruction = "go";
  q.candidates = {candidate(1, ViewDirection::kFront, {1, 0, 0})};
  q.deadline = std::chrono::steady_clock::now();
  const PathChoice c = agent.choose(q);
  EXPECT_EQ(server.requests(), 0);
  EXPECT_EQ(c.account.calls, 0);
  EXPECT_EQ(c.account.failed_calls, 1);
  ASSERT_FALSE(c.account.errors.empty());
  EXPECT_NE(c.account.errors[0].find("llm.retry.step_deadline_s"), std::string::npos) << c.account.errors[0];
}

// The prompts shipped in config/prompts/ (what `builtin` means in llm.prompts.*).
PromptSet shippedPrompts() {
  auto text = [](const std::string& name) {
    const std::string* found = resources::find("prompts/" + name);
    if (found == nullptr) throw InvalidArgument("no shipped prompt " + name);
    return *found;
  };
  return {text("low_level_system.txt"), text("low_level_user.txt"), text("high_level_system.txt"),
          text("high_level_user.txt"), text("high_level_candidate.txt"), text("retry.txt")};
}

// The same two candidates as each arm tags them (proposal_step.cpp): off "unchecked", check "free",
// repair "free" for an unchanged path and "repaired" for a repaired one.
PathAgentQuery armQuery(const std::string& first_tag, const std::string& second_tag) {
  PathAgentQuery q;
  q.instruction = "go to the kitchen";
  q.images = {"png-front", "png-left", "png-back", "png-right"};
  q.candidates = {candidate(1, ViewDirection::kFront, {1, 0, 0}), candidate(2, ViewDirection::kLeft, {0, 1, 0})};
  q.candidates[0].safety = first_tag;
  q.candidates[1].safety = second_tag;
  return q;
}

// Issue 12: every arm sends the model the same PathAgent request by default; the arm's tags are
// the prompt folder's choice and appear only with the tagged candidate line.
TEST(LlmPathAgent, TheShippedPromptIsByteIdenticalInEveryArmAndTagsAppearOnlyWhenAsked) {
  FakeLlmServer server([](const std::string&) { return R"({"Thought": "t", "New Planning": "p", "Action": 1})"; });
  auto client = makeHttpLlmClient(localProvider(server.openaiUrl(), "m"), "");
  const std::vector<std::pair<std::string, std::string>> arms = {
      {"unchecked", "unchecked"}, {"free", "free"}, {"free", "repaired"}};
  LlmPathAgent plain(*client, shippedPrompts());
  for (const auto& [first, second] : arms) EXPECT_EQ(plain.choose(armQuery(first, second)).candidate, 1);
  auto bodies = server.bodiesSeen();
  ASSERT_EQ(bodies.size(), 3u);
  EXPECT_EQ(bodies[0], bodies[1]) << "off and check arms";
  EXPECT_EQ(bodies[0], bodies[2]) << "off and repair arms";
  for (const char* said : {"unchecked", "repaired", "(free)", "checked for safety"}) {
    EXPECT_EQ(bodies[0].find(said), std::string::npos) << said;
  }
  // Hand-computed lines: candidate 1 ends 1 m straight ahead, candidate 2 1 m to the left (+90 deg).
  EXPECT_NE(bodies[0].find("1: in the front view, ends 1 m away at 0 deg\\n"
                           "2: in the left view, ends 1 m away at 90 deg\\n"),
            std::string::npos)
      << bodies[0];

  PromptSet tagged = shippedPrompts();
  tagged.high_candidate = *resources::find("prompts/high_level_candidate_tagged.txt");
  LlmPathAgent tagging(*client, tagged);
  for (const auto& [first, second] : arms) tagging.choose(armQuery(first, second));
  bodies = server.bodiesSeen();
  ASSERT_EQ(bodies.size(), 6u);
  EXPECT_NE(bodies[3].find("ends 1 m away at 0 deg (unchecked)\\n"
                           "2: in the left view, ends 1 m away at 90 deg (unchecked)"),
            std::string::npos)
      << bodies[3];
  EXPECT_NE(bodies[4].find("at 90 deg (free)"), std::string::npos) << bodies[4];
  EXPECT_NE(bodies[5].find("at 0 deg (free)\\n2: in the left view, ends 1 m away at 90 deg (repaired)"),
            std::string::npos)
      << bodies[5];
  PromptSet empty = shippedPrompts();
  empty.high_candidate.clear();
  EXPECT_THROW(LlmPathAgent(*client, empty), InvalidArgument);
}

// A query as ProposalStep makes it: four views' images, candidates in the front and left views,
// numbered from `first`, with the episode's earlier plans.
PathAgentQuery viewsQuery(int first, std::vector<std::string> plans) {
  PathAgentQuery q = armQuery("free", "free");
  q.candidates[0].id = 10;
  q.candidates[1].id = 20;
  q.candidates.push_back(candidate(30, ViewDirection::kFront, {2, 0, 0}));
  q.first_number = first;
  q.image_views = {ViewDirection::kFront, ViewDirection::kLeft, ViewDirection::kBack, ViewDirection::kRight};
  q.plans = std::move(plans);
  q.decision = 2;
  return q;
}

// llm.protocol ao-planner (AO-Planner's release, prompt_manager.py and GPT_api.py): every image
// comes after a text label naming its view and the numbers drawn on it, with "detail": "low"; the
// last answer's New Planning is sent as "Previous Planning" (the release's texts before the first
// answer and for an answer without one); the numbers start at first_number and the answer's number
// maps back to the id; the answer's New Planning is returned.
TEST(LlmPathAgent, AoPlannerLabelsEachImageWithItsViewSendsDetailAndThePreviousPlanning) {
  std::string action = "5";
  FakeLlmServer server([&](const std::string&) {
    return R"({"Thought": "t", "New Planning": "then the stairs", "Action": )" + action + "}";
  });
  auto client = makeHttpLlmClient(localProvider(server.openaiUrl(), "m"), "");
  PromptSet ao = shippedPrompts();
  ao.protocol = Protocol::kAoPlanner;
  LlmPathAgent agent(*client, ao);
  EXPECT_EQ(agent.protocol(), Protocol::kAoPlanner);
  const PathChoice c = agent.choose(viewsQuery(4, {"to the hall", "past the sofa"}));
  EXPECT_EQ(c.candidate, 20) << "5 is the second shown (4, 5, 6)";
  ASSERT_TRUE(c.new_planning.has_value());
  EXPECT_EQ(*c.new_planning, "then the stairs");
  const nlohmann::json body = nlohmann::json::parse(server.bodiesSeen().back());
  const nlohmann::json& content = body["messages"][1]["content"];
  ASSERT_EQ(content.size(), 9u) << body.dump();
  const std::string text = content[0]["text"];
  for (const char* line : {"\n4: in the front view", "\n5: in the left view", "\n6: in the front view"}) {
    EXPECT_NE(text.find(line), std::string::npos) << line << "\n" << text;
  }
  EXPECT_EQ(text.find("1: in the"), std::string::npos) << text;
  EXPECT_NE(text.find("\nPrevious Planning: past the sofa"), std::string::npos) << text;
  EXPECT_EQ(text.find("to the hall"), std::string::npos) << "only the last plan, as AO-Planner";
  const std::vector<std::string> labels = {"(front) Locations {4, 6} in Image 0:", "(left) Locations {5} in Image 1:",
                                           "(back) Locations {} in Image 2:", "(right) Locations {} in Image 3:"};
  const std::vector<std::string> pngs = {"png-front", "png-left", "png-back", "png-right"};
  for (size_t i = 0; i < 4; ++i) {
    EXPECT_EQ(content[1 + 2 * i]["type"], "text");
    EXPECT_EQ(content[1 + 2 * i]["text"], labels[i]);
    EXPECT_EQ(content[2 + 2 * i]["image_url"]["detail"], "low");
    EXPECT_EQ(content[2 + 2 * i]["image_url"]["url"], "data:image/png;base64," + base64Encode(pngs[i]));
  }
  agent.choose(viewsQuery(1, {}));
  EXPECT_NE(server.bodiesSeen().back().find("Previous Planning: Navigation has just started, with no planning yet."),
            std::string::npos);
  agent.choose(viewsQuery(1, {"first plan", ""}));
  EXPECT_NE(server.bodiesSeen().back().find("Previous Planning: No planning in last step."), std::string::npos);
  action = "\"Stop\"";
  EXPECT_EQ(agent.choose(viewsQuery(4, {})).candidate, -1);
  action = "1";
  const PathChoice unknown = agent.choose(viewsQuery(4, {}));
  EXPECT_EQ(unknown.candidate, 10) << "1 was not shown: the first candidate (AO-Planner's rule)";
  EXPECT_FALSE(unknown.new_planning.has_value()) << "no usable answer";
  // Gemini: the same labels as text parts, and no detail (it has no such field).
  ProviderConfig g = localProvider(server.geminiUrl(), "m");
  g.provider = "gemini";
  auto gemini = makeHttpLlmClient(g, "");
  action = "4";
  LlmPathAgent(*gemini, ao).choose(viewsQuery(4, {}));
  const std::string gbody = server.bodiesSeen().back();
  const nlohmann::json gdoc = nlohmann::json::parse(gbody);
  const nlohmann::json& parts = gdoc["contents"][0]["parts"];
  ASSERT_EQ(parts.size(), 9u);
  for (size_t i = 0; i < 4; ++i) EXPECT_EQ(parts[1 + 2 * i]["text"], labels[i]);
  EXPECT_EQ(gbody.find("detail"), std::string::npos);
}

// llm.protocol aonav (the default) sends the request built as before the protocol existed, whatever
// the query carries for ao-planner: the user text rendered from the template with the candidates
// 1..k and the images alone, compared with a body built here the old way.
TEST(LlmPathAgent, TheDefaultProtocolSendsTheOldRequest) {
  FakeLlmServer server([](const std::string&) { return R"({"Thought": "t", "New Planning": "p", "Action": 2})"; });
  const ProviderConfig c = localProvider(server.openaiUrl(), "m");
  auto client = makeHttpLlmClient(c, "");
  const PromptSet shipped = shippedPrompts();
  ASSERT_EQ(shipped.protocol, Protocol::kAonav);
  LlmPathAgent agent(*client, shipped);
  EXPECT_EQ(agent.protocol(), Protocol::kAonav);
  PathAgentQuery q = viewsQuery(1, {"a plan"});
  q.history = {"decision 1: candidate 2 (t)"};
  EXPECT_EQ(agent.choose(q).candidate, 20);
  const std::string candidates =
      "1: in the front view, ends 1 m away at 0 deg\n2: in the left view, ends 1 m away at 90 deg\n"
      "3: in the front view, ends 2 m away at 0 deg\n";
  const std::string user = renderTemplate(shipped.high_user, {{"instruction", q.instruction},
                                                              {"decision", "3"},
                                                              {"history", "1. decision 1: candidate 2 (t)"},
                                                              {"candidates", candidates}});
  nlohmann::json content = nlohmann::json::array();
  content.push_back({{"type", "text"}, {"text", user}});
  for (const auto& png : q.images) {
    content.push_back({{"type", "image_url"}, {"image_url", {{"url", "data:image/png;base64," + base64Encode(png)}}}});
  }
  nlohmann::json old = {{"model", c.model},
                        {"messages", {{{"role", "system"}, {"content", shipped.high_system}}, {{"role", "user"}, {"content", content}}}},
                        {"temperature", c.temperature},
                        {"max_tokens", c.max_tokens},
                        {"response_format", {{"type", "json_object"}}}};
  EXPECT_EQ(server.bodiesSeen().back(), old.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace));
}

TEST(Protocol, ParsesItsTwoNamesAndRefusesOthersNamingTheKeyAndValue) {
  EXPECT_EQ(parseProtocol("aonav"), Protocol::kAonav);
  EXPECT_EQ(parseProtocol("ao-planner"), Protocol::kAoPlanner);
  EXPECT_STREQ(toString(Protocol::kAoPlanner), "ao-planner");
  EXPECT_STREQ(toString(Protocol::kAonav), "aonav");
  try {
    parseProtocol("foo");
    FAIL();
  } catch (const InvalidArgument& e) {
    EXPECT_EQ(std::string(e.what()).rfind("llm.protocol = foo: expected aonav or ao-planner", 0), 0u) << e.what();
  }
}

TEST(PromptTemplate, RendersPlaceholdersAndNamesMissingOnes) {
  EXPECT_EQ(renderTemplate("a {{x}} {\"k\": 1} {{y}}", {{"x", "1"}, {"y", "2"}}), "a 1 {\"k\": 1} 2");
  try {
    renderTemplate("{{missing}}", {});
    FAIL();
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("{{missing}}"), std::string::npos);
  }
  EXPECT_THROW(renderTemplate("{{open", {}), InvalidArgument);
}

}  // namespace
}  // namespace aonav::llm

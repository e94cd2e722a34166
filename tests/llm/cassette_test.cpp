// SPDX-License-Identifier: Apache-2.0
#include "aonav/llm/cassette.hpp"

#include <filesystem>
#include <fstream>
#include <memory>
#include <set>
#include <sstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "aonav/common/errors.hpp"
#include "support/fake_llm_server.hpp"
#include "support/local_provider.hpp"

namespace aonav::llm {
namespace {

namespace fs = std::filesystem;
using aonav::testing::FakeLlmServer;
using aonav::testing::localProvider;

LlmRequest ask(const std::string& text, const std::string& image = "img") {
  LlmRequest r;
  r.system = "sys";
  r.user = text;
  r.images = {image};
  r.tag = "low:" + text;
  return r;
}

std::string slurp(const std::string& file) {
  std::ifstream in(file);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// llm.protocol: the key of a request without image labels or detail is the one computed before they
// existed (cassettes recorded under the default protocol still replay); labels and detail are
// part of the key when set (an ao-planner request never replays an answer to another layout).
TEST(Cassette, KeysWithoutLabelsOrDetailAreTheOldOnesAndLabelsAndDetailChangeThem) {
  LlmRequest r = ask("where now?");
  r.images.push_back("img2");
  const nlohmann::json old = {{"identity", "id"}, {"system", r.system}, {"user", r.user},
                              {"image_sha256", {sha256Hex("img"), sha256Hex("img2")}}};
  EXPECT_EQ(cassetteKey("id", r), sha256Hex(old.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace)));
  LlmRequest labelled = r;
  labelled.image_labels = {"(front) Locations {1} in Image 0:", "(left) Locations {} in Image 1:"};
  LlmRequest detailed = r;
  detailed.image_detail = "low";
  LlmRequest relabelled = labelled;
  relabelled.image_labels[1] = "(left) Locations {2} in Image 1:";
  const std::set<std::string> keys = {cassetteKey("id", r), cassetteKey("id", labelled), cassetteKey("id", detailed),
                                      cassetteKey("id", relabelled)};
  EXPECT_EQ(keys.size(), 4u);
}

TEST(Cassette, RecordThenReplayWithoutTheServerAndWithoutTheKey) {
  const std::string file = (fs::temp_directory_path() / "aonav_cassette.jsonl").string();
  fs::remove(file);
  const std::string secret = "sk-super-secret-123";
  std::string identity;
  {
    FakeLlmServer server([](const std::string& u) { return "answer to " + u; });
    auto inner = makeHttpLlmClient(localProvider(server.openaiUrl(), "local-model"), secret);
    identity = inner->describe();
    CassetteClient rec(std::move(inner), identity, file, CassetteMode::kRecord);
    const auto r = rec.completeAll({ask("one"), ask("two")});
    ASSERT_TRUE(r[0] && r[1]);
    EXPECT_FALSE(r[0]->from_cassette);
    EXPECT_EQ(server.requests(), 2);
  }
  EXPECT_EQ(slurp(file).find(secret), std::string::npos) << "the API key never reaches the cassette";
  EXPECT_EQ(slurp(file).find("Authorization"), std::string::npos);
  CassetteClient replay(nullptr, identity, file, CassetteMode::kReplay);
  EXPECT_EQ(replay.size(), 2u);
  const auto r = replay.completeAll({ask("two"), ask("one")});
  ASSERT_TRUE(r[0] && r[1]);
  EXPECT_EQ(r[0]->text, "answer to two");
  EXPECT_TRUE(r[1]->from_cassette);
  // Any change to the request (text, image, model) is a miss that names the request.
  const auto miss = replay.completeAll({ask("one", "other image")});
  ASSERT_FALSE(miss[0]);
  EXPECT_EQ(miss[0].error().code, "replay_miss");
  EXPECT_NE(miss[0].error().message.find("low:one"), std::string::npos);
  CassetteClient other_model(nullptr, "{\"model\": \"x\"}", file, CassetteMode::kReplay);
  EXPECT_FALSE(other_model.complete(ask("one")));
  fs::remove(file);
}

TEST(Cassette, ReplayOrRecordCallsOnlyForMissesAndSurvivesATornLine) {
  const std::string file = (fs::temp_directory_path() / "aonav_cassette2.jsonl").string();
  fs::remove(file);
  FakeLlmServer server([](const std::string& u) { return "a:" + u; });
  auto make = [&] {
    auto inner = makeHttpLlmClient(localProvider(server.openaiUrl(), "local-model"), "");
    const std::string id = inner->describe();
    return std::make_unique<CassetteClient>(std::move(inner), id, file, CassetteMode::kReplayOrRecord);
  };
  make()->completeAll({ask("x")});
  EXPECT_EQ(server.requests(), 1);
  std::ofstream(file, std::ios::app) << "{\"key\": \"torn";  // a run killed mid-write
  auto again = make();
  const auto r = again->completeAll({ask("x"), ask("y")});
  ASSERT_TRUE(r[0] && r[1]);
  EXPECT_TRUE(r[0]->from_cassette);
  EXPECT_FALSE(r[1]->from_cassette);
  EXPECT_EQ(server.requests(), 2) << "only the miss reached the server";
  const auto reloaded = make();
  EXPECT_EQ(reloaded->size(), 2u) << "the line after the torn one is intact";
  EXPECT_EQ(reloaded->skippedLines(), 1u);
  fs::remove(file);
  EXPECT_THROW(CassetteClient(nullptr, "id", "/nonexistent/c.jsonl", CassetteMode::kReplay), InvalidArgument);
  EXPECT_THROW(parseCassetteMode("sometimes"), InvalidArgument);
}


// Issue 11: cassette lines and files are bounded, and a failed append is an error naming the file.
TEST(Cassette, AnExchangeBeyondTheLineLimitIsNotRecordedButAnError) {
  const std::string file = (fs::temp_directory_path() / "aonav_cassette_limit.jsonl").string();
  fs::remove(file);
  FakeLlmServer server([](const std::string& u) { return u == "long" ? std::string(5000, 'l') : std::string("ok"); });
  auto inner = makeHttpLlmClient(localProvider(server.openaiUrl(), "local-model"), "");
  const std::string id = inner->describe();
  CassetteLimits limits;
  limits.max_line_bytes = 2048;
  CassetteClient rec(std::move(inner), id, file, CassetteMode::kRecord, limits);
  const auto r = rec.completeAll({ask("long"), ask("short")});
  ASSERT_FALSE(r[0]);
  EXPECT_EQ(r[0].error().code, "cassette_line_too_large");
  EXPECT_NE(r[0].error().message.find(file), std::string::npos) << r[0].error().message;
  EXPECT_NE(r[0].error().message.find("llm.cassette.max_line_bytes = 2048"), std::string::npos);
  ASSERT_TRUE(r[1]) << "the other exchange is recorded";
  EXPECT_EQ(CassetteClient(nullptr, id, file, CassetteMode::kReplay).size(), 1u);
  fs::remove(file);
}

// Review of issue 27 item 7: appends never checked llm.cassette.max_file_bytes, so a long run grew
// its cassette past the limit and the resume's load refused it. Recording now stops before the
// limit: every answer is still returned, the file stays within it and loads again.
TEST(Cassette, RecordingStopsBeforeTheFileLimitSoTheCassetteStillLoads) {
  const std::string file = (fs::temp_directory_path() / "aonav_cassette_file_limit.jsonl").string();
  fs::remove(file);
  FakeLlmServer server([](const std::string& u) { return "answer " + u + std::string(400, 'a'); });
  auto inner = makeHttpLlmClient(localProvider(server.openaiUrl(), "local-model"), "");
  const std::string id = inner->describe();
  CassetteLimits limits;
  limits.max_file_bytes = 4096;
  CassetteClient rec(std::move(inner), id, file, CassetteMode::kReplayOrRecord, limits);
  for (int i = 0; i < 12; ++i) {
    const auto r = rec.completeAll({ask("q" + std::to_string(i))});
    ASSERT_TRUE(r[0]) << "answer " << i << " is used: " << r[0].error().message;
    EXPECT_EQ(r[0]->text, "answer q" + std::to_string(i) + std::string(400, 'a'));
  }
  EXPECT_LE(fs::file_size(file), limits.max_file_bytes);
  EXPECT_GT(rec.unrecorded(), 0u) << "positive control: 12 exchanges of ~700 bytes do not fit 4096";
  EXPECT_LT(rec.unrecorded(), 12u) << "those that fit are recorded";
  std::unique_ptr<CassetteClient> again;
  ASSERT_NO_THROW(again = std::make_unique<CassetteClient>(nullptr, id, file, CassetteMode::kReplay, limits));
  EXPECT_EQ(again->size(), 12u - rec.unrecorded());
  fs::remove(file);
}

TEST(Cassette, ReplayRefusesOversizedLinesAndFilesNamingThem) {
  const std::string file = (fs::temp_directory_path() / "aonav_cassette_big.jsonl").string();
  {
    std::ofstream out(file, std::ios::trunc);
    out << R"({"key": "a", "response": {"text": "ok"}})" << "\n";
    out << R"({"key": "b", "response": {"text": ")" << std::string(5000, 'x') << "\"}}\n";
  }
  CassetteLimits limits;
  limits.max_line_bytes = 2048;
  try {
    CassetteClient(nullptr, "id", file, CassetteMode::kReplay, limits);
    FAIL() << "an oversized line was read";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find(file + ": line 2 is"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("llm.cassette.max_line_bytes"), std::string::npos) << e.what();
  }
  limits.max_line_bytes = 1u << 20;
  limits.max_file_bytes = 4096;
  try {
    CassetteClient(nullptr, "id", file, CassetteMode::kReplay, limits);
    FAIL() << "an oversized file was read";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find(file), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("llm.cassette.max_file_bytes"), std::string::npos) << e.what();
  }
  // Deeply nested lines are refused by name, not parsed.
  std::ofstream(file, std::ios::trunc) << std::string(2000, '[') << "\n";
  EXPECT_THROW(CassetteClient(nullptr, "id", file, CassetteMode::kReplay), InvalidArgument);
  fs::remove(file);
}

TEST(Cassette, AFailedAppendIsAnErrorNamingTheCassette) {
  const std::string file = (fs::temp_directory_path() / "aonav_cassette_full.jsonl").string();
  fs::remove(file);
  FakeLlmServer server;
  auto inner = makeHttpLlmClient(localProvider(server.openaiUrl(), "local-model"), "");
  const std::string id = inner->describe();
  CassetteClient rec(std::move(inner), id, file, CassetteMode::kRecord);
  fs::create_symlink("/dev/full", file);  // every write fails with ENOSPC, as on a full disk
  try {
    rec.complete(ask("x"));
    FAIL() << "a failed append was silent";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find(file), std::string::npos) << e.what();
  }
  fs::remove(file);
}

}  // namespace
}  // namespace aonav::llm

// SPDX-License-Identifier: Apache-2.0
// Robustness: llm. Hostile model services and cassettes against `aonav propose` and `aonav run`:
// no leaked key, no unbounded wait, no unbounded answer, no silent failure (issue 11, items 6-8).
#include <atomic>
#include <chrono>
#include <functional>
#include <thread>

#include <gtest/gtest.h>
#include <httplib.h>
#include <nlohmann/json.hpp>

#include "command_runner.hpp"

namespace aonav::testing {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// The key the child reads from the environment, and a second one only the server knows.
const std::string kKey = "sk-test-9fQ2xLr7Vb4NcT1mZ8sKe3Hw";
const std::string kGeminiKey = "AIzaSyTest-7hG2kLm9Qr4Tx1Vb8Nc3Ws";

/// A model service on 127.0.0.1 run by the test with a handler of its choosing (OpenAI and
/// Gemini paths). Handlers that stall poll `stopping()` so the destructor never waits long.
class HostileServer {
 public:
  using Handler = std::function<void(const httplib::Request&, httplib::Response&, const HostileServer&)>;
  explicit HostileServer(Handler handler) : handler_(std::move(handler)) {
    auto handle = [this](const httplib::Request& req, httplib::Response& res) {
      ++requests_;
      handler_(req, res, *this);
    };
    server_.Post("/v1/chat/completions", handle);
    server_.Post(R"(/v1beta/models/([^:]+):generateContent)", handle);
    port_ = server_.bind_to_any_port("127.0.0.1");
    thread_ = std::thread([this] { server_.listen_after_bind(); });
    for (int i = 0; i < 200 && !server_.is_running(); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  ~HostileServer() {
    stopping_ = true;
    server_.stop();
    thread_.join();
  }
  std::string url() const { return "http://127.0.0.1:" + std::to_string(port_); }
  bool stopping() const { return stopping_.load(); }
  int requests() const { return requests_.load(); }
  /// Sleeps up to `seconds`, returning early when the server stops.
  void stall(double seconds) const {
    const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    while (!stopping() && std::chrono::steady_clock::now() < until) {
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  }

 private:
  Handler handler_;
  httplib::Server server_;
  int port_ = 0;
  std::thread thread_;
  std::atomic<bool> stopping_{false};
  std::atomic<int> requests_{0};
};

std::string allHeaders(const httplib::Request& req) {
  std::string all;
  for (const auto& [name, value] : req.headers) all += name + ": " + value + "\n";
  return all;
}

std::string openAiAnswer(const std::string& text) {
  return json{{"choices", {{{"message", {{"role", "assistant"}, {"content", text}}}}}},
              {"usage", {{"prompt_tokens", 10}, {"completion_tokens", 5}}}}
      .dump();
}

class LlmRobustness : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    scratch_ = new ScratchDirectory();
    const CommandResult r = runAonav({"render", "--scene", "builtin:2", "--seed", "4", "--view-size", "64", "--out",
                                      *scratch_ / "obs"});
    ASSERT_EQ(r.exit_code, 0) << r.describe();
  }
  static void TearDownTestSuite() {
    delete scratch_;
    scratch_ = nullptr;
  }
  static std::string observation() { return *scratch_ / "obs"; }

  /// `aonav propose` with the low level on `server` (fast retries, small timeouts) and `extra` options.
  std::vector<std::string> propose(const std::string& base_url, const std::vector<std::string>& extra,
                                   const std::string& provider = "openai") const {
    std::vector<std::string> args = {"propose", "--observation", observation(), "--instruction", "Walk forward.",
                                     "--out", out(),
                                     "--set", "llm.low.provider=" + provider,
                                     "--set", "llm.low.base_url=" + base_url,
                                     "--set", "llm.low.model=test-model",
                                     "--set", "llm.low.api_key_env=AONAV_TEST_KEY",
                                     "--set", "llm.retry.max_attempts=2",
                                     "--set", "llm.retry.initial_backoff_s=0.05",
                                     "--set", "llm.retry.max_backoff_s=0.1",
                                     "--set", "llm.retry.timeout_s=2",
                                     "--set", "llm.retry.connect_timeout_s=1"};
    args.insert(args.end(), extra.begin(), extra.end());
    return args;
  }
  std::string out() const { return dir_ / "out"; }
  std::string proposalText() const { return readWholeFile(fs::path(out()) / "proposal.json"); }

  static ScratchDirectory* scratch_;
  ScratchDirectory dir_;
  const std::map<std::string, std::string> env_ = {{"AONAV_TEST_KEY", kKey}};
};

ScratchDirectory* LlmRobustness::scratch_ = nullptr;

// Exit 3 = the command ran but every model call failed (README, exit codes).
void expectModelFailed(const CommandResult& r) {
  EXPECT_FALSE(r.timed_out) << r.describe();
  EXPECT_EQ(r.signal, 0) << r.describe();
  EXPECT_EQ(r.exit_code, 3) << r.describe();
}

TEST_F(LlmRobustness, AServerEchoingTheRequestHeadersNeverLeaksTheKey) {
  HostileServer server([](const httplib::Request& req, httplib::Response& res, const HostileServer&) {
    res.status = 400;
    res.set_content("bad request; you sent:\n" + allHeaders(req) + "url: " + req.path + "?key=" + kKey +
                        "&alt=json\n",
                    "text/plain");
  });
  const CommandResult r = runAonav(propose(server.url() + "/v1", {}), {20.0}, "", env_);
  expectModelFailed(r);
  const std::string proposal = proposalText();
  ASSERT_FALSE(proposal.empty()) << "proposal.json is written with the errors";
  EXPECT_NE(proposal.find("HTTP 400"), std::string::npos) << "the error is kept, redacted";
  for (const std::string& where : {proposal, r.out, r.err}) {
    EXPECT_EQ(where.find(kKey), std::string::npos) << where.substr(0, 2000);
    EXPECT_EQ(where.find("9fQ2xLr7"), std::string::npos) << "no part of the key either";
  }
  EXPECT_NE(proposal.find("[REDACTED]"), std::string::npos);
}

TEST_F(LlmRobustness, AGeminiServerEchoingItsKeyHeaderNeverLeaksTheKey) {
  HostileServer server([](const httplib::Request& req, httplib::Response& res, const HostileServer&) {
    res.status = 403;
    // The key as the header value, as a JSON field and in the query string, as real services echo it.
    res.set_content(R"({"error": {"message": "denied", "headers": ")" + req.get_header_value("x-goog-api-key") +
                        R"(", "x-goog-api-key": ")" + req.get_header_value("x-goog-api-key") +
                        R"(", "url": "https://x/v1beta/models/m:generateContent?key=)" + kGeminiKey + R"("}})",
                    "application/json");
  });
  const std::map<std::string, std::string> env = {{"AONAV_TEST_KEY", kGeminiKey}};
  const CommandResult r = runAonav(propose(server.url() + "/v1beta", {}, "gemini"), {20.0}, "", env);
  expectModelFailed(r);
  const std::string proposal = proposalText();
  ASSERT_FALSE(proposal.empty());
  for (const std::string& where : {proposal, r.out, r.err}) {
    EXPECT_EQ(where.find(kGeminiKey), std::string::npos) << where.substr(0, 2000);
    EXPECT_EQ(where.find("7hG2kLm9"), std::string::npos);
  }
}

TEST_F(LlmRobustness, AKeyPastedAsTheVariableNameIsRefusedWithoutPrintingIt) {
  for (const std::string& pasted : {kKey, kGeminiKey, std::string("q7Zr2Lx9Vb4NcT1mZ8sKe3Hw5Jd0Pf6A")}) {
    std::vector<std::string> args = propose("http://127.0.0.1:9/v1", {"--set", "llm.low.api_key_env=" + pasted});
    const CommandResult r = runAonav(args, {20.0});
    EXPECT_REFUSED(r, "llm.low.api_key_env looks like a key, not a variable name");
    EXPECT_EQ(r.err.find(pasted), std::string::npos) << r.err;
    EXPECT_EQ(r.out.find(pasted), std::string::npos) << r.out;
    // Nor through `aonav config --print`.
    const CommandResult printed = runAonav({"config", "--print", "--set", "llm.high.api_key_env=" + pasted}, {20.0});
    EXPECT_REFUSED(printed, "llm.high.api_key_env looks like a key");
    EXPECT_EQ(printed.out.find(pasted), std::string::npos);
    EXPECT_EQ(printed.err.find(pasted), std::string::npos);
  }
  // An ordinary variable name that is not set is still named, as before.
  const CommandResult unset = runAonav(propose("http://127.0.0.1:9/v1", {"--set", "llm.low.api_key_env=AONAV_NO_SUCH_VAR"}), {20.0});
  EXPECT_REFUSED(unset, "AONAV_NO_SUCH_VAR");
}

TEST_F(LlmRobustness, ASilentServerIsBoundedByTheStepDeadline) {
  HostileServer server([](const httplib::Request&, httplib::Response& res, const HostileServer& self) {
    self.stall(30.0);
    res.set_content(openAiAnswer("{}"), "application/json");
  });
  // Per attempt 10 s, 4 attempts: without a step deadline this waits 40 s.
  const CommandResult r = runAonav(propose(server.url() + "/v1", {"--set", "llm.retry.timeout_s=10",
                                                                   "--set", "llm.retry.max_attempts=4",
                                                                   "--set", "llm.retry.step_deadline_s=1.5"}),
                                   {15.0}, "", env_);
  expectModelFailed(r);
  EXPECT_LT(r.seconds, 6.0) << r.describe();
  EXPECT_NE(proposalText().find("llm.retry.step_deadline_s"), std::string::npos) << "the error names the deadline";
  EXPECT_NE(r.err.find("llm.retry.step_deadline_s"), std::string::npos) << r.err;
}

TEST_F(LlmRobustness, ARetryAfterBeyondTheDeadlineFailsAtOnceSayingSo) {
  HostileServer server([](const httplib::Request&, httplib::Response& res, const HostileServer&) {
    res.status = 429;
    res.set_header("Retry-After", "120");
    res.set_content(R"({"error": "slow down"})", "application/json");
  });
  const CommandResult r = runAonav(propose(server.url() + "/v1", {"--set", "llm.retry.max_attempts=4",
                                                                   "--set", "llm.retry.max_retry_after_s=60",
                                                                   "--set", "llm.retry.step_deadline_s=5"}),
                                   {15.0}, "", env_);
  expectModelFailed(r);
  EXPECT_LT(r.seconds, 4.0) << "no waiting for a Retry-After that cannot fit: " << r.describe();
  EXPECT_NE(proposalText().find("Retry-After"), std::string::npos) << proposalText().substr(0, 3000);
  // One attempt per view that has markers, none repeated.
  const json proposal = json::parse(proposalText());
  int asked = 0;
  for (const auto& view : proposal["views"]) asked += !view["skipped"].get<bool>();
  EXPECT_GT(asked, 0);
  EXPECT_EQ(server.requests(), asked);
}

TEST_F(LlmRobustness, EveryModelCallFailingIsExitThreeWithTheErrorsInItsJson) {
  HostileServer server([](const httplib::Request&, httplib::Response& res, const HostileServer&) {
    res.status = 503;
    res.set_content("overloaded", "text/plain");
  });
  const CommandResult r = runAonav(propose(server.url() + "/v1", {}), {20.0}, "", env_);
  expectModelFailed(r);
  const json proposal = json::parse(proposalText());
  EXPECT_EQ(proposal.value("status", ""), "llm_failed");
  ASSERT_TRUE(proposal.contains("llm_errors"));
  int asked = 0;
  for (const auto& view : proposal["views"]) asked += !view["skipped"].get<bool>();
  ASSERT_GT(asked, 0);
  EXPECT_EQ(proposal["llm_errors"].size(), static_cast<size_t>(asked)) << "one per view asked";
  for (const auto& error : proposal["llm_errors"]) EXPECT_NE(error.get<std::string>().find("HTTP 503"), std::string::npos);
  const json summary = json::parse(r.out);
  EXPECT_EQ(summary.value("status", ""), "llm_failed");
  EXPECT_NE(r.err.find("HTTP 503"), std::string::npos) << "stderr says why";
}

TEST_F(LlmRobustness, AHugeAnswerIsRefusedWhileItIsReceived) {
  // 24 MB of answer text in a well-formed body, streamed as it would come from a real service.
  const std::string body = openAiAnswer(std::string(24u << 20, 'w'));
  HostileServer server([&body](const httplib::Request&, httplib::Response& res, const HostileServer&) {
    res.set_content(body, "application/json");
  });
  CommandLimits limits{20.0};
  limits.address_space_bytes = 2ull << 30;
  const CommandResult r =
      runAonav(propose(server.url() + "/v1", {"--set", "llm.max_response_bytes=1000000"}), limits, "", env_);
  expectModelFailed(r);
  const std::string proposal = proposalText();
  EXPECT_LT(proposal.size(), 200000u) << "the answer is not copied into proposal.json";
  EXPECT_NE(proposal.find("llm.max_response_bytes"), std::string::npos) << proposal.substr(0, 2000);
  EXPECT_LT(r.err.size(), 20000u);
}

TEST_F(LlmRobustness, ALongAnswerIsQuotedShortInTheRetryAndTheProposal) {
  // 600 kB of prose (under the response cap): unusable, so the model is asked once more; neither
  // the second request nor proposal.json carries the whole answer.
  std::atomic<size_t> largest_request{0};
  HostileServer server([&largest_request](const httplib::Request& req, httplib::Response& res, const HostileServer&) {
    size_t seen = largest_request.load();
    while (req.body.size() > seen && !largest_request.compare_exchange_weak(seen, req.body.size())) {
    }
    res.set_content(openAiAnswer(std::string(600000, 'p')), "application/json");
  });
  const CommandResult r = runAonav(propose(server.url() + "/v1", {}), {20.0}, "", env_);
  EXPECT_FALSE(r.timed_out) << r.describe();
  EXPECT_EQ(r.signal, 0) << r.describe();
  EXPECT_GT(server.requests(), 0);
  EXPECT_EQ(server.requests() % 2, 0) << "each view asked twice";
  EXPECT_LT(largest_request.load(), 200000u) << "the retry quotes a short prefix of the answer";
  EXPECT_LT(proposalText().size(), 400000u);
}

TEST_F(LlmRobustness, AnAnswerOfOpenBracesDoesNotHangTheParser) {
  // 1 MB of "{": the parser's JSON search is quadratic, so such an answer is refused by size.
  HostileServer server([](const httplib::Request&, httplib::Response& res, const HostileServer&) {
    res.set_content(openAiAnswer(std::string(1u << 20, '{')), "application/json");
  });
  const CommandResult r = runAonav(propose(server.url() + "/v1", {}), {20.0}, "", env_);
  EXPECT_FALSE(r.timed_out) << r.describe();
  EXPECT_EQ(r.signal, 0) << r.describe();
  EXPECT_EQ(r.exit_code, 0) << "the model answered, unusably: " << r.describe();
  EXPECT_NE(proposalText().find("answer_too_long"), std::string::npos) << proposalText().substr(0, 2000);
}

TEST_F(LlmRobustness, ACassetteOnAFullDiskIsAnErrorNamingItAndKeepsWhatItHad) {
  HostileServer server([](const httplib::Request&, httplib::Response& res, const HostileServer&) {
    res.set_content(openAiAnswer(R"({"Waypoints": [1], "Paths": [[1]]})"), "application/json");
  });
  const std::string cassette = dir_ / "full.jsonl";
  const std::vector<std::string> record = {"--set", "llm.cassette.mode=record", "--set", "llm.cassette.path=" + cassette};
  const CommandResult first = runAonav(propose(server.url() + "/v1", record), {20.0}, "", env_);
  ASSERT_EQ(first.exit_code, 0) << first.describe();
  const std::string before = readWholeFile(cassette);
  ASSERT_FALSE(before.empty());
  // The disk fills up 100 bytes into the next exchange (a recorded line is about 2 kB).
  CommandLimits limits{20.0};
  limits.file_size_bytes = before.size() + 100;
  std::vector<std::string> args = propose(server.url() + "/v1", record);
  args[4] = "Walk somewhere else.";  // a new request, so it is recorded
  const CommandResult r = runAonav(args, limits, "", env_);
  EXPECT_REFUSED(r, cassette);
  EXPECT_EQ(readWholeFile(cassette), before) << "no torn line is left behind";
}

TEST_F(LlmRobustness, ReplayRefusesAnOversizedCassetteLineOrFile) {
  const std::string cassette = dir_ / "big.jsonl";
  const std::string line = json{{"key", "k"}, {"response", {{"text", std::string(3u << 20, 'x')}}}}.dump();
  writeWholeFile(cassette, line + "\n");
  const std::vector<std::string> replay = {"--set", "llm.low.provider=replay", "--set", "llm.cassette.mode=replay",
                                           "--set", "llm.cassette.path=" + cassette};
  std::vector<std::string> args = propose("http://127.0.0.1:9/v1", replay);
  args.insert(args.end(), {"--set", "llm.cassette.max_line_bytes=1000000"});
  CommandLimits limits{20.0};
  limits.address_space_bytes = 2ull << 30;
  const CommandResult by_line = runAonav(args, limits);
  EXPECT_REFUSED(by_line, cassette + ": line 1");
  EXPECT_NE(by_line.err.find("llm.cassette.max_line_bytes"), std::string::npos);
  EXPECT_LT(by_line.err.size(), 2000u);
  args = propose("http://127.0.0.1:9/v1", replay);
  args.insert(args.end(), {"--set", "llm.cassette.max_file_bytes=2000000"});
  const CommandResult by_file = runAonav(args, limits);
  EXPECT_REFUSED(by_file, cassette);
  EXPECT_NE(by_file.err.find("llm.cassette.max_file_bytes"), std::string::npos) << by_file.err;
}

TEST_F(LlmRobustness, AnOutputFolderThatIsAFileIsRefusedNamingIt) {
  writeWholeFile(out(), "not a folder");
  std::vector<std::string> args = {"propose", "--observation", observation(), "--instruction", "Walk forward.",
                                   "--out", out()};
  const CommandResult r = runAonav(args, {20.0});
  EXPECT_REFUSED(r, out());
  EXPECT_EQ(readWholeFile(out()), "not a folder");
}

TEST_F(LlmRobustness, ProposalJsonOnAFullDiskIsAnErrorAndNeverTorn) {
  // Offline proposers; a long instruction (echoed in proposal.json) makes proposal.json the
  // largest file, so a size cap between it and the images fails only its write.
  const std::string instruction = "Walk forward" + std::string(100000, '.');
  std::vector<std::string> args = {"propose", "--observation", observation(), "--instruction", instruction,
                                   "--out", out()};
  const CommandResult full = runAonav(args, {20.0});
  ASSERT_EQ(full.exit_code, 0) << full.describe();
  const std::uint64_t proposal_size = fs::file_size(fs::path(out()) / "proposal.json");
  std::uint64_t largest_other = 0;
  for (const auto& entry : fs::directory_iterator(out())) {
    if (entry.path().filename() != "proposal.json") largest_other = std::max<std::uint64_t>(largest_other, entry.file_size());
  }
  if (largest_other >= proposal_size) GTEST_SKIP() << "an image is larger than proposal.json here";
  CommandLimits limits{20.0};
  limits.file_size_bytes = (largest_other + proposal_size) / 2;
  const CommandResult r = runAonav(args, limits);
  EXPECT_REFUSED(r, "proposal.json");
  const std::string left = proposalText();
  EXPECT_TRUE(left.empty() || json::accept(left)) << "the old proposal.json stays whole, or there is none";
}

TEST_F(LlmRobustness, AnEpisodeWhoseModelFailedSaysSoInItsResultRow) {
  HostileServer server([](const httplib::Request&, httplib::Response& res, const HostileServer&) {
    res.status = 500;
    res.set_content("down", "text/plain");
  });
  // The off arm: every candidate reaches the PathAgent (at 64 px the safety layer may leave none at
  // the first decisions, and then the PathAgent is never asked).
  const CommandResult r = runAonav({"run", "--out", dir_ / "run", "--safety", "off", "--set", "run.episodes=1",
                                    "--set", "sim.view_size=64",
                                    "--set", "executive.max_decisions=2", "--set", "llm.high.provider=openai",
                                    "--set", "llm.high.base_url=" + server.url() + "/v1",
                                    "--set", "llm.high.api_key_env=AONAV_TEST_KEY",
                                    "--set", "llm.retry.max_attempts=1", "--set", "llm.retry.timeout_s=2"},
                                   {60.0}, "", env_);
  EXPECT_FALSE(r.timed_out) << r.describe();
  EXPECT_EQ(r.signal, 0) << r.describe();
  const std::string rows = readWholeFile(fs::path(dir_ / "run") / "results.jsonl");
  ASSERT_FALSE(rows.empty()) << r.describe();
  const json row = json::parse(rows.substr(0, rows.find('\n')));
  EXPECT_EQ(row.value("status", ""), "llm_failed") << row.dump();
  EXPECT_NE(row.value("llm_error", "").find("HTTP 500"), std::string::npos) << row.dump();
  EXPECT_EQ(rows.find(kKey), std::string::npos);
}

}  // namespace
}  // namespace aonav::testing

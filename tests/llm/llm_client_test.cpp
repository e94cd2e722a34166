// SPDX-License-Identifier: Apache-2.0
#include "aonav/llm/llm_client.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <limits>
#include <stdexcept>
#include <string>
#include <thread>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "aonav/common/errors.hpp"
#include "support/fake_llm_server.hpp"

namespace aonav::llm {
namespace {

using aonav::testing::Behaviour;
using aonav::testing::FakeLlmServer;
using Clock = std::chrono::steady_clock;

ProviderConfig config(const std::string& provider, const std::string& url) {
  ProviderConfig c;
  c.provider = provider;
  c.base_url = url;
  c.model = provider == "gemini" ? "gemini-1.5-pro" : "gpt-4o";
  c.retry.initial_backoff_s = 0.05;
  c.retry.max_backoff_s = 0.2;
  c.retry.timeout_s = 2.0;
  c.prices["gpt-4o"] = {2.5, 10.0};
  return c;
}

LlmRequest request(const std::string& text) {
  LlmRequest r;
  r.system = "You are a navigator.";
  r.user = text;
  r.images = {std::string("\x89PNG\r\n\x1a\nfake", 12)};
  return r;
}

TEST(HttpLlmClient, OpenAiWireFormatWithImagesTokensAndCost) {
  FakeLlmServer server([](const std::string& user) { return "echo: " + user; });
  auto client = makeHttpLlmClient(config("openai", server.openaiUrl()), "sk-test-secret");
  const auto r = client->complete(request("hello"));
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_EQ(r->text, "echo: hello");
  EXPECT_EQ(r->input_tokens, 100);
  EXPECT_EQ(r->output_tokens, 20);
  EXPECT_NEAR(r->cost, (100 * 2.5 + 20 * 10.0) / 1e6, 1e-12);
  const std::string body = server.bodiesSeen().at(0);
  EXPECT_NE(body.find("data:image/png;base64,iVBORw0KGgpmYWtl"), std::string::npos);
  EXPECT_NE(body.find("\"json_object\""), std::string::npos);
  EXPECT_NE(server.headersSeen().at(0).find("Bearer sk-test-secret"), std::string::npos);
}

TEST(HttpLlmClient, GeminiWireFormat) {
  FakeLlmServer server([](const std::string& user) { return "gemini: " + user; });
  auto client = makeHttpLlmClient(config("gemini", server.geminiUrl()), "g-key");
  const auto r = client->complete(request("hi"));
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_EQ(r->text, "gemini: hi");
  EXPECT_EQ(r->input_tokens, 120);
  const std::string body = server.bodiesSeen().at(0);
  EXPECT_NE(body.find("inline_data"), std::string::npos);
  EXPECT_NE(body.find("systemInstruction"), std::string::npos);
  EXPECT_NE(server.headersSeen().at(0).find("g-key"), std::string::npos);
}

// The bodies as the client built them before image labels and detail existed (llm.protocol
// aonav must send exactly these): the text, then each image, nothing else.
std::string oldOpenAiBody(const ProviderConfig& c, const LlmRequest& r) {
  using nlohmann::json;
  json content = json::array();
  content.push_back({{"type", "text"}, {"text", r.user}});
  for (const auto& png : r.images) {
    content.push_back({{"type", "image_url"}, {"image_url", {{"url", "data:image/png;base64," + base64Encode(png)}}}});
  }
  json body = {{"model", c.model},
               {"messages", {{{"role", "system"}, {"content", r.system}}, {{"role", "user"}, {"content", content}}}},
               {"temperature", c.temperature},
               {"max_tokens", c.max_tokens}};
  if (c.json_mode) body["response_format"] = {{"type", "json_object"}};
  return body.dump(-1, ' ', false, json::error_handler_t::replace);
}

std::string oldGeminiBody(const ProviderConfig& c, const LlmRequest& r) {
  using nlohmann::json;
  json parts = json::array();
  parts.push_back({{"text", r.user}});
  for (const auto& png : r.images) {
    parts.push_back({{"inline_data", {{"mime_type", "image/png"}, {"data", base64Encode(png)}}}});
  }
  json generation = {{"temperature", c.temperature}, {"maxOutputTokens", c.max_tokens}};
  if (c.json_mode) generation["responseMimeType"] = "application/json";
  const json body = {{"contents", {{{"role", "user"}, {"parts", parts}}}},
                     {"systemInstruction", {{"parts", {{{"text", r.system}}}}}},
                     {"generationConfig", generation}};
  return body.dump(-1, ' ', false, json::error_handler_t::replace);
}

// llm.protocol: a request without labels or detail (the default protocol's) is sent byte for byte
// as before; labels go as text parts just before their images, OpenAI's detail on every image,
// and Gemini, which has no detail field, gets the labels only.
TEST(HttpLlmClient, LabelsPrecedeTheirImagesDetailIsOpenAiOnlyAndWithoutThemTheBodyIsTheOldOne) {
  FakeLlmServer server([](const std::string&) { return std::string("{}"); });
  LlmRequest plain = request("hello");
  plain.images.push_back("second image");
  for (const std::string provider : {"openai", "gemini"}) {
    const ProviderConfig c = config(provider, provider == "gemini" ? server.geminiUrl() : server.openaiUrl());
    auto client = makeHttpLlmClient(c, "");
    ASSERT_TRUE(client->complete(plain));
    EXPECT_EQ(server.bodiesSeen().back(), provider == "gemini" ? oldGeminiBody(c, plain) : oldOpenAiBody(c, plain))
        << provider;
    LlmRequest labelled = plain;
    labelled.image_labels = {"(front) Locations {1} in Image 0:", "(left) Locations {} in Image 1:"};
    labelled.image_detail = "low";
    ASSERT_TRUE(client->complete(labelled));
    const std::string body = server.bodiesSeen().back();
    EXPECT_NE(body, provider == "gemini" ? oldGeminiBody(c, plain) : oldOpenAiBody(c, plain)) << "control";
    const nlohmann::json doc = nlohmann::json::parse(body);
    if (provider == "openai") {
      const nlohmann::json& content = doc["messages"][1]["content"];
      ASSERT_EQ(content.size(), 5u) << body;
      EXPECT_EQ(content[0]["text"], "hello");
      for (size_t i = 0; i < 2; ++i) {
        EXPECT_EQ(content[1 + 2 * i]["type"], "text");
        EXPECT_EQ(content[1 + 2 * i]["text"], labelled.image_labels[i]);
        EXPECT_EQ(content[2 + 2 * i]["type"], "image_url");
        EXPECT_EQ(content[2 + 2 * i]["image_url"]["detail"], "low");
        EXPECT_EQ(content[2 + 2 * i]["image_url"]["url"], "data:image/png;base64," + base64Encode(plain.images[i]));
      }
    } else {
      const nlohmann::json& parts = doc["contents"][0]["parts"];
      ASSERT_EQ(parts.size(), 5u) << body;
      for (size_t i = 0; i < 2; ++i) {
        EXPECT_EQ(parts[1 + 2 * i]["text"], labelled.image_labels[i]);
        EXPECT_EQ(parts[2 + 2 * i]["inline_data"]["data"], base64Encode(plain.images[i]));
      }
      EXPECT_EQ(body.find("detail"), std::string::npos) << "Gemini has no detail field";
    }
  }
}

TEST(HttpLlmClient, FourCallsAreInFlightTogether) {
  // The latency target (4 x 300 ms in < 450 ms) is measured by `aonav bench`; here the server
  // observes that all four requests overlap.
  FakeLlmServer server([](const std::string& user) { return "answer " + user; });
  server.setFallback({Behaviour::kAnswer, 200, "", 300});
  auto client = makeHttpLlmClient(config("openai", server.openaiUrl()), "");
  const auto results = client->completeAll({request("a"), request("b"), request("c"), request("d")});
  ASSERT_EQ(results.size(), 4u);
  const char* names[] = {"a", "b", "c", "d"};
  for (int i = 0; i < 4; ++i) {
    ASSERT_TRUE(results[i]);
    EXPECT_EQ(results[i]->text, std::string("answer ") + names[i]) << "answers keep request order";
  }
  EXPECT_EQ(server.maxInFlight(), 4);
}

TEST(HttpLlmClient, RetriesOn429HonouringRetryAfterAnd5xx) {
  FakeLlmServer server;
  server.script({{Behaviour::kStatus, 429, "1", 0}, {Behaviour::kStatus, 503, "", 0}});
  auto client = makeHttpLlmClient(config("openai", server.openaiUrl()), "");
  const auto t0 = Clock::now();
  const auto r = client->complete(request("x"));
  const double s = std::chrono::duration<double>(Clock::now() - t0).count();
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_EQ(r->attempts, 3);
  EXPECT_EQ(server.requests(), 3);
  EXPECT_GE(s, 0.95) << "Retry-After: 1 is honoured";
}

TEST(HttpLlmClient, GivesUpAfterBoundedAttemptsWithANamedError) {
  FakeLlmServer server;
  server.setFallback({Behaviour::kStatus, 500, "", 0});
  ProviderConfig c = config("openai", server.openaiUrl());
  c.retry.max_attempts = 3;
  auto client = makeHttpLlmClient(c, "");
  const auto r = client->complete(request("x"));
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, "http_error");
  EXPECT_NE(r.error().message.find("3 attempt"), std::string::npos);
  EXPECT_EQ(server.requests(), 3);
}

// One call, one attempt, to an OpenAI server that answers every request with `behaviour` and the
// body `failure_body` (FakeLlmServer::setFailureBody).
Expected<LlmResponse> oneAttemptAgainst(const Behaviour& behaviour, const std::string& failure_body) {
  FakeLlmServer server;
  server.setFallback(behaviour);
  server.setFailureBody(failure_body);
  ProviderConfig c = config("openai", server.openaiUrl());
  c.retry.max_attempts = 1;
  return makeHttpLlmClient(c, "")->complete(request("x"));
}

// Issue 27: an error body that is not UTF-8 reached the result row, whose JSON could not be written
// ("invalid UTF-8 byte"), and ended the whole run. It is a failed call with a valid UTF-8 message.
TEST(HttpLlmClient, AnErrorBodyThatIsNotUtf8IsAFailedCallWithAValidUtf8Message) {
  const auto r = oneAttemptAgainst({Behaviour::kStatus, 500, "", 0}, "upstream \xff\xfe\xc3 failed");
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, "http_error");
  EXPECT_NE(r.error().message.find("upstream \xef\xbf\xbd\xef\xbf\xbd\xef\xbf\xbd failed"), std::string::npos)
      << r.error().message;
  EXPECT_NO_THROW(nlohmann::json(r.error().message).dump()) << "the message goes into a JSON row";
}

TEST(HttpLlmClient, AnAnswerBodyThatIsNotUtf8IsAMalformedBodyWithAValidUtf8Message) {
  const auto r = oneAttemptAgainst({Behaviour::kInvalidJson, 200, "", 0},
                                   "{\"choices\": [{\"message\": {\"content\": \"\xff\xfe\"}}]}");
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, "malformed_body");
  EXPECT_NO_THROW(nlohmann::json(r.error().message).dump()) << r.error().message;
}

TEST(HttpLlmClient, ClientErrorsAreNotRetried) {
  FakeLlmServer server;
  server.setFallback({Behaviour::kStatus, 401, "", 0});
  auto client = makeHttpLlmClient(config("openai", server.openaiUrl()), "");
  EXPECT_FALSE(client->complete(request("x")));
  EXPECT_EQ(server.requests(), 1);
}

TEST(HttpLlmClient, StallsTimeOutAndAreRetried) {
  FakeLlmServer server;
  server.script({{Behaviour::kAnswer, 200, "", 1500}});
  ProviderConfig c = config("openai", server.openaiUrl());
  c.retry.timeout_s = 0.4;
  auto client = makeHttpLlmClient(c, "");
  const auto r = client->complete(request("x"));
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_EQ(r->attempts, 2);
}

TEST(HttpLlmClient, TruncatedInvalidAndEmptyBodiesAreErrorsNotCrashes) {
  FakeLlmServer server;
  server.script({{Behaviour::kTruncated, 200, "", 0}, {Behaviour::kInvalidJson, 200, "", 0},
                 {Behaviour::kEmptyChoices, 200, "", 0}});
  auto client = makeHttpLlmClient(config("openai", server.openaiUrl()), "");
  for (const char* code : {"malformed_body", "malformed_body", "empty_answer"}) {
    const auto r = client->complete(request("x"));
    ASSERT_FALSE(r);
    EXPECT_EQ(r.error().code, code);
  }
}

TEST(HttpLlmClient, ConnectionRefusedIsATransportError) {
  ProviderConfig c = config("openai", "http://127.0.0.1:9/v1");
  c.retry.max_attempts = 2;
  const auto r = makeHttpLlmClient(c, "")->complete(request("x"));
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, "transport");
}

// Issue 27: a negative price let a run's spending fall (llm.budget_usd never stopped it); NaN,
// infinite or absurd prices made every cost meaningless.
TEST(ProviderConfig, RefusesPricesThatAreNegativeNotFiniteOrAbsurdNamingTheKeyAndValue) {
  const double nan = std::numeric_limits<double>::quiet_NaN(), inf = std::numeric_limits<double>::infinity();
  struct Case {
    double input, output;
    std::string key, value;
  };
  for (const Case& bad : {Case{-1.0, 2.0, "input_per_mtok", "-1"}, Case{1.0, -0.5, "output_per_mtok", "-0.5"},
                          Case{nan, 2.0, "input_per_mtok", "nan"}, Case{1.0, inf, "output_per_mtok", "inf"},
                          Case{-inf, 2.0, "input_per_mtok", "-inf"}, Case{1e308, 2.0, "input_per_mtok", "1e+308"},
                          Case{1.0, 1e6 * 1.000001, "output_per_mtok", "1e+06"}}) {
    ProviderConfig c;
    c.prices["cheap"] = {0.1, 0.2};
    c.prices["gpt-4o"] = {bad.input, bad.output};
    try {
      c.validate("llm.low");
      ADD_FAILURE() << bad.key << " = " << bad.value << " was accepted";
    } catch (const InvalidArgument& e) {
      const std::string why = e.what();
      EXPECT_NE(why.find("llm.prices[\"gpt-4o\"]." + bad.key + " = " + bad.value), std::string::npos) << why;
    }
  }
}

TEST(ProviderConfig, AcceptsFreeAndDearPricesUpToTheBound) {
  ProviderConfig c;
  c.prices["free"] = {0.0, 0.0};
  c.prices["dear"] = {ModelPrice::kMaxPerMtok, ModelPrice::kMaxPerMtok};
  EXPECT_NO_THROW(c.validate("llm.low"));
}

TEST(ProviderConfig, RejectsBadFieldsByName) {
  ProviderConfig c;
  c.temperature = 5;
  try {
    c.validate("llm.low");
    FAIL();
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("llm.low.temperature"), std::string::npos);
  }
  EXPECT_EQ(base64Encode("Man"), "TWFu");
  EXPECT_EQ(base64Encode("Ma"), "TWE=");
  EXPECT_EQ(base64Encode("M"), "TQ==");
  EXPECT_EQ(sha256Hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
}

// A file hashed in pieces (run folders' scene files) has the digest of its bytes at once.
TEST(Sha256, PiecesGiveTheDigestOfTheWhole) {
  std::string bytes;
  for (int i = 0; i < 300000; ++i) bytes += static_cast<char>((i * 7919) & 0xff);
  Sha256 hash;
  for (size_t at = 0; at < bytes.size(); at += 65521) hash.update(bytes.data() + at, std::min<size_t>(65521, bytes.size() - at));
  EXPECT_EQ(hash.hexDigest(), sha256Hex(bytes));
  Sha256 empty;
  EXPECT_EQ(empty.hexDigest(), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
}

// Review of issue 27 item 7: EVP_DigestUpdate/Final_ex results went unchecked, so a use past the
// digest returned a digest of something else. Bytes after the digest, or a second digest, throw.
TEST(Sha256, AnUpdateAfterTheDigestOrASecondDigestThrows) {
  Sha256 hash;
  hash.update("abc", 3);
  EXPECT_EQ(hash.hexDigest(), sha256Hex("abc"));
  EXPECT_THROW(hash.update("d", 1), std::logic_error);
  EXPECT_THROW(hash.hexDigest(), std::logic_error);
}


// Issue 11: the step deadline bounds attempts, backoff and Retry-After together.
TEST(HttpLlmClient, TheDeadlineClipsAttemptsAndNoAttemptStartsWithoutTime) {
  FakeLlmServer server;
  server.setFallback({Behaviour::kAnswer, 200, "", 2500});  // silent for 2.5 s
  ProviderConfig c = config("openai", server.openaiUrl());
  c.retry.timeout_s = 3.0;
  c.retry.max_attempts = 5;
  auto client = makeHttpLlmClient(c, "");
  LlmRequest r = request("x");
  const auto t0 = Clock::now();
  r.deadline = t0 + std::chrono::milliseconds(1200);
  const auto answer = client->complete(r);
  const double s = std::chrono::duration<double>(Clock::now() - t0).count();
  ASSERT_FALSE(answer);
  EXPECT_EQ(answer.error().code, "deadline") << answer.error().message;
  EXPECT_NE(answer.error().message.find("llm.retry.step_deadline_s"), std::string::npos) << answer.error().message;
  EXPECT_LT(s, 2.0) << "the 3 s attempt was clipped to the 1.2 s left";
  EXPECT_GE(s, 1.1);
  // A deadline already passed: no attempt at all.
  r.deadline = Clock::now();
  const int before = server.requests();
  const auto late = client->complete(r);
  ASSERT_FALSE(late);
  EXPECT_EQ(late.error().code, "deadline");
  EXPECT_EQ(server.requests(), before);
}

TEST(HttpLlmClient, ARetryAfterBeyondTheDeadlineFailsAtOnce) {
  FakeLlmServer server;
  server.setFallback({Behaviour::kStatus, 429, "30", 0});
  ProviderConfig c = config("openai", server.openaiUrl());
  c.retry.max_attempts = 4;
  auto client = makeHttpLlmClient(c, "");
  LlmRequest r = request("x");
  const auto t0 = Clock::now();
  r.deadline = t0 + std::chrono::seconds(5);
  const auto answer = client->complete(r);
  ASSERT_FALSE(answer);
  EXPECT_LT(std::chrono::duration<double>(Clock::now() - t0).count(), 1.0);
  EXPECT_EQ(answer.error().code, "deadline");
  EXPECT_NE(answer.error().message.find("Retry-After of 30"), std::string::npos) << answer.error().message;
  EXPECT_EQ(server.requests(), 1);
  // Within the deadline a Retry-After is still honoured (RetriesOn429HonouringRetryAfterAnd5xx).
}

TEST(HttpLlmClient, ABackoffThatCannotFitEndsTheCallSayingSo) {
  FakeLlmServer server;
  server.setFallback({Behaviour::kStatus, 503, "", 0});
  ProviderConfig c = config("openai", server.openaiUrl());
  c.retry.max_attempts = 10;
  c.retry.initial_backoff_s = 0.4;
  c.retry.max_backoff_s = 10;
  c.retry.jitter = 0;
  c.retry.timeout_s = 0.5;
  auto client = makeHttpLlmClient(c, "");
  LlmRequest r = request("x");
  const auto t0 = Clock::now();
  r.deadline = t0 + std::chrono::milliseconds(2000);
  const auto answer = client->complete(r);
  const double s = std::chrono::duration<double>(Clock::now() - t0).count();
  ASSERT_FALSE(answer);
  EXPECT_EQ(answer.error().code, "deadline");
  EXPECT_NE(answer.error().message.find("HTTP 503"), std::string::npos) << answer.error().message;
  EXPECT_LE(s, 2.0) << "never past the deadline";
  EXPECT_LT(server.requests(), 10);
  EXPECT_GE(server.requests(), 2);
}

TEST(HttpLlmClient, AnOversizedBodyIsRefusedWhileReceived) {
  FakeLlmServer server([](const std::string&) { return std::string(3u << 20, 'a'); });
  ProviderConfig c = config("openai", server.openaiUrl());
  c.retry.max_response_bytes = 1u << 20;
  const auto r = makeHttpLlmClient(c, "")->complete(request("x"));
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, "response_too_large");
  EXPECT_NE(r.error().message.find("llm.max_response_bytes = 1048576"), std::string::npos) << r.error().message;
  EXPECT_LT(r.error().message.size(), 1000u);
  EXPECT_EQ(server.requests(), 1) << "not retried";
  c.retry.max_response_bytes = 8u << 20;
  EXPECT_TRUE(makeHttpLlmClient(c, "")->complete(request("x"))) << "under the limit it is an answer";
}

TEST(HttpLlmClient, AChunkedBodyWithoutLengthIsCutAtTheLimitWhileStreaming) {
  // No Content-Length: the write callback stops the transfer once the limit is passed.
  httplib::Server stream;
  std::atomic<size_t> sent{0};
  stream.Post("/v1/chat/completions", [&sent](const httplib::Request&, httplib::Response& res) {
    res.set_chunked_content_provider("application/json", [&sent](size_t, httplib::DataSink& sink) {
      const std::string chunk(64 * 1024, 'c');
      if (sent > (64u << 20) || !sink.write(chunk.data(), chunk.size())) {
        sink.done();
        return false;
      }
      sent += chunk.size();
      return true;
    });
  });
  const int port = stream.bind_to_any_port("127.0.0.1");
  std::thread thread([&] { stream.listen_after_bind(); });
  ProviderConfig c = config("openai", "http://127.0.0.1:" + std::to_string(port) + "/v1");
  c.retry.max_response_bytes = 1u << 20;
  const auto r = makeHttpLlmClient(c, "")->complete(request("x"));
  stream.stop();
  thread.join();
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, "response_too_large") << r.error().message;
  EXPECT_LT(sent.load(), 32u << 20) << "the client stopped reading long before the server's 64 MiB";
}

TEST(HttpLlmClient, ErrorsAndAnswersNeverCarryTheKey) {
  const std::string key = "sk-unit-Zz81Qw73Lp0";
  httplib::Server echo;
  echo.Post("/v1/chat/completions", [](const httplib::Request& req, httplib::Response& res) {
    std::string all;
    for (const auto& [name, value] : req.headers) all += name + ": " + value + "\n";
    res.status = 401;
    res.set_content("unauthorized, you sent:\n" + all, "text/plain");
  });
  const int port = echo.bind_to_any_port("127.0.0.1");
  std::thread thread([&] { echo.listen_after_bind(); });
  const auto r = makeHttpLlmClient(config("openai", "http://127.0.0.1:" + std::to_string(port) + "/v1"), key)
                     ->complete(request("x"));
  echo.stop();
  thread.join();
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().message.find("Zz81Qw73"), std::string::npos) << r.error().message;
  EXPECT_NE(r.error().message.find("HTTP 401"), std::string::npos);
  FakeLlmServer parrot([&key](const std::string&) { return "my key is " + key; });
  const auto answer = makeHttpLlmClient(config("openai", parrot.openaiUrl()), key)->complete(request("x"));
  ASSERT_TRUE(answer);
  EXPECT_EQ(answer->text, "my key is [REDACTED]");
}

TEST(RetryParams, RejectsBadDeadlinesAndLimitsByName) {
  for (auto bad : {+[](RetryParams& p) { p.step_deadline_s = 0; }, +[](RetryParams& p) { p.step_deadline_s = 1e9; },
                   +[](RetryParams& p) { p.max_response_bytes = 10; }, +[](RetryParams& p) { p.max_retry_after_s = -1; }}) {
    RetryParams p;
    bad(p);
    EXPECT_THROW(p.validate(), InvalidArgument);
  }
}

}  // namespace
}  // namespace aonav::llm

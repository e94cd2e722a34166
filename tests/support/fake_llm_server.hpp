// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <atomic>
#include <chrono>
#include <deque>
#include <functional>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <httplib.h>
#include <nlohmann/json.hpp>

namespace aonav::testing {

/// What the server does with one request.
struct Behaviour {
  enum Kind { kAnswer, kStatus, kTruncated, kInvalidJson, kEmptyChoices } kind = kAnswer;
  int status = 200;           ///< for kStatus
  std::string retry_after;    ///< Retry-After header value for kStatus, if any
  int delay_ms = 0;           ///< latency (or a stall longer than the client's timeout)
};

/// A real HTTP server on 127.0.0.1 speaking the OpenAI chat-completions and Gemini
/// generateContent wire formats, with scripted failures. Started by the test, stopped on
/// destruction.
class FakeLlmServer {
 public:
  /// `reply` maps the request's user text to the model's answer text.
  explicit FakeLlmServer(std::function<std::string(const std::string&)> reply =
                             [](const std::string&) { return std::string(R"({"Waypoints": [1], "Paths": [[1]]})"); })
      : reply_(std::move(reply)) {
    server_.Post("/v1/chat/completions", [this](const httplib::Request& req, httplib::Response& res) {
      handle(req, res, false);
    });
    server_.Post(R"(/v1beta/models/([^:]+):generateContent)", [this](const httplib::Request& req, httplib::Response& res) {
      handle(req, res, true);
    });
    port_ = server_.bind_to_any_port("127.0.0.1");
    thread_ = std::thread([this] { server_.listen_after_bind(); });
    for (int i = 0; i < 200 && !server_.is_running(); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  ~FakeLlmServer() {
    server_.stop();
    thread_.join();
  }

  std::string openaiUrl() const { return "http://127.0.0.1:" + std::to_string(port_) + "/v1"; }
  std::string geminiUrl() const { return "http://127.0.0.1:" + std::to_string(port_) + "/v1beta"; }

  /// Behaviours for the next requests, in arrival order; afterwards `fallback`.
  void script(std::vector<Behaviour> next) {
    std::lock_guard<std::mutex> lock(mutex_);
    script_.assign(next.begin(), next.end());
  }
  void setFallback(Behaviour b) {
    std::lock_guard<std::mutex> lock(mutex_);
    fallback_ = b;
  }
  /// The body of kStatus and kInvalidJson answers from now on (any bytes); "" = the default one.
  void setFailureBody(std::string body) {
    std::lock_guard<std::mutex> lock(mutex_);
    failure_body_ = std::move(body);
  }
  /// From now on answers every request at once with HTTP `status` and `body` (any bytes).
  void failEveryRequest(int status, std::string body) {
    setFallback({Behaviour::kStatus, status, "", 0});
    setFailureBody(std::move(body));
  }
  int requests() const { return requests_.load(); }
  /// The most requests that were being handled at the same time.
  int maxInFlight() const { return max_in_flight_.load(); }
  std::vector<std::string> headersSeen() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return headers_;
  }
  std::vector<std::string> bodiesSeen() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return bodies_;
  }

 private:
  void handle(const httplib::Request& req, httplib::Response& res, bool gemini) {
    ++requests_;
    const int now = ++in_flight_;
    int seen = max_in_flight_.load();
    while (now > seen && !max_in_flight_.compare_exchange_weak(seen, now)) {
    }
    struct Leave {
      std::atomic<int>& count;
      ~Leave() { --count; }
    } leave{in_flight_};
    Behaviour b;
    std::string failure_body;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      failure_body = failure_body_;
      if (!script_.empty()) {
        b = script_.front();
        script_.pop_front();
      } else {
        b = fallback_;
      }
      std::string all;
      for (const auto& [k, v] : req.headers) all += k + ": " + v + "\n";
      headers_.push_back(all);
      bodies_.push_back(req.body);
    }
    if (b.delay_ms > 0) std::this_thread::sleep_for(std::chrono::milliseconds(b.delay_ms));
    if (b.kind == Behaviour::kStatus) {
      res.status = b.status;
      if (!b.retry_after.empty()) res.set_header("Retry-After", b.retry_after);
      res.set_content(failure_body.empty() ? std::string(R"({"error": {"message": "scripted failure"}})") : failure_body,
                      "application/json");
      return;
    }
    if (b.kind == Behaviour::kInvalidJson) {
      res.set_content(failure_body.empty() ? std::string("<html>gateway</html>") : failure_body, "text/html");
      return;
    }
    std::string user;
    try {
      const auto doc = nlohmann::json::parse(req.body);
      if (gemini) {
        user = doc.at("contents")[0].at("parts")[0].at("text").get<std::string>();
      } else {
        user = doc.at("messages")[1].at("content")[0].at("text").get<std::string>();
      }
    } catch (const std::exception&) {
      res.status = 400;
      return;
    }
    const std::string text = reply_(user);
    nlohmann::json body;
    if (gemini) {
      body = {{"candidates", {{{"content", {{"role", "model"}, {"parts", {{{"text", text}}}}}}}}},
              {"usageMetadata", {{"promptTokenCount", 120}, {"candidatesTokenCount", 30}}}};
    } else if (b.kind == Behaviour::kEmptyChoices) {
      body = {{"choices", nlohmann::json::array()}};
    } else {
      body = {{"choices", {{{"message", {{"role", "assistant"}, {"content", text}}}}}},
              {"usage", {{"prompt_tokens", 100}, {"completion_tokens", 20}}}};
    }
    std::string out = body.dump();
    if (b.kind == Behaviour::kTruncated) out = out.substr(0, out.size() / 2);
    res.set_content(out, "application/json");
  }

  std::function<std::string(const std::string&)> reply_;
  httplib::Server server_;
  int port_ = 0;
  std::thread thread_;
  mutable std::mutex mutex_;
  std::deque<Behaviour> script_;
  Behaviour fallback_;
  std::string failure_body_;
  std::atomic<int> requests_{0};
  std::atomic<int> in_flight_{0};
  std::atomic<int> max_in_flight_{0};
  std::vector<std::string> headers_;
  std::vector<std::string> bodies_;
};

}  // namespace aonav::testing

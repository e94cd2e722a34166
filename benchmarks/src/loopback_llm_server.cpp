// SPDX-License-Identifier: Apache-2.0
#include "loopback_llm_server.hpp"

#include <chrono>
#include <regex>

#include <nlohmann/json.hpp>

#include <httplib.h>

namespace aonav::benchmarks::internal {

LoopbackLlmServer::LoopbackLlmServer(int delay_ms, std::function<std::string(const std::string&)> reply)
    : server_(std::make_unique<httplib::Server>()) {
  server_->Post("/v1/chat/completions", [delay_ms, reply = std::move(reply)](const httplib::Request& req,
                                                                             httplib::Response& res) {
    std::this_thread::sleep_for(std::chrono::milliseconds(delay_ms));
    std::string user;
    try {
      const nlohmann::json doc = nlohmann::json::parse(req.body);
      user = doc.at("messages").at(1).at("content").at(0).at("text").get<std::string>();
    } catch (const std::exception&) {
      // Not a proposal-step prompt (e.g. the empty batch of the concurrency figure).
    }
    const nlohmann::json body = {{"choices", {{{"message", {{"role", "assistant"}, {"content", reply(user)}}}}}},
                                 {"usage", {{"prompt_tokens", 1}, {"completion_tokens", 1}}}};
    res.set_content(body.dump(), "application/json");
  });
  port_ = server_->bind_to_any_port("127.0.0.1");
  thread_ = std::thread([this] { server_->listen_after_bind(); });
  while (!server_->is_running()) std::this_thread::yield();
}

LoopbackLlmServer::~LoopbackLlmServer() {
  server_->stop();
  thread_.join();
}

std::string LoopbackLlmServer::url() const { return "http://127.0.0.1:" + std::to_string(port_) + "/v1"; }

std::string firstTwoMarkersReply(const std::string& user) {
  std::smatch m;
  if (user.find("Candidates:") != std::string::npos) {
    if (std::regex_search(user, m, std::regex("\\n(\\d+): in the"))) {
      return "{\"Thought\": \"go\", \"New Planning\": \"\", \"Action\": " + m[1].str() + "}";
    }
    return R"({"Thought": "nothing", "Action": "Stop"})";
  }
  if (std::regex_search(user, m, std::regex("in this view: (\\d+), (\\d+)"))) {
    return "{\"Waypoints\": [" + m[2].str() + "], \"Paths\": [[" + m[1].str() + ", " + m[2].str() + "]]}";
  }
  return "I see no floor.";
}

}  // namespace aonav::benchmarks::internal

// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <thread>

namespace httplib {
class Server;
}

namespace aonav::benchmarks::internal {

/// An OpenAI-style chat-completions server on 127.0.0.1 (a free port) that answers every call after
/// `delay_ms`: the model time of a real provider without its variance. `reply` maps the request's
/// user text to the answer text; a body without that text is answered with `reply("")`.
class LoopbackLlmServer {
 public:
  LoopbackLlmServer(int delay_ms, std::function<std::string(const std::string& user)> reply);
  ~LoopbackLlmServer();
  LoopbackLlmServer(const LoopbackLlmServer&) = delete;
  LoopbackLlmServer& operator=(const LoopbackLlmServer&) = delete;
  /// The base URL a provider config takes ("http://127.0.0.1:<port>/v1").
  std::string url() const;

 private:
  std::unique_ptr<httplib::Server> server_;
  int port_ = 0;
  std::thread thread_;
};

/// The answer of a model that understands the prompts of the proposal step: to a low-level prompt,
/// one path through the first two markers the prompt lists; to the PathAgent's, the first candidate
/// it lists; "Stop" when it lists none, and prose (unparseable) to anything else.
std::string firstTwoMarkersReply(const std::string& user);

}  // namespace aonav::benchmarks::internal

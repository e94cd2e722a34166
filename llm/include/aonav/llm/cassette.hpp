// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <map>
#include <memory>
#include <mutex>
#include <string>

#include "aonav/llm/llm_client.hpp"

namespace aonav::llm {

enum class CassetteMode {
  kOff,             ///< pass through
  kRecord,          ///< call the model and append every exchange
  kReplay,          ///< answer only from the cassette; a miss is an error naming the request
  kReplayOrRecord,  ///< replay hits, call the model for misses and record them
};

/// Parses "off" | "record" | "replay" | "replay_or_record". @throws InvalidArgument.
CassetteMode parseCassetteMode(const std::string& name);

/// The cassette key of a request: SHA-256 of its canonical JSON (client identity = provider,
/// model, sampling parameters; system and user text; SHA-256 of each image). Never includes keys
/// or headers.
std::string cassetteKey(const std::string& identity, const LlmRequest& request);

/// Record/replay around any LlmClient. The cassette is JSONL, one exchange per line
/// ({"key", "request": {identity, system, user, image_sha256}, "response": {text, tokens, ...}}),
/// appended and flushed as answers arrive, so an interrupted run keeps what it recorded.
class CassetteClient final : public LlmClient {
 public:
  /// `inner` may be null in replay mode; `identity` is the describe() of the configured client.
  /// @throws InvalidArgument naming the file when it cannot be read (replay) or written (record).
  CassetteClient(std::unique_ptr<LlmClient> inner, std::string identity, std::string path, CassetteMode mode);

  std::vector<Expected<LlmResponse>> completeAll(const std::vector<LlmRequest>& requests) override;
  std::string describe() const override { return identity_; }
  size_t size() const;
  /// Unreadable lines found when loading (torn by a killed run).
  size_t skippedLines() const { return skipped_lines_; }

 private:
  void append(const std::string& key, const LlmRequest& request, const LlmResponse& response);

  std::unique_ptr<LlmClient> inner_;
  std::string identity_;
  std::string path_;
  CassetteMode mode_;
  mutable std::mutex mutex_;
  std::map<std::string, LlmResponse> entries_;
  size_t skipped_lines_ = 0;
};

}  // namespace aonav::llm

// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <cstdint>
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

/// Size limits of a cassette, so a hostile or runaway file cannot exhaust memory.
struct CassetteLimits {
  std::uint64_t max_file_bytes = 256ull << 20;  ///< a larger cassette is refused on load (llm.cassette.max_file_bytes)
  std::uint64_t max_line_bytes = 8ull << 20;    ///< one exchange; refused on load and never recorded (llm.cassette.max_line_bytes)
  /// @throws InvalidArgument naming the bad field ("llm.cassette.<field>").
  void validate() const;
};

/// Record/replay around any LlmClient. The cassette is JSONL, one exchange per line
/// ({"key", "request": {identity, system, user, image_sha256}, "response": {text, tokens, ...}}),
/// appended and flushed as answers arrive, so an interrupted run keeps what it recorded. Every
/// write is checked: a failed append (full disk, EFBIG) throws InvalidArgument naming the cassette,
/// after cutting the file back to its last whole line. An exchange whose line would exceed
/// max_line_bytes is not recorded and is returned as the Error "cassette_line_too_large". An
/// exchange that would take the file past max_file_bytes (which the next load would refuse, so a
/// resume would be impossible) is not recorded either: its answer is returned as is, recording
/// stops (said once on stderr) and unrecorded() counts it; the file stays loadable.
/// Request texts are stored redacted (redactCredentials); keys and headers are never stored.
class CassetteClient final : public LlmClient {
 public:
  /// `inner` may be null in replay mode; `identity` is the describe() of the configured client.
  /// @throws InvalidArgument naming the file when it cannot be read (replay) or written (record),
  /// is not a regular file (a folder, FIFO or device), is larger than limits.max_file_bytes, or has
  /// a line longer than limits.max_line_bytes or nested deeper than kMaxJsonNesting (naming the line).
  CassetteClient(std::unique_ptr<LlmClient> inner, std::string identity, std::string path, CassetteMode mode,
                 const CassetteLimits& limits = {});

  std::vector<Expected<LlmResponse>> completeAll(const std::vector<LlmRequest>& requests) override;
  std::string describe() const override { return identity_; }
  size_t size() const;
  /// Answers not recorded because the cassette would have grown past limits.max_file_bytes.
  size_t unrecorded() const;
  /// Unreadable lines found when loading (torn by a killed run).
  size_t skippedLines() const { return skipped_lines_; }

 private:
  /// Empty on success, else why the exchange was not recorded (line too long).
  std::string append(const std::string& key, const LlmRequest& request, const LlmResponse& response);

  std::unique_ptr<LlmClient> inner_;
  std::string identity_;
  std::string path_;
  CassetteMode mode_;
  CassetteLimits limits_;
  mutable std::mutex mutex_;
  std::map<std::string, LlmResponse> entries_;
  size_t skipped_lines_ = 0;
  size_t unrecorded_ = 0;  ///< guarded by mutex_
};

}  // namespace aonav::llm

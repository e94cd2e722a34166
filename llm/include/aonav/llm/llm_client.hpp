// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <chrono>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "aonav/common/expected.hpp"
#include "aonav/llm/http_client.hpp"

namespace aonav::llm {

/// One multimodal chat request.
struct LlmRequest {
  std::string system;               ///< system / instruction prompt
  std::string user;                 ///< user text
  std::vector<std::string> images;  ///< PNG bytes, sent after the text
  /// Text sent just before each image (OpenAI: a text part, Gemini: a text part): empty, or one
  /// per image. Part of the cassette key when not empty.
  std::vector<std::string> image_labels;
  /// OpenAI's image_url "detail" ("low", "high", "auto"); "" = not sent (the API's default, auto).
  /// Gemini has no such field: it is not sent there. Part of the cassette key when not empty.
  std::string image_detail;
  std::string tag;                  ///< caller's label for logs ("low:front", "high"), not sent
  /// The step deadline: no attempt, backoff or Retry-After runs past it (HttpRequest::deadline);
  /// max() = none. Not part of the cassette key.
  std::chrono::steady_clock::time_point deadline = std::chrono::steady_clock::time_point::max();
};

/// Token prices of one model (USD per million tokens).
struct ModelPrice {
  /// Largest accepted price per million tokens (USD): far above any model's, and small enough that
  /// a run's cost stays a finite number.
  static constexpr double kMaxPerMtok = 1e6;
  double input_per_mtok = 0.0;   ///< in [0, kMaxPerMtok]
  double output_per_mtok = 0.0;  ///< in [0, kMaxPerMtok]

  /// A negative price would let a run's spending fall and llm.budget_usd never stop it; NaN or an
  /// infinite one makes every cost NaN. @throws InvalidArgument naming `where`.input_per_mtok or
  /// .output_per_mtok (e.g. where = llm.prices["gpt-4o"]) and the value unless both are finite and
  /// in [0, kMaxPerMtok].
  void validate(const std::string& where) const;
};

/// One answer with its accounting.
struct LlmResponse {
  std::string text;
  long input_tokens = 0;
  long output_tokens = 0;
  double latency_s = 0.0;  ///< wall time including retries
  int attempts = 1;
  double cost = 0.0;       ///< from the price table; 0 when the model is not listed
  bool from_cassette = false;
};

/// Settings of one provider endpoint.
struct ProviderConfig {
  std::string provider = "openai";  ///< "openai" (also vLLM, llama.cpp server, Ollama) or "gemini"
  std::string base_url = "https://api.openai.com/v1";
  std::string model = "gpt-4o";
  std::string api_key_env = "OPENAI_API_KEY";  ///< name of the environment variable holding the key
  double temperature = 0.0;         ///< in [0, 2]
  int max_tokens = 1024;            ///< in [1, 1000000]
  bool json_mode = true;            ///< ask for a JSON object where the API offers it
  RetryParams retry;
  std::map<std::string, ModelPrice> prices;  ///< model -> price (llm.prices, shared by the levels)

  /// @throws InvalidArgument naming the bad field under `prefix` (e.g. "llm.low"); a bad price
  /// as llm.prices["MODEL"].input_per_mtok or .output_per_mtok (ModelPrice::validate).
  void validate(const std::string& prefix) const;
};

/// Checks that `name` (the value of `field`, e.g. "llm.low.api_key_env") is an environment
/// variable name and not a pasted key. @throws InvalidArgument naming `field` but never the value
/// when it looks like a key (looksLikeKey) or is not a variable name. An empty name is allowed
/// (no key).
void validateKeyVariableName(const std::string& name, const std::string& field);

/// A multimodal LLM. `completeAll` runs requests concurrently: a batch waits for the slowest call.
/// Failures (HTTP errors after retries, the step deadline, oversized or malformed bodies) are
/// per-request Errors, never thrown; their messages and the answer texts never hold a credential
/// (redactCredentials) and are valid UTF-8 (a server's bytes that are not are replaced, validUtf8).
/// Error codes: "http_error", "rate_limited", "transport", "deadline", "response_too_large",
/// "malformed_body", "empty_answer" (and the cassette's "replay_miss", "cassette_line_too_large").
class LlmClient {
 public:
  virtual ~LlmClient() = default;
  virtual std::vector<Expected<LlmResponse>> completeAll(const std::vector<LlmRequest>& requests) = 0;
  Expected<LlmResponse> complete(const LlmRequest& request) { return completeAll({request})[0]; }
  /// Identity used in cassette keys: provider, model and sampling parameters.
  virtual std::string describe() const = 0;
};

/// The OpenAI chat-completions or Gemini generateContent client for `config`. The API key is
/// passed in by the caller (read from the environment in apps/), kept in memory only and sent
/// only as a header; it is never written to a cassette, log or result: answers and error messages
/// are redacted (the key's value, Authorization / x-goog-api-key values, key= parameters) before
/// they leave the client.
std::unique_ptr<LlmClient> makeHttpLlmClient(const ProviderConfig& config, const std::string& api_key);

}  // namespace aonav::llm

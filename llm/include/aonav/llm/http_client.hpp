// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <chrono>
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

namespace aonav::llm {

/// Timeouts and retries of HTTP calls to model services.
struct RetryParams {
  int max_attempts = 4;               ///< attempts per call including the first, in [1, 20]
  double initial_backoff_s = 0.5;     ///< first retry delay (s), doubled each time, in [0, 60]
  double max_backoff_s = 8.0;         ///< cap on one delay (s), in [0, 600]
  double jitter = 0.25;               ///< +- this fraction of each delay, in [0, 1]
  double timeout_s = 60.0;            ///< whole-attempt timeout (s), in (0, 3600]
  double connect_timeout_s = 10.0;    ///< (s), in (0, 600]
  double max_retry_after_s = 60.0;    ///< a server's Retry-After is honoured up to this (s)
  int max_concurrent = 8;             ///< transfers in flight at once, in [1, 256]
  unsigned seed = 1;                  ///< jitter random seed
  /// Model time of one navigation step (s), in (0, 3600]: bounds attempts, backoff and Retry-After
  /// of every call of the step together (HttpRequest::deadline; set by the ProposalStep).
  double step_deadline_s = 30.0;
  /// Largest response body accepted (bytes), in [1 KiB, 1 GiB]; refused while it is received
  /// (config key llm.max_response_bytes).
  std::uint64_t max_response_bytes = 4u << 20;

  /// @throws InvalidArgument naming the bad field ("llm.retry.<field>").
  void validate() const;
};

struct HttpRequest {
  std::string url;
  std::vector<std::string> headers;  ///< "Name: value"; never logged or recorded
  std::string body;                  ///< POST body (JSON)
  /// No attempt starts after this time, none runs past it and no backoff or Retry-After waits
  /// beyond it (the step deadline); max() = none.
  std::chrono::steady_clock::time_point deadline = std::chrono::steady_clock::time_point::max();
};

struct HttpResult {
  long status = 0;                   ///< HTTP status of the last attempt, 0 on transport errors
  std::string body;
  std::map<std::string, std::string> headers;  ///< lower-case names
  std::string error;                 ///< transport error or final HTTP failure, empty on success
  /// Why the call ended without an answer beyond the HTTP status: "deadline" (the step deadline
  /// left no time, or a Retry-After beyond it), "too_large" (llm.max_response_bytes), else empty.
  std::string failure;
  int attempts = 0;
  double seconds = 0.0;              ///< wall time including retries
  bool ok() const { return error.empty() && status >= 200 && status < 300; }
};

/// POSTs requests over libcurl's multi interface so that a batch waits for its slowest call, not
/// the sum, with retries (exponential backoff with jitter, Retry-After honoured) on 429, 5xx,
/// timeouts and connection errors. Other 4xx answers are final. Each request's deadline bounds its
/// attempts: an attempt starts only when at least min(timeout_s, 1 s, step_deadline_s / 4) is left, its timeout is
/// clipped to the time left, and a backoff or Retry-After that would end past the deadline fails
/// the call at once, saying so. A body larger than max_response_bytes (or a Content-Length above
/// it, or more than 64 KiB of headers) aborts the transfer as it arrives; it is not retried.
/// Thread-safe: each call uses its own curl handles. A value: it holds only its parameters, so a
/// copy is an independent client with the same retry policy.
class HttpClient {
 public:
  explicit HttpClient(const RetryParams& params);

  std::vector<HttpResult> postAll(const std::vector<HttpRequest>& requests) const;
  HttpResult post(const HttpRequest& request) const;
  const RetryParams& params() const { return params_; }

 private:
  RetryParams params_;
};

/// Base64 (RFC 4648) of bytes, for image data URLs.
std::string base64Encode(const std::string& bytes);
/// Lower-case hex SHA-256 of bytes.
std::string sha256Hex(const std::string& bytes);

/// SHA-256 of bytes given in pieces (a large file streamed through it), the same digest as
/// sha256Hex of their concatenation. Not thread-safe. Every OpenSSL call is checked: a failure
/// throws std::runtime_error (never a digest of part of the bytes), and update() after
/// hexDigest(), or a second hexDigest(), throws std::logic_error.
class Sha256 {
 public:
  Sha256();
  ~Sha256();
  Sha256(const Sha256&) = delete;
  Sha256& operator=(const Sha256&) = delete;
  void update(const char* data, size_t size);
  /// Lower-case hex of the digest of everything given; no update() may follow.
  std::string hexDigest();

 private:
  void* context_;  ///< EVP_MD_CTX (OpenSSL stays out of this header)
  bool finished_ = false;  ///< hexDigest() was called
};

}  // namespace aonav::llm

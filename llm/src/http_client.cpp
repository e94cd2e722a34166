// SPDX-License-Identifier: Apache-2.0
#include "aonav/llm/http_client.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <iomanip>
#include <limits>
#include <mutex>
#include <new>
#include <optional>
#include <random>
#include <stdexcept>
#include <sstream>
#include <thread>

#include <curl/curl.h>
#include <openssl/evp.h>

#include "aonav/common/errors.hpp"

namespace aonav::llm {

void RetryParams::validate() const {
  requireParam(max_attempts >= 1 && max_attempts <= 20, "llm.retry.max_attempts", max_attempts, "must be in [1, 20]");
  requireParam(initial_backoff_s >= 0 && initial_backoff_s <= 60, "llm.retry.initial_backoff_s", initial_backoff_s, "must be in [0, 60] s");
  requireParam(max_backoff_s >= 0 && max_backoff_s <= 600, "llm.retry.max_backoff_s", max_backoff_s, "must be in [0, 600] s");
  requireParam(jitter >= 0 && jitter <= 1, "llm.retry.jitter", jitter, "must be in [0, 1]");
  requireParam(timeout_s > 0 && timeout_s <= 3600, "llm.retry.timeout_s", timeout_s, "must be in (0, 3600] s");
  requireParam(connect_timeout_s > 0 && connect_timeout_s <= 600, "llm.retry.connect_timeout_s", connect_timeout_s, "must be in (0, 600] s");
  requireParam(max_retry_after_s >= 0 && max_retry_after_s <= 3600, "llm.retry.max_retry_after_s", max_retry_after_s,
               "must be in [0, 3600] s");
  requireParam(max_concurrent >= 1 && max_concurrent <= 256, "llm.retry.max_concurrent", max_concurrent, "must be in [1, 256]");
  requireParam(step_deadline_s > 0 && step_deadline_s <= 3600, "llm.retry.step_deadline_s", step_deadline_s,
               "must be in (0, 3600] s");
  requireParam(max_response_bytes >= 1024 && max_response_bytes <= (1ull << 30), "llm.max_response_bytes",
               max_response_bytes, "must be in [1024, 1073741824] bytes");
}

namespace {

using Clock = std::chrono::steady_clock;

// Response headers beyond this are refused (libcurl bounds each header line, not their number).
constexpr size_t kMaxHeaderBytes = 64 * 1024;

void globalInit() {
  static std::once_flag once;
  std::call_once(once, [] { curl_global_init(CURL_GLOBAL_DEFAULT); });
}

double secondsBetween(Clock::time_point from, Clock::time_point to) {
  return std::chrono::duration<double>(to - from).count();
}

std::string seconds(double s) {
  std::ostringstream out;
  out << std::fixed << std::setprecision(s < 10 ? 2 : 0) << s << " s";
  return out.str();
}

bool retryableStatus(long status) { return status == 429 || status == 408 || (status >= 500 && status <= 599); }

// One call's state across attempts.
struct Transfer {
  const HttpRequest* request = nullptr;
  HttpResult* result = nullptr;
  CURL* easy = nullptr;
  curl_slist* headers = nullptr;
  std::string body;
  std::map<std::string, std::string> response_headers;
  size_t header_bytes = 0;
  std::uint64_t max_body = 0;
  bool body_too_large = false;     // set by the callbacks, which then abort the transfer
  bool headers_too_large = false;
  Clock::time_point started;
  Clock::time_point not_before;
  bool active = false;
  bool done = false;
};

// libcurl callbacks: no exception may leave them (noexcept; an allocation failure aborts the
// transfer instead).
size_t writeBody(char* data, size_t size, size_t count, void* user) noexcept {
  auto& t = *static_cast<Transfer*>(user);
  const size_t n = size * count;
  if (t.body.size() + n > t.max_body) {
    t.body_too_large = true;
    return 0;  // CURLE_WRITE_ERROR
  }
  try {
    t.body.append(data, n);
  } catch (...) {
    t.body_too_large = true;
    return 0;
  }
  return n;
}

size_t writeHeader(char* data, size_t size, size_t count, void* user) noexcept {
  auto& t = *static_cast<Transfer*>(user);
  const size_t n = size * count;
  t.header_bytes += n;
  if (t.header_bytes > kMaxHeaderBytes) {
    t.headers_too_large = true;
    return 0;
  }
  try {
    const std::string line(data, n);
    const auto colon = line.find(':');
    if (colon != std::string::npos) {
      std::string name = line.substr(0, colon);
      std::transform(name.begin(), name.end(), name.begin(), [](unsigned char c) { return std::tolower(c); });
      std::string value = line.substr(colon + 1);
      const auto b = value.find_first_not_of(" \t");
      const auto e = value.find_last_not_of(" \t\r\n");
      value = b == std::string::npos ? "" : value.substr(b, e - b + 1);
      // A declared body beyond the limit is refused before it is sent.
      if (name == "content-length") {
        char* end = nullptr;
        const unsigned long long declared = std::strtoull(value.c_str(), &end, 10);
        if (end != value.c_str() && declared > t.max_body) {
          t.body_too_large = true;
          return 0;
        }
      }
      t.response_headers[name] = value;
    }
  } catch (...) {
    t.headers_too_large = true;
    return 0;
  }
  return n;
}

// A Retry-After in seconds (RFC 9110 delay-seconds); nullopt when absent or not a finite
// non-negative number (an HTTP-date is not parsed: the computed backoff applies).
std::optional<double> retryAfter(const std::map<std::string, std::string>& headers) {
  const auto it = headers.find("retry-after");
  if (it == headers.end()) return std::nullopt;
  char* end = nullptr;
  const double value = std::strtod(it->second.c_str(), &end);
  if (end == it->second.c_str() || !std::isfinite(value) || value < 0) return std::nullopt;
  return value;
}

// One postAll: its transfers on one libcurl multi handle, each started when a slot is free and
// its backoff has passed, retried or finished within its deadline. Not copyable: libcurl holds
// pointers to the transfers.
class TransferBatch {
 public:
  TransferBatch(const RetryParams& params, const std::vector<HttpRequest>& requests, std::vector<HttpResult>& results)
      : params_(params), transfers_(requests.size()), rng_(params.seed), multi_(curl_multi_init()), t0_(Clock::now()),
        // The least time an attempt needs to be worth starting (a short step deadline still allows one).
        min_attempt_s_(std::min({params.timeout_s, 1.0, 0.25 * params.step_deadline_s})),
        remaining_(requests.size()),
        deadline_text_("the step deadline (llm.retry.step_deadline_s = " + seconds(params.step_deadline_s) + ")") {
    for (size_t i = 0; i < requests.size(); ++i) {
      transfers_[i].request = &requests[i];
      transfers_[i].result = &results[i];
      transfers_[i].not_before = t0_;
      transfers_[i].started = t0_;
      transfers_[i].max_body = params_.max_response_bytes;
    }
  }
  ~TransferBatch() { curl_multi_cleanup(multi_); }
  TransferBatch(const TransferBatch&) = delete;
  TransferBatch& operator=(const TransferBatch&) = delete;

  // Until every transfer has finished: start what is due, let curl work, end the attempts it
  // completed, sleep until curl has work or the next retry is due.
  void run() {
    failCallsWithoutTime();
    while (remaining_ > 0) {
      startDueTransfers();
      if (remaining_ == 0) break;
      int running = 0;
      curl_multi_perform(multi_, &running);
      endCompletedAttempts();
      if (remaining_ == 0) break;
      waitForWork();
    }
  }

 private:
  void finish(Transfer& t, const std::string& error, const std::string& failure) {
    t.result->error = error;
    t.result->failure = failure;
    t.result->seconds = secondsBetween(t0_, Clock::now());
    t.done = true;
    --remaining_;
  }

  static double timeLeft(const Transfer& t, Clock::time_point now) {
    return t.request->deadline == Clock::time_point::max() ? std::numeric_limits<double>::infinity()
                                                           : secondsBetween(now, t.request->deadline);
  }

  // The next attempt's easy handle, its timeouts clipped to the `left` seconds of its deadline.
  void start(Transfer& t, double left) {
    t.body.clear();
    t.response_headers.clear();
    t.header_bytes = 0;
    t.easy = curl_easy_init();
    for (const auto& h : t.request->headers) t.headers = curl_slist_append(t.headers, h.c_str());
    const double attempt_s = std::min(params_.timeout_s, left);
    curl_easy_setopt(t.easy, CURLOPT_URL, t.request->url.c_str());
    curl_easy_setopt(t.easy, CURLOPT_POST, 1L);
    curl_easy_setopt(t.easy, CURLOPT_POSTFIELDS, t.request->body.c_str());
    curl_easy_setopt(t.easy, CURLOPT_POSTFIELDSIZE_LARGE, static_cast<curl_off_t>(t.request->body.size()));
    curl_easy_setopt(t.easy, CURLOPT_HTTPHEADER, t.headers);
    curl_easy_setopt(t.easy, CURLOPT_WRITEFUNCTION, writeBody);
    curl_easy_setopt(t.easy, CURLOPT_WRITEDATA, &t);
    curl_easy_setopt(t.easy, CURLOPT_HEADERFUNCTION, writeHeader);
    curl_easy_setopt(t.easy, CURLOPT_HEADERDATA, &t);
    curl_easy_setopt(t.easy, CURLOPT_MAXFILESIZE_LARGE, static_cast<curl_off_t>(params_.max_response_bytes));
    curl_easy_setopt(t.easy, CURLOPT_TIMEOUT_MS, std::max(1L, static_cast<long>(attempt_s * 1000)));
    curl_easy_setopt(t.easy, CURLOPT_CONNECTTIMEOUT_MS,
                     std::max(1L, static_cast<long>(std::min(params_.connect_timeout_s, attempt_s) * 1000)));
    curl_easy_setopt(t.easy, CURLOPT_NOSIGNAL, 1L);
    curl_easy_setopt(t.easy, CURLOPT_PRIVATE, &t);
    curl_multi_add_handle(multi_, t.easy);
    t.active = true;
    ++t.result->attempts;
  }

  void release(Transfer& t) {
    curl_multi_remove_handle(multi_, t.easy);
    curl_easy_cleanup(t.easy);
    curl_slist_free_all(t.headers);
    t.easy = nullptr;
    t.headers = nullptr;
    t.active = false;
  }

  // Exponential backoff with jitter before attempt `attempt` + 1.
  double backoff(int attempt) {
    double delay = params_.initial_backoff_s * std::pow(2.0, attempt - 1);
    delay = std::min(delay, params_.max_backoff_s);
    delay *= 1.0 + std::uniform_real_distribution<double>(-params_.jitter, params_.jitter)(rng_);
    return std::max(0.0, delay);
  }

  // A call that has not started yet and whose deadline leaves no room for an attempt fails now.
  void failCallsWithoutTime() {
    for (auto& t : transfers_) {
      const double left = timeLeft(t, t0_);
      if (left < min_attempt_s_) {
        finish(t, "no time left for an attempt (" + seconds(std::max(0.0, left)) + " left of " + deadline_text_ + ")",
               "deadline");
      }
    }
  }

  // Starts every waiting transfer whose backoff has passed, while fewer than max_concurrent fly.
  void startDueTransfers() {
    const auto now = Clock::now();
    int in_flight = 0;
    for (const auto& t : transfers_) in_flight += t.active;
    for (auto& t : transfers_) {
      if (!t.done && !t.active && t.not_before <= now && in_flight < params_.max_concurrent) {
        const double left = timeLeft(t, now);
        if (left < min_attempt_s_) {
          // Waiting for a free slot ate the time.
          finish(t, (t.result->error.empty() ? std::string() : t.result->error + "; then ") + "no time left for attempt " +
                        std::to_string(t.result->attempts + 1) + " (" + seconds(std::max(0.0, left)) + " left of " +
                        deadline_text_ + ")",
                 "deadline");
          continue;
        }
        start(t, left);
        ++in_flight;
      }
    }
  }

  void endCompletedAttempts() {
    int queued = 0;
    while (CURLMsg* msg = curl_multi_info_read(multi_, &queued)) {
      if (msg->msg != CURLMSG_DONE) continue;
      Transfer* t = nullptr;
      curl_easy_getinfo(msg->easy_handle, CURLINFO_PRIVATE, reinterpret_cast<char**>(&t));
      long status = 0;
      curl_easy_getinfo(msg->easy_handle, CURLINFO_RESPONSE_CODE, &status);
      endAttempt(*t, msg->data.result, status);
    }
  }

  // One attempt ended with `code` (and `status` when it is CURLE_OK): the call finishes, or waits
  // for its next attempt.
  void endAttempt(Transfer& t, CURLcode code, long status) {
    HttpResult& r = *t.result;
    const bool too_large = t.body_too_large || code == CURLE_FILESIZE_EXCEEDED;
    const bool headers_too_large = t.headers_too_large;
    r.status = code == CURLE_OK ? status : 0;
    r.body = std::move(t.body);
    t.body.clear();
    r.headers = t.response_headers;
    const bool transport_error = code != CURLE_OK;
    const auto headers = t.response_headers;
    release(t);
    if (too_large || headers_too_large) {
      r.body.clear();
      finish(t, too_large ? "the response body exceeds llm.max_response_bytes = " +
                                std::to_string(params_.max_response_bytes) + " bytes (refused while receiving it)"
                          : "the response headers exceed " + std::to_string(kMaxHeaderBytes) + " bytes",
             "too_large");
      return;
    }
    const std::string attempt_error =
        transport_error ? std::string("transport error: ") + curl_easy_strerror(code)
                        : (status < 200 || status >= 300 ? "HTTP " + std::to_string(status) : std::string());
    const bool retry = transport_error || retryableStatus(status);
    if (retry && r.attempts < params_.max_attempts) {
      scheduleRetry(t, attempt_error, retryAfter(headers));
      return;
    }
    finish(t, attempt_error, "");
  }

  // After a retryable failure: the next attempt waits for the backoff (at least the server's
  // Retry-After, capped); the call fails at once when that wait would end past its deadline.
  void scheduleRetry(Transfer& t, const std::string& attempt_error, std::optional<double> after) {
    HttpResult& r = *t.result;
    const auto done_at = Clock::now();
    const double left = timeLeft(t, done_at);
    if (after && *after > left) {
      finish(t, attempt_error + ": the server's Retry-After of " + seconds(*after) + " is beyond " + deadline_text_ +
                    " (" + seconds(std::max(0.0, left)) + " left)",
             "deadline");
      return;
    }
    double delay = backoff(r.attempts);
    if (after) delay = std::max(delay, std::min(*after, params_.max_retry_after_s));
    if (delay + min_attempt_s_ > left) {
      finish(t, attempt_error + "; no time left for attempt " + std::to_string(r.attempts + 1) + " after a " +
                    seconds(delay) + " backoff (" + seconds(std::max(0.0, left)) + " left of " + deadline_text_ + ")",
             "deadline");
      return;
    }
    r.error = attempt_error;  // kept until the next attempt ends
    t.not_before = done_at + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(delay));
  }

  // Sleeps until curl has work or the next retry is due (50 ms at most).
  void waitForWork() {
    auto wait = std::chrono::milliseconds(50);
    for (const auto& t : transfers_) {
      if (!t.done && !t.active) {
        wait = std::min(wait, std::chrono::duration_cast<std::chrono::milliseconds>(t.not_before - Clock::now()));
      }
    }
    int numfds = 0;
    curl_multi_poll(multi_, nullptr, 0, static_cast<int>(std::max<long long>(0, wait.count())), &numfds);
  }

  const RetryParams& params_;
  std::vector<Transfer> transfers_;
  std::mt19937 rng_;
  CURLM* multi_;
  const Clock::time_point t0_;
  const double min_attempt_s_;
  size_t remaining_;
  const std::string deadline_text_;
};

}  // namespace

HttpClient::HttpClient(const RetryParams& params) : params_(params) {
  params_.validate();
  globalInit();
}

HttpResult HttpClient::post(const HttpRequest& request) const { return postAll({request})[0]; }

std::vector<HttpResult> HttpClient::postAll(const std::vector<HttpRequest>& requests) const {
  std::vector<HttpResult> results(requests.size());
  TransferBatch(params_, requests, results).run();
  return results;
}

std::string base64Encode(const std::string& bytes) {
  static const char kTable[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  size_t i = 0;
  for (; i + 2 < bytes.size(); i += 3) {
    const unsigned v = (static_cast<unsigned char>(bytes[i]) << 16) | (static_cast<unsigned char>(bytes[i + 1]) << 8) |
                       static_cast<unsigned char>(bytes[i + 2]);
    out += kTable[(v >> 18) & 63];
    out += kTable[(v >> 12) & 63];
    out += kTable[(v >> 6) & 63];
    out += kTable[v & 63];
  }
  if (i + 1 == bytes.size()) {
    const unsigned v = static_cast<unsigned char>(bytes[i]) << 16;
    out += kTable[(v >> 18) & 63];
    out += kTable[(v >> 12) & 63];
    out += "==";
  } else if (i + 2 == bytes.size()) {
    const unsigned v = (static_cast<unsigned char>(bytes[i]) << 16) | (static_cast<unsigned char>(bytes[i + 1]) << 8);
    out += kTable[(v >> 18) & 63];
    out += kTable[(v >> 12) & 63];
    out += kTable[(v >> 6) & 63];
    out += '=';
  }
  return out;
}

namespace {

std::string hexOf(const unsigned char* digest, unsigned int length) {
  static const char kHex[] = "0123456789abcdef";
  std::string out;
  for (unsigned i = 0; i < length; ++i) {
    out += kHex[digest[i] >> 4];
    out += kHex[digest[i] & 15];
  }
  return out;
}

}  // namespace

std::string sha256Hex(const std::string& bytes) {
  unsigned char digest[EVP_MAX_MD_SIZE];
  unsigned int length = 0;
  if (EVP_Digest(bytes.data(), bytes.size(), digest, &length, EVP_sha256(), nullptr) != 1 || length != 32) {
    throw std::runtime_error("SHA-256: EVP_Digest failed");
  }
  return hexOf(digest, length);
}

Sha256::Sha256() : context_(EVP_MD_CTX_new()) {
  if (context_ == nullptr || EVP_DigestInit_ex(static_cast<EVP_MD_CTX*>(context_), EVP_sha256(), nullptr) != 1) {
    throw std::bad_alloc();
  }
}

Sha256::~Sha256() { EVP_MD_CTX_free(static_cast<EVP_MD_CTX*>(context_)); }

void Sha256::update(const char* data, size_t size) {
  if (finished_) throw std::logic_error("Sha256::update after hexDigest");
  if (EVP_DigestUpdate(static_cast<EVP_MD_CTX*>(context_), data, size) != 1) {
    throw std::runtime_error("SHA-256: EVP_DigestUpdate failed");  // a digest of part of the bytes is never returned
  }
}

std::string Sha256::hexDigest() {
  unsigned char digest[EVP_MAX_MD_SIZE];
  unsigned int length = 0;
  if (finished_) throw std::logic_error("Sha256::hexDigest called twice");
  finished_ = true;
  if (EVP_DigestFinal_ex(static_cast<EVP_MD_CTX*>(context_), digest, &length) != 1 || length != 32) {
    throw std::runtime_error("SHA-256: EVP_DigestFinal_ex failed");
  }
  return hexOf(digest, length);
}

}  // namespace aonav::llm

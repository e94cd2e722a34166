// SPDX-License-Identifier: Apache-2.0
#include "aonav/llm/http_client.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <mutex>
#include <random>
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
  requireParam(max_retry_after_s >= 0, "llm.retry.max_retry_after_s", max_retry_after_s, "must be >= 0 s");
  requireParam(max_concurrent >= 1 && max_concurrent <= 256, "llm.retry.max_concurrent", max_concurrent, "must be in [1, 256]");
}

namespace {

using Clock = std::chrono::steady_clock;

void globalInit() {
  static std::once_flag once;
  std::call_once(once, [] { curl_global_init(CURL_GLOBAL_DEFAULT); });
}

size_t writeBody(char* data, size_t size, size_t count, void* user) {
  static_cast<std::string*>(user)->append(data, size * count);
  return size * count;
}

size_t writeHeader(char* data, size_t size, size_t count, void* user) {
  const std::string line(data, size * count);
  const auto colon = line.find(':');
  if (colon != std::string::npos) {
    std::string name = line.substr(0, colon);
    std::transform(name.begin(), name.end(), name.begin(), [](unsigned char c) { return std::tolower(c); });
    std::string value = line.substr(colon + 1);
    const auto b = value.find_first_not_of(" \t");
    const auto e = value.find_last_not_of(" \t\r\n");
    value = b == std::string::npos ? "" : value.substr(b, e - b + 1);
    (*static_cast<std::map<std::string, std::string>*>(user))[name] = value;
  }
  return size * count;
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
  Clock::time_point started;
  Clock::time_point not_before;
  bool active = false;
  bool done = false;
};

}  // namespace

HttpClient::HttpClient(const RetryParams& params) : params_(params) {
  params_.validate();
  globalInit();
}

HttpClient::~HttpClient() = default;

HttpResult HttpClient::post(const HttpRequest& request) const { return postAll({request})[0]; }

std::vector<HttpResult> HttpClient::postAll(const std::vector<HttpRequest>& requests) const {
  std::vector<HttpResult> results(requests.size());
  std::vector<Transfer> transfers(requests.size());
  std::mt19937 rng(params_.seed);
  CURLM* multi = curl_multi_init();
  const auto t0 = Clock::now();
  for (size_t i = 0; i < requests.size(); ++i) {
    transfers[i].request = &requests[i];
    transfers[i].result = &results[i];
    transfers[i].not_before = t0;
    transfers[i].started = t0;
  }
  auto start = [&](Transfer& t) {
    t.body.clear();
    t.response_headers.clear();
    t.easy = curl_easy_init();
    for (const auto& h : t.request->headers) t.headers = curl_slist_append(t.headers, h.c_str());
    curl_easy_setopt(t.easy, CURLOPT_URL, t.request->url.c_str());
    curl_easy_setopt(t.easy, CURLOPT_POST, 1L);
    curl_easy_setopt(t.easy, CURLOPT_POSTFIELDS, t.request->body.c_str());
    curl_easy_setopt(t.easy, CURLOPT_POSTFIELDSIZE_LARGE, static_cast<curl_off_t>(t.request->body.size()));
    curl_easy_setopt(t.easy, CURLOPT_HTTPHEADER, t.headers);
    curl_easy_setopt(t.easy, CURLOPT_WRITEFUNCTION, writeBody);
    curl_easy_setopt(t.easy, CURLOPT_WRITEDATA, &t.body);
    curl_easy_setopt(t.easy, CURLOPT_HEADERFUNCTION, writeHeader);
    curl_easy_setopt(t.easy, CURLOPT_HEADERDATA, &t.response_headers);
    curl_easy_setopt(t.easy, CURLOPT_TIMEOUT_MS, static_cast<long>(params_.timeout_s * 1000));
    curl_easy_setopt(t.easy, CURLOPT_CONNECTTIMEOUT_MS, static_cast<long>(params_.connect_timeout_s * 1000));
    curl_easy_setopt(t.easy, CURLOPT_NOSIGNAL, 1L);
    curl_easy_setopt(t.easy, CURLOPT_PRIVATE, &t);
    curl_multi_add_handle(multi, t.easy);
    t.active = true;
    ++t.result->attempts;
  };
  auto release = [&](Transfer& t) {
    curl_multi_remove_handle(multi, t.easy);
    curl_easy_cleanup(t.easy);
    curl_slist_free_all(t.headers);
    t.easy = nullptr;
    t.headers = nullptr;
    t.active = false;
  };
  auto backoff = [&](int attempt, const std::map<std::string, std::string>& headers) {
    double delay = params_.initial_backoff_s * std::pow(2.0, attempt - 1);
    delay = std::min(delay, params_.max_backoff_s);
    delay *= 1.0 + std::uniform_real_distribution<double>(-params_.jitter, params_.jitter)(rng);
    const auto it = headers.find("retry-after");
    if (it != headers.end()) {
      try {
        delay = std::max(delay, std::min(std::stod(it->second), params_.max_retry_after_s));
      } catch (const std::exception&) {
        // An HTTP-date Retry-After is not parsed; the computed backoff applies.
      }
    }
    return std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(std::max(0.0, delay)));
  };
  size_t remaining = transfers.size();
  while (remaining > 0) {
    const auto now = Clock::now();
    int in_flight = 0;
    for (const auto& t : transfers) in_flight += t.active;
    for (auto& t : transfers) {
      if (!t.done && !t.active && t.not_before <= now && in_flight < params_.max_concurrent) {
        start(t);
        ++in_flight;
      }
    }
    int running = 0;
    curl_multi_perform(multi, &running);
    int queued = 0;
    while (CURLMsg* msg = curl_multi_info_read(multi, &queued)) {
      if (msg->msg != CURLMSG_DONE) continue;
      Transfer* t = nullptr;
      curl_easy_getinfo(msg->easy_handle, CURLINFO_PRIVATE, reinterpret_cast<char**>(&t));
      long status = 0;
      curl_easy_getinfo(msg->easy_handle, CURLINFO_RESPONSE_CODE, &status);
      const CURLcode code = msg->data.result;
      HttpResult& r = *t->result;
      r.status = code == CURLE_OK ? status : 0;
      r.body = t->body;
      r.headers = t->response_headers;
      const bool transport_error = code != CURLE_OK;
      const bool retry = transport_error || retryableStatus(status);
      const auto headers = t->response_headers;
      release(*t);
      if (retry && r.attempts < params_.max_attempts) {
        t->not_before = Clock::now() + backoff(r.attempts, headers);
        continue;
      }
      if (transport_error) {
        r.error = std::string("transport error: ") + curl_easy_strerror(code);
      } else if (status < 200 || status >= 300) {
        r.error = "HTTP " + std::to_string(status);
      }
      r.seconds = std::chrono::duration<double>(Clock::now() - t0).count();
      t->done = true;
      --remaining;
    }
    if (remaining == 0) break;
    // Sleep until curl has work or the next retry is due.
    auto wait = std::chrono::milliseconds(50);
    for (const auto& t : transfers) {
      if (!t.done && !t.active) {
        wait = std::min(wait, std::chrono::duration_cast<std::chrono::milliseconds>(t.not_before - Clock::now()));
      }
    }
    int numfds = 0;
    curl_multi_poll(multi, nullptr, 0, static_cast<int>(std::max<long long>(0, wait.count())), &numfds);
  }
  curl_multi_cleanup(multi);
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

std::string sha256Hex(const std::string& bytes) {
  unsigned char digest[EVP_MAX_MD_SIZE];
  unsigned int length = 0;
  EVP_Digest(bytes.data(), bytes.size(), digest, &length, EVP_sha256(), nullptr);
  static const char kHex[] = "0123456789abcdef";
  std::string out;
  for (unsigned i = 0; i < length; ++i) {
    out += kHex[digest[i] >> 4];
    out += kHex[digest[i] & 15];
  }
  return out;
}

}  // namespace aonav::llm

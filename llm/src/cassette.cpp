// SPDX-License-Identifier: Apache-2.0
#include "aonav/llm/cassette.hpp"

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <nlohmann/json.hpp>

#include "aonav/common/enum_names.hpp"
#include "aonav/common/errors.hpp"
#include "aonav/common/record_file_reader.hpp"
#include "aonav/common/text.hpp"
#include "aonav/llm/redaction.hpp"

namespace aonav::llm {

using nlohmann::json;

CassetteMode parseCassetteMode(const std::string& name) {
  static constexpr EnumName<CassetteMode> kNames[] = {{CassetteMode::kOff, "off"},
                                                      {CassetteMode::kRecord, "record"},
                                                      {CassetteMode::kReplay, "replay"},
                                                      {CassetteMode::kReplayOrRecord, "replay_or_record"}};
  return parseName(kNames, name, "llm.cassette.mode", "expected off, record, replay or replay_or_record");
}

namespace {
json canonical(const std::string& identity, const LlmRequest& r) {
  json images = json::array();
  for (const auto& png : r.images) images.push_back(sha256Hex(png));
  json key = {{"identity", identity}, {"system", r.system}, {"user", r.user}, {"image_sha256", images}};
  // Only when set, so that the keys of requests without them (llm.protocol aonav) stay as recorded.
  if (!r.image_labels.empty()) key["image_labels"] = r.image_labels;
  if (!r.image_detail.empty()) key["image_detail"] = r.image_detail;
  return key;
}
}  // namespace

std::string cassetteKey(const std::string& identity, const LlmRequest& request) {
  return sha256Hex(canonical(identity, request).dump(-1, ' ', false, json::error_handler_t::replace));
}

void CassetteLimits::validate() const {
  requireParam(max_file_bytes >= 1024, "llm.cassette.max_file_bytes", max_file_bytes, "must be >= 1024 bytes");
  requireParam(max_line_bytes >= 1024, "llm.cassette.max_line_bytes", max_line_bytes, "must be >= 1024 bytes");
}

CassetteClient::CassetteClient(std::unique_ptr<LlmClient> inner, std::string identity, std::string path,
                               CassetteMode mode, const CassetteLimits& limits)
    : inner_(std::move(inner)), identity_(std::move(identity)), path_(std::move(path)), mode_(mode), limits_(limits) {
  limits_.validate();
  if (mode_ != CassetteMode::kReplay && !inner_) {
    throw InvalidArgument("llm.cassette: recording needs a model client");
  }
  if (mode_ == CassetteMode::kOff) return;
  std::error_code ec;
  if (!std::filesystem::exists(path_, ec)) {
    if (mode_ == CassetteMode::kReplay) throw InvalidArgument(path_ + ": no such cassette to replay");
    return;
  }
  // Bounded before it is read; every line bounded before it is parsed; a regular file only.
  RecordFileLimits bounds;
  bounds.max_file_bytes = limits_.max_file_bytes;
  bounds.max_line_bytes = limits_.max_line_bytes;
  bounds.file_limit_name = "llm.cassette.max_file_bytes";
  bounds.line_limit_name = "llm.cassette.max_line_bytes";
  RecordFileReader in(path_, bounds);
  for (std::string line; in.next(line);) {
    const size_t line_number = in.lineNumber();
    if (line.empty()) continue;
    requireJsonNesting(line, path_ + ": line " + std::to_string(line_number));
    try {
      const json e = json::parse(line);
      LlmResponse r;
      const json& resp = e.at("response");
      r.text = resp.at("text").get<std::string>();
      r.input_tokens = resp.value("input_tokens", 0L);
      r.output_tokens = resp.value("output_tokens", 0L);
      r.latency_s = resp.value("latency_s", 0.0);
      r.cost = resp.value("cost", 0.0);
      r.from_cassette = true;
      entries_[e.at("key").get<std::string>()] = r;
    } catch (const json::exception&) {
      // A line torn by a killed run: skipped (and counted), the exchange is simply not recorded.
      ++skipped_lines_;
    }
  }
}

size_t CassetteClient::size() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return entries_.size();
}

size_t CassetteClient::unrecorded() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return unrecorded_;
}

namespace {

// Appends `bytes` to `path` with every result checked; on failure cuts the file back to its size
// before the append (a torn line never stays) and throws naming the file.
void appendChecked(const std::string& path, const std::string& bytes) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC | O_NOFOLLOW, 0644);
  if (fd < 0 && errno == ELOOP) {
    throw InvalidArgument(path + ": is a symbolic link; aonav records only into a regular file (a link could "
                          "write elsewhere): replace it with the file itself");
  }
  if (fd < 0) throw InvalidArgument(path + ": cannot append to cassette: " + std::strerror(errno));
  struct stat before {};
  const bool sized = ::fstat(fd, &before) == 0;
  const char* data = bytes.data();
  size_t left = bytes.size();
  int error = 0;
  while (left > 0) {
    const ssize_t n = ::write(fd, data, left);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      error = n < 0 ? errno : EIO;
      break;
    }
    data += n;
    left -= static_cast<size_t>(n);
  }
  if (error == 0 && ::fsync(fd) != 0) error = errno;
  if (error != 0 && sized) {
    if (::ftruncate(fd, before.st_size) != 0) {
      // The torn line stays; loading skips it (and counts it).
    }
  }
  if (::close(fd) != 0 && error == 0) error = errno;
  if (error != 0) {
    throw InvalidArgument(path + ": cannot append to cassette (" + std::to_string(bytes.size()) +
                          " bytes): " + std::strerror(error));
  }
}

}  // namespace

std::string CassetteClient::append(const std::string& key, const LlmRequest& request, const LlmResponse& response) {
  json stored_request = canonical(identity_, request);
  stored_request["system"] = redactCredentials(request.system);
  stored_request["user"] = redactCredentials(request.user);
  const std::string line = json{{"key", key},
                                {"request", stored_request},
                                {"response",
                                 {{"text", response.text}, {"input_tokens", response.input_tokens},
                                  {"output_tokens", response.output_tokens}, {"latency_s", response.latency_s},
                                  {"cost", response.cost}}}}
                               .dump(-1, ' ', false, json::error_handler_t::replace);
  if (line.size() + 1 > limits_.max_line_bytes) {
    return path_ + ": the exchange for " + (request.tag.empty() ? "a request" : request.tag) + " would be a " +
           std::to_string(line.size()) + "-byte line, beyond llm.cassette.max_line_bytes = " +
           std::to_string(limits_.max_line_bytes) + ": not recorded";
  }
  std::lock_guard<std::mutex> lock(mutex_);
  if (!path_.empty() && std::filesystem::path(path_).has_parent_path()) {
    std::error_code ec;
    std::filesystem::create_directories(std::filesystem::path(path_).parent_path(), ec);
    if (ec) throw InvalidArgument(path_ + ": cannot create the cassette's folder: " + ec.message());
  }
  bool needs_newline = false;
  {
    // A run killed mid-write leaves a torn last line: start a fresh one after it.
    std::ifstream in(path_, std::ios::binary | std::ios::ate);
    if (in && in.tellg() > 0) {
      in.seekg(-1, std::ios::end);
      needs_newline = in.get() != '\n';
    }
  }
  const std::string bytes = (needs_newline ? "\n" : "") + line + "\n";
  // A cassette past max_file_bytes could not be loaded again (a resume would be refused), so
  // recording stops before it: the answer is still used, it is only not kept (a resume asks again).
  std::error_code size_error;
  const std::uint64_t size = std::filesystem::exists(path_, size_error) ? std::filesystem::file_size(path_, size_error) : 0;
  if (!size_error && size + bytes.size() > limits_.max_file_bytes) {
    ++unrecorded_;
    if (unrecorded_ == 1) {
      std::cerr << "aonav: " << path_ << ": the cassette is " << size << " bytes; recording this exchange would take it "
                << "past llm.cassette.max_file_bytes = " << limits_.max_file_bytes
                << " (a larger cassette is refused when loaded), so answers from here on are used but not recorded; "
                << "raise llm.cassette.max_file_bytes to keep them\n";
    }
    entries_[key] = response;  // this run still asks nothing twice
    return "";
  }
  appendChecked(path_, bytes);
  entries_[key] = response;
  return "";
}

std::vector<Expected<LlmResponse>> CassetteClient::completeAll(const std::vector<LlmRequest>& requests) {
  if (mode_ == CassetteMode::kOff) return inner_->completeAll(requests);
  std::vector<Expected<LlmResponse>> out(requests.size(), Expected<LlmResponse>(Error{"pending", ""}));
  std::vector<size_t> misses;
  std::vector<std::string> keys;
  for (size_t i = 0; i < requests.size(); ++i) {
    keys.push_back(cassetteKey(identity_, requests[i]));
    std::lock_guard<std::mutex> lock(mutex_);
    const auto it = mode_ == CassetteMode::kRecord ? entries_.end() : entries_.find(keys.back());
    if (it != entries_.end()) {
      LlmResponse hit = it->second;
      hit.from_cassette = true;
      out[i] = hit;
    } else {
      misses.push_back(i);
    }
  }
  if (misses.empty()) return out;
  if (mode_ == CassetteMode::kReplay) {
    for (size_t i : misses) {
      const std::string tag = requests[i].tag.empty() ? "request " + std::to_string(i) : requests[i].tag;
      out[i] = Error{"replay_miss", "no recording in " + path_ + " for " + tag + " (key " + keys[i].substr(0, 16) +
                                        "..., " + identity_ + ", user text \"" + shortPrefix(redactCredentials(requests[i].user)) + "\")"};
    }
    return out;
  }
  std::vector<LlmRequest> batch;
  for (size_t i : misses) batch.push_back(requests[i]);
  std::vector<Expected<LlmResponse>> answers = inner_->completeAll(batch);
  for (size_t k = 0; k < misses.size(); ++k) {
    if (answers[k]) {
      const std::string refused = append(keys[misses[k]], requests[misses[k]], *answers[k]);
      if (!refused.empty()) {
        out[misses[k]] = Error{"cassette_line_too_large", refused};
        continue;
      }
    }
    out[misses[k]] = std::move(answers[k]);
  }
  return out;
}

}  // namespace aonav::llm

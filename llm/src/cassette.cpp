// SPDX-License-Identifier: Apache-2.0
#include "aonav/llm/cassette.hpp"

#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>

#include "aonav/common/errors.hpp"

namespace aonav::llm {

using nlohmann::json;

CassetteMode parseCassetteMode(const std::string& name) {
  if (name == "off") return CassetteMode::kOff;
  if (name == "record") return CassetteMode::kRecord;
  if (name == "replay") return CassetteMode::kReplay;
  if (name == "replay_or_record") return CassetteMode::kReplayOrRecord;
  throwInvalid("llm.cassette.mode", name, "expected off, record, replay or replay_or_record");
}

namespace {
json canonical(const std::string& identity, const LlmRequest& r) {
  json images = json::array();
  for (const auto& png : r.images) images.push_back(sha256Hex(png));
  return {{"identity", identity}, {"system", r.system}, {"user", r.user}, {"image_sha256", images}};
}
}  // namespace

std::string cassetteKey(const std::string& identity, const LlmRequest& request) {
  return sha256Hex(canonical(identity, request).dump());
}

CassetteClient::CassetteClient(std::unique_ptr<LlmClient> inner, std::string identity, std::string path,
                               CassetteMode mode)
    : inner_(std::move(inner)), identity_(std::move(identity)), path_(std::move(path)), mode_(mode) {
  if (mode_ != CassetteMode::kReplay && !inner_) {
    throw InvalidArgument("llm.cassette: recording needs a model client");
  }
  if (mode_ == CassetteMode::kOff) return;
  std::ifstream in(path_);
  if (!in) {
    if (mode_ == CassetteMode::kReplay) throw InvalidArgument(path_ + ": no such cassette to replay");
    return;
  }
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty()) continue;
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

void CassetteClient::append(const std::string& key, const LlmRequest& request, const LlmResponse& response) {
  const json line = {{"key", key},
                     {"request", canonical(identity_, request)},
                     {"response",
                      {{"text", response.text}, {"input_tokens", response.input_tokens},
                       {"output_tokens", response.output_tokens}, {"latency_s", response.latency_s},
                       {"cost", response.cost}}}};
  std::lock_guard<std::mutex> lock(mutex_);
  if (!path_.empty() && std::filesystem::path(path_).has_parent_path()) {
    std::filesystem::create_directories(std::filesystem::path(path_).parent_path());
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
  std::ofstream out(path_, std::ios::app);
  if (needs_newline) out << "\n";
  out << line.dump() << "\n";
  out.flush();
  if (!out) throw InvalidArgument(path_ + ": cannot append to cassette");
  entries_[key] = response;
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
                                        "..., " + identity_ + ", user text \"" + requests[i].user.substr(0, 80) + "\")"};
    }
    return out;
  }
  std::vector<LlmRequest> batch;
  for (size_t i : misses) batch.push_back(requests[i]);
  std::vector<Expected<LlmResponse>> answers = inner_->completeAll(batch);
  for (size_t k = 0; k < misses.size(); ++k) {
    if (answers[k]) append(keys[misses[k]], requests[misses[k]], *answers[k]);
    out[misses[k]] = std::move(answers[k]);
  }
  return out;
}

}  // namespace aonav::llm

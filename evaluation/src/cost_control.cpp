// SPDX-License-Identifier: Apache-2.0
#include "aonav/evaluation/cost_control.hpp"

#include <algorithm>
#include <cmath>
#include <iostream>

namespace aonav::evaluation {

using nlohmann::json;

namespace {

constexpr int kViews = 4;                  // front, left, back, right: one low-level call each
constexpr size_t kGeneratedInstructionBytes = 120;  // a generated episode's instruction, about
constexpr size_t kHistoryBytesPerDecision = 120;    // one earlier decision in {{history}}, about
constexpr size_t kCandidateExtraBytes = 20;          // a candidate line's numbers beyond its template

bool callsAModel(const std::string& provider) {
  return provider == "openai" || provider == "gemini" || provider == "replay";
}

struct LevelEstimate {
  long calls = 0;
  long input_tokens = 0;
  long output_tokens = 0;
  double cost = 0.0;
  bool priced = true;
};

void price(const executive::LlmLevelConfig& level, LevelEstimate& e) {
  const auto it = level.http.prices.find(level.http.model);
  if (it == level.http.prices.end()) {
    e.priced = false;
    return;
  }
  e.cost = (static_cast<double>(e.input_tokens) * it->second.input_per_mtok +
            static_cast<double>(e.output_tokens) * it->second.output_per_mtok) / 1e6;
}

// One episode of `c` at most: every decision asks every view and the PathAgent once.
std::pair<LevelEstimate, LevelEstimate> episodeEstimate(const executive::AonavConfig& c, size_t instruction_bytes) {
  LevelEstimate low, high;
  const long decisions = c.max_decisions;
  const long image = approximateImageTokens(c.sim.view_size);
  if (callsAModel(c.low.provider)) {
    const size_t marker_ids = static_cast<size_t>(c.markers.max_markers) * 4;  // "12, " each
    const size_t text = c.prompts.low_system.size() + c.prompts.low_user.size() + instruction_bytes + marker_ids;
    low.calls = decisions * kViews;
    low.input_tokens = low.calls * (approximateTextTokens(text) + image);
    low.output_tokens = low.calls * c.low.http.max_tokens;
    price(c.low, low);
  }
  if (callsAModel(c.high.provider)) {
    const size_t candidates = static_cast<size_t>(kViews * c.proposer.max_waypoints) *
                              (c.prompts.high_candidate.size() + kCandidateExtraBytes);
    // {{history}} grows by one entry per decision: on average (decisions - 1) / 2 entries.
    const size_t history = kHistoryBytesPerDecision * static_cast<size_t>(std::max(0L, decisions - 1)) / 2;
    const size_t text =
        c.prompts.high_system.size() + c.prompts.high_user.size() + instruction_bytes + candidates + history;
    high.calls = decisions;
    high.input_tokens = high.calls * (approximateTextTokens(text) + kViews * image);
    high.output_tokens = high.calls * c.high.http.max_tokens;
    price(c.high, high);
  }
  return {low, high};
}

json levelJson(const executive::LlmLevelConfig& level, const LevelEstimate& e) {
  json out = {{"provider", level.provider}, {"calls", e.calls}, {"input_tokens", e.input_tokens},
              {"output_tokens_max", e.output_tokens}};
  if (e.calls > 0) {
    out["model"] = level.http.model;
    out["cost_usd_max"] = e.priced ? json(e.cost) : json();
    if (!e.priced) out["note"] = "no price for model " + level.http.model + " in llm.prices";
  }
  return out;
}

}  // namespace

long approximateImageTokens(int side) {
  const long tiles = (std::max(1, side) + 511) / 512;
  return 85 + 170 * tiles * tiles;
}

long approximateTextTokens(size_t bytes) { return static_cast<long>((bytes + 3) / 4); }

double episodeCostUpperBound(const executive::AonavConfig& config, const sim::EpisodeSet& set) {
  size_t longest = 0;
  for (const auto& e : set.episodes) longest = std::max(longest, e.instruction.size());
  const auto [low, high] = episodeEstimate(config, longest);
  return low.cost + high.cost;
}

json estimateCost(const std::vector<std::pair<std::string, const executive::AonavConfig*>>& arms,
                  const std::vector<const sim::Episode*>& episodes, size_t episode_count) {
  std::vector<size_t> instructions;
  for (const sim::Episode* e : episodes) instructions.push_back(e->instruction.size());
  if (episodes.empty()) instructions.assign(episode_count, kGeneratedInstructionBytes);
  json arms_json = json::object();
  long calls = 0, input = 0, output = 0;
  double cost = 0.0;
  bool priced = true;
  for (const auto& [arm, config] : arms) {
    LevelEstimate low, high;
    for (size_t bytes : instructions) {
      const auto [l, h] = episodeEstimate(*config, bytes);
      for (auto [sum, one] : {std::pair<LevelEstimate*, const LevelEstimate*>{&low, &l}, {&high, &h}}) {
        sum->calls += one->calls;
        sum->input_tokens += one->input_tokens;
        sum->output_tokens += one->output_tokens;
        sum->cost += one->cost;
        sum->priced = sum->priced && one->priced;
      }
    }
    arms_json[arm] = {{"low", levelJson(config->low, low)}, {"high", levelJson(config->high, high)}};
    calls += low.calls + high.calls;
    input += low.input_tokens + high.input_tokens;
    output += low.output_tokens + high.output_tokens;
    cost += low.cost + high.cost;
    priced = priced && (low.calls == 0 || low.priced) && (high.calls == 0 || high.priced);
  }
  const executive::AonavConfig& first = *arms.front().second;
  return {{"dry_run", true},
          {"episodes", instructions.size()},
          {"arms", arms_json},
          {"decisions_per_episode_max", first.max_decisions},
          {"calls_max", calls},
          {"calls_max_with_retries", 2 * calls},
          {"input_tokens", input},
          {"output_tokens_max", output},
          {"cost_usd_max", priced ? json(cost) : json()},
          {"budget_usd", first.budget_usd},
          {"rule",
           "calls = episodes x arms x executive.max_decisions x (4 low-level views + 1 PathAgent call), for the levels "
           "whose provider calls a model (an upper bound: episodes stop earlier; one retry per unusable answer may "
           "double it); input tokens = prompt text bytes / 4 + " +
               std::to_string(approximateImageTokens(first.sim.view_size)) + " per " +
               std::to_string(first.sim.view_size) +
               " px image (85 + 170 per 512 px tile: an approximation); output tokens = max_tokens per call; cost "
               "from llm.prices; rows already finished and cassette replays cost nothing and are not subtracted"}};
}

CostBudget::CostBudget(double budget_usd, double first_episode_usd) : budget_(budget_usd), first_(first_episode_usd) {}

bool CostBudget::admit() {
  if (stopped_) return false;
  if (budget_ <= 0) return true;
  const double expected = paid_episodes_ > 0 ? spent_ / paid_episodes_ : first_;
  if (spent_ + expected <= budget_) return true;
  stopped_ = true;
  std::cerr << "aonav: stopped by llm.budget_usd = " << budget_ << ": spent " << spent_ << " USD, the next episode is "
            << "expected to cost " << expected << " USD; finished rows are kept, rerun to continue\n";
  return false;
}

void CostBudget::charge(double cost_usd) {
  spent_ += cost_usd;
  if (cost_usd > 0) ++paid_episodes_;
}

json CostBudget::toJson() const {
  return {{"budget_usd", budget_}, {"spent_usd", spent_}, {"stopped", stopped_ ? "budget" : "none"}};
}

}  // namespace aonav::evaluation

// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "aonav/executive/config.hpp"
#include "aonav/sim/episode.hpp"

namespace aonav::evaluation {

/// Approximate tokens of one image of `side` x `side` pixels: 85 + 170 per 512-pixel tile (OpenAI's
/// high-detail tile count without its rescaling; Gemini 1.5 counts 258 per small image). A stated
/// approximation: neither REFERENCE.md nor llm/README.md documents the providers' rules.
long approximateImageTokens(int side);
/// Approximate tokens of `bytes` of English prompt text: one per 4 bytes, rounded up.
long approximateTextTokens(size_t bytes);

/// What a run would cost before it starts (`--dry-run`): per arm and in total, the model calls
/// (episodes x executive.max_decisions x (4 low-level views + 1 PathAgent call), for the levels
/// whose provider calls a model; an upper bound, since an episode may stop earlier), the input
/// tokens (prompt texts as rendered, from the configured prompt files and the episodes'
/// instructions, plus the images), the output tokens (llm.low/high.max_tokens per call: an upper
/// bound) and the cost from llm.prices. `episodes` are those the run would start (instructions are
/// used for their lengths; empty = `episode_count` generated ones of 120 bytes).
nlohmann::json estimateCost(const std::vector<std::pair<std::string, const executive::AonavConfig*>>& arms,
                            const std::vector<const sim::Episode*>& episodes, size_t episode_count);

/// The upper-bound cost (USD) of one episode of `config` with the longest instruction of `set`,
/// as estimateCost() counts it.
double episodeCostUpperBound(const executive::AonavConfig& config, const sim::EpisodeSet& set);

/// The llm.budget_usd cap of one run or comparison (shared by its arms). Before each episode,
/// admit() says whether it may start: not when what is spent plus its expected cost (the mean
/// actual cost of this run's paid episodes, or the upper bound before any) passes the budget.
/// Episodes are never cut, so spending passes the cap by at most one episode's excess over its
/// expectation. Not thread-safe.
class CostBudget {
 public:
  CostBudget(double budget_usd, double first_episode_usd);
  /// True when the next episode may start (always, without a cap); false once stopped, and it
  /// says so on stderr the first time.
  bool admit();
  /// Adds an episode's paid cost (USD; replays are free).
  void charge(double cost_usd);
  bool stopped() const { return stopped_; }
  /// {"budget_usd", "spent_usd", "stopped": "budget" | "none"}.
  nlohmann::json toJson() const;

 private:
  double budget_ = 0.0;
  double first_ = 0.0;
  double spent_ = 0.0;
  int paid_episodes_ = 0;
  bool stopped_ = false;
};

}  // namespace aonav::evaluation

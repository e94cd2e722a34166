// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <string>

namespace aonav::evaluation {

/// True when the interval [low, high] holds 0: the paired difference is not told apart from none.
bool spansZero(double low, double high);

/// A paired difference as summary.md writes it: "mean [low, high]" with three decimals, followed by
/// " (spans 0)" when spansZero(low, high).
std::string intervalMarkdown(double mean, double low, double high);

}  // namespace aonav::evaluation

// SPDX-License-Identifier: Apache-2.0
#pragma once

#include "aonav/evaluation/safety_cost.hpp"

namespace aonav::apps {

/// `aonav safety-cost` (issue 23): evaluation::runSafetyCost, its answer on stdout (one JSON
/// document); exit 2 after it when a unit failed.
int runSafetyCost(const evaluation::SafetyCostOptions& options);

}  // namespace aonav::apps

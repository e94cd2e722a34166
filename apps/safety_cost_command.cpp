// SPDX-License-Identifier: Apache-2.0
#include "safety_cost_command.hpp"

#include <iostream>

#include "aonav/common/errors.hpp"
#include "json_output.hpp"
#include "propose_command.hpp"

namespace aonav::apps {

int runSafetyCost(const evaluation::SafetyCostOptions& o) {
  const evaluation::SafetyCostReport report = evaluation::runSafetyCost(o, environmentVariable);
  std::cout << dumpAnswer(report.answer) << "\n";
  if (!report.failure.empty()) throw InvalidArgument(report.failure);
  return 0;
}

}  // namespace aonav::apps

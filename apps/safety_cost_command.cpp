// SPDX-License-Identifier: Apache-2.0
#include "safety_cost_command.hpp"

#include "json_output.hpp"
#include "propose_command.hpp"

namespace aonav::apps {

int runSafetyCost(const evaluation::SafetyCostOptions& o) {
  const evaluation::SafetyCostReport report = evaluation::runSafetyCost(o, environmentVariable);
  return printAnswer(report.answer, report.failure);
}

}  // namespace aonav::apps

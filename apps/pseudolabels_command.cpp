// SPDX-License-Identifier: Apache-2.0
#include "pseudolabels_command.hpp"

#include "json_output.hpp"
#include "propose_command.hpp"

namespace aonav::apps {

int runPseudolabels(const distill::PseudolabelsOptions& o) {
  const distill::PseudolabelsReport report = distill::runPseudolabels(o, environmentVariable);
  return printAnswer(report.answer, report.failure);
}

}  // namespace aonav::apps

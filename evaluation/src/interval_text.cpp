// SPDX-License-Identifier: Apache-2.0
#include "aonav/evaluation/interval_text.hpp"

#include <iomanip>
#include <sstream>

namespace aonav::evaluation {

bool spansZero(double low, double high) { return low <= 0.0 && high >= 0.0; }

std::string intervalMarkdown(double mean, double low, double high) {
  std::ostringstream out;
  out << std::fixed << std::setprecision(3) << mean << " [" << low << ", " << high << "]";
  if (spansZero(low, high)) out << " (spans 0)";
  return out.str();
}

}  // namespace aonav::evaluation

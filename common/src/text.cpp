// SPDX-License-Identifier: Apache-2.0
#include "aonav/common/text.hpp"

#include <sstream>
#include <stdexcept>

#include "aonav/common/errors.hpp"

namespace aonav {

std::vector<double> parseNumbers(const std::string& text, const std::string& where, size_t expected) {
  std::istringstream in(text);
  std::vector<double> values;
  std::string token;
  while (in >> token) {
    try {
      size_t used = 0;
      values.push_back(std::stod(token, &used));
      if (used != token.size()) throw std::invalid_argument(token);
    } catch (const std::exception&) {
      throw InvalidArgument(where + ": \"" + token + "\" is not a number");
    }
  }
  if (expected != 0 && values.size() != expected) {
    throw InvalidArgument(where + ": expected " + std::to_string(expected) + " numbers, found " +
                          std::to_string(values.size()));
  }
  return values;
}

}  // namespace aonav

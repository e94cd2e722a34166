// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <sstream>
#include <stdexcept>
#include <string>

namespace aonav {

/// Thrown at an API entry for a bad argument, parameter or input file. The message names the
/// field (or file) and the offending value.
class InvalidArgument : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

/// Builds "<field> = <value>: <why>" messages for InvalidArgument.
template <typename T>
[[noreturn]] void throwInvalid(const std::string& field, const T& value, const std::string& why) {
  std::ostringstream out;
  out << field << " = " << value << ": " << why;
  throw InvalidArgument(out.str());
}

/// Throws InvalidArgument naming `field` unless `condition` holds.
template <typename T>
void requireParam(bool condition, const std::string& field, const T& value,
                  const std::string& why) {
  if (!condition) throwInvalid(field, value, why);
}

}  // namespace aonav

// SPDX-License-Identifier: Apache-2.0
#pragma once

// The names of an enum in parameters and outputs: one table per enum serves both directions, so a
// name parsed and a name printed cannot drift apart.

#include <cstddef>
#include <string>

#include "aonav/common/errors.hpp"

namespace aonav {

/// One row of an enum's name table.
template <typename Enum>
struct EnumName {
  Enum value;
  const char* name;
};

/// The name of `value` in `names`; "invalid" for a value the table lacks.
template <typename Enum, size_t N>
const char* nameOf(const EnumName<Enum> (&names)[N], Enum value) {
  for (const EnumName<Enum>& entry : names) {
    if (entry.value == value) return entry.name;
  }
  return "invalid";
}

/// The value `name` names in `names`.
/// @throws InvalidArgument naming `field` and `name`, saying `expected`, for a name the table lacks.
template <typename Enum, size_t N>
Enum parseName(const EnumName<Enum> (&names)[N], const std::string& name, const std::string& field,
               const std::string& expected) {
  for (const EnumName<Enum>& entry : names) {
    if (name == entry.name) return entry.value;
  }
  throwInvalid(field, name, expected);
}

}  // namespace aonav

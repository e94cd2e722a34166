// SPDX-License-Identifier: Apache-2.0
// The Python-side configuration, shared by the binding files that take a Config.
#pragma once

#include <string>
#include <vector>

#include "aonav/executive/config.hpp"

namespace aonav::python {

/// A configuration as loaded: the file and the --set overrides it came from, so that set() loads
/// again and every value is validated by the C++ loader.
struct Config {
  std::string file;
  std::vector<std::string> sets;
  executive::AonavConfig config;
};

}  // namespace aonav::python

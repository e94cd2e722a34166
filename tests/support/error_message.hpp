// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <functional>
#include <string>

#include "aonav/common/errors.hpp"

namespace aonav::testing {

/// The message of the InvalidArgument `call` throws, or "" when it throws none.
inline std::string message(const std::function<void()>& call) {
  try {
    call();
  } catch (const InvalidArgument& e) {
    return e.what();
  }
  return "";
}

}  // namespace aonav::testing

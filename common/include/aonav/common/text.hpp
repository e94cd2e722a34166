// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <string>
#include <vector>

namespace aonav {

/// Splits whitespace-separated numbers ("1 2.5 -3e-2"). @throws InvalidArgument naming `where`
/// and the token that is not a number, or the count when `expected` is non-zero and differs.
std::vector<double> parseNumbers(const std::string& text, const std::string& where, size_t expected = 0);

}  // namespace aonav

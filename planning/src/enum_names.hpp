// SPDX-License-Identifier: Apache-2.0
#pragma once

// planning's enum names use common's tables (one implementation: aonav/common/enum_names.hpp).

#include "aonav/common/enum_names.hpp"

namespace aonav::planning::internal {

using aonav::EnumName;
using aonav::nameOf;
using aonav::parseName;

}  // namespace aonav::planning::internal

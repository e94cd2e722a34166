// SPDX-License-Identifier: Apache-2.0
// Robustness: writes. Filled in by issue 11.
#include <gtest/gtest.h>

#include "command_runner.hpp"

// SPDX-License-Identifier: Apache-2.0
// Robustness: map_files. Filled in by issue 11.
#include <gtest/gtest.h>

#include "command_runner.hpp"

# SPDX-License-Identifier: Apache-2.0
aonav_library(control
  SOURCES src/rotate_then_forward_controller.cpp
  PUBLIC aonav::common)

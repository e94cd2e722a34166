# SPDX-License-Identifier: Apache-2.0
add_library(aonav_control
  src/rotate_then_forward_controller.cpp
)
add_library(aonav::control ALIAS aonav_control)
target_include_directories(aonav_control PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(aonav_control PUBLIC aonav::common PRIVATE aonav_warnings)

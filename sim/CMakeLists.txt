# SPDX-License-Identifier: Apache-2.0
add_library(aonav_sim
  src/box_scene.cpp
)
add_library(aonav::sim ALIAS aonav_sim)
target_include_directories(aonav_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(aonav_sim
  PUBLIC aonav::common
  PRIVATE Threads::Threads aonav_warnings)

# SPDX-License-Identifier: Apache-2.0
# The shipped configuration and prompts, built into the binary so aonav works from any directory.
set(_aonav_resources
  default.yaml
  prompts/low_level_system.txt
  prompts/low_level_user.txt
  prompts/high_level_system.txt
  prompts/high_level_user.txt
  prompts/high_level_candidate.txt
  prompts/high_level_candidate_tagged.txt
  prompts/retry.txt
  trees/navigate.xml
)
set(_inputs "")
set(_depends "")
foreach(r ${_aonav_resources})
  list(APPEND _inputs "${r}=${CMAKE_CURRENT_SOURCE_DIR}/${r}")
  list(APPEND _depends "${CMAKE_CURRENT_SOURCE_DIR}/${r}")
endforeach()
string(REPLACE ";" "\\;" _inputs_escaped "${_inputs}")
add_custom_command(
  OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/resources.cpp
  COMMAND ${CMAKE_COMMAND} "-DINPUTS=${_inputs_escaped}" -DOUTPUT=${CMAKE_CURRENT_BINARY_DIR}/resources.cpp
          -P ${CMAKE_CURRENT_SOURCE_DIR}/embed.cmake
  DEPENDS ${_depends} ${CMAKE_CURRENT_SOURCE_DIR}/embed.cmake
  COMMENT "Embedding config/ and prompts")
add_library(aonav_resources ${CMAKE_CURRENT_BINARY_DIR}/resources.cpp)
add_library(aonav::resources ALIAS aonav_resources)
target_include_directories(aonav_resources PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)

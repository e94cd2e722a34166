# SPDX-License-Identifier: Apache-2.0
# One library per folder, declared the same way everywhere:
#
#   aonav_library(<name> SOURCES <files...> [PUBLIC <deps...>] [PRIVATE <deps...>] [OCTOMAP_HEADERS])
#
# makes the static library aonav_<name>, its alias aonav::<name>, the folder's include/ its public
# include directory, and links the project's warning flags privately. OCTOMAP_HEADERS adds OctoMap's
# headers as private system includes (for sources that include octomap/ without linking it publicly).
function(aonav_library name)
  cmake_parse_arguments(ARG "OCTOMAP_HEADERS" "" "SOURCES;PUBLIC;PRIVATE" ${ARGN})
  if(NOT ARG_SOURCES)
    message(FATAL_ERROR "aonav_library(${name}): SOURCES is empty")
  endif()
  set(target aonav_${name})
  add_library(${target} ${ARG_SOURCES})
  add_library(aonav::${name} ALIAS ${target})
  target_include_directories(${target} PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
  if(ARG_OCTOMAP_HEADERS)
    target_include_directories(${target} SYSTEM PRIVATE ${OCTOMAP_INCLUDE_DIRS})
  endif()
  target_link_libraries(${target} PUBLIC ${ARG_PUBLIC} PRIVATE ${ARG_PRIVATE} aonav_warnings)
endfunction()

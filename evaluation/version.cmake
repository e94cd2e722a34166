# SPDX-License-Identifier: Apache-2.0
# Writes OUTPUT defining AONAV_VERSION as `git describe --always --dirty --tags` of SOURCE_DIR now
# ("unknown" outside a git checkout); run at every build, the file is rewritten only when it changes.
execute_process(COMMAND git describe --always --dirty --tags WORKING_DIRECTORY ${SOURCE_DIR}
                OUTPUT_VARIABLE version OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET RESULT_VARIABLE status)
if(NOT status EQUAL 0 OR version STREQUAL "")
  set(version unknown)
endif()
set(text "#define AONAV_VERSION \"${version}\"\n")
set(old "")
if(EXISTS ${OUTPUT})
  file(READ ${OUTPUT} old)
endif()
if(NOT old STREQUAL text)
  file(WRITE ${OUTPUT} "${text}")
endif()

# SPDX-License-Identifier: Apache-2.0
add_library(aonav_llm
  src/answer_parser.cpp
  src/cassette.cpp
  src/http_client.cpp
  src/http_segmenter.cpp
  src/prompt_template.cpp
  src/proposers.cpp
  src/providers.cpp
  src/redaction.cpp
)
add_library(aonav::llm ALIAS aonav_llm)
target_include_directories(aonav_llm PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(aonav_llm
  PUBLIC aonav::common
  PRIVATE CURL::libcurl OpenSSL::Crypto nlohmann_json::nlohmann_json opencv_core opencv_imgproc opencv_imgcodecs
          aonav_warnings)

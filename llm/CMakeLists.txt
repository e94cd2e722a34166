# SPDX-License-Identifier: Apache-2.0
aonav_library(llm
  SOURCES src/answer_parser.cpp src/cassette.cpp src/http_client.cpp src/http_segmenter.cpp
          src/prompt_template.cpp src/proposers.cpp src/providers.cpp src/redaction.cpp
  PUBLIC aonav::common
  PRIVATE CURL::libcurl OpenSSL::Crypto nlohmann_json::nlohmann_json opencv_core opencv_imgproc
          opencv_imgcodecs)

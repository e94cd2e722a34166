// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "aonav/common/errors.hpp"
#include "aonav/common/text.hpp"

namespace aonav::perception::internal {

// Encodes `image` as PNG in memory, then writes it atomically: cv::imwrite does not report a short
// write, so a full disk would leave a truncated picture behind without a word.
inline void writePngAtomic(const cv::Mat& image, const std::string& filename) {
  std::vector<unsigned char> bytes;
  bool encoded = false;
  try {
    encoded = cv::imencode(".png", image, bytes);
  } catch (const cv::Exception& e) {
    throw InvalidArgument(filename + ": cannot encode PNG: " + e.what());
  }
  if (!encoded) throw InvalidArgument(filename + ": cannot encode PNG");
  writeFileAtomic(filename, std::string(bytes.begin(), bytes.end()));
}

}  // namespace aonav::perception::internal

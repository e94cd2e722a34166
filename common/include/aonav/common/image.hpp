// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <cstdint>
#include <vector>

#include "aonav/common/demand.hpp"

namespace aonav {

/// A dense row-major image of `channels` interleaved values of T. Kept free of OpenCV so that
/// libraries that do not link it can pass images around; wrap `data.data()` in a cv::Mat to draw.
template <typename T>
struct Image {
  int width = 0;
  int height = 0;
  int channels = 1;
  std::vector<T> data;

  Image() = default;
  Image(int width_px, int height_px, int channel_count = 1, T fill = T{})
      : width(width_px),
        height(height_px),
        channels(channel_count),
        data(static_cast<size_t>(width_px) * height_px * channel_count, fill) {}

  bool empty() const { return data.empty(); }
  /// True when the buffer size agrees with width × height × channels and the sizes are positive.
  bool consistent() const {
    return width > 0 && height > 0 && channels > 0 &&
           data.size() == static_cast<size_t>(width) * height * channels;
  }
  T& at(int u, int v, int c = 0) {
    AONAV_DEMAND(u >= 0 && u < width && v >= 0 && v < height, "pixel out of range");
    return data[(static_cast<size_t>(v) * width + u) * channels + c];
  }
  const T& at(int u, int v, int c = 0) const {
    AONAV_DEMAND(u >= 0 && u < width && v >= 0 && v < height, "pixel out of range");
    return data[(static_cast<size_t>(v) * width + u) * channels + c];
  }
};

/// Depth image in metres (planar z-depth, not range along the ray).
using DepthImage = Image<float>;
/// 8-bit RGB image, 3 channels.
using RgbImage = Image<std::uint8_t>;

}  // namespace aonav

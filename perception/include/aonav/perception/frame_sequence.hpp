// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <string>
#include <vector>

#include "aonav/perception/depth_view.hpp"

namespace aonav::perception {

/// One frame of a recorded RGB-D sequence.
struct FrameFiles {
  std::string depth_png;  ///< uint16 depth image
  std::string pose_txt;   ///< 4x4 camera-to-world matrix, row-major, metres
  std::string color_png;  ///< colour image, empty when absent
};

/// Reader for the 3DMatch / 7-Scenes layout:
/// `DIR/camera-intrinsics.txt` (3x3 K), `DIR/seq-*/frame-XXXXXX.depth.png` (uint16, millimetres by
/// default, 0 = invalid) and `frame-XXXXXX.pose.txt` (4x4 camera-to-world, OpenCV camera axes).
class FrameSequence {
 public:
  /// Scans `directory`. @throws InvalidArgument naming the missing or malformed file.
  explicit FrameSequence(const std::string& directory, double depth_scale = 0.001);

  size_t size() const { return frames_.size(); }
  const FrameFiles& files(size_t index) const { return frames_.at(index); }
  const CameraIntrinsics& intrinsics() const { return intrinsics_; }

  /// Loads frame `index` as a depth view (metres; 0 stays 0 and means invalid).
  /// @throws InvalidArgument naming the file when it is unreadable or malformed.
  DepthView load(size_t index) const;

 private:
  std::string directory_;
  double depth_scale_;
  CameraIntrinsics intrinsics_;
  std::vector<FrameFiles> frames_;
};

/// Reads a 3x3 intrinsics matrix; the image size is given. @throws InvalidArgument.
CameraIntrinsics readIntrinsicsMatrix(const std::string& filename, int width, int height);
/// Reads a 4x4 row-major rigid transform. @throws InvalidArgument naming the file.
Eigen::Isometry3d readPoseMatrix(const std::string& filename);
/// Reads a uint16 depth PNG and scales it to metres. @throws InvalidArgument.
DepthImage readDepthPng(const std::string& filename, double depth_scale);
/// Writes metres as a uint16 PNG (value = round(d / depth_scale); 0 for invalid or no return).
void writeDepthPng(const DepthImage& depth, const std::string& filename, double depth_scale);

}  // namespace aonav::perception

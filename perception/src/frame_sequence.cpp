// SPDX-License-Identifier: Apache-2.0
#include "aonav/perception/frame_sequence.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <opencv2/imgcodecs.hpp>

#include "aonav/common/errors.hpp"
#include "aonav/common/text.hpp"
#include "png_file.hpp"

namespace aonav::perception {

namespace fs = std::filesystem;

namespace {
std::vector<double> readNumbers(const std::string& filename, size_t expected) {
  std::ifstream in(filename);
  if (!in) throw InvalidArgument(filename + ": cannot open");
  std::stringstream text;
  text << in.rdbuf();
  return parseNumbers(text.str(), filename, expected);
}
}  // namespace

CameraIntrinsics readIntrinsicsMatrix(const std::string& filename, int width, int height) {
  const std::vector<double> k = readNumbers(filename, 9);
  CameraIntrinsics intrinsics;
  intrinsics.fx = k[0];
  intrinsics.cx = k[2];
  intrinsics.fy = k[4];
  intrinsics.cy = k[5];
  intrinsics.width = width;
  intrinsics.height = height;
  try {
    intrinsics.validate();
  } catch (const InvalidArgument& e) {
    throw InvalidArgument(filename + ": " + e.what());
  }
  return intrinsics;
}

Eigen::Isometry3d readPoseMatrix(const std::string& filename) {
  const std::vector<double> m = readNumbers(filename, 16);
  Eigen::Matrix4d T;
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) T(r, c) = m[static_cast<size_t>(4 * r + c)];
  }
  const Eigen::Matrix3d R = T.topLeftCorner<3, 3>();
  if (!T.allFinite() || !(R.transpose() * R).isApprox(Eigen::Matrix3d::Identity(), 1e-3) ||
      std::fabs(R.determinant() - 1.0) > 1e-3 ||
      !T.row(3).isApprox(Eigen::RowVector4d(0, 0, 0, 1), 1e-9)) {
    throw InvalidArgument(filename + ": not a rigid 4x4 camera-to-world transform");
  }
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  // Re-orthonormalise the stored rotation (text files keep about 6 digits).
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(R, Eigen::ComputeFullU | Eigen::ComputeFullV);
  X.linear() = svd.matrixU() * svd.matrixV().transpose();
  X.translation() = T.topRightCorner<3, 1>();
  return X;
}

DepthImage readDepthPng(const std::string& filename, double depth_scale) {
  const cv::Mat raw = cv::imread(filename, cv::IMREAD_UNCHANGED);
  if (raw.empty()) throw InvalidArgument(filename + ": cannot read depth image");
  if (raw.type() != CV_16UC1) {
    throw InvalidArgument(filename + ": depth must be a single-channel 16-bit PNG (type " +
                          std::to_string(raw.type()) + ")");
  }
  DepthImage depth(raw.cols, raw.rows, 1, 0.0f);
  for (int v = 0; v < raw.rows; ++v) {
    const uint16_t* row = raw.ptr<uint16_t>(v);
    for (int u = 0; u < raw.cols; ++u) {
      depth.at(u, v) = static_cast<float>(row[u] * depth_scale);
    }
  }
  return depth;
}

void writeDepthPng(const DepthImage& depth, const std::string& filename, double depth_scale) {
  if (!depth.consistent() || depth.channels != 1) {
    throw InvalidArgument(filename + ": malformed depth image");
  }
  cv::Mat raw(depth.height, depth.width, CV_16UC1);
  for (int v = 0; v < depth.height; ++v) {
    auto* row = raw.ptr<uint16_t>(v);
    for (int u = 0; u < depth.width; ++u) {
      const double d = depth.at(u, v);
      const double scaled = std::isfinite(d) && d > 0.0 ? std::round(d / depth_scale) : 0.0;
      row[u] = static_cast<uint16_t>(std::min(scaled, 65535.0));
    }
  }
  internal::writePngAtomic(raw, filename);
}

FrameSequence::FrameSequence(const std::string& directory, double depth_scale)
    : directory_(directory), depth_scale_(depth_scale) {
  requireParam(depth_scale > 0.0 && std::isfinite(depth_scale), "depth_scale", depth_scale,
               "must be > 0");
  if (!fs::is_directory(directory)) throw InvalidArgument(directory + ": no such frame directory");
  const std::string k_file = (fs::path(directory) / "camera-intrinsics.txt").string();
  if (!fs::is_regular_file(k_file)) {
    throw InvalidArgument(k_file + ": missing (3DMatch layout needs camera-intrinsics.txt)");
  }
  std::vector<fs::path> seqs;
  for (const auto& entry : fs::directory_iterator(directory)) {
    if (entry.is_directory() && entry.path().filename().string().rfind("seq-", 0) == 0) {
      seqs.push_back(entry.path());
    }
  }
  std::sort(seqs.begin(), seqs.end());
  const std::string suffix = ".depth.png";
  for (const fs::path& seq : seqs) {
    std::vector<fs::path> depths;
    for (const auto& entry : fs::directory_iterator(seq)) {
      const std::string name = entry.path().filename().string();
      if (name.rfind("frame-", 0) == 0 && name.size() > suffix.size() &&
          name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0) {
        depths.push_back(entry.path());
      }
    }
    std::sort(depths.begin(), depths.end());
    for (const fs::path& d : depths) {
      const std::string stem = d.string().substr(0, d.string().size() - suffix.size());
      FrameFiles f;
      f.depth_png = d.string();
      f.pose_txt = stem + ".pose.txt";
      if (!fs::is_regular_file(f.pose_txt)) {
        throw InvalidArgument(f.pose_txt + ": missing pose for " + f.depth_png);
      }
      if (fs::is_regular_file(stem + ".color.png")) f.color_png = stem + ".color.png";
      frames_.push_back(f);
    }
  }
  if (frames_.empty()) {
    throw InvalidArgument(directory + ": no seq-*/frame-*.depth.png files found");
  }
  const cv::Mat first = cv::imread(frames_[0].depth_png, cv::IMREAD_UNCHANGED);
  if (first.empty()) throw InvalidArgument(frames_[0].depth_png + ": cannot read depth image");
  intrinsics_ = readIntrinsicsMatrix(k_file, first.cols, first.rows);
}

DepthView FrameSequence::load(size_t index) const {
  const FrameFiles& f = frames_.at(index);
  DepthView view;
  view.depth = readDepthPng(f.depth_png, depth_scale_);
  if (view.depth.width != intrinsics_.width || view.depth.height != intrinsics_.height) {
    throw InvalidArgument(f.depth_png + ": size differs from the sequence's first frame");
  }
  view.camera = CameraModel(intrinsics_, PixelConvention::kPixelCentre);
  view.X_WC = readPoseMatrix(f.pose_txt);
  return view;
}

}  // namespace aonav::perception

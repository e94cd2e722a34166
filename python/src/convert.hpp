// SPDX-License-Identifier: Apache-2.0
// numpy <-> aonav conversions shared by the binding's translation units. Every check names the
// argument, the expected dtype and shape and what was given, and raises ValueError.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include "aonav/common/frames.hpp"
#include "aonav/common/image.hpp"
#include "aonav/sim/metrics.hpp"

namespace aonav::python {

namespace py = pybind11;

/// "float32 (480, 640)" for the message of a refused array.
std::string describeArray(const py::array& array);

/// A depth image from float32 metres (H x W, or H x W x 1 as Habitat gives it) or uint16
/// millimetres (0 stays 0: no measurement). @throws ValueError naming `name`.
DepthImage depthFromNumpy(const py::handle& object, const std::string& name);
/// An RGB image from uint8 H x W x 3. @throws ValueError naming `name`.
RgbImage rgbFromNumpy(const py::handle& object, const std::string& name);
/// A path from an N x 3 array of finite numbers (any real dtype; N >= 1). @throws ValueError naming
/// `name` and the first point that is NaN or infinite.
Path3 pathFromNumpy(const py::handle& object, const std::string& name);
/// A 3-vector from any sequence of three finite-or-not numbers. @throws ValueError.
Eigen::Vector3d vector3FromPython(const py::handle& object, const std::string& name);
/// A rigid pose from a 4 x 4 float64 (or any real) array whose last row is [0 0 0 1] and whose
/// rotation is orthonormal within 1e-6. @throws ValueError.
Eigen::Isometry3d poseFromNumpy(const py::handle& object, const std::string& name);
/// An AgentPose from an AgentPose object or a sequence (x, y, z, yaw). @throws ValueError.
AgentPose agentPoseFromPython(const py::handle& object, const std::string& name);

/// N x 3 float64 array (a copy: a Path3 is a vector of Eigen vectors).
py::array_t<double> pathToNumpy(const Path3& path);
py::array_t<double> vector3ToNumpy(const Eigen::Vector3d& v);
py::array_t<double> poseToNumpy(const Eigen::Isometry3d& X);
/// A quaternion [x, y, z, w] (Habitat's rotation) as a float64 array of 4.
py::array_t<double> vector4ToNumpy(const Eigen::Vector4d& q);

/// VLN-CE's metrics of an episode as compute_metrics' dict (also run_episode's "metrics").
py::dict metricsToDict(const sim::EpisodeMetrics& e);

/// A numpy view of an image owned by `owner` (kept alive by the array): no copy. `depth_channel`
/// adds Habitat's trailing axis of 1 to single-channel images.
template <typename T>
py::array imageView(const Image<T>& image, std::shared_ptr<const void> owner, bool depth_channel = false) {
  auto* holder = new std::shared_ptr<const void>(std::move(owner));
  py::capsule base(holder, [](void* p) { delete static_cast<std::shared_ptr<const void>*>(p); });
  std::vector<py::ssize_t> shape{image.height, image.width};
  if (image.channels > 1 || depth_channel) shape.push_back(image.channels);
  std::vector<py::ssize_t> strides;
  py::ssize_t stride = sizeof(T);
  for (size_t i = shape.size(); i-- > 0;) {
    strides.insert(strides.begin(), stride);
    stride *= shape[i];
  }
  py::array out(py::dtype::of<T>(), shape, strides, image.data.data(), base);
  // The C++ object is const to Python: a view is read-only.
  out.attr("setflags")(py::arg("write") = false);
  return out;
}

/// An image moved into a shared owner and returned as a numpy view of it (no copy of the pixels).
template <typename T>
py::array imageToNumpy(Image<T> image, bool depth_channel = false) {
  auto owned = std::make_shared<Image<T>>(std::move(image));
  const Image<T>& ref = *owned;
  return imageView(ref, owned, depth_channel);
}

}  // namespace aonav::python

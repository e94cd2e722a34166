// SPDX-License-Identifier: Apache-2.0
#include "convert.hpp"

#include <cmath>
#include <cstring>
#include <sstream>

#include "aonav/common/camera_model.hpp"

namespace aonav::python {

namespace {

[[noreturn]] void refuse(const std::string& name, const std::string& expected, const py::handle& given) {
  std::string what;
  if (py::isinstance<py::array>(given)) {
    what = describeArray(py::reinterpret_borrow<py::array>(given));
  } else {
    what = std::string(py::str(py::type::handle_of(given).attr("__name__")));
  }
  throw py::value_error(name + ": expected " + expected + ", got " + what);
}

py::array asArray(const py::handle& object, const std::string& name, const std::string& expected) {
  if (py::isinstance<py::array>(object)) return py::reinterpret_borrow<py::array>(object);
  try {
    return py::array::ensure(object);
  } catch (const py::error_already_set&) {
    refuse(name, expected, object);
  }
}

// A float64 copy (or view) of a real-valued array of any dtype; refuses non-numeric dtypes.
py::array_t<double, py::array::c_style | py::array::forcecast> asDoubles(const py::array& array, const std::string& name,
                                                                          const std::string& expected) {
  const char kind = array.dtype().kind();
  if (kind != 'f' && kind != 'i' && kind != 'u') refuse(name, expected, array);
  return py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(array);
}

}  // namespace

std::string describeArray(const py::array& array) {
  std::ostringstream out;
  out << std::string(py::str(array.dtype())) << " (";
  for (py::ssize_t i = 0; i < array.ndim(); ++i) out << (i ? ", " : "") << array.shape(i);
  if (array.ndim() == 1) out << ",";
  out << ")";
  return out.str();
}

DepthImage depthFromNumpy(const py::handle& object, const std::string& name) {
  const std::string expected = "a float32 (metres) or uint16 (millimetres) array of shape (H, W) or (H, W, 1)";
  const py::array array = asArray(object, name, expected);
  const bool one_channel = array.ndim() == 2 || (array.ndim() == 3 && array.shape(2) == 1);
  if (!one_channel || array.shape(0) < 1 || array.shape(1) < 1) refuse(name, expected, array);
  const int height = static_cast<int>(array.shape(0));
  const int width = static_cast<int>(array.shape(1));
  if (static_cast<long long>(width) * height > kMaxCameraPixels) refuse(name, expected + " of at most 2^26 pixels", array);
  DepthImage depth(width, height, 1);
  if (py::isinstance<py::array_t<float>>(array)) {
    const auto c = py::array_t<float, py::array::c_style>::ensure(array);
    std::memcpy(depth.data.data(), c.data(), depth.data.size() * sizeof(float));
  } else if (py::isinstance<py::array_t<std::uint16_t>>(array)) {
    const auto c = py::array_t<std::uint16_t, py::array::c_style>::ensure(array);
    const std::uint16_t* in = c.data();
    for (size_t i = 0; i < depth.data.size(); ++i) depth.data[i] = static_cast<float>(in[i]) * 0.001f;
  } else {
    refuse(name, expected, array);
  }
  return depth;
}

RgbImage rgbFromNumpy(const py::handle& object, const std::string& name) {
  const std::string expected = "a uint8 array of shape (H, W, 3)";
  const py::array array = asArray(object, name, expected);
  if (!py::isinstance<py::array_t<std::uint8_t>>(array) || array.ndim() != 3 || array.shape(2) != 3 ||
      array.shape(0) < 1 || array.shape(1) < 1) {
    refuse(name, expected, array);
  }
  const auto c = py::array_t<std::uint8_t, py::array::c_style>::ensure(array);
  RgbImage rgb(static_cast<int>(array.shape(1)), static_cast<int>(array.shape(0)), 3);
  std::memcpy(rgb.data.data(), c.data(), rgb.data.size());
  return rgb;
}

Path3 pathFromNumpy(const py::handle& object, const std::string& name) {
  const std::string expected = "an array of shape (N, 3) with N >= 1 (foot points in W, metres)";
  const py::array array = asArray(object, name, expected);
  if (array.ndim() != 2 || array.shape(1) != 3 || array.shape(0) < 1) refuse(name, expected, array);
  const auto c = asDoubles(array, name, expected);
  Path3 path(static_cast<size_t>(array.shape(0)));
  const double* data = c.data();
  for (size_t i = 0; i < path.size(); ++i) {
    path[i] = Eigen::Vector3d(data[3 * i], data[3 * i + 1], data[3 * i + 2]);
    // A NaN or infinite foot point has no length, distance or metric (they would come out NaN).
    if (!path[i].allFinite()) {
      std::ostringstream point;
      point << "(" << path[i].x() << ", " << path[i].y() << ", " << path[i].z() << ")";
      throw py::value_error(name + "[" + std::to_string(i) + "] = " + point.str() + ": not a finite point");
    }
  }
  return path;
}

Eigen::Vector3d vector3FromPython(const py::handle& object, const std::string& name) {
  const std::string expected = "three numbers (x, y, z)";
  const py::array array = asArray(object, name, expected);
  if (array.ndim() != 1 || array.shape(0) != 3) refuse(name, expected, array);
  const auto c = asDoubles(array, name, expected);
  return {c.data()[0], c.data()[1], c.data()[2]};
}

Eigen::Isometry3d poseFromNumpy(const py::handle& object, const std::string& name) {
  const std::string expected = "a float64 array of shape (4, 4), a rigid transform";
  const py::array array = asArray(object, name, expected);
  if (array.ndim() != 2 || array.shape(0) != 4 || array.shape(1) != 4) refuse(name, expected, array);
  const auto c = asDoubles(array, name, expected);
  Eigen::Matrix4d m;
  for (int r = 0; r < 4; ++r) {
    for (int k = 0; k < 4; ++k) m(r, k) = c.data()[4 * r + k];
  }
  if (!m.allFinite()) throw py::value_error(name + ": the pose has a non-finite entry");
  const Eigen::Matrix3d R = m.topLeftCorner<3, 3>();
  if ((m.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).cwiseAbs().maxCoeff() > 1e-9 ||
      (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() > 1e-6 || R.determinant() < 0) {
    throw py::value_error(name + ": not a rigid transform (the last row must be [0, 0, 0, 1] and the rotation "
                                 "orthonormal with determinant +1)");
  }
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() = R;
  X.translation() = m.topRightCorner<3, 1>();
  return X;
}

AgentPose agentPoseFromPython(const py::handle& object, const std::string& name) {
  if (py::isinstance<AgentPose>(object)) return object.cast<AgentPose>();
  const std::string expected = "an AgentPose or four numbers (x, y, z, yaw)";
  const py::array array = asArray(object, name, expected);
  if (array.ndim() != 1 || array.shape(0) != 4) refuse(name, expected, array);
  const auto c = asDoubles(array, name, expected);
  AgentPose pose;
  pose.p_WB = Eigen::Vector3d(c.data()[0], c.data()[1], c.data()[2]);
  pose.yaw = c.data()[3];
  return pose;
}

py::array_t<double> pathToNumpy(const Path3& path) {
  py::array_t<double> out({static_cast<py::ssize_t>(path.size()), static_cast<py::ssize_t>(3)});
  auto m = out.mutable_unchecked<2>();
  for (size_t i = 0; i < path.size(); ++i) {
    for (int k = 0; k < 3; ++k) m(static_cast<py::ssize_t>(i), k) = path[i][k];
  }
  return out;
}

py::array_t<double> vector3ToNumpy(const Eigen::Vector3d& v) {
  py::array_t<double> out(3);
  for (int k = 0; k < 3; ++k) out.mutable_at(k) = v[k];
  return out;
}

py::array_t<double> poseToNumpy(const Eigen::Isometry3d& X) {
  py::array_t<double> out({4, 4});
  auto m = out.mutable_unchecked<2>();
  const Eigen::Matrix4d M = X.matrix();
  for (int r = 0; r < 4; ++r) {
    for (int k = 0; k < 4; ++k) m(r, k) = M(r, k);
  }
  return out;
}

py::array_t<double> vector4ToNumpy(const Eigen::Vector4d& q) {
  py::array_t<double> out(4);
  for (int i = 0; i < 4; ++i) out.mutable_at(i) = q[i];
  return out;
}

py::dict metricsToDict(const sim::EpisodeMetrics& e) {
  using namespace pybind11::literals;  // NOLINT(google-build-using-namespace)
  return py::dict("navigation_error"_a = e.navigation_error, "success"_a = e.success,
                  "success_without_stop"_a = e.success_without_stop, "oracle_success"_a = e.oracle_success,
                  "spl"_a = e.spl, "ndtw"_a = e.ndtw, "sdtw"_a = e.sdtw, "path_length"_a = e.path_length,
                  "collisions"_a = e.collisions, "collision_rate"_a = e.collision_rate, "steps"_a = e.steps);
}

}  // namespace aonav::python

// SPDX-License-Identifier: Apache-2.0
// Frames (AgentPose, the y-up <-> z-up conversion) and the pinhole camera.
#include <string>

#include <pybind11/stl.h>

#include "aonav/common/camera_model.hpp"
#include "aonav/common/frames.hpp"
#include "bindings.hpp"

namespace aonav::python {

using namespace pybind11::literals;  // NOLINT(google-build-using-namespace)

namespace {

const char* conventionName(PixelConvention c) {
  return c == PixelConvention::kPixelCentre ? "pixel_centre" : "ao_planner";
}

}  // namespace

void bindFrames(py::module_& m) {
  py::class_<AgentPose>(m, "AgentPose", "Planar pose of the agent: foot point p_WB (m, W, z up) and yaw (rad, CCW about +z from +x).")
      .def(py::init([](const py::object& p_WB, double yaw) {
             AgentPose pose;
             pose.p_WB = vector3FromPython(p_WB, "p_WB");
             pose.yaw = yaw;
             return pose;
           }),
           "p_WB"_a = py::make_tuple(0.0, 0.0, 0.0), "yaw"_a = 0.0)
      .def_property(
          "p_WB", [](const AgentPose& a) { return vector3ToNumpy(a.p_WB); },
          [](AgentPose& a, const py::object& v) { a.p_WB = vector3FromPython(v, "p_WB"); }, "foot point (m, W)")
      .def_readwrite("yaw", &AgentPose::yaw, "heading (rad, CCW about +z from +x)")
      .def("__repr__", [](const AgentPose& a) {
        return "AgentPose(p_WB=[" + std::to_string(a.p_WB.x()) + ", " + std::to_string(a.p_WB.y()) + ", " +
               std::to_string(a.p_WB.z()) + "], yaw=" + std::to_string(a.yaw) + ")";
      });

  m.def("y_up_to_z_up", [](const py::object& p) { return vector3ToNumpy(yUpToZUp(vector3FromPython(p, "p"))); }, "p"_a,
        "Habitat / glTF y-up point (x, y, z) to W (z up): (x, -z, y), C++ yUpToZUp.");
  m.def("z_up_to_y_up", [](const py::object& p) { return vector3ToNumpy(zUpToYUp(vector3FromPython(p, "p"))); }, "p"_a,
        "Inverse of y_up_to_z_up: (x, y, z) -> (x, z, -y).");
  m.def("wrap_to_pi", &wrapToPi, "angle"_a, "Wraps an angle (rad) to (-pi, pi].");
  m.def("path_length", [](const py::object& path) { return pathLength(pathFromNumpy(path, "path")); }, "path"_a,
        "Sum of the Euclidean lengths of an N x 3 path's segments (m).");
}

void bindCamera(py::module_& m) {
  py::class_<CameraIntrinsics> intrinsics(m, "CameraIntrinsics",
                                          "Pinhole intrinsics in pixels (OpenCV: integer pixel coordinates are centres).");
  intrinsics.def_readwrite("fx", &CameraIntrinsics::fx, "focal length along u (px)")
      .def_readwrite("fy", &CameraIntrinsics::fy, "focal length along v (px)")
      .def_readwrite("cx", &CameraIntrinsics::cx, "principal point u (px)")
      .def_readwrite("cy", &CameraIntrinsics::cy, "principal point v (px)")
      .def_readwrite("width", &CameraIntrinsics::width, "image width (px)")
      .def_readwrite("height", &CameraIntrinsics::height, "image height (px)")
      .def_static("from_hfov", &CameraIntrinsics::fromHfov, "width"_a, "height"_a, "hfov"_a,
                  "Centred pinhole with horizontal field of view hfov (rad) and square pixels.")
      .def_property_readonly("hfov", &CameraIntrinsics::hfov, "horizontal field of view (rad)");
  addKeywordConstructor<CameraIntrinsics>(intrinsics, "CameraIntrinsics");

  py::class_<CameraModel>(m, "CameraModel", "A pinhole camera; unprojects pixels with planar z-depth into C (OpenCV axes).")
      .def(py::init([](const CameraIntrinsics& i, const std::string& convention) {
             i.validate();
             return CameraModel(i, parsePixelConvention(convention));
           }),
           "intrinsics"_a = CameraIntrinsics{}, "convention"_a = "pixel_centre",
           "convention: pixel_centre (OpenCV) | ao_planner (AO-Planner's formula, no half-pixel offset).")
      .def_static(
          "from_hfov",
          [](int width, int height, double hfov, const std::string& convention) {
            const auto i = CameraIntrinsics::fromHfov(width, height, hfov);
            i.validate();
            return CameraModel(i, parsePixelConvention(convention));
          },
          "width"_a = 512, "height"_a = 512, "hfov"_a = kPi / 2, "convention"_a = "pixel_centre",
          "A centred camera of horizontal field of view hfov (rad).")
      .def_property_readonly("intrinsics", &CameraModel::intrinsics)
      .def_property_readonly("convention", [](const CameraModel& c) { return conventionName(c.convention()); })
      .def(
          "unproject", [](const CameraModel& c, double u, double v, double d) { return vector3ToNumpy(c.unproject(u, v, d)); },
          "u"_a, "v"_a, "depth"_a, "Camera-frame point p_C (m) of pixel (u, v) at planar depth (m).")
      .def(
          "ray_direction", [](const CameraModel& c, double u, double v) { return vector3ToNumpy(c.rayDirection(u, v)); },
          "u"_a, "v"_a, "Unit ray direction in C through pixel (u, v).")
      .def(
          "project",
          [](const CameraModel& c, const py::object& p_C) -> py::object {
            const auto uv = c.project(vector3FromPython(p_C, "p_C"));
            if (!uv) return py::none();
            return py::make_tuple(uv->x(), uv->y());
          },
          "p_C"_a, "Pixel (u, v) of a camera-frame point, or None behind the camera.");

  m.def("camera_pose_for_view",
        [](const py::object& agent, double camera_height, const std::string& view) {
          return poseToNumpy(cameraPoseForView(agentPoseFromPython(agent, "agent"), camera_height, viewFromName(view)));
        },
        "agent"_a, "camera_height"_a = 1.25, "view"_a = "front",
        "X_WC (4 x 4) of a level camera camera_height above the agent's foot point, facing front | left | back | "
        "right.");
  m.def("level_camera_pose", [](const py::object& p_WC, double yaw) {
    return poseToNumpy(levelCameraPose(vector3FromPython(p_WC, "p_WC"), yaw));
  }, "p_WC"_a, "yaw"_a, "X_WC (4 x 4) of a level camera at p_WC looking along yaw (rad) in W.");
}

}  // namespace aonav::python

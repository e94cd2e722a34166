// SPDX-License-Identifier: Apache-2.0
// Observations: ObservationView and Observation (from depth images, or the simulator's) and the
// habitat-like dict of one.
#include <cmath>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <pybind11/stl.h>

#include "aonav/common/camera_model.hpp"
#include "aonav/common/frames.hpp"
#include "aonav/common/observation.hpp"
#include "bindings.hpp"
#include "observation.hpp"

namespace aonav::python {

using namespace pybind11::literals;  // NOLINT(google-build-using-namespace)

namespace {

// Habitat's sensor suffixes of the four views: "depth" (front), "depth_90" (left, +90 deg about
// y), "depth_180" (back), "depth_270" (right), as ETPNav / AO-Planner name their 30-degree views.
const char* habitatSuffix(ViewDirection v) {
  switch (v) {
    case ViewDirection::kFront: return "";
    case ViewDirection::kLeft: return "_90";
    case ViewDirection::kBack: return "_180";
    case ViewDirection::kRight: return "_270";
  }
  return "";
}

}  // namespace

py::dict observationToDict(const std::shared_ptr<const Observation>& obs, bool normalize_depth, double min_depth,
                           double max_depth) {
  py::dict out;
  for (const ObservationView& view : obs->views) {
    const std::string suffix = habitatSuffix(view.direction);
    const std::shared_ptr<const void> owner = obs;
    if (!view.rgb.empty()) out[("rgb" + suffix).c_str()] = imageView(view.rgb, owner);
    if (!view.depth.empty()) {
      if (normalize_depth) {
        // Habitat's NORMALIZE_DEPTH: clip to [min, max], then (d - min) / (max - min); a copy.
        DepthImage d = view.depth;
        for (float& v : d.data) {
          const double clipped = std::isnan(v) ? min_depth : std::min(max_depth, std::max(min_depth, double(v)));
          v = static_cast<float>((clipped - min_depth) / (max_depth - min_depth));
        }
        out[("depth" + suffix).c_str()] = imageToNumpy(std::move(d), true);
      } else {
        out[("depth" + suffix).c_str()] = imageView(view.depth, owner, true);
      }
    }
    if (!view.semantic.empty()) out[("semantic" + suffix).c_str()] = imageView(view.semantic, owner);
  }
  return out;
}

namespace {

// The views of depth images {"front": HxW, ...} (an unknown view's name is refused by name), each
// with the intrinsics of `hfov` at the image's size and the pose `pose(view)`.
std::vector<ObservationView> depthViews(const py::dict& images, const char* field, double hfov,
                                        const std::function<Eigen::Isometry3d(ViewDirection)>& pose) {
  for (const auto& item : images) (void)viewFromName(py::str(item.first));
  std::vector<ObservationView> views;
  for (ViewDirection v : kAllViews) {
    const char* name = viewName(v);
    if (!images.contains(name)) continue;
    ObservationView view;
    view.direction = v;
    view.depth = depthFromNumpy(images[name], std::string(field) + "[\"" + name + "\"]");
    view.intrinsics = CameraIntrinsics::fromHfov(view.depth.width, view.depth.height, hfov);
    view.intrinsics.validate();
    view.X_WC = pose(v);
    views.push_back(std::move(view));
  }
  return views;
}

}  // namespace

void bindObservation(py::module_& m) {
  py::class_<ObservationView, std::shared_ptr<ObservationView>>(m, "ObservationView", "One camera of an observation.")
      .def_property_readonly("direction", [](const ObservationView& v) { return viewName(v.direction); })
      .def_property_readonly("intrinsics", [](const ObservationView& v) { return v.intrinsics; })
      .def_property_readonly("camera", [](const ObservationView& v) { return CameraModel(v.intrinsics); })
      .def_property_readonly("X_WC", [](const ObservationView& v) { return poseToNumpy(v.X_WC); }, "camera pose (4 x 4)")
      .def_property_readonly("rgb", [](const std::shared_ptr<ObservationView>& v) -> py::object {
        if (v->rgb.empty()) return py::none();
        return imageView(v->rgb, v);
      }, "H x W x 3 uint8 (a read-only view, no copy), or None")
      .def_property_readonly("depth", [](const std::shared_ptr<ObservationView>& v) -> py::object {
        if (v->depth.empty()) return py::none();
        return imageView(v->depth, v);
      }, "H x W float32 planar depth (m; a read-only view), or None");

  py::class_<Observation, std::shared_ptr<Observation>>(
      m, "Observation", "What the agent perceives at one step: four views (front, left, back, right) and its pose.")
      .def(py::init([](const py::dict& depth, const py::object& agent, const py::object& rgb, double hfov,
                       double camera_height, int step, const py::object& floor_depth, double floor_pitch_deg) {
             auto obs = std::make_shared<Observation>();
             obs->agent = agentPoseFromPython(agent, "agent");
             obs->step = step;
             obs->views = depthViews(depth, "depth", hfov,
                                     [&](ViewDirection v) { return cameraPoseForView(obs->agent, camera_height, v); });
             for (ObservationView& view : obs->views) {
               const char* name = viewName(view.direction);
               if (rgb.is_none() || !rgb.cast<py::dict>().contains(name)) continue;
               view.rgb = rgbFromNumpy(rgb.cast<py::dict>()[name], std::string("rgb[\"") + name + "\"]");
               if (view.rgb.width != view.depth.width || view.rgb.height != view.depth.height) {
                 throw py::value_error(std::string("rgb[\"") + name + "\"]: its size differs from the depth image's");
               }
             }
             if (obs->views.empty()) throw py::value_error("depth: give at least one of front, left, back, right");
             if (!floor_depth.is_none()) {
               if (!std::isfinite(floor_pitch_deg) || floor_pitch_deg <= 0.0 || floor_pitch_deg > 90.0) {
                 throw py::value_error("floor_pitch_deg = " + std::to_string(floor_pitch_deg) + ": must be in (0, 90]");
               }
               obs->map_views = depthViews(floor_depth.cast<py::dict>(), "floor_depth", hfov, [&](ViewDirection v) {
                 return floorCameraPoseForView(obs->agent, camera_height, v, floor_pitch_deg * kPi / 180.0);
               });
             }
             return obs;
           }),
           "depth"_a, "agent"_a, "rgb"_a = py::none(), "hfov"_a = kPi / 2, "camera_height"_a = 1.25, "step"_a = 0,
           "floor_depth"_a = py::none(), "floor_pitch_deg"_a = 45.0,
           "Views from depth images {\"front\": HxW, ...} (float32 m or uint16 mm) of level cameras camera_height above "
           "the agent's foot point (AgentPose or (x, y, z, yaw)), facing front/left/back/right, with an optional "
           "rgb {view: HxWx3 uint8}. floor_depth {view: HxW}: floor cameras at the same place and heading tilted "
           "floor_pitch_deg toward the floor (a Habitat depth sensor with orientation [-pitch, 0, 0]), for the map "
           "alone (map_views): they see the floor the level views cannot; aonav.validator_params_for(params, obs) "
           "gives the validator the blind region of all the cameras (what no camera sees).")
      .def_property_readonly("views", [](const std::shared_ptr<Observation>& o) {
        py::list views;
        for (auto& v : o->views) views.append(std::shared_ptr<ObservationView>(o, &v));
        return views;
      })
      .def_property_readonly("map_views", [](const std::shared_ptr<Observation>& o) {
        py::list views;
        for (auto& v : o->map_views) views.append(std::shared_ptr<ObservationView>(o, &v));
        return views;
      }, "the floor cameras' depth views, for the map alone (empty without them)")
      .def_property_readonly("agent", [](const Observation& o) { return o.agent; })
      .def_readonly("step", &Observation::step)
      .def(
          "to_habitat",
          [](const std::shared_ptr<Observation>& o, bool normalize_depth, double min_depth, double max_depth) {
            return observationToDict(o, normalize_depth, min_depth, max_depth);
          },
          "normalize_depth"_a = false, "min_depth"_a = 0.0, "max_depth"_a = 10.0,
          "A habitat-like dict: rgb, depth (H x W x 1), semantic; suffixes '' (front), _90 (left), _180 (back), _270 "
          "(right). Views of the C++ buffers (no copy) unless depth is normalised.");
}

}  // namespace aonav::python

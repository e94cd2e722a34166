// SPDX-License-Identifier: Apache-2.0
#pragma once

#include <string>

#include <Eigen/Core>

#include "aonav/sim/box_scene.hpp"

namespace aonav::sim::internal {

/// The colour of a category: distinct enough for a vision model to name the object.
std::array<std::uint8_t, 3> categoryColour(const std::string& category);

/// Sides of a footprint, for the side a back rests against.
enum class Side { kPlusX, kPlusY, kMinusX, kMinusY };

// Furniture builders. Footprints are axis-aligned: `centre` and `half` extents in x and y (m).
void addTable(BoxScene& scene, const std::string& room, const Eigen::Vector2d& centre,
              const Eigen::Vector2d& half, double height);
void addChair(BoxScene& scene, const std::string& room, const Eigen::Vector2d& centre, Side back);
void addSofa(BoxScene& scene, const std::string& room, const Eigen::Vector2d& centre,
             const Eigen::Vector2d& half, Side back);
void addBed(BoxScene& scene, const std::string& room, const Eigen::Vector2d& centre,
            const Eigen::Vector2d& half, Side head);
void addPlant(BoxScene& scene, const std::string& room, const Eigen::Vector2d& centre);
/// A solid block object (shelf, fridge, counter, cabinet, tv stand, toilet, bathtub...).
void addBlock(BoxScene& scene, const std::string& category, const std::string& room,
              const Eigen::Vector2d& centre, const Eigen::Vector2d& half, double height);

}  // namespace aonav::sim::internal

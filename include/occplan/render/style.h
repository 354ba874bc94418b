// The colours of occplan's pictures, in one place so that every picture (and docs/pictures.md)
// uses the same meaning for the same colour.
#pragma once

#include "occplan/render/painter.h"
#include "occplan/scene/scene.h"

namespace occplan::palette {

// Canvas and map.
inline constexpr Color kBackground =
    Color::Rgb(226, 227, 222);  ///< Neutral grey: out of sensor range.
inline constexpr Color kLaneSurface = Color::Rgb(200, 202, 210);    ///< Asphalt around lanes.
inline constexpr Color kLaneCenter = Color::Rgb(150, 154, 166);     ///< Centreline dashes.
inline constexpr Color kRoadEdge = Color::Rgb(60, 64, 74);          ///< Kerb lines.
inline constexpr Color kRoadLine = Color::Rgb(222, 166, 20);        ///< Painted lines.
inline constexpr Color kCrosswalkBase = Color::Rgb(176, 179, 190);  ///< Between zebra bars.
inline constexpr Color kCrosswalkBar = Color::Rgb(255, 255, 255);   ///< Zebra bars.
inline constexpr Color kSidewalk = Color::Rgb(214, 205, 184);       ///< Walkable surface.
inline constexpr Color kParking = Color::Rgb(128, 132, 142);        ///< Parking space outlines.
inline constexpr Color kBuilding = Color::Rgb(96, 98, 106);         ///< Static obstacles.
inline constexpr Color kBuildingEdge = Color::Rgb(52, 54, 60);      ///< Their outlines.
inline constexpr Color kSpeedBump = Color::Rgb(236, 196, 90);       ///< Speed bumps.
inline constexpr Color kStopSign = Color::Rgb(200, 30, 30);         ///< Stop signs.

// Occlusion.
inline constexpr Color kVisibleArea = Color::Rgb(255, 253, 240, 0.50);  ///< Seen, in range: lit.
inline constexpr Color kShadow = Color::Rgb(30, 36, 56, 0.50);   ///< Occluded, in range: dark.
inline constexpr Color kRangeCircle = Color::Rgb(190, 150, 30);  ///< Sensor range.

// Agents.
inline constexpr Color kVehicle = Color::Rgb(96, 125, 139);     ///< Blue-grey.
inline constexpr Color kPedestrian = Color::Rgb(245, 124, 0);   ///< Orange.
inline constexpr Color kCyclist = Color::Rgb(124, 179, 66);     ///< Green.
inline constexpr Color kOther = Color::Rgb(142, 68, 173);       ///< Purple.
inline constexpr Color kEgo = Color::Rgb(0, 137, 123);          ///< Teal (ego, route, goal).
inline constexpr Color kAgentEdge = Color::Rgb(30, 32, 38);     ///< Outline of agents.
inline constexpr Color kOccluderEdge = Color::Rgb(20, 20, 24);  ///< Outline of occluders.
inline constexpr Color kHidden = Color::Rgb(220, 38, 38);       ///< Hidden-agent marker.

// Anchors.
inline constexpr Color kGridAnchor = Color::Rgb(40, 46, 70, 0.75);  ///< Occluded-area grid.
inline constexpr Color kAgentAnchor = Color::Rgb(30, 90, 200);      ///< Observed-agent anchors.
inline constexpr Color kLabelAnchor = Color::Rgb(220, 38, 38);      ///< Hidden agents' labels.

/// Fill colour of an agent type.
inline Color AgentColor(AgentType type) {
  switch (type) {
    case AgentType::kVehicle:
      return kVehicle;
    case AgentType::kPedestrian:
      return kPedestrian;
    case AgentType::kCyclist:
      return kCyclist;
    case AgentType::kOther:
      return kOther;
  }
  return kOther;
}

}  // namespace occplan::palette

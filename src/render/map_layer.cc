#include <algorithm>
#include <cmath>
#include <limits>

#include "occplan/render/layers.h"
#include "occplan/render/style.h"

namespace occplan {
namespace {

constexpr double kLaneSurfaceWidthM = 3.6;  // A typical lane, for the asphalt under centrelines.
constexpr double kZebraBarWidthM = 0.55;
constexpr double kZebraPitchM = 1.1;

// Zebra bars: lines across the crosswalk's long axis, clipped to its polygon.
void DrawZebra(Painter& painter, const std::vector<Vec2>& polygon) {
  std::size_t longest = 0;
  double longest_length = -1.0;
  for (std::size_t k = 0; k < polygon.size(); ++k) {
    const double length = Distance(polygon[k], polygon[(k + 1) % polygon.size()]);
    if (length > longest_length) {
      longest_length = length;
      longest = k;
    }
  }
  if (!(longest_length > 1e-6)) return;
  const Vec2 u =
      (polygon[(longest + 1) % polygon.size()] - polygon[longest]) * (1.0 / longest_length);
  const Vec2 n{-u.y, u.x};
  double s_min = std::numeric_limits<double>::infinity(), s_max = -s_min;
  double t_min = s_min, t_max = -s_min;
  for (const Vec2& p : polygon) {
    s_min = std::min(s_min, p.Dot(u));
    s_max = std::max(s_max, p.Dot(u));
    t_min = std::min(t_min, p.Dot(n));
    t_max = std::max(t_max, p.Dot(n));
  }
  if (s_max - s_min > 1000.0) return;  // Not a crosswalk; avoid drawing thousands of bars.
  painter.PushClipPolygon(polygon);
  const Stroke bar{palette::kCrosswalkBar, kZebraBarWidthM, LengthUnit::kMetres};
  for (double s = s_min + kZebraPitchM / 2.0; s < s_max; s += kZebraPitchM) {
    painter.Polyline({u * s + n * (t_min - 1.0), u * s + n * (t_max + 1.0)}, bar);
  }
  painter.PopClip();
}

bool Has(const Scene& scene, MapFeatureType type) {
  return std::any_of(scene.map_features().begin(), scene.map_features().end(),
                     [type](const MapFeature& f) { return f.type == type; });
}

}  // namespace

MapLayer::MapLayer(const Scene& scene) : scene_(scene) {}

void MapLayer::Draw(Painter& painter) const {
  const auto& features = scene_.map_features();
  auto each = [&](MapFeatureType type, auto&& draw) {
    for (const MapFeature& f : features)
      if (f.type == type) draw(f.points);
  };
  // Surfaces first, bottom to top, then lines, then buildings (which occlude).
  each(MapFeatureType::kSidewalk, [&](const auto& pts) {
    painter.FillPolygon(pts, palette::kSidewalk);
    painter.StrokePolygon(pts, Stroke{palette::kSidewalk.WithAlpha(1.0), 1.0});
  });
  each(MapFeatureType::kDriveway,
       [&](const auto& pts) { painter.FillPolygon(pts, palette::kLaneSurface); });
  each(MapFeatureType::kLaneCenter, [&](const auto& pts) {
    painter.Polyline(
        pts, Stroke{palette::kLaneSurface, kLaneSurfaceWidthM, LengthUnit::kMetres, {}, true});
  });
  each(MapFeatureType::kParkingSpace, [&](const auto& pts) {
    painter.FillPolygon(pts, palette::kLaneSurface);
    painter.StrokePolygon(pts, Stroke{palette::kParking, 1.2});
  });
  each(MapFeatureType::kCrosswalk, [&](const auto& pts) {
    painter.FillPolygon(pts, palette::kCrosswalkBase);
    DrawZebra(painter, pts);
  });
  each(MapFeatureType::kSpeedBump, [&](const auto& pts) {
    painter.FillPolygon(pts, palette::kSpeedBump);
    painter.StrokePolygon(pts, Stroke{palette::kRoadEdge, 0.8});
  });
  each(MapFeatureType::kRoadEdge, [&](const auto& pts) {
    painter.Polyline(pts, Stroke{palette::kRoadEdge, 2.0});
  });
  each(MapFeatureType::kRoadLine, [&](const auto& pts) {
    painter.Polyline(pts, Stroke{palette::kRoadLine, 1.6});
  });
  each(MapFeatureType::kLaneCenter, [&](const auto& pts) {
    painter.Polyline(pts, Stroke{palette::kLaneCenter, 1.0, LengthUnit::kPixels, {6.0, 6.0}});
  });
  each(MapFeatureType::kStopSign, [&](const auto& pts) {
    for (const Vec2& p : pts)
      painter.Circle(p, 4.5, LengthUnit::kPixels, palette::kStopSign,
                     Stroke{Color::Rgb(255, 255, 255), 1.2});
  });
  each(MapFeatureType::kStaticObstacle, [&](const auto& pts) {
    painter.FillPolygon(pts, palette::kBuilding);
    painter.StrokePolygon(pts, Stroke{palette::kBuildingEdge, 1.5});
  });
}

std::vector<LegendEntry> MapLayer::Legend() const {
  std::vector<LegendEntry> entries;
  if (Has(scene_, MapFeatureType::kLaneCenter))
    entries.push_back({"lane (centreline dashed)",
                       LegendSymbol::kSwatch,
                       palette::kLaneSurface,
                       Stroke{palette::kLaneCenter, 1.0, LengthUnit::kPixels, {4.0, 3.0}},
                       {}});
  if (Has(scene_, MapFeatureType::kRoadEdge))
    entries.push_back({"road edge",
                       LegendSymbol::kLine,
                       palette::kRoadEdge,
                       Stroke{palette::kRoadEdge, 2.0},
                       {}});
  if (Has(scene_, MapFeatureType::kRoadLine))
    entries.push_back({"road line",
                       LegendSymbol::kLine,
                       palette::kRoadLine,
                       Stroke{palette::kRoadLine, 1.6},
                       {}});
  if (Has(scene_, MapFeatureType::kCrosswalk))
    entries.push_back({"crosswalk",
                       LegendSymbol::kSwatch,
                       palette::kCrosswalkBase,
                       Stroke{palette::kCrosswalkBar, 2.0, LengthUnit::kPixels, {3.0, 2.0}},
                       {}});
  if (Has(scene_, MapFeatureType::kSidewalk))
    entries.push_back({"sidewalk", LegendSymbol::kSwatch, palette::kSidewalk, std::nullopt, {}});
  if (Has(scene_, MapFeatureType::kParkingSpace))
    entries.push_back({"parking space",
                       LegendSymbol::kSwatch,
                       palette::kLaneSurface,
                       Stroke{palette::kParking, 1.2},
                       {}});
  if (Has(scene_, MapFeatureType::kStaticObstacle))
    entries.push_back({"building / static obstacle",
                       LegendSymbol::kSwatch,
                       palette::kBuilding,
                       Stroke{palette::kBuildingEdge, 1.0},
                       {}});
  return entries;
}

}  // namespace occplan

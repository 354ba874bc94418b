#include "occplan/render/layers.h"
#include "occplan/render/style.h"

namespace occplan {

GoalLayer::GoalLayer(const Scene& scene) : scene_(scene) {}

void GoalLayer::Draw(Painter& painter) const {
  if (!scene_.goal()) return;
  const PlanningGoal& goal = *scene_.goal();
  // Goal regions (CommonRoad rectangles, circles, polygons, lanelets) as given.
  for (const std::vector<Vec2>& region : goal.regions)
    painter.FillPolygon(region, palette::kEgo.WithAlpha(0.18));
  for (const std::vector<Vec2>& region : goal.regions)
    painter.StrokePolygon(region, Stroke{palette::kEgo, 1.5, LengthUnit::kPixels, {6.0, 3.0}});
  if (!goal.has_position_goal) return;  // a time-only goal has no place to draw
  painter.Polyline(goal.route,
                   Stroke{palette::kEgo.WithAlpha(0.35), 6.0, LengthUnit::kPixels, {}, true});
  // With regions the tolerance circle (their circumscribed radius) would only blur them.
  if (goal.regions.empty())
    painter.Circle(goal.position, goal.tolerance_m, LengthUnit::kMetres,
                   palette::kEgo.WithAlpha(0.15), Stroke{palette::kEgo, 1.5});
  painter.Circle(goal.position, 5.0, LengthUnit::kPixels, palette::kEgo,
                 Stroke{Color::Rgb(255, 255, 255), 1.5});
  const double offset_m =
      (goal.regions.empty() ? goal.tolerance_m : 0.0) + 8.0 / painter.view().pixels_per_metre();
  painter.Text(goal.position + Vec2{offset_m, 0.0}, "goal",
               TextStyle{13.0, palette::kEgo, true, TextAlign::kLeft, true,
                         Color::Rgb(255, 255, 255, 0.85)});
}

std::vector<LegendEntry> GoalLayer::Legend() const {
  if (!scene_.goal()) return {};
  std::vector<LegendEntry> entries;
  if (scene_.goal()->route.size() >= 2)
    entries.push_back({"ego route",
                       LegendSymbol::kLine,
                       palette::kEgo,
                       Stroke{palette::kEgo.WithAlpha(0.35), 6.0},
                       {}});
  if (!scene_.goal()->regions.empty())
    entries.push_back({"goal region",
                       LegendSymbol::kSwatch,
                       palette::kEgo.WithAlpha(0.18),
                       Stroke{palette::kEgo, 1.5},
                       {}});
  if (!scene_.goal()->has_position_goal || !scene_.goal()->regions.empty()) return entries;
  entries.push_back({"goal (tolerance circle)",
                     LegendSymbol::kRing,
                     palette::kEgo,
                     Stroke{palette::kEgo, 1.5},
                     {}});
  return entries;
}

}  // namespace occplan

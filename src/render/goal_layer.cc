#include "occplan/render/layers.h"
#include "occplan/render/style.h"

namespace occplan {

GoalLayer::GoalLayer(const Scene& scene) : scene_(scene) {}

void GoalLayer::Draw(Painter& painter) const {
  if (!scene_.goal()) return;
  const PlanningGoal& goal = *scene_.goal();
  painter.Polyline(goal.route,
                   Stroke{palette::kEgo.WithAlpha(0.35), 6.0, LengthUnit::kPixels, {}, true});
  painter.Circle(goal.position, goal.tolerance_m, LengthUnit::kMetres,
                 palette::kEgo.WithAlpha(0.15), Stroke{palette::kEgo, 1.5});
  painter.Circle(goal.position, 5.0, LengthUnit::kPixels, palette::kEgo,
                 Stroke{Color::Rgb(255, 255, 255), 1.5});
  const double offset_m = goal.tolerance_m + 8.0 / painter.view().pixels_per_metre();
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
  entries.push_back({"goal (tolerance circle)",
                     LegendSymbol::kRing,
                     palette::kEgo,
                     Stroke{palette::kEgo, 1.5},
                     {}});
  return entries;
}

}  // namespace occplan

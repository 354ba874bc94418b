#include "occplan/render/prediction_layers.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <utility>

namespace occplan {
namespace {

constexpr Color kWhite = Color::Rgb(255, 255, 255);
constexpr Color kRed = Color::Rgb(220, 20, 20);

}  // namespace

OccupancyLayer::OccupancyLayer(std::vector<OccupancyPoint> points, double radius_m)
    : points_(std::move(points)), radius_m_(radius_m) {
  if (!(radius_m > 0.0) || !std::isfinite(radius_m))
    throw std::invalid_argument("OccupancyLayer radius_m must be > 0, is " +
                                std::to_string(radius_m));
  std::stable_sort(points_.begin(), points_.end(),
                   [](const OccupancyPoint& a, const OccupancyPoint& b) {
                     return a.probability < b.probability;
                   });
}

Color OccupancyLayer::ColorOf(double p) {
  if (!std::isfinite(p)) p = 0.0;
  return Lerp(kWhite, kRed, std::clamp(p, 0.0, 1.0));
}

void OccupancyLayer::Draw(Painter& painter) const {
  const Stroke edge{Color::Rgb(120, 120, 120, 0.6), 0.5};
  for (const OccupancyPoint& p : points_)
    painter.Circle(p.position, radius_m_, LengthUnit::kMetres, ColorOf(p.probability), edge);
}

std::vector<LegendEntry> OccupancyLayer::Legend() const {
  if (points_.empty()) return {};
  return {{"occupancy 0 → 1", LegendSymbol::kGradient, ColorOf(0.0), std::nullopt, ColorOf(1.0)}};
}

TrajectoryLayer::TrajectoryLayer(std::vector<TrajectoryPath> paths, Color color, std::string label,
                                 bool dashed)
    : paths_(std::move(paths)), color_(color), label_(std::move(label)), dashed_(dashed) {}

void TrajectoryLayer::Draw(Painter& painter) const {
  for (const TrajectoryPath& path : paths_) {
    if (path.points.empty()) continue;
    const double weight = std::clamp(std::isfinite(path.weight) ? path.weight : 0.0, 0.0, 1.0);
    Stroke line{color_.WithAlpha(color_.a * (0.25 + 0.75 * weight)), 2.0};
    line.round_caps = true;
    if (dashed_) line.dash = {6.0, 4.0};
    painter.Polyline(path.points, line);
    painter.Circle(path.points.front(), 3.0, LengthUnit::kPixels, color_, Stroke{kWhite, 1.0});
    if (path.heading) {
      const Vec2 tip =
          path.points.front() + Vec2{std::cos(*path.heading), std::sin(*path.heading)} * 2.0;
      painter.Polyline({path.points.front(), tip}, Stroke{color_, 2.0});
    }
  }
}

std::vector<LegendEntry> TrajectoryLayer::Legend() const {
  if (paths_.empty()) return {};
  Stroke line{color_, 2.0};
  if (dashed_) line.dash = {6.0, 4.0};
  return {{label_, LegendSymbol::kLine, color_, line, {}}};
}

}  // namespace occplan

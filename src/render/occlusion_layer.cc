#include <cmath>
#include <sstream>

#include "occplan/render/layers.h"
#include "occplan/render/style.h"

namespace occplan {

OcclusionLayer::OcclusionLayer(const Observation& observation)
    : sensor_{0.0, 0.0}, range_m_(observation.sensor_range_m) {
  const int now = observation.current_step - observation.first_step;
  if (now >= 0 && now < static_cast<int>(observation.sensor_positions.size())) {
    sensor_ = observation.sensor_positions[now];
    has_sensor_ = true;
  } else if (!observation.sensor_positions.empty()) {
    sensor_ = observation.sensor_positions.back();
    has_sensor_ = true;
  }
  for (const Shadow& shadow : observation.current_shadows) shadows_.push_back(shadow.polygon);
}

void OcclusionLayer::Draw(Painter& painter) const {
  const bool has_range = has_sensor_ && std::isfinite(range_m_) && range_m_ > 0.0;
  if (has_range) {
    painter.Circle(sensor_, range_m_, LengthUnit::kMetres, palette::kVisibleArea, std::nullopt);
    painter.PushClipCircle(sensor_, range_m_);
  }
  // One union fill: where shadows overlap the shade stays the same.
  painter.FillUnion(shadows_, palette::kShadow);
  if (has_range) {
    painter.PopClip();
    painter.Circle(sensor_, range_m_, LengthUnit::kMetres, std::nullopt,
                   Stroke{palette::kRangeCircle, 1.5, LengthUnit::kPixels, {10.0, 5.0}});
    std::ostringstream label;
    label << "sensor range " << range_m_ << " m";
    painter.Text(sensor_ + Vec2{0.0, range_m_}, label.str(),
                 TextStyle{12.0, palette::kRangeCircle, true, TextAlign::kCenter, false,
                           Color::Rgb(255, 255, 255, 0.85)});
  }
}

std::vector<LegendEntry> OcclusionLayer::Legend() const {
  // Swatches show the composited shade over the default background, as it appears on screen.
  const Color visible =
      Lerp(palette::kBackground, palette::kVisibleArea.WithAlpha(1.0), palette::kVisibleArea.a);
  const Color under_shadow = has_sensor_ ? visible : palette::kBackground;
  std::vector<LegendEntry> entries;
  if (has_sensor_) {
    entries.push_back({"visible (in sensor range)",
                       LegendSymbol::kSwatch,
                       visible,
                       Stroke{Color::Rgb(150, 154, 164), 1.0},
                       {}});
  }
  entries.push_back({"occluded (in shadow)",
                     LegendSymbol::kSwatch,
                     Lerp(under_shadow, palette::kShadow.WithAlpha(1.0), palette::kShadow.a),
                     std::nullopt,
                     {}});
  if (has_sensor_) {
    entries.push_back({"sensor range",
                       LegendSymbol::kRing,
                       palette::kRangeCircle,
                       Stroke{palette::kRangeCircle, 1.5, LengthUnit::kPixels, {4.0, 2.0}},
                       {}});
  }
  return entries;
}

}  // namespace occplan

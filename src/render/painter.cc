#include "occplan/render/painter.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

namespace occplan {

Color Lerp(const Color& from, const Color& to, double t) {
  if (!std::isfinite(t)) t = 0.0;
  t = std::clamp(t, 0.0, 1.0);
  return {from.r + (to.r - from.r) * t, from.g + (to.g - from.g) * t, from.b + (to.b - from.b) * t,
          from.a + (to.a - from.a) * t};
}

ViewTransform::ViewTransform(int width_px, int height_px, Vec2 center, double half_width_m)
    : width_px_(width_px), height_px_(height_px), center_(center), pixels_per_metre_(0.0) {
  if (width_px <= 0 || height_px <= 0) {
    std::ostringstream msg;
    msg << "ViewTransform: picture size must be positive, got " << width_px << " x " << height_px
        << " px";
    throw std::invalid_argument(msg.str());
  }
  if (!std::isfinite(half_width_m) || half_width_m <= 0.0) {
    std::ostringstream msg;
    msg << "ViewTransform: half width must be a positive number of metres, got " << half_width_m;
    throw std::invalid_argument(msg.str());
  }
  if (!std::isfinite(center.x) || !std::isfinite(center.y)) {
    std::ostringstream msg;
    msg << "ViewTransform: view centre must be finite, got (" << center.x << ", " << center.y
        << ")";
    throw std::invalid_argument(msg.str());
  }
  pixels_per_metre_ = width_px / (2.0 * half_width_m);
}

Vec2 ViewTransform::WorldToPixel(const Vec2& world) const {
  return {width_px_ / 2.0 + (world.x - center_.x) * pixels_per_metre_,
          height_px_ / 2.0 - (world.y - center_.y) * pixels_per_metre_};
}

Vec2 ViewTransform::PixelToWorld(const Vec2& pixel) const {
  return {center_.x + (pixel.x - width_px_ / 2.0) / pixels_per_metre_,
          center_.y - (pixel.y - height_px_ / 2.0) / pixels_per_metre_};
}

void Painter::Box(const OrientedBox& box, const std::optional<Color>& fill,
                  const std::optional<Stroke>& stroke) {
  const auto corners = box.Corners();
  const std::vector<Vec2> polygon(corners.begin(), corners.end());
  if (fill) FillPolygon(polygon, *fill);
  if (stroke) StrokePolygon(polygon, *stroke);
}

}  // namespace occplan

#include "cairo_painter.h"

#include <algorithm>
#include <cmath>

#include "occplan/scene/geometry.h"

namespace occplan::render_internal {
namespace {

constexpr double kTwoPi = 6.283185307179586;

bool Finite(const Vec2& p) {
  return std::isfinite(p.x) && std::isfinite(p.y);
}

bool AllFinite(const std::vector<Vec2>& points) {
  for (const Vec2& p : points)
    if (!Finite(p)) return false;
  return true;
}

}  // namespace

CairoPainter::CairoPainter(cairo_t* cr, const ViewTransform& view) : cr_(cr), view_(view) {}

CairoPainter::~CairoPainter() {
  PopAllClips();
}

void CairoPainter::SetColor(const Color& color) {
  cairo_set_source_rgba(cr_, color.r, color.g, color.b, color.a);
}

void CairoPainter::ApplyStroke(const Stroke& stroke) {
  const double scale = stroke.unit == LengthUnit::kMetres ? view_.pixels_per_metre() : 1.0;
  cairo_set_line_width(cr_, std::max(0.0, stroke.width * scale));
  std::vector<double> dash;
  bool dash_ok = !stroke.dash.empty();
  for (double d : stroke.dash) {
    if (!std::isfinite(d) || d < 0.0) dash_ok = false;
    dash.push_back(d * scale);
  }
  double total = 0.0;
  for (double d : dash) total += d;
  if (dash_ok && total > 0.0) {
    cairo_set_dash(cr_, dash.data(), static_cast<int>(dash.size()), 0.0);
  } else {
    cairo_set_dash(cr_, nullptr, 0, 0.0);
  }
  cairo_set_line_cap(cr_, stroke.round_caps ? CAIRO_LINE_CAP_ROUND : CAIRO_LINE_CAP_BUTT);
  cairo_set_line_join(cr_, stroke.round_caps ? CAIRO_LINE_JOIN_ROUND : CAIRO_LINE_JOIN_MITER);
  SetColor(stroke.color);
}

bool CairoPainter::AddWorldPolygonPath(const std::vector<Vec2>& polygon, bool reverse) {
  if (polygon.size() < 3 || !AllFinite(polygon)) return false;
  const std::size_t n = polygon.size();
  for (std::size_t k = 0; k < n; ++k) {
    const Vec2 p = view_.WorldToPixel(polygon[reverse ? n - 1 - k : k]);
    if (k == 0)
      cairo_move_to(cr_, p.x, p.y);
    else
      cairo_line_to(cr_, p.x, p.y);
  }
  cairo_close_path(cr_);
  return true;
}

void CairoPainter::FillPolygon(const std::vector<Vec2>& polygon, const Color& fill) {
  cairo_new_path(cr_);
  if (!AddWorldPolygonPath(polygon, false)) return;
  cairo_set_fill_rule(cr_, CAIRO_FILL_RULE_EVEN_ODD);
  SetColor(fill);
  cairo_fill(cr_);
}

void CairoPainter::FillUnion(const std::vector<std::vector<Vec2>>& polygons, const Color& fill) {
  // Non-zero winding with every outline turned the same way fills the union exactly once.
  cairo_new_path(cr_);
  bool any = false;
  for (const auto& polygon : polygons) {
    if (polygon.size() < 3 || !AllFinite(polygon)) continue;
    any |= AddWorldPolygonPath(polygon, SignedArea(polygon) < 0.0);
  }
  if (!any) return;
  cairo_set_fill_rule(cr_, CAIRO_FILL_RULE_WINDING);
  SetColor(fill);
  cairo_fill(cr_);
}

void CairoPainter::StrokePolygon(const std::vector<Vec2>& polygon, const Stroke& stroke) {
  cairo_new_path(cr_);
  if (!AddWorldPolygonPath(polygon, false)) return;
  ApplyStroke(stroke);
  cairo_stroke(cr_);
}

void CairoPainter::Polyline(const std::vector<Vec2>& points, const Stroke& stroke) {
  if (points.size() < 2 || !AllFinite(points)) return;
  std::vector<Vec2> pixels;
  pixels.reserve(points.size());
  for (const Vec2& p : points) pixels.push_back(view_.WorldToPixel(p));
  Stroke in_pixels = stroke;
  if (stroke.unit == LengthUnit::kMetres) {
    in_pixels.width *= view_.pixels_per_metre();
    for (double& d : in_pixels.dash) d *= view_.pixels_per_metre();
    in_pixels.unit = LengthUnit::kPixels;
  }
  ScreenPolyline(pixels, in_pixels);
}

void CairoPainter::Circle(const Vec2& center, double radius, LengthUnit unit,
                          const std::optional<Color>& fill, const std::optional<Stroke>& stroke) {
  if (!Finite(center) || !std::isfinite(radius) || radius <= 0.0) return;
  const double radius_px = unit == LengthUnit::kMetres ? radius * view_.pixels_per_metre() : radius;
  ScreenCircle(view_.WorldToPixel(center), radius_px, fill, stroke);
}

void CairoPainter::Arrow(const Vec2& from, const Vec2& to, const Stroke& stroke, double head_px) {
  if (!Finite(from) || !Finite(to)) return;
  const Vec2 a = view_.WorldToPixel(from), b = view_.WorldToPixel(to);
  const Vec2 d = b - a;
  const double length = d.Norm();
  if (length < 1e-9) return;
  const Vec2 u = d * (1.0 / length), n{-u.y, u.x};
  const double head = std::min(std::max(0.0, head_px), length);
  Stroke line = stroke;
  if (line.unit == LengthUnit::kMetres) {
    line.width *= view_.pixels_per_metre();
    line.dash.clear();
    line.unit = LengthUnit::kPixels;
  }
  ScreenPolyline({a, b - u * (head * 0.8)}, line);
  if (head <= 0.0) return;
  const Vec2 base = b - u * head;
  cairo_new_path(cr_);
  cairo_move_to(cr_, b.x, b.y);
  cairo_line_to(cr_, base.x + n.x * head * 0.5, base.y + n.y * head * 0.5);
  cairo_line_to(cr_, base.x - n.x * head * 0.5, base.y - n.y * head * 0.5);
  cairo_close_path(cr_);
  SetColor(stroke.color);
  cairo_fill(cr_);
}

void CairoPainter::Text(const Vec2& at, const std::string& text, const TextStyle& style) {
  if (!Finite(at)) return;
  ScreenText(view_.WorldToPixel(at), text, style);
}

void CairoPainter::PushClipCircle(const Vec2& center, double radius_m) {
  cairo_save(cr_);
  ++clip_depth_;
  cairo_new_path(cr_);
  if (Finite(center) && std::isfinite(radius_m) && radius_m > 0.0) {
    const Vec2 c = view_.WorldToPixel(center);
    cairo_arc(cr_, c.x, c.y, radius_m * view_.pixels_per_metre(), 0.0, kTwoPi);
  }
  // An empty path clips everything away: a degenerate circle shows nothing, as it should.
  cairo_clip(cr_);
}

void CairoPainter::PushClipPolygon(const std::vector<Vec2>& polygon) {
  cairo_save(cr_);
  ++clip_depth_;
  cairo_new_path(cr_);
  AddWorldPolygonPath(polygon, false);
  cairo_set_fill_rule(cr_, CAIRO_FILL_RULE_EVEN_ODD);
  cairo_clip(cr_);
}

void CairoPainter::PopClip() {
  if (clip_depth_ == 0) return;
  cairo_restore(cr_);
  --clip_depth_;
}

void CairoPainter::PopAllClips() {
  while (clip_depth_ > 0) PopClip();
}

void CairoPainter::ScreenRect(const Vec2& top_left, double width_px, double height_px,
                              const std::optional<Color>& fill,
                              const std::optional<Stroke>& stroke) {
  if (!Finite(top_left) || !std::isfinite(width_px) || !std::isfinite(height_px)) return;
  cairo_new_path(cr_);
  cairo_rectangle(cr_, top_left.x, top_left.y, width_px, height_px);
  if (fill) {
    SetColor(*fill);
    cairo_fill_preserve(cr_);
  }
  if (stroke) {
    ApplyStroke(*stroke);
    cairo_stroke_preserve(cr_);
  }
  cairo_new_path(cr_);
}

void CairoPainter::ScreenPolyline(const std::vector<Vec2>& points, const Stroke& stroke) {
  if (points.size() < 2 || !AllFinite(points)) return;
  cairo_new_path(cr_);
  cairo_move_to(cr_, points[0].x, points[0].y);
  for (std::size_t k = 1; k < points.size(); ++k) cairo_line_to(cr_, points[k].x, points[k].y);
  Stroke in_pixels = stroke;
  in_pixels.unit = LengthUnit::kPixels;
  ApplyStroke(in_pixels);
  cairo_stroke(cr_);
}

void CairoPainter::ScreenCircle(const Vec2& center, double radius_px,
                                const std::optional<Color>& fill,
                                const std::optional<Stroke>& stroke) {
  if (!Finite(center) || !std::isfinite(radius_px) || radius_px <= 0.0) return;
  cairo_new_path(cr_);
  cairo_arc(cr_, center.x, center.y, radius_px, 0.0, kTwoPi);
  cairo_close_path(cr_);
  if (fill) {
    SetColor(*fill);
    cairo_fill_preserve(cr_);
  }
  if (stroke) {
    ApplyStroke(*stroke);
    cairo_stroke_preserve(cr_);
  }
  cairo_new_path(cr_);
}

void CairoPainter::SetFont(const TextStyle& style) {
  cairo_select_font_face(cr_, "DejaVu Sans", CAIRO_FONT_SLANT_NORMAL,
                         style.bold ? CAIRO_FONT_WEIGHT_BOLD : CAIRO_FONT_WEIGHT_NORMAL);
  cairo_set_font_size(cr_, std::max(1.0, style.size_px));
}

double CairoPainter::TextWidthPx(const std::string& text, const TextStyle& style) {
  if (text.empty()) return 0.0;
  SetFont(style);
  cairo_text_extents_t extents;
  cairo_text_extents(cr_, text.c_str(), &extents);
  return extents.x_advance;
}

void CairoPainter::ScreenText(const Vec2& at, const std::string& text, const TextStyle& style) {
  if (text.empty() || !Finite(at)) return;
  const double width = TextWidthPx(text, style);  // Also selects the font.
  double x = at.x, y = at.y;
  if (style.align == TextAlign::kCenter) x -= width / 2.0;
  if (style.align == TextAlign::kRight) x -= width;
  if (style.middle) y += 0.36 * std::max(1.0, style.size_px);
  cairo_new_path(cr_);
  cairo_move_to(cr_, x, y);
  cairo_text_path(cr_, text.c_str());
  if (style.halo) {
    cairo_set_dash(cr_, nullptr, 0, 0.0);
    cairo_set_line_join(cr_, CAIRO_LINE_JOIN_ROUND);
    cairo_set_line_width(cr_, std::max(2.0, style.size_px * 0.25));
    SetColor(*style.halo);
    cairo_stroke_preserve(cr_);
  }
  SetColor(style.color);
  cairo_fill(cr_);
}

}  // namespace occplan::render_internal

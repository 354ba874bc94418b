// The Painter implementation on a Cairo context (private to the render library).
#pragma once

#include <cairo.h>

#include "occplan/render/painter.h"

namespace occplan::render_internal {

/// Draws on a Cairo context whose user space is the picture's pixel space.
class CairoPainter : public Painter {
 public:
  /// Does not take ownership of `cr`; the context must outlive the painter.
  CairoPainter(cairo_t* cr, const ViewTransform& view);
  ~CairoPainter() override;

  const ViewTransform& view() const override { return view_; }

  void FillPolygon(const std::vector<Vec2>& polygon, const Color& fill) override;
  void FillUnion(const std::vector<std::vector<Vec2>>& polygons, const Color& fill) override;
  void StrokePolygon(const std::vector<Vec2>& polygon, const Stroke& stroke) override;
  void Polyline(const std::vector<Vec2>& points, const Stroke& stroke) override;
  void Circle(const Vec2& center, double radius, LengthUnit unit, const std::optional<Color>& fill,
              const std::optional<Stroke>& stroke) override;
  void Arrow(const Vec2& from, const Vec2& to, const Stroke& stroke, double head_px) override;
  void Text(const Vec2& at, const std::string& text, const TextStyle& style) override;

  void PushClipCircle(const Vec2& center, double radius_m) override;
  void PushClipPolygon(const std::vector<Vec2>& polygon) override;
  void PopClip() override;
  int clip_depth() const override { return clip_depth_; }
  /// Pops every clip still active (after a layer that forgot to).
  void PopAllClips();

  void ScreenRect(const Vec2& top_left, double width_px, double height_px,
                  const std::optional<Color>& fill, const std::optional<Stroke>& stroke) override;
  void ScreenPolyline(const std::vector<Vec2>& points, const Stroke& stroke) override;
  void ScreenCircle(const Vec2& center, double radius_px, const std::optional<Color>& fill,
                    const std::optional<Stroke>& stroke) override;
  void ScreenText(const Vec2& at, const std::string& text, const TextStyle& style) override;
  double TextWidthPx(const std::string& text, const TextStyle& style) override;

 private:
  void SetColor(const Color& color);
  /// Applies a stroke's width, dash and caps; `scale` converts its unit to pixels.
  void ApplyStroke(const Stroke& stroke);
  /// Adds a closed sub-path of world points; false when it has fewer than 3 finite points.
  bool AddWorldPolygonPath(const std::vector<Vec2>& polygon, bool reverse);
  void SetFont(const TextStyle& style);

  cairo_t* cr_;
  ViewTransform view_;
  int clip_depth_ = 0;
};

}  // namespace occplan::render_internal

// Painter: the drawing surface that render layers draw on, in world coordinates.
//
// Layers never see the graphics library: they call this interface with positions in metres in
// the scene frame (x right, y up in the picture) and sizes in pixels or metres as each call
// says. The Cairo implementation lives in src/render/; tests and other back ends can implement
// the same interface.
#pragma once

#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "occplan/scene/geometry.h"

namespace occplan {

/// A colour with alpha. Components in [0, 1]; not premultiplied.
struct Color {
  double r = 0.0;  ///< Red in [0, 1].
  double g = 0.0;  ///< Green in [0, 1].
  double b = 0.0;  ///< Blue in [0, 1].
  double a = 1.0;  ///< Opacity in [0, 1]; 1 is opaque.

  /// From 8-bit components (0..255) and an opacity in [0, 1].
  static constexpr Color Rgb(int red, int green, int blue, double alpha = 1.0) {
    return {red / 255.0, green / 255.0, blue / 255.0, alpha};
  }
  /// The same colour with another opacity.
  constexpr Color WithAlpha(double alpha) const { return {r, g, b, alpha}; }
  bool operator==(const Color& o) const { return r == o.r && g == o.g && b == o.b && a == o.a; }
};

/// Linear interpolation between two colours (t = 0 gives `from`, 1 gives `to`; t is clamped).
/// Colour maps such as "white to red by probability" are built from it.
Color Lerp(const Color& from, const Color& to, double t);

/// Units of a length given to the painter.
enum class LengthUnit : int {
  kPixels = 0,  ///< Screen pixels: the same on screen whatever the zoom.
  kMetres = 1,  ///< World metres: scales with the zoom (lane surfaces, crosswalk bars).
};

/// How a line is drawn.
struct Stroke {
  Stroke() = default;
  /// A line of `width` in `unit`, solid unless `dash` is given (on/off lengths in `unit`).
  Stroke(Color color_in, double width_in, LengthUnit unit_in = LengthUnit::kPixels,
         std::vector<double> dash_in = {}, bool round_caps_in = false)
      : color(color_in),
        width(width_in),
        unit(unit_in),
        dash(std::move(dash_in)),
        round_caps(round_caps_in) {}

  Color color;                            ///< Line colour.
  double width = 1.0;                     ///< Line width, in `unit`.
  LengthUnit unit = LengthUnit::kPixels;  ///< Unit of `width` and of `dash`.
  std::vector<double> dash;               ///< On/off lengths in `unit`; empty for a solid line.
  bool round_caps = false;  ///< Round line ends and joins (else butt ends, miter joins).
};

/// Horizontal placement of text relative to its anchor point.
enum class TextAlign : int { kLeft = 0, kCenter = 1, kRight = 2 };

/// How text is drawn. The anchor point is at the left/centre/right of the text's baseline
/// (per `align`), moved up by half the font size when `middle` is set.
struct TextStyle {
  double size_px = 13.0;               ///< Font size [px].
  Color color;                         ///< Glyph colour.
  bool bold = false;                   ///< Bold face.
  TextAlign align = TextAlign::kLeft;  ///< Horizontal placement.
  bool middle = true;                  ///< Vertically centre the text on the anchor point.
  std::optional<Color> halo;           ///< Outline behind the glyphs (legibility over clutter).
};

/// Maps the scene frame (metres, y up) to picture pixels (origin top-left, y down).
class ViewTransform {
 public:
  /// A `width_px` × `height_px` picture centred on `center` showing `half_width_m` metres on
  /// each side horizontally (the vertical extent follows the aspect ratio). Throws
  /// std::invalid_argument for non-positive sizes or a non-finite centre.
  ViewTransform(int width_px, int height_px, Vec2 center, double half_width_m);

  /// Pixel coordinates of a world point (fractional; pixel (i, j) covers [i, i+1) × [j, j+1)).
  Vec2 WorldToPixel(const Vec2& world) const;
  /// World point of a pixel position (inverse of WorldToPixel).
  Vec2 PixelToWorld(const Vec2& pixel) const;
  /// Scale [px/m].
  double pixels_per_metre() const { return pixels_per_metre_; }
  int width_px() const { return width_px_; }
  int height_px() const { return height_px_; }
  Vec2 center() const { return center_; }

 private:
  int width_px_;
  int height_px_;
  Vec2 center_;
  double pixels_per_metre_;
};

/// The drawing interface layers use. World-space calls take metres in the scene frame;
/// screen-space calls (prefixed Screen) take pixels from the top-left corner, for legends,
/// titles and scale bars. Calls never throw for degenerate input (too few points, zero sizes):
/// they draw nothing.
class Painter {
 public:
  virtual ~Painter() = default;

  /// The world-to-pixel mapping this painter draws with.
  virtual const ViewTransform& view() const = 0;
  /// Shorthand for view().WorldToPixel(world).
  Vec2 WorldToPixel(const Vec2& world) const { return view().WorldToPixel(world); }

  // --- World space -------------------------------------------------------------------------
  /// Fills a closed polygon (even-odd rule for a self-intersecting outline).
  virtual void FillPolygon(const std::vector<Vec2>& polygon, const Color& fill) = 0;
  /// Fills the union of several polygons in one pass, so overlaps are not painted twice
  /// (a translucent colour keeps one shade where shadows overlap). Orientation does not matter.
  virtual void FillUnion(const std::vector<std::vector<Vec2>>& polygons, const Color& fill) = 0;
  /// Strokes a closed polygon's outline.
  virtual void StrokePolygon(const std::vector<Vec2>& polygon, const Stroke& stroke) = 0;
  /// Strokes an open polyline.
  virtual void Polyline(const std::vector<Vec2>& points, const Stroke& stroke) = 0;
  /// A circle of radius `radius` (in `unit`) at a world point, filled and/or stroked.
  virtual void Circle(const Vec2& center, double radius, LengthUnit unit,
                      const std::optional<Color>& fill, const std::optional<Stroke>& stroke) = 0;
  /// An arrow from `from` to `to` with a filled head `head_px` long.
  virtual void Arrow(const Vec2& from, const Vec2& to, const Stroke& stroke, double head_px) = 0;
  /// Text anchored at a world point (the text itself is not rotated or scaled).
  virtual void Text(const Vec2& at, const std::string& text, const TextStyle& style) = 0;

  /// An oriented box, filled and/or stroked (a polygon of its four corners).
  void Box(const OrientedBox& box, const std::optional<Color>& fill,
           const std::optional<Stroke>& stroke);

  // --- Clipping ----------------------------------------------------------------------------
  /// Restricts drawing to the inside of a world circle until the matching PopClip.
  virtual void PushClipCircle(const Vec2& center, double radius_m) = 0;
  /// Restricts drawing to the inside of a world polygon until the matching PopClip.
  virtual void PushClipPolygon(const std::vector<Vec2>& polygon) = 0;
  /// Undoes the last PushClip*; does nothing when none is active.
  virtual void PopClip() = 0;
  /// How many PushClip* calls are active (not yet popped).
  virtual int clip_depth() const = 0;

  // --- Screen space ------------------------------------------------------------------------
  /// An axis-aligned rectangle with its top-left corner at `top_left` [px].
  virtual void ScreenRect(const Vec2& top_left, double width_px, double height_px,
                          const std::optional<Color>& fill,
                          const std::optional<Stroke>& stroke) = 0;
  /// A polyline in pixels (stroke widths and dashes are taken as pixels).
  virtual void ScreenPolyline(const std::vector<Vec2>& points, const Stroke& stroke) = 0;
  /// A circle in pixels.
  virtual void ScreenCircle(const Vec2& center, double radius_px, const std::optional<Color>& fill,
                            const std::optional<Stroke>& stroke) = 0;
  /// Text at a pixel position.
  virtual void ScreenText(const Vec2& at, const std::string& text, const TextStyle& style) = 0;
  /// Width [px] that `text` takes in `style` (for laying out boxes around text).
  virtual double TextWidthPx(const std::string& text, const TextStyle& style) = 0;
};

}  // namespace occplan

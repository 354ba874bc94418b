// Picture: a stack of layers rendered to PNG or SVG, with a legend, a scale bar and a title.
//
//   occplan::RenderOptions options;
//   options.title = "gen-straight-42, step 10";
//   occplan::MakeScenePicture(scene, &observation, options).Save("scene.png");
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "occplan/perception/observation.h"
#include "occplan/render/layer.h"
#include "occplan/render/painter.h"
#include "occplan/render/style.h"
#include "occplan/scene/scene.h"

namespace occplan {

/// How a picture is framed and decorated.
struct RenderOptions {
  /// Picture width [px], in [1, 16384].
  int width_px = 1200;
  /// Picture height [px], in [1, 16384].
  int height_px = 1200;
  /// World point at the picture centre [m], scene frame. Unset: MakeScenePicture uses the
  /// ego's position at the drawn step; a bare Picture uses the origin.
  std::optional<Vec2> view_center;
  /// Half the visible width [m] (> 0); the visible height follows the aspect ratio.
  double view_radius_m = 60.0;
  /// Draw a legend box (top-right corner) with the entries of every layer.
  bool legend = true;
  /// Draw a metre scale bar (bottom-left corner) of a round length (5, 10, 20, 50 m, ...).
  bool scale_bar = true;
  /// Title drawn at the top-left; empty for none.
  std::string title;
  /// Colour of the canvas where no layer draws.
  Color background = palette::kBackground;
};

/// Checks the options; throws std::invalid_argument naming the field and its value.
void ValidateRenderOptions(const RenderOptions& options);

/// An 8-bit RGBA raster (not premultiplied), row-major from the top-left pixel.
struct RasterImage {
  int width = 0;                   ///< [px]
  int height = 0;                  ///< [px]
  std::vector<std::uint8_t> rgba;  ///< 4 bytes per pixel: red, green, blue, alpha.

  /// Colour of pixel (x, y) with components in [0, 1]; throws std::out_of_range outside.
  Color At(int x, int y) const;
};

/// Decodes PNG bytes; throws std::runtime_error when they are not a readable PNG.
RasterImage DecodePng(const std::string& png_bytes);

/// A picture of layers. Layers draw in the order added, then the legend, scale bar and title.
class Picture {
 public:
  /// Throws std::invalid_argument for invalid options (see ValidateRenderOptions).
  explicit Picture(RenderOptions options);

  /// Appends a layer (drawn above the ones added before). Null layers are rejected with
  /// std::invalid_argument.
  void Add(std::unique_ptr<Layer> layer);

  /// The picture as PNG bytes.
  std::string EncodePng() const;
  /// The picture as an SVG document.
  std::string EncodeSvg() const;
  /// The picture drawn into a raster, without encoding (for tests and further processing).
  RasterImage Rasterize() const;
  /// Writes the picture to `path` atomically, as PNG or SVG by the extension (".png" / ".svg",
  /// any case). Throws std::invalid_argument for any other extension and std::runtime_error
  /// when the file cannot be written (no partial file is left behind).
  void Save(const std::string& path) const;

  const RenderOptions& options() const { return options_; }
  /// The world-to-pixel mapping of the picture.
  const ViewTransform& view() const { return view_; }
  /// Shorthand for view().WorldToPixel(world).
  Vec2 WorldToPixel(const Vec2& world) const { return view_.WorldToPixel(world); }
  const std::vector<std::unique_ptr<Layer>>& layers() const { return layers_; }
  /// The legend rows of all layers in order, rows with an already seen label dropped.
  std::vector<LegendEntry> LegendEntries() const;

  /// Draws everything on `painter` (what the Encode functions do on their Cairo surface).
  void DrawOn(Painter& painter) const;

 private:
  RenderOptions options_;
  ViewTransform view_;
  std::vector<std::unique_ptr<Layer>> layers_;
};

/// The round scale-bar length [m] (1, 2, 5 × a power of ten) nearest below `target_m`.
double RoundScaleLength(double target_m);

/// A scene picture with the standard layers in order: map, occlusion (when `observation` is
/// set), goal, agents, anchors (when `observation` is set). Agents are drawn at the
/// observation's current step, or the scene's current step without one. The view centres on
/// the ego at that step unless `options.view_center` is set.
Picture MakeScenePicture(const Scene& scene, const Observation* observation,
                         const RenderOptions& options);

}  // namespace occplan

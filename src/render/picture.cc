#include "occplan/render/picture.h"

#include <cairo-svg.h>
#include <cairo.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstring>
#include <set>
#include <sstream>
#include <stdexcept>

#include "cairo_painter.h"
#include "occplan/render/layers.h"
#include "occplan/scene/atomic_file.h"

namespace occplan {
namespace {

using render_internal::CairoPainter;

constexpr int kMaxPictureSidePx = 16384;

Vec2 ViewCenterOf(const RenderOptions& options) {
  return options.view_center.value_or(Vec2{0.0, 0.0});
}

// Owns a Cairo surface and context; checks their status.
class CairoCanvas {
 public:
  explicit CairoCanvas(cairo_surface_t* surface) : surface_(surface) {
    if (cairo_surface_status(surface_) != CAIRO_STATUS_SUCCESS) {
      const std::string reason = cairo_status_to_string(cairo_surface_status(surface_));
      cairo_surface_destroy(surface_);
      throw std::runtime_error("cannot create a drawing surface: " + reason);
    }
    cr_ = cairo_create(surface_);
  }
  ~CairoCanvas() {
    if (cr_) cairo_destroy(cr_);
    cairo_surface_destroy(surface_);
  }
  CairoCanvas(const CairoCanvas&) = delete;
  CairoCanvas& operator=(const CairoCanvas&) = delete;

  cairo_t* cr() const { return cr_; }
  cairo_surface_t* surface() const { return surface_; }

  /// Throws when drawing has put the context into an error state.
  void Check(const char* what) const {
    const cairo_status_t status = cairo_status(cr_);
    if (status != CAIRO_STATUS_SUCCESS)
      throw std::runtime_error(std::string(what) + ": " + cairo_status_to_string(status));
  }
  /// Destroys the context and finishes the surface (flushes a stream surface).
  void Finish(const char* what) {
    Check(what);
    cairo_destroy(cr_);
    cr_ = nullptr;
    cairo_surface_finish(surface_);
    const cairo_status_t status = cairo_surface_status(surface_);
    if (status != CAIRO_STATUS_SUCCESS)
      throw std::runtime_error(std::string(what) + ": " + cairo_status_to_string(status));
  }

 private:
  cairo_surface_t* surface_;
  cairo_t* cr_ = nullptr;
};

cairo_status_t AppendToString(void* closure, const unsigned char* data, unsigned int length) {
  static_cast<std::string*>(closure)->append(reinterpret_cast<const char*>(data), length);
  return CAIRO_STATUS_SUCCESS;
}

struct ReadCursor {
  const std::string* bytes;
  std::size_t offset;
};

cairo_status_t ReadFromString(void* closure, unsigned char* data, unsigned int length) {
  auto* cursor = static_cast<ReadCursor*>(closure);
  if (cursor->bytes->size() - cursor->offset < length) return CAIRO_STATUS_READ_ERROR;
  std::memcpy(data, cursor->bytes->data() + cursor->offset, length);
  cursor->offset += length;
  return CAIRO_STATUS_SUCCESS;
}

// Un-premultiplies an ARGB32 image surface into RGBA bytes.
RasterImage ToRaster(cairo_surface_t* surface) {
  cairo_surface_flush(surface);
  RasterImage image;
  image.width = cairo_image_surface_get_width(surface);
  image.height = cairo_image_surface_get_height(surface);
  const int stride = cairo_image_surface_get_stride(surface);
  const cairo_format_t format = cairo_image_surface_get_format(surface);
  const unsigned char* data = cairo_image_surface_get_data(surface);
  if (data == nullptr || (format != CAIRO_FORMAT_ARGB32 && format != CAIRO_FORMAT_RGB24))
    throw std::runtime_error("unsupported image surface format");
  image.rgba.resize(static_cast<std::size_t>(image.width) * image.height * 4);
  for (int y = 0; y < image.height; ++y) {
    const auto* row =
        reinterpret_cast<const std::uint32_t*>(data + static_cast<std::size_t>(y) * stride);
    for (int x = 0; x < image.width; ++x) {
      const std::uint32_t pixel = row[x];
      const unsigned alpha = format == CAIRO_FORMAT_RGB24 ? 255u : (pixel >> 24) & 0xffu;
      unsigned rgb[3] = {(pixel >> 16) & 0xffu, (pixel >> 8) & 0xffu, pixel & 0xffu};
      std::uint8_t* out = &image.rgba[(static_cast<std::size_t>(y) * image.width + x) * 4];
      for (int c = 0; c < 3; ++c) {
        const unsigned value = alpha == 0 ? 0u : (rgb[c] * 255u + alpha / 2u) / alpha;
        out[c] = static_cast<std::uint8_t>(std::min(255u, value));
      }
      out[3] = static_cast<std::uint8_t>(alpha);
    }
  }
  return image;
}

std::string LowerExtension(const std::string& path) {
  const std::size_t slash = path.find_last_of('/');
  const std::size_t dot = path.find_last_of('.');
  if (dot == std::string::npos || (slash != std::string::npos && dot < slash)) return "";
  std::string ext = path.substr(dot);
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ext;
}

// --- Decorations -----------------------------------------------------------------------------

const TextStyle kLegendText{11.5, Color::Rgb(35, 38, 46), false, TextAlign::kLeft, true, {}};

void DrawLegendSymbol(Painter& painter, const LegendEntry& entry, const Vec2& left_middle) {
  const double w = 22.0, h = 11.0;
  const Vec2 top_left{left_middle.x, left_middle.y - h / 2.0};
  const Vec2 centre{left_middle.x + w / 2.0, left_middle.y};
  std::optional<Stroke> stroke = entry.stroke;
  if (stroke && stroke->unit == LengthUnit::kMetres) {
    // A line drawn metres wide in the scene is shown at a legible fixed width.
    stroke->width = std::clamp(stroke->width * painter.view().pixels_per_metre(), 1.0, 8.0);
    for (double& d : stroke->dash) d *= painter.view().pixels_per_metre();
    stroke->unit = LengthUnit::kPixels;
  }
  switch (entry.symbol) {
    case LegendSymbol::kSwatch:
      painter.ScreenRect(top_left, w, h, Color::Rgb(255, 255, 255), std::nullopt);
      painter.ScreenRect(top_left, w, h, entry.fill, stroke);
      break;
    case LegendSymbol::kLine: {
      Stroke line = stroke.value_or(Stroke{entry.fill, 2.0});
      line.width = std::min(line.width, 8.0);
      painter.ScreenPolyline({{top_left.x, centre.y}, {top_left.x + w, centre.y}}, line);
      break;
    }
    case LegendSymbol::kDot:
      painter.ScreenCircle(centre, 3.0, entry.fill, stroke);
      break;
    case LegendSymbol::kRing:
      painter.ScreenCircle(centre, 5.5, std::nullopt, stroke.value_or(Stroke{entry.fill, 1.5}));
      break;
    case LegendSymbol::kBox:
      painter.ScreenRect({top_left.x + 2.0, top_left.y + 1.0}, w - 4.0, h - 2.0,
                         Color::Rgb(255, 255, 255), std::nullopt);
      painter.ScreenRect({top_left.x + 2.0, top_left.y + 1.0}, w - 4.0, h - 2.0, entry.fill,
                         stroke);
      break;
    case LegendSymbol::kGradient: {
      const int bands = 12;
      for (int k = 0; k < bands; ++k) {
        const Color c = Lerp(entry.fill, entry.fill_end, (k + 0.5) / bands);
        painter.ScreenRect({top_left.x + w * k / bands, top_left.y}, w / bands + 0.5, h, c,
                           std::nullopt);
      }
      if (stroke) painter.ScreenRect(top_left, w, h, std::nullopt, stroke);
      break;
    }
    case LegendSymbol::kCross: {
      const Stroke line = stroke.value_or(Stroke{entry.fill, 2.0});
      const double r = 4.0;
      painter.ScreenPolyline({{centre.x - r, centre.y - r}, {centre.x + r, centre.y + r}}, line);
      painter.ScreenPolyline({{centre.x - r, centre.y + r}, {centre.x + r, centre.y - r}}, line);
      break;
    }
    case LegendSymbol::kArrow: {
      const ViewTransform& view = painter.view();
      painter.Arrow(view.PixelToWorld({top_left.x, centre.y}),
                    view.PixelToWorld({top_left.x + w, centre.y}),
                    stroke.value_or(Stroke{entry.fill, 2.0}), 8.0);
      break;
    }
  }
}

void DrawLegend(Painter& painter, const std::vector<LegendEntry>& entries) {
  if (entries.empty()) return;
  const double pad = 8.0, row = 17.0, symbol_w = 22.0, gap = 7.0;
  double text_w = 0.0;
  for (const auto& e : entries)
    text_w = std::max(text_w, painter.TextWidthPx(e.label, kLegendText));
  const double box_w = pad + symbol_w + gap + text_w + pad;
  const double box_h = pad * 2.0 + row * (entries.size() - 1) + 12.0;
  const double margin = 12.0;
  const Vec2 top_left{painter.view().width_px() - margin - box_w, margin};
  painter.ScreenRect(top_left, box_w, box_h, Color::Rgb(255, 255, 255, 0.92),
                     Stroke{Color::Rgb(150, 154, 164), 1.0});
  for (std::size_t k = 0; k < entries.size(); ++k) {
    const double y = top_left.y + pad + 6.0 + row * k;
    DrawLegendSymbol(painter, entries[k], {top_left.x + pad, y});
    painter.ScreenText({top_left.x + pad + symbol_w + gap, y}, entries[k].label, kLegendText);
  }
}

void DrawScaleBar(Painter& painter) {
  const ViewTransform& view = painter.view();
  const double ppm = view.pixels_per_metre();
  const double length_m = RoundScaleLength(view.width_px() / 6.0 / ppm);
  const double bar_px = length_m * ppm;
  if (!std::isfinite(bar_px) || bar_px < 2.0) return;
  const double margin = 16.0, bar_h = 7.0;
  std::ostringstream label;
  label << length_m << " m";
  const TextStyle text{13.0, Color::Rgb(35, 38, 46), true, TextAlign::kCenter, true, {}};
  const double label_w = painter.TextWidthPx(label.str(), text);
  const double box_w = std::max(bar_px, label_w) + 20.0, box_h = 40.0;
  const Vec2 box{margin, view.height_px() - margin - box_h};
  painter.ScreenRect(box, box_w, box_h, Color::Rgb(255, 255, 255, 0.88),
                     Stroke{Color::Rgb(150, 154, 164), 1.0});
  const double x0 = box.x + (box_w - bar_px) / 2.0, y0 = box.y + box_h - 12.0 - bar_h;
  const Color dark = Color::Rgb(35, 38, 46);
  painter.ScreenRect({x0, y0}, bar_px / 2.0, bar_h, dark, std::nullopt);
  painter.ScreenRect({x0 + bar_px / 2.0, y0}, bar_px / 2.0, bar_h, Color::Rgb(255, 255, 255),
                     std::nullopt);
  painter.ScreenRect({x0, y0}, bar_px, bar_h, std::nullopt, Stroke{dark, 1.0});
  painter.ScreenText({x0 + bar_px / 2.0, box.y + 11.0}, label.str(), text);
}

void DrawTitle(Painter& painter, const std::string& title) {
  if (title.empty()) return;
  const TextStyle style{18.0, Color::Rgb(25, 28, 36),        true, TextAlign::kLeft,
                        true, Color::Rgb(255, 255, 255, 0.9)};
  painter.ScreenText({16.0, 22.0}, title, style);
}

}  // namespace

void ValidateRenderOptions(const RenderOptions& options) {
  auto fail = [](const std::string& field, const std::string& value, const std::string& rule) {
    throw std::invalid_argument("RenderOptions." + field + " = " + value + ": " + rule);
  };
  if (options.width_px < 1 || options.width_px > kMaxPictureSidePx)
    fail("width_px", std::to_string(options.width_px), "must be in [1, 16384]");
  if (options.height_px < 1 || options.height_px > kMaxPictureSidePx)
    fail("height_px", std::to_string(options.height_px), "must be in [1, 16384]");
  if (!std::isfinite(options.view_radius_m) || options.view_radius_m <= 0.0) {
    std::ostringstream v;
    v << options.view_radius_m;
    fail("view_radius_m", v.str(), "must be a positive number of metres");
  }
  if (options.view_center &&
      (!std::isfinite(options.view_center->x) || !std::isfinite(options.view_center->y))) {
    std::ostringstream v;
    v << "(" << options.view_center->x << ", " << options.view_center->y << ")";
    fail("view_center", v.str(), "must be finite");
  }
  const Color& c = options.background;
  for (double component : {c.r, c.g, c.b, c.a}) {
    if (!(component >= 0.0 && component <= 1.0)) {
      std::ostringstream v;
      v << "(" << c.r << ", " << c.g << ", " << c.b << ", " << c.a << ")";
      fail("background", v.str(), "components must be in [0, 1]");
    }
  }
}

Color RasterImage::At(int x, int y) const {
  if (x < 0 || y < 0 || x >= width || y >= height) {
    std::ostringstream msg;
    msg << "RasterImage::At(" << x << ", " << y << ") is outside the " << width << " x " << height
        << " image";
    throw std::out_of_range(msg.str());
  }
  const std::uint8_t* p = &rgba[(static_cast<std::size_t>(y) * width + x) * 4];
  return {p[0] / 255.0, p[1] / 255.0, p[2] / 255.0, p[3] / 255.0};
}

RasterImage DecodePng(const std::string& png_bytes) {
  ReadCursor cursor{&png_bytes, 0};
  cairo_surface_t* surface = cairo_image_surface_create_from_png_stream(ReadFromString, &cursor);
  const cairo_status_t status = cairo_surface_status(surface);
  if (status != CAIRO_STATUS_SUCCESS) {
    cairo_surface_destroy(surface);
    throw std::runtime_error(std::string("DecodePng: not a readable PNG (") +
                             cairo_status_to_string(status) + ")");
  }
  try {
    RasterImage image = ToRaster(surface);
    cairo_surface_destroy(surface);
    return image;
  } catch (...) {
    cairo_surface_destroy(surface);
    throw;
  }
}

double RoundScaleLength(double target_m) {
  if (!std::isfinite(target_m) || target_m <= 0.0) return 1.0;
  const double power = std::pow(10.0, std::floor(std::log10(target_m)));
  double best = power;
  for (double mantissa : {1.0, 2.0, 5.0})
    if (mantissa * power <= target_m * (1.0 + 1e-9)) best = mantissa * power;
  return best;
}

Picture::Picture(RenderOptions options)
    : options_((ValidateRenderOptions(options), std::move(options))),
      view_(options_.width_px, options_.height_px, ViewCenterOf(options_), options_.view_radius_m) {
}

void Picture::Add(std::unique_ptr<Layer> layer) {
  if (!layer) throw std::invalid_argument("Picture::Add: the layer is null");
  layers_.push_back(std::move(layer));
}

std::vector<LegendEntry> Picture::LegendEntries() const {
  std::vector<LegendEntry> entries;
  std::set<std::string> seen;
  for (const auto& layer : layers_)
    for (LegendEntry& entry : layer->Legend())
      if (seen.insert(entry.label).second) entries.push_back(std::move(entry));
  return entries;
}

void Picture::DrawOn(Painter& painter) const {
  painter.ScreenRect({0.0, 0.0}, options_.width_px, options_.height_px, options_.background,
                     std::nullopt);
  for (const auto& layer : layers_) {
    const int depth = painter.clip_depth();
    layer->Draw(painter);
    while (painter.clip_depth() > depth) painter.PopClip();  // A layer's clips end with it.
  }
  if (options_.scale_bar) DrawScaleBar(painter);
  if (options_.legend) DrawLegend(painter, LegendEntries());
  DrawTitle(painter, options_.title);
}

RasterImage Picture::Rasterize() const {
  CairoCanvas canvas(
      cairo_image_surface_create(CAIRO_FORMAT_ARGB32, options_.width_px, options_.height_px));
  {
    CairoPainter painter(canvas.cr(), view_);
    DrawOn(painter);
  }
  canvas.Check("drawing the picture");
  return ToRaster(canvas.surface());
}

std::string Picture::EncodePng() const {
  CairoCanvas canvas(
      cairo_image_surface_create(CAIRO_FORMAT_ARGB32, options_.width_px, options_.height_px));
  {
    CairoPainter painter(canvas.cr(), view_);
    DrawOn(painter);
  }
  canvas.Check("drawing the picture");
  cairo_surface_flush(canvas.surface());
  std::string png;
  const cairo_status_t status =
      cairo_surface_write_to_png_stream(canvas.surface(), AppendToString, &png);
  if (status != CAIRO_STATUS_SUCCESS)
    throw std::runtime_error(std::string("encoding PNG: ") + cairo_status_to_string(status));
  return png;
}

std::string Picture::EncodeSvg() const {
  std::string svg;
  CairoCanvas canvas(cairo_svg_surface_create_for_stream(AppendToString, &svg, options_.width_px,
                                                         options_.height_px));
  {
    CairoPainter painter(canvas.cr(), view_);
    DrawOn(painter);
  }
  canvas.Finish("encoding SVG");
  return svg;
}

void Picture::Save(const std::string& path) const {
  const std::string ext = LowerExtension(path);
  std::string bytes;
  if (ext == ".png") {
    bytes = EncodePng();
  } else if (ext == ".svg") {
    bytes = EncodeSvg();
  } else {
    throw std::invalid_argument("Picture::Save: cannot tell the format of '" + path +
                                "': the extension must be .png or .svg (any case)");
  }
  WriteFileAtomically(path, bytes);
}

Picture MakeScenePicture(const Scene& scene, const Observation* observation,
                         const RenderOptions& options) {
  const int step = observation ? observation->current_step : scene.current_index();
  if (step < 0 || step >= scene.num_steps()) {
    throw std::out_of_range("MakeScenePicture: step " + std::to_string(step) +
                            " is outside the scene's " + std::to_string(scene.num_steps()) +
                            " steps");
  }
  RenderOptions framed = options;
  if (!framed.view_center) {
    const AgentState& now = scene.ego().states[step];
    const AgentState& fallback = scene.ego().states[scene.current_index()];
    framed.view_center = now.valid ? now.position() : fallback.position();
  }
  Picture picture(std::move(framed));
  picture.Add(std::make_unique<MapLayer>(scene));
  if (observation) picture.Add(std::make_unique<OcclusionLayer>(*observation));
  picture.Add(std::make_unique<GoalLayer>(scene));
  picture.Add(std::make_unique<AgentLayer>(scene, step, observation));
  if (observation) picture.Add(std::make_unique<AnchorLayer>(*observation));
  return picture;
}

}  // namespace occplan

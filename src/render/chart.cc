#include "occplan/render/chart.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <stdexcept>
#include <string>

#include "occplan/render/layer.h"

namespace occplan {
namespace {

constexpr Color kInk = Color::Rgb(30, 32, 38);
constexpr Color kGrid = Color::Rgb(215, 217, 222);
constexpr Color kPlotBackground = Color::Rgb(255, 255, 255);
constexpr double kLeftMarginPx = 72.0;
constexpr double kTopMarginPx = 64.0;
constexpr double kBottomMarginPx = 62.0;
constexpr double kLegendGapPx = 18.0;
constexpr double kLegendSymbolPx = 22.0;

std::string FormatTick(double value, double step) {
  const int decimals = std::max(0, static_cast<int>(-std::floor(std::log10(step) + 1e-9)));
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "%.*f", decimals, value == 0.0 ? 0.0 : value);
  return buffer;
}

/// [lo, hi] of the finite values in every series' `y` (or `x`); NaNs when there is none.
std::pair<double, double> FiniteRange(const Chart& chart, bool of_x) {
  double lo = std::numeric_limits<double>::infinity();
  double hi = -std::numeric_limits<double>::infinity();
  for (const ChartSeries& s : chart.series)
    for (double v : of_x ? s.x : s.y)
      if (std::isfinite(v)) {
        lo = std::min(lo, v);
        hi = std::max(hi, v);
      }
  if (lo > hi) return {std::nan(""), std::nan("")};
  return {lo, hi};
}

class ChartLayer : public Layer {
 public:
  explicit ChartLayer(Chart chart) : chart_(std::move(chart)) {}
  std::string name() const override { return "chart"; }

  void Draw(Painter& painter) const override {
    const TextStyle label_style{13.0, kInk, false, TextAlign::kLeft, true, std::nullopt};
    const TextStyle tick_style{12.0, kInk, false, TextAlign::kRight, true, std::nullopt};
    const TextStyle title_style{17.0, kInk, true, TextAlign::kLeft, true, std::nullopt};

    // Legend width decides where the plot ends.
    double legend_width = 0.0;
    for (const ChartSeries& s : chart_.series)
      legend_width = std::max(legend_width, painter.TextWidthPx(s.label, label_style));
    legend_width += kLegendSymbolPx + 10.0;
    const double left = kLeftMarginPx;
    const double top = kTopMarginPx;
    const double right = chart_.width_px - legend_width - 2.0 * kLegendGapPx;
    const double bottom = chart_.height_px - kBottomMarginPx;
    if (right - left < 40.0 || bottom - top < 40.0) return;  // Validated sizes make this rare.

    // y axis.
    auto [y_lo, y_hi] = FiniteRange(chart_, /*of_x=*/false);
    if (!std::isfinite(y_lo)) y_lo = y_hi = 0.0;
    if (chart_.kind == ChartKind::kBars) {
      y_lo = std::min(y_lo, 0.0);
      y_hi = std::max(y_hi, 0.0);
    }
    if (chart_.y_min) y_lo = *chart_.y_min;
    if (chart_.y_max) y_hi = *chart_.y_max;
    std::vector<double> y_ticks = NiceTicks(y_lo, y_hi);
    const double y_step = y_ticks[1] - y_ticks[0];
    const double y_axis_lo = chart_.y_min ? *chart_.y_min : y_ticks.front();
    const double y_axis_hi = chart_.y_max ? *chart_.y_max : y_ticks.back();
    auto to_py = [&](double y) {
      return bottom - (y - y_axis_lo) / (y_axis_hi - y_axis_lo) * (bottom - top);
    };

    // x axis.
    std::vector<double> x_ticks;
    double x_axis_lo = 0.0, x_axis_hi = 1.0;
    if (chart_.kind == ChartKind::kLine) {
      auto [x_lo, x_hi] = FiniteRange(chart_, /*of_x=*/true);
      if (!std::isfinite(x_lo)) x_lo = x_hi = 0.0;
      x_ticks = NiceTicks(x_lo, x_hi);
      x_axis_lo = x_ticks.front();
      x_axis_hi = x_ticks.back();
    }
    auto to_px = [&](double x) {
      return left + (x - x_axis_lo) / (x_axis_hi - x_axis_lo) * (right - left);
    };

    painter.ScreenRect({left, top}, right - left, bottom - top, kPlotBackground, std::nullopt);
    for (double y : y_ticks) {
      if (y < y_axis_lo - 1e-12 || y > y_axis_hi + 1e-12) continue;
      painter.ScreenPolyline({{left, to_py(y)}, {right, to_py(y)}}, Stroke(kGrid, 1.0));
      painter.ScreenText({left - 8.0, to_py(y)}, FormatTick(y, y_step), tick_style);
    }
    TextStyle x_tick_style = tick_style;
    x_tick_style.align = TextAlign::kCenter;
    if (chart_.kind == ChartKind::kLine) {
      const double x_step = x_ticks[1] - x_ticks[0];
      for (double x : x_ticks) {
        painter.ScreenPolyline({{to_px(x), bottom}, {to_px(x), bottom + 5.0}}, Stroke(kInk, 1.0));
        painter.ScreenText({to_px(x), bottom + 17.0}, FormatTick(x, x_step), x_tick_style);
      }
      DrawLines(painter, to_px, to_py);
    } else {
      DrawBars(painter, left, right, bottom, to_py, x_tick_style);
    }
    painter.ScreenRect({left, top}, right - left, bottom - top, std::nullopt, Stroke(kInk, 1.0));
    if (y_axis_lo < 0.0 && y_axis_hi > 0.0)
      painter.ScreenPolyline({{left, to_py(0.0)}, {right, to_py(0.0)}}, Stroke(kInk, 1.0));

    TextStyle x_label_style = label_style;
    x_label_style.align = TextAlign::kCenter;
    painter.ScreenText({0.5 * (left + right), bottom + 42.0}, chart_.x_label, x_label_style);
    painter.ScreenText({left - 50.0, top - 14.0}, chart_.y_label, label_style);
    painter.ScreenText({16.0, 22.0}, chart_.title, title_style);

    // Legend, right of the plot.
    double y = top + 10.0;
    for (std::size_t i = 0; i < chart_.series.size(); ++i) {
      const Color color = SeriesColor(i);
      const double x = right + kLegendGapPx;
      if (chart_.kind == ChartKind::kLine) {
        painter.ScreenPolyline({{x, y}, {x + kLegendSymbolPx, y}}, Stroke(color, 2.5));
        painter.ScreenCircle({x + 0.5 * kLegendSymbolPx, y}, 3.5, color, std::nullopt);
      } else {
        painter.ScreenRect({x + 4.0, y - 7.0}, 14.0, 14.0, color, Stroke(kInk, 0.8));
      }
      painter.ScreenText({x + kLegendSymbolPx + 8.0, y}, chart_.series[i].label, label_style);
      y += 22.0;
    }
  }

 private:
  Color SeriesColor(std::size_t i) const {
    return chart_.series[i].color.value_or(ChartColor(static_cast<int>(i)));
  }

  template <typename ToPx, typename ToPy>
  void DrawLines(Painter& painter, const ToPx& to_px, const ToPy& to_py) const {
    for (std::size_t i = 0; i < chart_.series.size(); ++i) {
      const ChartSeries& s = chart_.series[i];
      const Color color = SeriesColor(i);
      std::vector<Vec2> run;
      auto flush = [&] {
        if (run.size() >= 2) painter.ScreenPolyline(run, Stroke(color, 2.5));
        run.clear();
      };
      for (std::size_t k = 0; k < s.x.size(); ++k) {
        if (!std::isfinite(s.y[k])) {
          flush();
          continue;
        }
        run.push_back({to_px(s.x[k]), to_py(s.y[k])});
      }
      flush();
      for (std::size_t k = 0; k < s.x.size(); ++k)
        if (std::isfinite(s.y[k]))
          painter.ScreenCircle({to_px(s.x[k]), to_py(s.y[k])}, 4.0, color,
                               Stroke(Color::Rgb(255, 255, 255), 1.0));
    }
  }

  template <typename ToPy>
  void DrawBars(Painter& painter, double left, double right, double bottom, const ToPy& to_py,
                const TextStyle& category_style) const {
    const std::size_t groups = chart_.categories.size();
    const double slot = (right - left) / static_cast<double>(groups);
    const double bar = 0.8 * slot / static_cast<double>(chart_.series.size());
    const double zero = to_py(0.0);
    for (std::size_t g = 0; g < groups; ++g) {
      const double group_left = left + g * slot + 0.1 * slot;
      for (std::size_t i = 0; i < chart_.series.size(); ++i) {
        const double v = chart_.series[i].y[g];
        if (!std::isfinite(v)) continue;
        const double y0 = std::min(zero, to_py(v));
        const double h = std::fabs(to_py(v) - zero);
        painter.ScreenRect({group_left + i * bar, y0}, bar * 0.92, h, SeriesColor(i),
                           Stroke(kInk, 0.6));
      }
      painter.ScreenText({left + (g + 0.5) * slot, bottom + 17.0}, chart_.categories[g],
                         category_style);
    }
  }

  Chart chart_;
};

void Fail(const std::string& field, const std::string& what) {
  throw std::invalid_argument("Chart." + field + ": " + what);
}

}  // namespace

Color ChartColor(int index) {
  static const Color kColors[] = {
      Color::Rgb(0, 137, 123),   Color::Rgb(230, 110, 20), Color::Rgb(57, 95, 185),
      Color::Rgb(200, 40, 60),   Color::Rgb(120, 160, 40), Color::Rgb(142, 68, 173),
      Color::Rgb(110, 110, 110), Color::Rgb(190, 150, 30),
  };
  const int n = static_cast<int>(sizeof(kColors) / sizeof(kColors[0]));
  return kColors[((index % n) + n) % n];
}

std::vector<double> NiceTicks(double lo, double hi, int target_count) {
  if (!std::isfinite(lo) || !std::isfinite(hi))
    throw std::invalid_argument("NiceTicks: the range must be finite");
  if (lo > hi) std::swap(lo, hi);
  if (hi - lo < 1e-12 * std::max(1.0, std::fabs(lo))) {
    const double pad = std::fabs(lo) > 0.0 ? 0.1 * std::fabs(lo) : 1.0;
    lo -= pad;
    hi += pad;
  }
  const double raw = (hi - lo) / std::max(1, target_count);
  const double magnitude = std::pow(10.0, std::floor(std::log10(raw)));
  double step = magnitude;
  for (double m : {1.0, 2.0, 5.0, 10.0})
    if (m * magnitude >= raw) {
      step = m * magnitude;
      break;
    }
  const double first = std::floor(lo / step + 1e-9) * step;
  const double last = std::ceil(hi / step - 1e-9) * step;
  std::vector<double> ticks;
  for (int k = 0; first + k * step <= last + 0.5 * step; ++k) ticks.push_back(first + k * step);
  if (ticks.size() < 2) ticks.push_back(ticks.back() + step);
  return ticks;
}

void ValidateChart(const Chart& chart) {
  if (chart.width_px < 200 || chart.width_px > 16384)
    Fail("width_px", std::to_string(chart.width_px) + " must be in [200, 16384]");
  if (chart.height_px < 150 || chart.height_px > 16384)
    Fail("height_px", std::to_string(chart.height_px) + " must be in [150, 16384]");
  if (chart.series.empty()) Fail("series", "a chart needs at least one series");
  if (chart.kind == ChartKind::kBars && chart.categories.empty())
    Fail("categories", "a bar chart needs at least one category");
  if ((chart.y_min && !std::isfinite(*chart.y_min)) ||
      (chart.y_max && !std::isfinite(*chart.y_max)))
    Fail("y_min/y_max", "must be finite");
  if (chart.y_min && chart.y_max && !(*chart.y_min < *chart.y_max))
    Fail("y_min",
         std::to_string(*chart.y_min) + " must be below y_max " + std::to_string(*chart.y_max));
  for (std::size_t i = 0; i < chart.series.size(); ++i) {
    const ChartSeries& s = chart.series[i];
    const std::string name = "series[" + std::to_string(i) + "] '" + s.label + "'";
    if (chart.kind == ChartKind::kLine) {
      if (s.x.size() != s.y.size())
        Fail(name, "has " + std::to_string(s.x.size()) + " x values but " +
                       std::to_string(s.y.size()) + " y values");
      for (double x : s.x)
        if (!std::isfinite(x)) Fail(name, "has a non-finite x value");
    } else if (s.y.size() != chart.categories.size()) {
      Fail(name, "has " + std::to_string(s.y.size()) + " values for " +
                     std::to_string(chart.categories.size()) + " categories");
    }
    for (double y : s.y)
      if (std::isinf(y)) Fail(name, "has an infinite y value");
  }
}

Picture MakeChartPicture(const Chart& chart) {
  ValidateChart(chart);
  RenderOptions options;
  options.width_px = chart.width_px;
  options.height_px = chart.height_px;
  options.legend = false;
  options.scale_bar = false;
  options.background = Color::Rgb(246, 246, 244);
  Picture picture(options);
  picture.Add(std::make_unique<ChartLayer>(chart));
  return picture;
}

}  // namespace occplan

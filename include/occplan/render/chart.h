// Chart: line and grouped-bar charts of result tables (evaluation, planner comparison), drawn
// with the same Painter and saved the same way (PNG or SVG, atomically) as scene pictures.
//
//   occplan::Chart chart;
//   chart.kind = occplan::ChartKind::kLine;
//   chart.title = "MCC@2m by occlusion level";
//   chart.x_label = "occlusion level [%]";
//   chart.series.push_back({"matchinformer", {0, 50, 100}, {0.3, 0.31, 0.29}});
//   occplan::MakeChartPicture(chart).Save("mcc.png");
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "occplan/render/painter.h"
#include "occplan/render/picture.h"

namespace occplan {

/// How the series of a chart are drawn.
enum class ChartKind : int {
  kLine = 0,  ///< Points joined by lines over a numeric x axis.
  kBars = 1,  ///< Grouped bars: one group per category, one bar per series.
};

/// One named series.
struct ChartSeries {
  std::string label;      ///< Legend text.
  std::vector<double> x;  ///< kLine: x of each point (ignored for kBars).
  /// kLine: y of each point (same length as x). kBars: one value per category. NaN values are
  /// left out (a gap in a line, no bar).
  std::vector<double> y;
  /// Colour; unset picks ChartColor(index of the series).
  std::optional<Color> color;
};

/// A chart and its decoration.
struct Chart {
  ChartKind kind = ChartKind::kLine;
  std::string title;    ///< Drawn at the top; empty for none.
  std::string x_label;  ///< Below the x axis.
  std::string y_label;  ///< Above the y axis.
  /// kBars: the group labels along the x axis (each series has one value per category).
  std::vector<std::string> categories;
  std::vector<ChartSeries> series;
  /// y-axis range; unset ends come from the data (rounded out to ticks; bars always include 0).
  std::optional<double> y_min, y_max;
  int width_px = 900;   ///< Picture width [px], in [200, 16384].
  int height_px = 520;  ///< Picture height [px], in [150, 16384].
};

/// The i-th colour of the chart palette (distinct hues, repeats after 8).
Color ChartColor(int index);

/// Round tick values covering [lo, hi] with about `target_count` steps of 1, 2 or 5 × 10^k.
/// Returns at least two ticks; a degenerate range (lo == hi) is widened around its value.
std::vector<double> NiceTicks(double lo, double hi, int target_count = 5);

/// Checks the chart; throws std::invalid_argument naming the field (and series) that is wrong:
/// no series, mismatched lengths, non-finite x, sizes out of range, y_min >= y_max.
void ValidateChart(const Chart& chart);

/// The chart as a Picture (no map legend or scale bar), ready to Save, EncodePng or Rasterize.
/// Throws std::invalid_argument as ValidateChart.
Picture MakeChartPicture(const Chart& chart);

}  // namespace occplan

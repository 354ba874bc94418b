// Layer: one kind of content in a picture (map, occlusion, agents, ...). A Picture draws its
// layers in the order they were added, then a legend of all their entries. New content
// (occupancy, predictions, plans) is a new Layer subclass; nothing else needs to change.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "occplan/render/painter.h"

namespace occplan {

/// The little symbol drawn beside a legend label.
enum class LegendSymbol : int {
  kSwatch = 0,    ///< A filled square (areas), outlined when `stroke` is set.
  kLine = 1,      ///< A short line in `stroke` (paths, edges, trails).
  kDot = 2,       ///< A small filled dot in `fill`.
  kRing = 3,      ///< A ring in `stroke` (observed-agent anchors, range circles).
  kBox = 4,       ///< A small oriented-box shape filled with `fill`, outlined with `stroke`.
  kGradient = 5,  ///< A bar shading from `fill` to `fill_end` (colour maps).
  kArrow = 6,     ///< A short arrow in `stroke`.
  kCross = 7,     ///< A small diagonal cross in `stroke` (point markers).
};

/// One row of the legend.
struct LegendEntry {
  std::string label;                            ///< Text shown; rows with equal labels are merged.
  LegendSymbol symbol = LegendSymbol::kSwatch;  ///< Which symbol to draw.
  Color fill;                                   ///< Fill colour of the symbol (swatch, dot, box).
  std::optional<Stroke> stroke;                 ///< Outline or line of the symbol.
  Color fill_end;                               ///< kGradient only: the colour at the bar's end.
};

/// A drawable piece of a picture.
class Layer {
 public:
  virtual ~Layer() = default;
  /// Draws the layer. Called once per encoding; must not keep the painter.
  virtual void Draw(Painter& painter) const = 0;
  /// Legend rows for what this layer draws (empty by default).
  virtual std::vector<LegendEntry> Legend() const { return {}; }
  /// Short name for messages and debugging, e.g. "map".
  virtual std::string name() const { return "layer"; }
};

}  // namespace occplan

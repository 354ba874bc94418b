// Layers for what a predictor said (the paper's Fig. 1): occupancy at the anchors from white (0)
// to red (1), and predicted trajectories. They take plain points, not a Prediction, so the
// render module depends on nothing learned (docs/architecture.md).
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "occplan/render/layer.h"
#include "occplan/scene/geometry.h"

namespace occplan {

/// One anchor's occupancy.
struct OccupancyPoint {
  Vec2 position;             ///< [m], scene frame.
  double probability = 0.0;  ///< In [0, 1] (clamped when drawn).
};

/// Occupancy probabilities as discs coloured from white (0) to red (1); higher ones on top.
class OccupancyLayer : public Layer {
 public:
  /// `radius_m` > 0: disc radius [m] (half the anchor spacing tiles the grid). Throws
  /// std::invalid_argument otherwise.
  explicit OccupancyLayer(std::vector<OccupancyPoint> points, double radius_m = 0.75);
  void Draw(Painter& painter) const override;
  std::vector<LegendEntry> Legend() const override;
  std::string name() const override { return "occupancy"; }

  /// The colour of probability `p`: white at 0, red at 1.
  static Color ColorOf(double p);

 private:
  std::vector<OccupancyPoint> points_;
  double radius_m_;
};

/// One path to draw.
struct TrajectoryPath {
  std::vector<Vec2> points;  ///< [m], scene frame; the first is where it starts.
  /// In [0, 1]: the line's opacity scales with it (a mode's probability); 1 for ground truth.
  double weight = 1.0;
  std::optional<double> heading;  ///< [rad]: draws a heading tick at the start when set.
};

/// Paths in one colour, with a dot at each start.
class TrajectoryLayer : public Layer {
 public:
  /// `label`: the legend text; `dashed`: a dashed line (ground truth).
  TrajectoryLayer(std::vector<TrajectoryPath> paths, Color color, std::string label,
                  bool dashed = false);
  void Draw(Painter& painter) const override;
  std::vector<LegendEntry> Legend() const override;
  std::string name() const override { return "trajectories"; }

 private:
  std::vector<TrajectoryPath> paths_;
  Color color_;
  std::string label_;
  bool dashed_;
};

}  // namespace occplan

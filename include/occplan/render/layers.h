// The standard layers of a scene picture. Each one copies what it draws (Scene is cheap to
// copy; the Observation parts are copied), so a layer can outlive its inputs.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "occplan/perception/observation.h"
#include "occplan/render/layer.h"
#include "occplan/scene/scene.h"

namespace occplan {

/// Static map: lane surfaces with thin dashed centrelines, road edges, painted road lines,
/// zebra-striped crosswalks, light sidewalks, parking space outlines, speed bumps, stop signs,
/// and buildings / static obstacles as dark grey filled polygons.
class MapLayer : public Layer {
 public:
  explicit MapLayer(const Scene& scene);
  void Draw(Painter& painter) const override;
  std::vector<LegendEntry> Legend() const override;
  std::string name() const override { return "map"; }

 private:
  Scene scene_;
};

/// What the sensor sees at the current step: the range disc as a light tint, the current
/// shadows (clipped to the range disc) as a darker grey, and the range circle.
class OcclusionLayer : public Layer {
 public:
  explicit OcclusionLayer(const Observation& observation);
  void Draw(Painter& painter) const override;
  std::vector<LegendEntry> Legend() const override;
  std::string name() const override { return "occlusion"; }

 private:
  Vec2 sensor_;
  bool has_sensor_ = false;
  double range_m_;
  std::vector<std::vector<Vec2>> shadows_;
};

/// Agents at scene step `step` as oriented boxes coloured by type; the ego in its own colour
/// with a heading arrow. With an Observation: observed agents solid with trails of their
/// observed history, hidden agents (ground truth the ego cannot see) with a dashed outline and
/// a red "hidden" marker, agents out of sensor range faint, occluders with a heavy outline.
/// Without one, every agent is drawn solid with a trail of its last second. The statuses come
/// from the observation (its current step) whatever `step` is drawn.
class AgentLayer : public Layer {
 public:
  /// `step` is a scene step index; throws std::out_of_range when it is not one. `observation`
  /// may be null; when set, it must describe `scene` (its track count must match).
  AgentLayer(const Scene& scene, int step, const Observation* observation);
  void Draw(Painter& painter) const override;
  std::vector<LegendEntry> Legend() const override;
  std::string name() const override { return "agents"; }

  /// How an agent is drawn.
  enum class Status : int { kEgo, kObserved, kHidden, kOutOfRange, kAbsent };
  /// The status of track `index` at the layer's step (kAbsent: no valid state then).
  Status StatusOf(int index) const;

 private:
  /// Observed positions of track `index` over the history window, split where unobserved.
  std::vector<std::vector<Vec2>> TrailOf(int index) const;

  Scene scene_;
  int step_;
  bool has_observation_;
  int first_history_step_;
  std::vector<Status> status_;
  std::vector<bool> occluder_;
  std::vector<std::vector<std::uint8_t>> visible_;
};

/// The predictor's query points: grid anchors over the occluded area as small dots,
/// observed-agent anchors as rings, and the label anchors of hidden agents highlighted.
class AnchorLayer : public Layer {
 public:
  explicit AnchorLayer(const Observation& observation);
  void Draw(Painter& painter) const override;
  std::vector<LegendEntry> Legend() const override;
  std::string name() const override { return "anchors"; }

 private:
  std::vector<Anchor> anchors_;
  std::vector<bool> is_label_;
};

/// The ego's route (a wide translucent line) and goal (its tolerance circle and a marker).
/// Draws nothing for a scene without a goal.
class GoalLayer : public Layer {
 public:
  explicit GoalLayer(const Scene& scene);
  void Draw(Painter& painter) const override;
  std::vector<LegendEntry> Legend() const override;
  std::string name() const override { return "goal"; }

 private:
  Scene scene_;
};

}  // namespace occplan

// Pictures of plans and closed-loop episodes, shared by `occplan plan` and `occplan simulate`.
#include "plan_picture.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <optional>
#include <stdexcept>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "occplan/predict/hypothesis_predictor.h"
#include "occplan/render/layers.h"
#include "occplan/render/picture.h"
#include "occplan/render/prediction_layers.h"

namespace occplan::cli {

bool IsLearned(const std::string& predictor) {
  return predictor == "matchinformer" || predictor == "sceneinformer";
}

std::vector<std::string> SplitComma(const std::string& text) {
  std::vector<std::string> parts;
  std::stringstream in(text);
  for (std::string part; std::getline(in, part, ',');)
    if (!part.empty()) parts.push_back(part);
  return parts;
}

std::string JoinNames(const std::vector<std::string>& names) {
  std::string list;
  for (const std::string& name : names) list += (list.empty() ? "" : ", ") + name;
  return list;
}

void CheckPredictorFlags(const std::string& predictor, const std::string& model_path,
                         double occlusion_level) {
  const std::vector<std::string> predictors = HypothesisPredictorNames();
  if (std::find(predictors.begin(), predictors.end(), predictor) == predictors.end())
    throw std::runtime_error(
        fmt::format("--predictor '{}' is unknown (use {})", predictor, JoinNames(predictors)));
  if (IsLearned(predictor) && model_path.empty())
    throw std::runtime_error(fmt::format(
        "--predictor {} needs --model FILE (a checkpoint written by occplan train)", predictor));
  if (!(occlusion_level >= 0.0 && occlusion_level <= 1.0))
    throw std::runtime_error(
        fmt::format("--occlusion-level {} must be in [0, 1]", occlusion_level));
}

namespace {

/// The planned trajectory as a line coloured by speed (blue at rest, red at the top speed),
/// with the ego's box at its end.
class PlanLayer : public Layer {
 public:
  PlanLayer(planners::EgoTrajectory trajectory, double max_speed_mps, double ego_length_m,
            double ego_width_m, std::string label)
      : trajectory_(std::move(trajectory)),
        max_speed_mps_(max_speed_mps),
        ego_length_m_(ego_length_m),
        ego_width_m_(ego_width_m),
        label_(std::move(label)) {}

  static Color SpeedColor(double fraction) {
    const Color slow = Color::Rgb(40, 70, 220), middle = Color::Rgb(40, 180, 80),
                fast = Color::Rgb(220, 40, 40);
    return fraction < 0.5 ? Lerp(slow, middle, 2.0 * fraction)
                          : Lerp(middle, fast, 2.0 * fraction - 1.0);
  }

  void Draw(Painter& painter) const override {
    const std::vector<planners::EgoState>& states = trajectory_.states;
    if (states.empty()) return;
    painter.Box(planners::EgoBox(states.back(), ego_length_m_, ego_width_m_), std::nullopt,
                Stroke(Color::Rgb(20, 20, 20, 0.6), 1.0, LengthUnit::kPixels, {4.0, 3.0}));
    for (std::size_t k = 1; k < states.size(); ++k) {
      const double speed = 0.5 * (states[k - 1].speed_mps + states[k].speed_mps);
      const double fraction =
          max_speed_mps_ > 0.0 ? std::clamp(speed / max_speed_mps_, 0.0, 1.0) : 0.0;
      painter.Polyline({states[k - 1].position(), states[k].position()},
                       Stroke(SpeedColor(fraction), 4.0, LengthUnit::kPixels, {}, true));
    }
  }

  std::vector<LegendEntry> Legend() const override {
    LegendEntry entry;
    entry.label = label_;
    entry.symbol = LegendSymbol::kGradient;
    entry.fill = SpeedColor(0.0);
    entry.fill_end = SpeedColor(1.0);
    return {entry};
  }
  std::string name() const override { return "plan"; }

 private:
  planners::EgoTrajectory trajectory_;
  double max_speed_mps_;
  double ego_length_m_;
  double ego_width_m_;
  std::string label_;
};

}  // namespace

/// Scene, occlusion, (learned predictors) occupancy of the hidden hypotheses, hypotheses with
/// their modes (opacity by existence × mode probability) and the plan coloured by speed.
std::string PlanPictureTitle(const Scene& scene, const planners::PlanningCycleResult& cycle,
                             const std::string& predictor) {
  return fmt::format("{}  —  {}: {} hypotheses ({} hidden), plan {} ({:.1f} m, {:.1f} ms)",
                     scene.scenario_id(), predictor, cycle.plan.load.hypotheses,
                     cycle.plan.load.hidden_hypotheses,
                     planners::PlanStatusName(cycle.plan.status), cycle.plan.progress_m,
                     cycle.plan.load.total_ms);
}

void SavePlanPicture(const Scene& scene, const planners::PlanningCycleResult& cycle,
                     const planners::PlanningCycleOptions& options, const std::string& picture_path,
                     const std::string& title) {
  RenderOptions render;
  render.title = title.empty() ? PlanPictureTitle(scene, cycle, options.predictor) : title;
  const AgentState& ego = scene.ego().states[scene.current_index()];
  render.view_center = ego.position();
  Picture picture(render);
  picture.Add(std::make_unique<MapLayer>(scene));
  picture.Add(std::make_unique<OcclusionLayer>(cycle.observation));
  if (IsLearned(options.predictor)) {
    // The hidden hypotheses are the anchors whose occupancy passed the threshold: their
    // existence probability is that occupancy.
    std::vector<OccupancyPoint> occupancy;
    for (const Hypothesis& h : cycle.hypotheses.hypotheses)
      if (h.hidden) occupancy.push_back({h.position, h.existence_probability});
    picture.Add(std::make_unique<OccupancyLayer>(std::move(occupancy),
                                                 options.observation.anchor_spacing_m * 0.5));
  }
  picture.Add(std::make_unique<AgentLayer>(scene, scene.current_index(), &cycle.observation));
  std::vector<TrajectoryPath> observed, hidden;
  for (const Hypothesis& h : cycle.hypotheses.hypotheses) {
    if (h.track_index == scene.sdc_index()) continue;
    for (const HypothesisMode& mode : h.modes) {
      TrajectoryPath path;
      path.points.push_back(h.position);
      path.points.insert(path.points.end(), mode.positions.begin(), mode.positions.end());
      path.weight = h.existence_probability * mode.probability;
      path.heading = h.heading;
      (h.hidden ? hidden : observed).push_back(std::move(path));
    }
  }
  picture.Add(std::make_unique<TrajectoryLayer>(std::move(observed), Color::Rgb(90, 90, 90),
                                                "observed agents: predicted modes"));
  picture.Add(
      std::make_unique<TrajectoryLayer>(std::move(hidden), Color::Rgb(150, 40, 180),
                                        "hidden hypotheses: modes (opacity = probability)"));
  picture.Add(std::make_unique<PlanLayer>(
      cycle.plan.trajectory, options.planner.sampler.limits.max_speed_mps, ego.length, ego.width,
      fmt::format("plan: speed 0 → {:.0f} m/s", options.planner.sampler.limits.max_speed_mps)));
  picture.Save(picture_path);
}

void SaveEpisodePicture(const Scene& scene, const sim::EpisodeResult& episode,
                        const planners::VehicleLimits& limits, const std::string& picture_path) {
  const int start = scene.current_index();
  const int last = start + static_cast<int>(episode.trajectory.states.size()) - 1;
  RenderOptions render;
  render.title = fmt::format(
      "{}  —  {}: {}, progress {:.1f} m, min distance {:.2f} m, planning {:.0f} ms median",
      scene.scenario_id(), episode.predictor,
      episode.collision ? fmt::format("collision with {} {} at {:.1f} s",
                                      episode.collision_agent_type, episode.collision_agent_id,
                                      episode.collision_time_s)
                        : std::string("no collision"),
      episode.progress_m, std::isfinite(episode.min_distance_m) ? episode.min_distance_m : -1.0,
      episode.planning_ms_median);
  const AgentState& ego = scene.ego().states[start];
  render.view_center = episode.trajectory.states.empty()
                           ? ego.position()
                           : (episode.trajectory.states.front().position() +
                              episode.trajectory.states.back().position()) *
                                 0.5;
  Picture picture(render);
  picture.Add(std::make_unique<MapLayer>(scene));
  // The true agents' paths over the episode, then the agents where they are at its end.
  std::vector<TrajectoryPath> paths;
  for (int i = 0; i < static_cast<int>(scene.tracks().size()); ++i) {
    if (i == scene.sdc_index()) continue;
    TrajectoryPath path;
    for (int k = start; k <= last; ++k)
      if (scene.track(i).states[k].valid) path.points.push_back(scene.track(i).states[k].position());
    if (path.points.size() < 2) continue;
    path.weight = 1.0;
    path.heading = scene.track(i).states[start].heading;
    paths.push_back(std::move(path));
  }
  picture.Add(std::make_unique<TrajectoryLayer>(std::move(paths), Color::Rgb(90, 90, 90),
                                                "true agents: their paths in the episode"));
  const Scene end_scene = sim::SceneAtStep(scene, last, sim::DrivenEgoStates(scene, episode));
  picture.Add(std::make_unique<AgentLayer>(end_scene, last, nullptr));
  picture.Add(std::make_unique<PlanLayer>(
      episode.trajectory, limits.max_speed_mps, ego.length, ego.width,
      fmt::format("driven: speed 0 → {:.0f} m/s", limits.max_speed_mps)));
  picture.Save(picture_path);
}

}  // namespace occplan::cli

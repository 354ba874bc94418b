// The HypothesisSet: the agents a planner must avoid, with where they may go.
//
// This is the contract between prediction and planning (docs/hypotheses.md). Every predictor
// behind the HypothesisPredictor seam (hypothesis_predictor.h) produces one: the observed agents
// and the hypothetical ones (agents that may stand in the occluded area), each with an existence
// probability, a box and a few trajectory modes. Positions are in metres and headings in radians
// (CCW from +x) in the SCENE frame of the observed Scene; mode times are seconds after the
// scene's current step. This header needs no LibTorch.
#pragma once

#include <limits>
#include <string>
#include <vector>

#include "occplan/perception/observation.h"
#include "occplan/predict/prediction.h"
#include "occplan/scene/geometry.h"
#include "occplan/scene/scene.h"

namespace occplan {

/// Trajectory points per mode: 4 s at 10 Hz, the learned models' horizon (model::kFutureSteps).
inline constexpr int kHypothesisSteps = 40;
/// Time between trajectory points [s].
inline constexpr double kHypothesisStepSeconds = 0.1;

/// One way a hypothetical agent may move.
struct HypothesisMode {
  /// Probability of this mode given that the agent exists, in [0, 1]; a hypothesis's modes
  /// sum to 1.
  double probability = 1.0;
  /// Box centre at 0.1 s, 0.2 s, ..., 4.0 s after the current step (kHypothesisSteps) [m],
  /// scene frame.
  std::vector<Vec2> positions;
  /// Box heading at the same times [rad], CCW from +x, scene frame (kHypothesisSteps).
  std::vector<double> headings;
};

/// One agent, observed or hypothetical, that the planner must keep clear of.
struct Hypothesis {
  AgentType type = AgentType::kVehicle;  ///< The agent's class.
  /// Probability in [0, 1] that the agent exists (1 for observed agents).
  double existence_probability = 1.0;
  Vec2 position;          ///< Box centre now [m], scene frame.
  double heading = 0.0;   ///< Box heading now [rad], CCW from +x, scene frame.
  double length_m = 4.5;  ///< Box extent along the heading [m], > 0.
  double width_m = 1.9;   ///< Box extent across the heading [m], > 0.
  /// True for an agent that stands for something in the occluded area (a planner-load
  /// "hidden hypothesis"); false for an agent the ego observes now.
  bool hidden = false;
  /// The Scene track this hypothesis stands for: the observed agent's, or (oracle) the true
  /// hidden agent's; -1 when it stands for no known track (learned and worst-case phantoms).
  int track_index = -1;
  /// Trajectory modes, most likely first; at least one.
  std::vector<HypothesisMode> modes;
};

/// Everything a predictor hands to the planner for one planning cycle.
struct HypothesisSet {
  std::string predictor;    ///< The predictor's registered name ("oracle", "matchinformer", ...).
  std::string scenario_id;  ///< Scene::scenario_id() of the observed scene.
  int current_step = 0;     ///< The scene step predicted from (>= 0).
  /// Time between trajectory points [s] (kHypothesisStepSeconds), > 0.
  double step_duration_s = kHypothesisStepSeconds;
  /// Observed agents first (in Observation::observed_agents order), then hidden ones.
  std::vector<Hypothesis> hypotheses;

  /// Hypotheses with `hidden` set (metrics.md: hidden_hypotheses).
  int HiddenCount() const;
  /// Sum over hypotheses of their modes (metrics.md: trajectories).
  int TrajectoryCount() const;
};

/// How hypotheses are made from predictions, and the boxes of agents whose size is unknown.
struct HypothesisOptions {
  /// Grid anchors become hidden hypotheses when their occupancy is > this, in [0, 1]
  /// (metrics.md's tau).
  double existence_threshold = 0.5;
  /// Modes less likely than this are dropped, in [0, 1); the most likely mode is always kept and
  /// the kept modes are renormalised to sum to 1.
  double mode_probability_floor = 0.05;
  /// Probability of the constant-velocity mode kept beside a learned model's modes for every
  /// observed agent, in [0, 1) (0: the model's modes alone). The model's modes of an observed
  /// agent keep the rest of the probability. 0.5: the small shipped models often predict an
  /// observed pedestrian who is walking into the road as standing still (a jaywalker in
  /// docs/simulation.md), and an agent the ego sees moving is at least as likely to keep moving
  /// as to do what the model says; at 0.5 the kinematic mode is forbidden at the planner's 0.3
  /// threshold. It is the none predictor's mode (ObservedVelocity), the same for both models.
  double observed_constant_velocity_probability = 0.5;
  /// The largest acceleration [m/s²] an observed agent's predicted mode may imply, > 0 and
  /// finite (ClipToReach). A point of a learned mode farther than ½·a·t² from where the
  /// agent's observed velocity takes it at time t is moved onto that circle. 8 m/s²: above a
  /// car's emergency braking. The small shipped models give parked cars low-probability modes
  /// that jump a metre sideways in the first 0.1 s, which no car can; such a box beside the
  /// ego blocks every plan, standing still included (docs/hypotheses.md).
  double observed_max_acceleration_mps2 = 8.0;
  /// Whether a grid anchor's hidden hypothesis whose centre (the predicted position, else the
  /// anchor) lies inside an observed agent's current box is dropped. Such a hypothesis is that
  /// agent predicted a second time, not an agent hidden behind it: two bodies do not stand in
  /// one place, and the observed agent is already a hypothesis with its own box. The small
  /// shipped models put hidden vehicles inside parked cars, at headings that swing their boxes
  /// into the space beside them (docs/hypotheses.md). Grid anchors inside an observed box are
  /// occluded ground to the ray-caster (the far side of a car is in its own shadow).
  bool drop_hidden_inside_observed = true;
  /// How sharply [1/m] the box of an observed vehicle may turn along one of its learned modes:
  /// at most this many radians per metre moved, > 0 and finite (HeadingsFromDisplacements).
  /// 0.25: a car's tightest turn is about 4-6 m in radius. The vehicle's heading is seen, and a
  /// box that faced each learned step's direction would spin: the shipped models give parked
  /// cars modes that creep 0.6 m sideways, which turned their boxes by 100 degrees into the
  /// space beside them. Hidden hypotheses, whose heading is itself a guess, and other agent
  /// types turn freely.
  double observed_vehicle_max_curvature_per_m = 0.25;
  /// Probability of the emergence mode that the learned predictors give each hidden hypothesis,
  /// in [0, 1) (0: none; AddEmergenceModes). A learned model predicts where a hidden agent is
  /// and how it usually moves, not the rare move that makes occlusions dangerous: stepping out
  /// in front of the ego. At 0.6 (with the 0.5 existence threshold and the planner's 0.3 forbid
  /// threshold every emergence is forbidden) the closed-loop suite got no safer and made less
  /// progress (docs/simulation.md), so it is off by default.
  double emergence_probability = 0.0;
  /// Which hidden hypotheses get the emergence mode [m], >= 0. 0: every one that can reach the
  /// ego's path. > 0: only those with a mode of the model's own that comes within this distance
  /// of the ego's reference path ahead of its front bumper within the horizon, so that the
  /// planner guards against the fastest entry only where the model says an entry is possible
  /// (docs/hypotheses.md, "Emergence modes").
  double emergence_gate_m = 0.0;
  /// A mode's heading turns only once it has moved this far [m] from where the heading last
  /// turned, >= 0 (HeadingsFromDisplacements). 0.5 m: a learned standstill jitters by a few
  /// centimetres per step in random directions, and a vehicle box turned by that jitter reaches
  /// into the next lane; a vehicle moving at 5 m/s or more turns every step.
  double min_heading_displacement_m = 0.5;
  /// Class of hidden hypotheses from a model without a class head (SceneInformer). Vehicle by
  /// default: the vehicle box contains the pedestrian and cyclist boxes centred on it, so it
  /// keeps the planner clear of any class that may stand there.
  AgentType class_without_class_head = AgentType::kVehicle;
  double vehicle_length_m = 4.5;     ///< Box of a vehicle whose size is unknown [m], > 0.
  double vehicle_width_m = 1.9;      ///< [m], > 0.
  double pedestrian_length_m = 0.6;  ///< Box of a pedestrian whose size is unknown [m], > 0.
  double pedestrian_width_m = 0.6;   ///< [m], > 0.
  double cyclist_length_m = 1.8;     ///< Box of a cyclist whose size is unknown [m], > 0.
  double cyclist_width_m = 0.6;      ///< [m], > 0.
  double other_length_m = 1.0;       ///< Box of an "other" agent whose size is unknown [m], > 0.
  double other_width_m = 1.0;        ///< [m], > 0.
};

/// Throws std::invalid_argument naming the field and its value when an option is out of range
/// (see each field) or not finite.
void ValidateHypothesisOptions(const HypothesisOptions& options);

/// The default box (length, width) [m] of `type` from `options`.
void DefaultBoxSize(const HypothesisOptions& options, AgentType type, double* length_m,
                    double* width_m);

/// Headings along a trajectory: the heading starts at `start_heading` at `start` and turns to
/// the direction from the last turning point to point k once point k is at least
/// `min_displacement_m` from it (point k then becomes the turning point); otherwise step k keeps
/// step k-1's heading. Each turn is at most max_curvature_per_m times the distance moved since
/// the last turn (a box that cannot spin in place); infinite: the heading faces the motion.
/// Radians in (-pi, pi].
std::vector<double> HeadingsFromDisplacements(
    const Vec2& start, double start_heading, const std::vector<Vec2>& positions,
    double min_displacement_m,
    double max_curvature_per_m = std::numeric_limits<double>::infinity());

/// Moves every point k of `mode` that lies farther than ½·a·t_k² (t_k = (k + 1) ·
/// kHypothesisStepSeconds) from `constant_velocity[k]` onto that circle: an agent whose velocity
/// was observed cannot be farther from its constant-velocity position with an acceleration of at
/// most `max_acceleration_mps2` in any direction. An infinite limit leaves the mode as it is
/// (the reach is then infinite).
void ClipToReach(const std::vector<Vec2>& constant_velocity, double max_acceleration_mps2,
                 PredictedMode* mode);

/// One mode (probability 1) moving from `position` at constant `velocity` [m/s] for
/// kHypothesisSteps steps of kHypothesisStepSeconds; headings by HeadingsFromDisplacements.
HypothesisMode ConstantVelocityMode(const Vec2& position, double heading, const Vec2& velocity,
                                    const HypothesisOptions& options);

/// Velocity [m/s] of observed track `track_index` now: the current state's velocity field when
/// it is not exactly zero, otherwise the displacement between its last two observed states over
/// the time between them (sources that leave velocities at zero), otherwise zero.
Vec2 ObservedVelocity(const Scene& scene, const Observation& observation, int track_index);

/// A hypothesis that exists for certain (probability 1) with the box of `state` [m, rad, scene
/// frame], standing for track `track_index`, and no modes yet.
Hypothesis CertainHypothesis(AgentType type, const AgentState& state, int track_index, bool hidden);

/// The observed agent `track_index` (one of Observation::observed_agents) as a hypothesis:
/// existence 1, box and pose from its current observed state, one constant-velocity mode.
Hypothesis ObservedConstantVelocityHypothesis(const Scene& scene, const Observation& observation,
                                              int track_index, const HypothesisOptions& options);

/// Throws std::invalid_argument when `observation` cannot be an observation of `scene` (other
/// track count, current step or history window).
void CheckObservationOfScene(const Scene& scene, const Observation& observation);

/// A learned model's Prediction as hypotheses (docs/hypotheses.md, "From a Prediction"):
///   - every observed agent (Observation::observed_agents) with existence 1, its box and pose
///     from its current observed state, and the modes of its observed-agent anchor when the
///     prediction has one, scaled by 1 − observed_constant_velocity_probability beside a
///     constant-velocity mode of that probability (else the constant-velocity mode alone);
///   - every grid anchor with occupancy > existence_threshold as a hidden hypothesis (but those
///     centred inside an observed agent's box, with drop_hidden_inside_observed), most
///     probable first: existence = occupancy, class = argmax of class_given_occupied (ties to
///     vehicle, then pedestrian) or class_without_class_head, box = the class default, pose = the
///     predicted position and heading when the model has a pose head, else the anchor and the
///     direction of the first mode's first move;
///   - modes below mode_probability_floor dropped (the most likely kept), the rest renormalised;
///     headings by HeadingsFromDisplacements.
/// Throws std::invalid_argument when the prediction is not of this scene and observation (its
/// scenario id or step differ, a track index is out of range) or a mode has other than
/// kHypothesisSteps points; and for options out of range.
HypothesisSet HypothesesFromPrediction(const Prediction& prediction, const Scene& scene,
                                       const Observation& observation,
                                       const HypothesisOptions& options);

/// Checks every documented rule of a set (finite values, probabilities in [0, 1], modes that
/// sum to 1 within 1e-6, positive box sizes, kHypothesisSteps positions and headings per mode,
/// at least one mode, track_index >= -1, current_step >= 0, step_duration_s > 0). Throws
/// std::invalid_argument "<source_name>: <path> = <value> <rule>", e.g.
/// "plan.json: hypotheses[2].modes[0].probability = 1.5 is outside [0, 1]".
void ValidateHypothesisSet(const HypothesisSet& set,
                           const std::string& source_name = "hypothesis set");

/// The set as one JSON object (docs/hypotheses.md gives the schema); doubles are written so
/// that HypothesisSetFromJson reads back exactly the same values. Validates first (throws as
/// ValidateHypothesisSet: JSON cannot hold NaN or infinity).
std::string HypothesisSetToJson(const HypothesisSet& set);

/// Reads a set written by HypothesisSetToJson. Strict: throws std::invalid_argument, one line
/// naming `source_name`, the JSON path and the value, for text that is not JSON, a missing or
/// unknown field, a value of the wrong type, an unknown agent type, or any rule of
/// ValidateHypothesisSet broken.
HypothesisSet HypothesisSetFromJson(const std::string& text, const std::string& source_name);

}  // namespace occplan

// The planner-facing prediction seam: from what the ego saw to a HypothesisSet.
//
// Five predictors are registered by name (docs/hypotheses.md describes each rule):
//   none          observed agents only, constant velocity;
//   oracle        observed agents and every hidden agent, all with their true futures;
//   worst-case    observed agents (constant velocity) plus phantom agents on the occlusion
//                 boundary next to the ego's route, moving toward it at each class's top speed;
//   matchinformer, sceneinformer
//                 the learned models (predictor.h) through HypothesesFromPrediction.
// Every predictor is const after construction and may be used from several threads. This header
// needs no LibTorch.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "occplan/perception/observation.h"
#include "occplan/predict/hypotheses.h"
#include "occplan/scene/scene.h"

namespace occplan {

/// Interface of every planner-facing predictor.
class HypothesisPredictor {
 public:
  virtual ~HypothesisPredictor() = default;
  /// The name it is registered under ("none", "oracle", ...).
  virtual std::string name() const = 0;
  /// The hypotheses for `observation` of `scene`. Throws std::invalid_argument when the
  /// observation does not belong to the scene.
  virtual HypothesisSet Predict(const Scene& scene, const Observation& observation) const = 0;
};

/// The worst-case predictor's phantom placement (docs/hypotheses.md, "worst-case").
struct WorstCaseOptions {
  /// Route points are sampled this far apart along the route, from the ego's projection on it
  /// [m], > 0.
  double route_spacing_m = 5.0;
  /// Route points reach this far ahead of the ego along the route [m], >= 0 (the default sensor
  /// range: nothing beyond it is occluded).
  double route_horizon_m = 50.0;
  /// A phantom is placed only within this distance of its route point [m], > 0.
  double lateral_range_m = 20.0;
  /// Top plausible speeds [m/s], >= 0: a running pedestrian, a fast urban cyclist, a vehicle
  /// at about the urban limit (54 km/h).
  double pedestrian_speed_mps = 2.5;
  double cyclist_speed_mps = 8.0;   ///< [m/s], >= 0.
  double vehicle_speed_mps = 15.0;  ///< [m/s], >= 0.
  /// Vehicle phantoms stand only within this distance of a lane centreline [m], >= 0 (cars
  /// drive on lanes; the rule is lifted for scenes without lane centrelines).
  double vehicle_lane_distance_m = 2.0;
  /// A phantom closer than this to one of the same class already placed is not added [m], >= 0
  /// (neighbouring route points often find the same shadow corner).
  double min_phantom_separation_m = 1.5;
  /// Most phantoms in one set, >= 0; route points nearest the ego are served first.
  int max_phantoms = 40;
  /// Precision of the boundary search between a visible route point and an occluded anchor
  /// [m], > 0.
  double boundary_tolerance_m = 0.02;
};

/// Throws std::invalid_argument naming the field and its value when an option is out of range.
void ValidateWorstCaseOptions(const WorstCaseOptions& options);

/// Options of every predictor MakeHypothesisPredictor can build.
struct HypothesisPredictorOptions {
  /// How predictions become hypotheses, and default box sizes.
  HypothesisOptions hypotheses;
  /// The worst-case predictor's phantoms.
  WorstCaseOptions worst_case;
  /// Checkpoint file of the learned predictors ("matchinformer", "sceneinformer"), written by
  /// `occplan train`; the model's feature options are the trainer's defaults.
  std::string checkpoint;
};

/// Names MakeHypothesisPredictor accepts: none, oracle, worst-case, matchinformer, sceneinformer.
std::vector<std::string> HypothesisPredictorNames();

/// The predictor registered as `name`. Throws std::invalid_argument naming the value for an
/// unknown name (listing the known ones), for options out of range, or for a learned predictor
/// without a checkpoint or with one of the other variant; std::runtime_error naming the file
/// for a checkpoint that is missing or cannot be loaded.
std::unique_ptr<HypothesisPredictor> MakeHypothesisPredictor(
    const std::string& name, const HypothesisPredictorOptions& options);

/// The ego's reference path for the worst-case rule [m], scene frame: the goal's route when it
/// has two distinct points; else the ego's own valid states from the current step on (its
/// logged path) when they span at least 1 m; else a straight line along the ego's current
/// heading, `length_m` long.
std::vector<Vec2> EgoReferencePath(const Scene& scene, double length_m);

/// Gives every hidden hypothesis of `set` that stands for no known track (track_index < 0) an
/// emergence mode of probability hypotheses.emergence_probability, scaling its other modes by
/// the rest (nothing changes when it is 0). The mode moves straight at the class's top
/// plausible speed (worst_case.*_speed_mps) across the ego's reference path (EgoReferencePath)
/// ahead of the ego's front bumper, when it can reach the path within the 4 s horizon:
///   - pedestrians and "other": toward the path's nearest point (any direction);
///   - vehicles and cyclists: along their heading, when that ray crosses the path at 30° or
///     more (a movement along the path is a merge, which the model's own modes describe); a
///     hypothesis whose ray misses the path gets no emergence mode.
/// The mode's headings are its direction of motion (a vehicle's or cyclist's own heading). It
/// comes first (the most likely mode, as modes are ordered).
void AddEmergenceModes(const Scene& scene, const HypothesisPredictorOptions& options,
                       HypothesisSet* set);

}  // namespace occplan

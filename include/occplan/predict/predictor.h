// The Predictor seam: something that says, from what the ego saw, where agents are and go.
//
// A Predictor reads a Scene only through an Observation of it: the scene holds the tracks and
// the map, the observation says which of them the ego saw (the model encodes nothing else,
// model/features.h). Implementations are chosen by name (MakePredictor); the learned ones load
// a checkpoint once and can then predict any number of scenes, from any number of threads.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "occplan/model/config.h"
#include "occplan/model/features.h"
#include "occplan/model/informer.h"
#include "occplan/perception/observation.h"
#include "occplan/predict/prediction.h"
#include "occplan/scene/scene.h"

namespace occplan {

/// Interface of every predictor.
class Predictor {
 public:
  virtual ~Predictor() = default;
  /// The name it is registered under ("matchinformer", ...).
  virtual std::string name() const = 0;
  /// Predicts from `observation` of `scene`. Throws std::invalid_argument when the observation
  /// does not belong to the scene.
  virtual Prediction Predict(const Scene& scene, const Observation& observation) const = 0;
};

/// How a learned predictor is built.
struct LearnedPredictorOptions {
  /// Checkpoint file written by `occplan train` (its model configuration travels inside).
  std::string checkpoint;
  /// How observations become model inputs; must match what the model was trained with (the
  /// defaults are the trainer's).
  model::FeatureOptions features;
};

/// MatchInformer or SceneInformer behind the Predictor interface.
class LearnedPredictor : public Predictor {
 public:
  /// Loads the checkpoint. Throws std::runtime_error naming the file when it is missing,
  /// unreadable, truncated, corrupt, of another format version, or its tensors do not fit its
  /// configuration; std::invalid_argument for bad feature options.
  explicit LearnedPredictor(const LearnedPredictorOptions& options);

  std::string name() const override;
  Prediction Predict(const Scene& scene, const Observation& observation) const override;

  /// The model configuration read from the checkpoint.
  const model::ModelConfig& config() const { return config_; }
  /// Training steps the weights had seen.
  std::int64_t trained_steps() const { return trained_steps_; }
  /// The checkpoint file.
  const std::string& checkpoint() const { return options_.checkpoint; }

 private:
  LearnedPredictorOptions options_;
  model::ModelConfig config_;
  mutable model::Informer network_{
      nullptr};  // forward() is not const in LibTorch; eval mode, no state
  std::int64_t trained_steps_ = 0;
};

/// Options of every predictor MakePredictor can build.
struct PredictorOptions {
  /// The learned predictors' settings ("matchinformer", "sceneinformer").
  LearnedPredictorOptions learned;
};

/// Names MakePredictor accepts.
std::vector<std::string> PredictorNames();

/// The predictor registered as `name`. For "matchinformer" and "sceneinformer" the checkpoint's
/// variant must be that one. Throws std::invalid_argument naming the value for an unknown name
/// (listing the known ones) or a checkpoint of the other variant; checkpoint errors as
/// LearnedPredictor.
std::unique_ptr<Predictor> MakePredictor(const std::string& name, const PredictorOptions& options);

}  // namespace occplan

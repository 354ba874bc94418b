#include "occplan/predict/predictor.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "occplan/train/checkpoint.h"

namespace occplan {

LearnedPredictor::LearnedPredictor(const LearnedPredictorOptions& options) : options_(options) {
  model::ValidateFeatureOptions(options_.features);
  train::InferenceModel loaded = train::LoadModelForInference(options_.checkpoint);
  config_ = loaded.config;
  network_ = loaded.network;
  trained_steps_ = loaded.step;
}

std::string LearnedPredictor::name() const {
  return model::VariantName(config_.variant);
}

Prediction LearnedPredictor::Predict(const Scene& scene, const Observation& observation) const {
  const model::SceneSample sample = model::MakeSceneSample(scene, observation, options_.features);
  const model::SceneBatch batch = model::CollateScenes({sample});
  torch::NoGradGuard no_grad;
  const model::ModelOutput out = network_->forward(batch);

  const bool matchinformer = config_.variant == model::Variant::kMatchInformer;
  // Probabilities in double precision, so that each distribution sums to 1 to ~1e-15.
  const torch::Tensor class_p = torch::softmax(out.class_logits[0].to(torch::kFloat64), -1);
  const torch::Tensor occupancy = model::OccupancyFromClassProbabilities(class_p).contiguous();
  const torch::Tensor position = out.position[0].to(torch::kFloat64).contiguous();
  const torch::Tensor heading = out.heading[0].to(torch::kFloat64).contiguous();
  const torch::Tensor trajectories = out.trajectories[0].to(torch::kFloat64).contiguous();
  const torch::Tensor mode_p = torch::softmax(out.mode_logits[0].to(torch::kFloat64), -1);
  const auto cls = class_p.accessor<double, 2>();
  const auto occ = occupancy.accessor<double, 1>();
  const auto pos = position.accessor<double, 2>();
  const auto head = heading.accessor<double, 2>();
  const auto traj = trajectories.accessor<double, 4>();
  const auto modes = mode_p.accessor<double, 2>();
  const int num_modes = static_cast<int>(mode_p.size(1));
  const int num_steps = static_cast<int>(trajectories.size(2));

  const model::EgoToScene frame = sample.SceneFrame();
  Prediction prediction;
  prediction.model = name();
  prediction.scenario_id = scene.scenario_id();
  prediction.current_step = observation.current_step;
  prediction.anchors.reserve(sample.anchors.size());
  for (int n = 0; n < static_cast<int>(sample.anchors.size()); ++n) {
    const model::SampleAnchor& a = sample.anchors[n];
    AnchorPrediction p;
    p.anchor = frame.Point({a.x, a.y});
    p.is_grid = a.is_grid;
    p.observation_index = a.observation_index;
    p.track_index = a.track_index;
    p.occupancy = occ[n];
    if (matchinformer) {
      const double occupied = std::max(1e-12, cls[n][0] + cls[n][1] + cls[n][2]);
      p.class_given_occupied =
          std::array<double, 3>{cls[n][0] / occupied, cls[n][1] / occupied, cls[n][2] / occupied};
      p.has_pose = true;
      p.position = frame.Point({pos[n][0], pos[n][1]});
      p.heading = frame.Heading(std::atan2(head[n][1], head[n][0]));
    } else {
      p.position = p.anchor;
    }
    for (int m = 0; m < num_modes; ++m) {
      PredictedMode mode;
      mode.probability = modes[n][m];
      mode.points.reserve(num_steps);
      for (int t = 0; t < num_steps; ++t)
        mode.points.push_back(frame.Point({traj[n][m][t][0], traj[n][m][t][1]}));
      p.modes.push_back(std::move(mode));
    }
    std::stable_sort(p.modes.begin(), p.modes.end(),
                     [](const PredictedMode& x, const PredictedMode& y) {
                       return x.probability > y.probability;
                     });
    prediction.anchors.push_back(std::move(p));
  }
  return prediction;
}

std::vector<std::string> PredictorNames() {
  return {"matchinformer", "sceneinformer"};
}

std::unique_ptr<Predictor> MakePredictor(const std::string& name, const PredictorOptions& options) {
  if (name == "matchinformer" || name == "sceneinformer") {
    auto predictor = std::make_unique<LearnedPredictor>(options.learned);
    if (predictor->name() != name) {
      throw std::invalid_argument("predictor '" + name + "': checkpoint " +
                                  options.learned.checkpoint + " holds a " + predictor->name() +
                                  " model");
    }
    return predictor;
  }
  std::string known;
  for (const std::string& n : PredictorNames()) known += (known.empty() ? "" : ", ") + n;
  throw std::invalid_argument("unknown predictor '" + name + "' (known: " + known + ")");
}

}  // namespace occplan

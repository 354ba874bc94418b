#include "predict_command.h"

#include <fmt/format.h>

#include <chrono>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "cli_common.h"
#include "occplan/predict/predictor.h"
#include "occplan/render/layers.h"
#include "occplan/render/picture.h"
#include "occplan/render/prediction_layers.h"
#include "occplan/scene/atomic_file.h"
#include "occplan/train/checkpoint.h"
#include "scene_input.h"

namespace occplan::cli {
namespace {

struct PredictFlags {
  std::string input;
  std::string model_path;
  std::string out_path;
  std::string picture_path;
  double threshold = 0.5;
  int threads = 1;
  ObserveFlags observe;
  InputFlags input_flags;
};

/// The paper's Fig. 1: occupancy at the anchors (white → red), the predicted trajectories of
/// anchors above the threshold (blue), and the hidden agents' true futures (dashed).
void SavePredictionPicture(const Scene& scene, const Observation& obs, const Prediction& pred,
                           double threshold, double anchor_spacing_m,
                           const std::string& picture_path) {
  RenderOptions options;
  const std::vector<int> positives = pred.Positives(threshold);
  options.title =
      fmt::format("{}  —  {}: {} anchors above {:.2f}, {} hidden agents", scene.scenario_id(),
                  pred.model, positives.size(), threshold, obs.hidden_agents.size());
  const int step = obs.current_step;
  options.view_center = scene.ego().states[step].position();
  Picture picture(options);
  picture.Add(std::make_unique<MapLayer>(scene));
  picture.Add(std::make_unique<OcclusionLayer>(obs));
  std::vector<OccupancyPoint> occupancy;
  for (const AnchorPrediction& a : pred.anchors) occupancy.push_back({a.anchor, a.occupancy});
  picture.Add(std::make_unique<OccupancyLayer>(std::move(occupancy), anchor_spacing_m * 0.5));
  picture.Add(std::make_unique<AgentLayer>(scene, step, &obs));

  std::vector<TrajectoryPath> truth;
  for (const HiddenAgent& h : obs.hidden_agents) {
    const Track& track = scene.track(h.track_index);
    TrajectoryPath path;
    for (int t = step; t < scene.num_steps(); ++t) {
      if (!track.states[t].valid) break;
      path.points.push_back(track.states[t].position());
    }
    path.heading = track.states[step].heading;
    if (!path.points.empty()) truth.push_back(std::move(path));
  }
  picture.Add(std::make_unique<TrajectoryLayer>(std::move(truth), Color::Rgb(20, 20, 20),
                                                "hidden agent: true future", /*dashed=*/true));
  std::vector<TrajectoryPath> predicted;
  for (int index : positives) {
    const AnchorPrediction& a = pred.anchors[index];
    for (const PredictedMode& mode : a.modes) {
      TrajectoryPath path;
      path.points.push_back(a.position);
      path.points.insert(path.points.end(), mode.points.begin(), mode.points.end());
      path.weight = mode.probability;
      if (a.has_pose) path.heading = a.heading;
      predicted.push_back(std::move(path));
    }
  }
  picture.Add(std::make_unique<TrajectoryLayer>(
      std::move(predicted), Color::Rgb(30, 90, 220),
      fmt::format("predicted modes (occupancy > {:.2f})", threshold)));
  picture.Save(picture_path);
}

int RunPredict(const PredictFlags& flags) {
  CheckOutputFile(flags.out_path, {".json"});
  if (!flags.picture_path.empty()) CheckOutputFile(flags.picture_path, {".png", ".svg"});
  if (!(flags.threshold >= 0.0 && flags.threshold <= 1.0))
    throw std::runtime_error(fmt::format("--threshold {} must be in [0, 1]", flags.threshold));
  model::SetComputeThreads(flags.threads);
  model::TuneAllocatorForModel();
  const ObservationOptions observe = flags.observe.ToOptions();
  LearnedPredictorOptions options;
  options.checkpoint = flags.model_path;
  const LearnedPredictor predictor(options);
  const Scene scene = LoadSceneInput(flags.input, flags.input_flags.options);
  const Observation obs = Observe(scene, observe, flags.observe.seed);
  const auto start = std::chrono::steady_clock::now();
  const Prediction prediction = predictor.Predict(scene, obs);
  const double ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  WriteFileAtomically(flags.out_path, PredictionToJson(prediction));
  if (!flags.picture_path.empty())
    SavePredictionPicture(scene, obs, prediction, flags.threshold, observe.anchor_spacing_m,
                          flags.picture_path);
  std::printf("%s (%s, step %lld): %zu anchors, %zu above %.2f; %zu hidden agents; %.1f ms\n",
              scene.scenario_id().c_str(), prediction.model.c_str(),
              static_cast<long long>(predictor.trained_steps()), prediction.anchors.size(),
              prediction.Positives(flags.threshold).size(), flags.threshold,
              obs.hidden_agents.size(), ms);
  std::printf("wrote %s%s%s\n", flags.out_path.c_str(), flags.picture_path.empty() ? "" : ", ",
              flags.picture_path.c_str());
  return 0;
}

/// `occplan model info FILE...`: variant, size and parameters of configs or checkpoints.
int RunModelInfo(const std::vector<std::string>& files) {
  std::printf("%-46s %-14s %7s %7s %7s %12s %s\n", "file", "variant", "d_model", "layers", "modes",
              "parameters", "trained steps");
  for (const std::string& file : files) {
    const std::string ext = LowerExtension(file);
    std::string steps = "-";
    model::Informer network{nullptr};
    if (ext == ".yaml" || ext == ".yml") {
      network = model::Informer(model::LoadModelConfigYaml(file));
    } else {
      const train::InferenceModel loaded = train::LoadModelForInference(file);
      network = loaded.network;
      steps = std::to_string(loaded.step);
    }
    const model::ModelConfig& config = network->config();
    std::printf("%-46s %-14s %7lld %3lld+%-3lld %7lld %12lld %s\n", file.c_str(),
                model::VariantName(config.variant).c_str(), static_cast<long long>(config.d_model),
                static_cast<long long>(config.encoder_layers),
                static_cast<long long>(config.decoder_layers),
                static_cast<long long>(config.num_modes),
                static_cast<long long>(model::CountParameters(*network)), steps.c_str());
  }
  return 0;
}

}  // namespace

CLI::App* AddModelCommand(CLI::App& app, std::function<int()>* handler) {
  auto files = std::make_shared<std::vector<std::string>>();
  CLI::App* cmd = app.add_subcommand("model", "Inspect model configurations and checkpoints");
  cmd->require_subcommand(1);
  CLI::App* info = cmd->add_subcommand(
      "info", "Print variant, size and parameter count of configs (.yaml) or checkpoints (.pt)");
  info->add_option("FILE", *files, "configs/*.yaml or checkpoints")->required();
  info->callback([files, handler] { *handler = [files] { return RunModelInfo(*files); }; });
  return cmd;
}

CLI::App* AddPredictCommand(CLI::App& app, std::function<int()>* handler) {
  auto flags = std::make_shared<PredictFlags>();
  CLI::App* cmd = app.add_subcommand(
      "predict", "Predict hidden agents and their futures in one scene with a trained model");
  cmd->add_option("INPUT", flags->input, kInputHelp)->required();
  cmd->add_option("--model", flags->model_path, "Checkpoint written by occplan train (models/*.pt)")
      ->required();
  cmd->add_option("--out", flags->out_path, "Prediction JSON (scene frame, docs/predict.md)")
      ->required();
  cmd->add_option("--picture", flags->picture_path,
                  "Also draw occupancy and predicted trajectories (.png or .svg)");
  cmd->add_option("--threshold", flags->threshold,
                  "Occupancy above which an anchor counts as a predicted agent")
      ->capture_default_str();
  cmd->add_option("--threads", flags->threads, "CPU threads for the network")
      ->capture_default_str()
      ->check(kPositive);
  flags->observe.AddTo(cmd);
  flags->input_flags.AddTo(cmd);
  cmd->callback([flags, handler] { *handler = [flags] { return RunPredict(*flags); }; });
  return cmd;
}

}  // namespace occplan::cli

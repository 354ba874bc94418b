// ModelConfig: one description of a prediction-model run — the network's sizes, the loss and
// matching weights the trainer reads, and the training schedule — loadable from YAML.
//
// MatchInformer and SceneInformer are two values of this one struct (`variant`), built by the
// same network code (include/occplan/model/informer.h). Preset files live in configs/; see
// docs/model.md for their sizes and parameter counts.
//
// This header deliberately does not include LibTorch: the trainer, the CLI and the tests can read
// and write configurations without compiling against it.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace occplan::model {

/// Which model the configuration describes.
enum class Variant {
  /// The paper's model: 4-way class head (vehicle, pedestrian, cyclist, no-class), positional
  /// head (offset + heading), trajectories decoupled from the heading; trained with Hungarian
  /// matching.
  kMatchInformer,
  /// The baseline: 2-way occupancy head, trajectories as ego-frame offsets from the anchor;
  /// trained against fixed label anchors with class weights.
  kSceneInformer,
};

/// "matchinformer" or "sceneinformer".
std::string VariantName(Variant variant);
/// Inverse of VariantName; throws std::invalid_argument naming the text otherwise.
Variant ParseVariant(const std::string& name);

/// The optimisation schedule of one training run.
struct TrainConfig {
  std::int64_t steps = 20000;        ///< Optimiser steps in the run (>= 1).
  std::int64_t batch_size = 8;       ///< Scenes per optimiser step (>= 1).
  double lr_peak = 1e-4;             ///< AdamW learning rate at the end of the warm-up (> 0).
  std::int64_t warmup_steps = 1000;  ///< Linear warm-up from 0 to lr_peak, then linear decay to 0.
  double weight_decay = 0.01;        ///< AdamW decoupled weight decay (>= 0).
  double grad_clip_norm = 1.0;       ///< Global gradient-norm clip; 0 disables clipping (>= 0).
  std::int64_t validation_interval = 500;   ///< Steps between validation passes (>= 1).
  std::int64_t checkpoint_interval = 1000;  ///< Steps between checkpoints (>= 1).
  /// Seeds torch once per run: the initial weights and dropout. The training samples do not
  /// depend on it (they are keyed by split and index, docs/model-inputs.md), so a fine-tune
  /// (--init-from) with dropout 0 is the same for every seed.
  std::uint64_t seed = 23;
};

/// Sizes of the network plus the loss/matching settings of a run. Widths are numbers of units
/// (features); a list of widths names the hidden layers of an MLP, each followed by a ReLU, in
/// order from input to output (the output layer's width is implied by its consumer).
struct ModelConfig {
  /// Which model these settings describe (output heads, trajectory frame, loss).
  Variant variant = Variant::kMatchInformer;

  // --- Transformer -------------------------------------------------------------------------
  std::int64_t d_model = 64;  ///< Token width of encoder and decoder (divisible by heads).
  std::int64_t heads = 4;     ///< Attention heads per layer (>= 1).
  std::int64_t feedforward_width = 128;  ///< Hidden width of each layer's feed-forward block.
  std::int64_t encoder_layers = 2;  ///< Transformer encoder layers over agent + polyline tokens.
  std::int64_t decoder_layers = 2;  ///< Transformer decoder layers (anchor queries).
  double dropout = 0.1;             ///< Dropout inside the transformer layers, in [0, 1).

  // --- Scene encoding ------------------------------------------------------------------------
  /// Hidden widths of each per-type agent MLP (input: the flattened 11 x 11 history; output:
  /// d_model). SceneInformer: {512, 512, 512}.
  std::vector<std::int64_t> agent_mlp_hidden = {128, 128};
  /// Per-point fully connected widths of the polyline encoder (each Linear, LayerNorm, ReLU),
  /// applied before the masked max-pool over a polyline's points. SceneInformer: {64, 128, 1024}.
  std::vector<std::int64_t> polyline_point_widths = {32, 64};
  /// Hidden widths after the max-pool (each Linear, LayerNorm, ReLU), then a Linear to d_model.
  /// SceneInformer: {256}.
  std::vector<std::int64_t> polyline_pooled_hidden = {64};
  /// Hidden widths of the anchor-position MLP (input (x, y) in metres; output d_model), the
  /// decoder queries. SceneInformer: {256, 256, 256, 256}.
  std::vector<std::int64_t> anchor_mlp_hidden = {64, 64};

  // --- Heads on each decoded anchor token ----------------------------------------------------
  /// Width of the token MLP's output, the input of every head. SceneInformer: 512.
  std::int64_t token_mlp_width = 128;
  /// Hidden widths of the token MLP (d_model → ... → token_mlp_width). SceneInformer: {512, 512,
  /// 512}.
  std::vector<std::int64_t> token_mlp_hidden = {128};
  /// Hidden widths of the trajectory head (token → ... → num_modes x 40 x 2).
  /// SceneInformer: {1024, 1024, 1024}.
  std::vector<std::int64_t> trajectory_head_hidden = {256};
  /// Hidden widths of the mode-logit head (token → ... → num_modes). SceneInformer: {256, 256}.
  std::vector<std::int64_t> mode_head_hidden = {64};
  /// Hidden widths of the class / occupancy head (token → ... → 4 or 2 logits).
  /// SceneInformer: {128, 128}.
  std::vector<std::int64_t> class_head_hidden = {64};
  /// Hidden widths of MatchInformer's positional head (token → ... → Δx, Δy, sin θ, cos θ);
  /// unused by SceneInformer.
  std::vector<std::int64_t> position_head_hidden = {64};
  /// M, trajectory modes per anchor (>= 1). Both models are compared at the same M (6).
  std::int64_t num_modes = 6;
  /// MatchInformer only. true: the paper's eq. 1 — the head predicts local (x, y) displacements
  /// in the agent frame, rotated into the ego frame by the predicted heading and added to the
  /// predicted position. false ("w/o yaw"): the displacements are already in the ego frame and
  /// are added to the predicted position unrotated.
  bool heading_decoupling = true;
  /// true: every encoder token (agent and polyline) also gets the anchor MLP's encoding of its
  /// own position (an agent's last observed centre, a polyline's mean point) added, so that the
  /// anchor queries and the scene tokens share one position code and cross-attention can find
  /// "the token here" by a dot product (Anchor-/Conditional-DETR practice; docs/model.md).
  /// false: tokens carry positions only inside their raw features (occplan's first models).
  bool memory_position_encoding = false;

  // --- Loss and matching (read by the trainer) -----------------------------------------------
  /// MatchInformer only. false = the paper's "w/o traj" ablation: the trajectory term of eq. 8
  /// is dropped (the heads still exist and produce outputs).
  bool trajectory_loss = true;
  /// Matching cost weight of the L2 distance [1/m] between predicted and true position (eq. 5).
  double lambda_pos = 1.0;
  /// Matching cost weight of the predicted probability of the true class (eq. 5). With
  /// lambda_pos = 1 this is the distance [m] a fully confident prediction may sit from an agent
  /// and still beat an unconfident one on it (the paper's Fig. 3 shows 1 and 3).
  double lambda_class = 3.0;
  /// true: DETR's auxiliary decoding losses. The heads (shared weights) also read the tokens of
  /// every earlier decoder layer, each of those outputs gets its own Hungarian matching and the
  /// same loss, and the losses are summed (training only; inference reads the last layer). It
  /// trains every layer to predict, so each later layer can refine its predecessor's set and
  /// drop its duplicates through self-attention. false: the last layer alone is trained (the
  /// paper's text names no auxiliary losses; docs/model.md). Needs decoder_layers >= 2 to act.
  bool auxiliary_losses = false;
  double omega_class = 1.0;  ///< Weight ω1 of the class cross-entropy in eq. 8 (>= 0).
  double omega_pos = 1.0;  ///< Weight ω2 of the positional loss (MSE + 1 − cos) in eq. 8 (>= 0).
  double omega_traj = 1.0;  ///< Weight ω3 of the trajectory loss (mode CE + WTA MSE) (>= 0).
  /// Weight of the cross-entropy term of anchors matched to no-class, relative to matched ones,
  /// in (0, 1]. DETR's 0.1 is the default. The paper's loss weights both alike (1.0), but at
  /// the small presets' budget a 1.0 run predicted almost nothing (validation sensitivity 0.05,
  /// MCC@2m 0.07 against 0.26; docs/results.md), and 0.2 and 0.3 cut the positives but fell
  /// below SceneInformer's MCC. A weight w multiplies the odds the trained model gives "an
  /// agent is here" by about 1/w, so a smaller w means more positives.
  double no_class_weight = 0.1;
  /// SceneInformer only: cross-entropy class weights {free, occupied} (both > 0); the
  /// baseline's {1, 50}.
  std::vector<double> sceneinformer_class_weights = {1.0, 50.0};

  /// The optimisation schedule.
  TrainConfig train;
};

/// Throws std::invalid_argument naming the first field that breaks its rule and its value.
void ValidateModelConfig(const ModelConfig& config);

/// Copies the loss and matching settings (trajectory_loss, lambda_pos, lambda_class,
/// auxiliary_losses, the omegas, no_class_weight, sceneinformer_class_weights) of `from` into
/// `to`: the settings a fine-tune may change while keeping the network (TrainOptions::init_from).
void CopyLossSettings(const ModelConfig& from, ModelConfig* to);

/// Parses YAML text (keys as the field names above; `train:` a nested mapping; `variant:`
/// matchinformer | sceneinformer; width lists as sequences). Absent keys keep their defaults.
/// Strict: an unknown or repeated key, a wrong type or an out-of-range value throws
/// std::invalid_argument with "source_name:line: field ... value".
ModelConfig ParseModelConfigYaml(const std::string& yaml_text, const std::string& source_name);
/// Reads and parses a file (errors name the path); throws std::invalid_argument when unreadable
/// or when the file holds no setting at all (empty, or comments only: an emptied file).
ModelConfig LoadModelConfigYaml(const std::string& path);
/// Every field, as YAML that ParseModelConfigYaml reads back to an identical config.
std::string ModelConfigToYaml(const ModelConfig& config);

bool operator==(const TrainConfig& a, const TrainConfig& b);
bool operator==(const ModelConfig& a, const ModelConfig& b);
inline bool operator!=(const ModelConfig& a, const ModelConfig& b) {
  return !(a == b);
}

}  // namespace occplan::model

// The test helpers that need LibTorch and the model/train modules. Apart from test_utils.cc so
// that the LibTorch-free unit tests can be built with test_utils.cc alone (tests/sanitizers/).
#include "occplan/model/config.h"
#include "occplan/model/informer.h"
#include "occplan/train/checkpoint.h"
#include "test_utils.h"

namespace occplan::testing {

std::string SaveFreshCheckpoint(const std::string& preset, const std::string& path,
                                std::uint64_t seed) {
  torch::manual_seed(seed);
  const model::ModelConfig config =
      model::LoadModelConfigYaml(SourceDir() + "/configs/" + preset + ".yaml");
  model::Informer network(config);
  train::SaveCheckpoint(path, config, network, nullptr, {});
  return path;
}

model::ModelConfig TinyTrainingConfig() {
  model::ModelConfig c;
  c.variant = model::Variant::kMatchInformer;
  c.d_model = 16;
  c.heads = 2;
  c.feedforward_width = 32;
  c.encoder_layers = 1;
  c.decoder_layers = 1;
  c.dropout = 0.1;  // exercises the generator state on resume
  c.agent_mlp_hidden = {16};
  c.polyline_point_widths = {16};
  c.polyline_pooled_hidden = {16};
  c.anchor_mlp_hidden = {16};
  c.token_mlp_width = 32;
  c.token_mlp_hidden = {32};
  c.trajectory_head_hidden = {32};
  c.mode_head_hidden = {16};
  c.class_head_hidden = {16};
  c.position_head_hidden = {16};
  c.num_modes = 2;
  c.train.steps = 6;
  c.train.batch_size = 2;
  c.train.lr_peak = 1e-3;
  c.train.warmup_steps = 2;
  c.train.validation_interval = 3;
  c.train.checkpoint_interval = 100;
  c.train.seed = 5;
  return c;
}

}  // namespace occplan::testing

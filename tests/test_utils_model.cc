// The test helpers that need LibTorch and the model/train modules. Apart from test_utils.cc so
// that the LibTorch-free unit tests can be built with test_utils.cc alone (tests/sanitizers/).
#include "occplan/model/config.h"
#include "occplan/model/informer.h"
#include "occplan/train/checkpoint.h"
#include "test_utils.h"
#include "tiny_model_config.h"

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
  model::ModelConfig c = TinyModelArchitecture();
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

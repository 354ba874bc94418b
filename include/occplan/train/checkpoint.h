// Training checkpoints: one file holding everything a run needs to continue exactly where it
// stopped, or a predictor needs to run (docs/training.md, "Checkpoint format").
//
// The file is a LibTorch archive (torch::serialize::OutputArchive, a zip of tensors) with:
//   format_version  int     kCheckpointFormatVersion
//   config_yaml     string  ModelConfigToYaml of the model's configuration
//   step            int     optimiser steps completed
//   next_sample     int     index of the next training sample to draw
//   rng_state       tensor  torch's default CPU generator state (dropout)
//   model/...       tensors the module's parameters and buffers
//   optimizer/...   archive the optimiser state (absent in a model-only checkpoint)
// It is serialised to memory and written with WriteFileAtomically, so a reader never sees a
// partial file and a crash while saving keeps the previous checkpoint.
#pragma once

#include <torch/torch.h>

#include <cstdint>
#include <string>

#include "occplan/model/config.h"
#include "occplan/model/informer.h"

namespace occplan::train {

/// Version of the checkpoint layout above; a file with another version is refused.
inline constexpr std::int64_t kCheckpointFormatVersion = 1;

/// Where a training run stands.
struct TrainingProgress {
  std::int64_t step = 0;         ///< Optimiser steps completed (>= 0).
  std::int64_t next_sample = 0;  ///< Index (train split) of the next training sample (>= 0).
};

/// Writes a checkpoint of `model` (with `config`, which must be the configuration it was built
/// from), the optimiser state (when `optimizer` is not null), `progress` and torch's default
/// CPU generator state to `path`, atomically. Throws std::runtime_error naming the path when
/// it cannot be written.
void SaveCheckpoint(const std::string& path, const model::ModelConfig& config,
                    model::Informer& model, const torch::optim::Optimizer* optimizer,
                    const TrainingProgress& progress);

/// Reads the configuration stored in a checkpoint. Throws std::runtime_error naming the path
/// for a missing, unreadable, truncated or corrupt file, or another format version.
model::ModelConfig ReadCheckpointConfig(const std::string& path);

/// Loads a checkpoint into `model` (and `optimizer` when not null) and restores torch's
/// default CPU generator state; returns the stored progress. The stored configuration must
/// equal `config` in everything but the training schedule (`ModelConfig::train`), which a
/// resumed run may change; otherwise throws std::runtime_error naming the path and the first
/// differing settings ("checkpoint has d_model: 128, the model d_model: 64"). Also throws
/// std::runtime_error naming the path for every error ReadCheckpointConfig reports, for
/// missing tensors or tensors of the wrong shape, and when `optimizer` is given but the file
/// has no optimiser state.
TrainingProgress LoadCheckpoint(const std::string& path, const model::ModelConfig& config,
                                model::Informer& model, torch::optim::Optimizer* optimizer);

/// ReadCheckpointConfig on the bytes of a checkpoint file already read; `name` stands for the
/// file in messages.
model::ModelConfig ReadCheckpointConfigFromBytes(const std::string& bytes, const std::string& name);

/// LoadCheckpoint on the bytes of a checkpoint file already read (a distributed run reads rank
/// 0's file once and hands every rank the same bytes); `name` stands for the file in messages.
TrainingProgress LoadCheckpointFromBytes(const std::string& bytes, const std::string& name,
                                         const model::ModelConfig& config, model::Informer& model,
                                         torch::optim::Optimizer* optimizer);

/// A trained model ready for prediction.
struct InferenceModel {
  model::ModelConfig config;         ///< The configuration stored in the checkpoint.
  model::Informer network{nullptr};  ///< Built from `config`, weights loaded, eval mode.
  std::int64_t step = 0;             ///< Training steps the weights had seen.
};

/// Builds the model described by a checkpoint and loads its weights; the model is in eval mode
/// on the CPU. Does not touch torch's generator state. Errors as LoadCheckpoint.
InferenceModel LoadModelForInference(const std::string& path);

/// LoadModelForInference on the bytes of a checkpoint file already read; `name` stands for the
/// file in messages.
InferenceModel LoadModelForInferenceFromBytes(const std::string& bytes, const std::string& name);

}  // namespace occplan::train

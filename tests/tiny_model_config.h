// The smallest MatchInformer the training tests and tools/fault_injection use: a training step
// of about a tenth of a second on one thread. Header-only, because the fault-injection tool
// is not linked with the test helpers (they bring gtest).
#pragma once

#include "occplan/model/config.h"

namespace occplan::testing {

/// d_model 16, one encoder and one decoder layer, two modes, dropout 0.1 (so that the
/// generator state must survive a resume); training options left at their defaults.
inline model::ModelConfig TinyModelArchitecture() {
  model::ModelConfig c;
  c.variant = model::Variant::kMatchInformer;
  c.d_model = 16;
  c.heads = 2;
  c.feedforward_width = 32;
  c.encoder_layers = 1;
  c.decoder_layers = 1;
  c.dropout = 0.1;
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
  return c;
}

}  // namespace occplan::testing

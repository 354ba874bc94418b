// The MatchInformer / SceneInformer network (see include/occplan/model/informer.h).
#include "occplan/model/informer.h"

#include <dlfcn.h>

#include <cstdlib>
#include <limits>
#include <stdexcept>
#include <string>
#include <utility>

#include "occplan/model/features.h"
#include "occplan/scene/allocator.h"

namespace occplan::model {
namespace {

using torch::indexing::Slice;

constexpr int kAgentTypes = 3;  ///< vehicle, pedestrian, cyclist (other → vehicle).

std::string ShapeText(const torch::Tensor& t) {
  if (!t.defined()) return "an undefined tensor";
  std::string out = "[";
  for (int64_t i = 0; i < t.dim(); ++i) out += (i ? ", " : "") + std::to_string(t.size(i));
  return out + "] " + std::string(c10::toString(t.scalar_type()));
}

/// Throws naming `field` unless `t` has `dims` dimensions, the listed sizes (−1 = any) and dtype.
void CheckTensor(const torch::Tensor& t, const char* field, const std::vector<int64_t>& sizes,
                 c10::ScalarType dtype, const char* expected) {
  bool ok =
      t.defined() && t.dim() == static_cast<int64_t>(sizes.size()) && t.scalar_type() == dtype;
  for (std::size_t i = 0; ok && i < sizes.size(); ++i) {
    ok = sizes[i] < 0 || t.size(static_cast<int64_t>(i)) == sizes[i];
  }
  if (!ok) {
    throw std::invalid_argument(std::string("Informer::forward: SceneBatch.") + field +
                                ": expected " + expected + ", got " + ShapeText(t));
  }
}

void CheckBatch(const SceneBatch& b, c10::ScalarType real) {
  CheckTensor(b.anchors, "anchors", {-1, -1, 2}, real, "[B, N, 2] float");
  const int64_t batch = b.anchors.size(0);
  const int64_t anchors = b.anchors.size(1);
  CheckTensor(b.anchor_mask, "anchor_mask", {batch, anchors}, torch::kBool, "[B, N] bool");
  CheckTensor(b.agent_features, "agent_features", {batch, -1, kHistorySteps, kAgentStepFeatures},
              real, "[B, A, 11, 11] float");
  const int64_t agents = b.agent_features.size(1);
  CheckTensor(b.agent_type, "agent_type", {batch, agents}, torch::kLong, "[B, A] int64");
  CheckTensor(b.agent_mask, "agent_mask", {batch, agents}, torch::kBool, "[B, A] bool");
  CheckTensor(b.map_features, "map_features", {batch, -1, -1, kMapPointFeatures}, real,
              "[B, P, L, 10] float");
  const int64_t polylines = b.map_features.size(1);
  const int64_t points = b.map_features.size(2);
  CheckTensor(b.map_point_mask, "map_point_mask", {batch, polylines, points}, torch::kBool,
              "[B, P, L] bool");
  CheckTensor(b.map_mask, "map_mask", {batch, polylines}, torch::kBool, "[B, P] bool");
}

/// A key padding mask (true = padding) in which every sample keeps at least one key: a sample
/// whose keys are all padding gets key 0 back (its input is zeroed, so what it contributes does
/// not depend on the padding's content), so attention never normalises over an empty set.
torch::Tensor GuardFullyMasked(const torch::Tensor& padding) {
  const torch::Tensor all_padding = padding.all(1);
  torch::Tensor guarded = padding.clone();
  guarded.index_put_({Slice(), 0}, padding.select(1, 0).logical_and(all_padding.logical_not()));
  return guarded;
}

/// `padding` itself, or an undefined tensor when nothing is padded: attention then skips the
/// masking pass over its [B·heads, queries, keys] weights (identical result, less time).
torch::Tensor MaskOrNone(const torch::Tensor& padding) {
  return padding.any().item<bool>() ? padding : torch::Tensor();
}

/// x with the entries where `keep` [leading dims of x] is false set to zero.
torch::Tensor ZeroWhereNot(const torch::Tensor& x, const torch::Tensor& keep) {
  torch::Tensor mask = keep;
  while (mask.dim() < x.dim()) mask = mask.unsqueeze(-1);
  return x.masked_fill(mask.logical_not(), 0.0);
}

}  // namespace

// --- Mlp ------------------------------------------------------------------------------------

MlpImpl::MlpImpl(std::int64_t in_width, const std::vector<std::int64_t>& hidden,
                 std::int64_t out_width, bool normalize, bool activate_output)
    : activate_output_(activate_output) {
  std::vector<std::int64_t> widths = {in_width};
  widths.insert(widths.end(), hidden.begin(), hidden.end());
  widths.push_back(out_width);
  const std::size_t layers = widths.size() - 1;
  for (std::size_t i = 0; i < layers; ++i) {
    linears_.push_back(
        register_module("linear" + std::to_string(i), torch::nn::Linear(widths[i], widths[i + 1])));
    const bool activated = i + 1 < layers || activate_output;
    if (normalize && activated) {
      norms_.push_back(
          register_module("norm" + std::to_string(i),
                          torch::nn::LayerNorm(torch::nn::LayerNormOptions({widths[i + 1]}))));
    }
  }
}

torch::Tensor MlpImpl::forward(torch::Tensor x) {
  const std::size_t layers = linears_.size();
  for (std::size_t i = 0; i < layers; ++i) {
    x = linears_[i]->forward(x);
    if (i + 1 < layers || activate_output_) {
      if (!norms_.empty()) x = norms_[i]->forward(x);
      x = torch::relu(x);
    }
  }
  return x;
}

// --- Informer -------------------------------------------------------------------------------

InformerImpl::InformerImpl(const ModelConfig& config) : config_(config) {
  ValidateModelConfig(config_);
  const int64_t d = config_.d_model;
  const char* agent_names[kAgentTypes] = {"vehicle_mlp", "pedestrian_mlp", "cyclist_mlp"};
  for (const char* name : agent_names) {
    agent_mlps_.push_back(register_module(
        name, Mlp(kHistorySteps * kAgentStepFeatures, config_.agent_mlp_hidden, d)));
  }
  const std::vector<int64_t>& point = config_.polyline_point_widths;
  polyline_point_mlp_ = register_module(
      "polyline_point_mlp",
      Mlp(kMapPointFeatures, std::vector<int64_t>(point.begin(), point.end() - 1), point.back(),
          /*normalize=*/true, /*activate_output=*/true));
  polyline_pooled_mlp_ = register_module(
      "polyline_pooled_mlp", Mlp(point.back(), config_.polyline_pooled_hidden, d, true));
  anchor_mlp_ = register_module("anchor_mlp", Mlp(2, config_.anchor_mlp_hidden, d));

  encoder_ =
      register_module("encoder", torch::nn::TransformerEncoder(torch::nn::TransformerEncoderOptions(
                                     torch::nn::TransformerEncoderLayerOptions(d, config_.heads)
                                         .dim_feedforward(config_.feedforward_width)
                                         .dropout(config_.dropout),
                                     config_.encoder_layers)));
  decoder_ =
      register_module("decoder", torch::nn::TransformerDecoder(torch::nn::TransformerDecoderOptions(
                                     torch::nn::TransformerDecoderLayerOptions(d, config_.heads)
                                         .dim_feedforward(config_.feedforward_width)
                                         .dropout(config_.dropout),
                                     config_.decoder_layers)));

  const int64_t token = config_.token_mlp_width;
  const bool match = config_.variant == Variant::kMatchInformer;
  token_mlp_ = register_module("token_mlp", Mlp(d, config_.token_mlp_hidden, token));
  class_head_ =
      register_module("class_head", Mlp(token, config_.class_head_hidden, match ? kNumClasses : 2));
  if (match) {
    position_head_ = register_module("position_head", Mlp(token, config_.position_head_hidden, 4));
  }
  trajectory_head_ = register_module("trajectory_head", Mlp(token, config_.trajectory_head_hidden,
                                                            config_.num_modes * kFutureSteps * 2));
  mode_head_ =
      register_module("mode_head", Mlp(token, config_.mode_head_hidden, config_.num_modes));
}

std::pair<torch::Tensor, torch::Tensor> InformerImpl::EncodeScene(const SceneBatch& b) {
  const int64_t batch = b.anchors.size(0);
  const int64_t agents = b.agent_features.size(1);
  const int64_t d = config_.d_model;

  // Agents: one MLP per type on the flattened history, real agents only. Padding may hold
  // anything (NaN included): only masked copies reach any layer, or weight gradients turn NaN.
  const torch::Tensor real_agents = ZeroWhereNot(b.agent_features, b.agent_mask);
  const torch::Tensor history =
      real_agents.reshape({batch * agents, kHistorySteps * kAgentStepFeatures});
  const torch::Tensor type = b.agent_type.reshape({-1});
  const torch::Tensor real_agent = b.agent_mask.reshape({-1});
  torch::Tensor agent_tokens = torch::zeros({batch * agents, d}, history.options());
  for (int t = 0; t < kAgentTypes; ++t) {
    torch::Tensor of_type = t == 0 ? type.ne(1).logical_and(type.ne(2)) : type.eq(t);
    const torch::Tensor rows = of_type.logical_and(real_agent).nonzero().reshape({-1});
    if (rows.numel() == 0) continue;
    agent_tokens =
        agent_tokens.index_copy(0, rows, agent_mlps_[t]->forward(history.index_select(0, rows)));
  }
  agent_tokens = agent_tokens.reshape({batch, agents, d});
  if (config_.memory_position_encoding) {
    // The position code of the last observed centre (the current one when observed now).
    const torch::Tensor valid = real_agents.select(-1, kAgentValid);  // [B, A, H]
    const torch::Tensor order =
        torch::arange(1, kHistorySteps + 1, valid.options()).expand_as(valid);
    const torch::Tensor last = (valid * order).argmax(-1, /*keepdim=*/true);  // [B, A, 1]
    const torch::Tensor xy = real_agents.slice(-1, kAgentX, kAgentY + 1);   // [B, A, H, 2]
    const torch::Tensor agent_xy =
        xy.gather(2, last.unsqueeze(-1).expand({batch, agents, 1, 2})).squeeze(2);
    agent_tokens = agent_tokens + ZeroWhereNot(anchor_mlp_->forward(agent_xy), b.agent_mask);
  }

  // Polylines: per-point layers, masked max-pool over points, then the pooled layers.
  const int64_t polylines = b.map_features.size(1);
  torch::Tensor polyline_tokens;
  if (polylines == 0 || b.map_features.size(2) == 0) {
    polyline_tokens = torch::zeros({batch, polylines, d}, history.options());
  } else {
    const torch::Tensor points = ZeroWhereNot(b.map_features, b.map_point_mask);
    torch::Tensor per_point = polyline_point_mlp_->forward(points);  // [B, P, L, W]
    per_point = per_point.masked_fill(b.map_point_mask.logical_not().unsqueeze(-1),
                                      -std::numeric_limits<float>::infinity());
    torch::Tensor pooled = std::get<0>(per_point.max(2));  // [B, P, W]
    const torch::Tensor has_points = b.map_point_mask.any(2).logical_and(b.map_mask);
    pooled = torch::where(has_points.unsqueeze(-1), pooled, torch::zeros_like(pooled));
    polyline_tokens = ZeroWhereNot(polyline_pooled_mlp_->forward(pooled), b.map_mask);
    if (config_.memory_position_encoding) {
      // The position code of the mean of the real points.
      const torch::Tensor point_mask = b.map_point_mask.unsqueeze(-1).to(points.dtype());
      const torch::Tensor mean =
          points.slice(-1, kMapX, kMapY + 1).sum(2) / point_mask.sum(2).clamp_min(1.0);
      polyline_tokens = polyline_tokens + ZeroWhereNot(anchor_mlp_->forward(mean), b.map_mask);
    }
  }

  torch::Tensor tokens = torch::cat({agent_tokens, polyline_tokens}, 1);  // [B, S, D]
  torch::Tensor padding = torch::cat({b.agent_mask, b.map_mask}, 1).logical_not();
  if (tokens.size(1) == 0) {  // No agent or polyline slots at all: one zero padding token.
    tokens = torch::zeros({batch, 1, d}, tokens.options());
    padding = torch::ones({batch, 1}, padding.options());
  }
  padding = MaskOrNone(GuardFullyMasked(padding));
  const torch::Tensor memory =
      encoder_->forward(tokens.transpose(0, 1), /*src_mask=*/{}, padding).transpose(0, 1);
  return {memory, padding};
}

ModelOutput InformerImpl::forward(const SceneBatch& b) {
  CheckBatch(b, anchor_mlp_->parameters().front().scalar_type());
  const int64_t batch = b.anchors.size(0);
  const int64_t anchors_n = b.anchors.size(1);
  const auto [memory, memory_padding] = EncodeScene(b);

  const torch::Tensor anchors = ZeroWhereNot(b.anchors, b.anchor_mask);  // [B, N, 2]
  const torch::Tensor queries = ZeroWhereNot(anchor_mlp_->forward(anchors), b.anchor_mask);
  if (anchors_n == 0) {
    return Heads(torch::zeros({batch, 0, config_.d_model}, queries.options()), anchors);
  }
  // The decoder's layers one by one (what TransformerDecoder::forward does, with no final norm),
  // so that the auxiliary losses can read every layer's tokens.
  const torch::Tensor anchor_padding = MaskOrNone(GuardFullyMasked(b.anchor_mask.logical_not()));
  const bool auxiliary = is_training() && config_.auxiliary_losses;
  const torch::Tensor memory_t = memory.transpose(0, 1);
  torch::Tensor x = queries.transpose(0, 1);  // [N, B, D]
  std::vector<ModelOutput> earlier;
  const std::size_t layers = decoder_->layers->size();
  for (std::size_t i = 0; i < layers; ++i) {
    x = decoder_->layers[i]->as<torch::nn::TransformerDecoderLayer>()->forward(
        x, memory_t, /*tgt_mask=*/{}, /*memory_mask=*/{}, anchor_padding, memory_padding);
    if (auxiliary && i + 1 < layers) earlier.push_back(Heads(x.transpose(0, 1), anchors));
  }
  ModelOutput out = Heads(x.transpose(0, 1), anchors);
  out.auxiliary = std::move(earlier);
  return out;
}

ModelOutput InformerImpl::Heads(const torch::Tensor& decoded, const torch::Tensor& anchors) {
  const int64_t batch = decoded.size(0);
  const int64_t anchors_n = decoded.size(1);
  const int64_t modes = config_.num_modes;
  const torch::Tensor tokens = token_mlp_->forward(decoded);  // [B, N, token]

  ModelOutput out;
  out.class_logits = class_head_->forward(tokens);
  out.mode_logits = mode_head_->forward(tokens);
  const torch::Tensor displacements =
      trajectory_head_->forward(tokens).reshape({batch, anchors_n, modes, kFutureSteps, 2});
  if (config_.variant == Variant::kMatchInformer) {
    const torch::Tensor raw = position_head_->forward(tokens);  // Δx, Δy, sin θ, cos θ
    out.position = anchors + raw.slice(-1, 0, 2);
    out.heading = NormalizeHeading(torch::stack({raw.select(-1, 3), raw.select(-1, 2)}, -1));
    const torch::Tensor ego_frame = config_.heading_decoupling
                                        ? RotateLocalTrajectories(displacements, out.heading)
                                        : displacements;
    out.trajectories = out.position.unsqueeze(2).unsqueeze(3) + ego_frame;
  } else {
    out.position = anchors;
    out.heading = torch::stack({torch::ones({batch, anchors_n}, anchors.options()),
                                torch::zeros({batch, anchors_n}, anchors.options())},
                               -1);
    out.trajectories = anchors.unsqueeze(2).unsqueeze(3) + displacements;
  }
  return out;
}

torch::Tensor InformerImpl::RotateLocalTrajectories(const torch::Tensor& local,
                                                    const torch::Tensor& cos_sin) {
  if (local.dim() != cos_sin.dim() + 2 || local.size(-1) != 2 || cos_sin.size(-1) != 2) {
    throw std::invalid_argument(
        "RotateLocalTrajectories: expected local [..., M, T, 2] and cos_sin [..., 2], got " +
        ShapeText(local) + " and " + ShapeText(cos_sin));
  }
  for (int64_t i = 0; i + 1 < cos_sin.dim(); ++i) {
    if (local.size(i) != cos_sin.size(i)) {
      throw std::invalid_argument("RotateLocalTrajectories: leading sizes differ: " +
                                  ShapeText(local) + " vs " + ShapeText(cos_sin));
    }
  }
  const torch::Tensor c = cos_sin.select(-1, 0).unsqueeze(-1).unsqueeze(-1);  // [..., 1, 1]
  const torch::Tensor s = cos_sin.select(-1, 1).unsqueeze(-1).unsqueeze(-1);
  const torch::Tensor dx = local.select(-1, 0);  // [..., M, T]
  const torch::Tensor dy = local.select(-1, 1);
  return torch::stack({c * dx - s * dy, s * dx + c * dy}, -1);
}

torch::Tensor InformerImpl::NormalizeHeading(const torch::Tensor& raw_cos_sin) {
  constexpr double kMinSquaredNorm = 1e-6;  // |v| >= 1e-3
  const torch::Tensor squared = raw_cos_sin.square().sum(-1, /*keepdim=*/true);
  const torch::Tensor unit = raw_cos_sin * torch::rsqrt(squared.clamp_min(kMinSquaredNorm));
  torch::Tensor fallback = torch::zeros_like(raw_cos_sin);
  fallback.select(-1, 0).fill_(1.0);
  return torch::where(squared >= kMinSquaredNorm, unit, fallback);
}

std::int64_t CountParameters(const torch::nn::Module& module) {
  std::int64_t count = 0;
  for (const torch::Tensor& p : module.parameters(/*recurse=*/true)) count += p.numel();
  return count;
}

bool TuneAllocatorForModel() {
  // Attention buffers of several MB per pass: serve them from the heap (mmap threshold at glibc's
  // 64-bit maximum) and keep them there between passes.
  // Batch-size attention maps exceed glibc's largest mmap threshold (32 MiB): no mmap at all.
  return RetainFreedHeap(std::size_t{1} << 30, kNeverMmap);
}

int SetComputeThreads(int threads) {
  if (threads < 1) throw std::invalid_argument("threads must be >= 1, is " + std::to_string(threads));
  torch::set_num_threads(threads);
  // LibTorch's intra-op pool does not size OpenBLAS's own pool, which otherwise starts one
  // spinning thread per core and competes with it (docs/model.md).
  using SetThreads = void (*)(int);
  const auto openblas = reinterpret_cast<SetThreads>(dlsym(RTLD_DEFAULT, "openblas_set_num_threads"));
  if (openblas != nullptr) openblas(threads);
  return threads;
}

}  // namespace occplan::model

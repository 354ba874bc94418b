// The prediction network: MatchInformer and SceneInformer as two configurations of one LibTorch
// module (ModelConfig::variant picks the heads; see docs/model.md for sizes).
//
//   agents [B, A, 11, 11] ──► per-type MLP (vehicle / pedestrian / cyclist) ──┐
//   polylines [B, P, L, 10] ─► per-point FC, masked max-pool, FC ─────────────┴► encoder ─► memory
//   anchors [B, N, 2] ──────► anchor MLP ─► queries ─► decoder (self-attn, cross-attn to memory)
//                                                       └► token MLP ─► heads
//
// Heads: MatchInformer — 4 class logits (no-class last), position = anchor + (Δx, Δy), heading
// = normalised (cos θ, sin θ), M trajectory modes of 40 local displacements rotated by the
// heading and added to the position (eq. 1; or unrotated without heading decoupling), M mode
// logits. SceneInformer — 2 occupancy logits (free, occupied), position = anchor, heading =
// (1, 0), M modes as ego-frame offsets from the anchor, M mode logits.
//
// Padding never influences real outputs: padded agents, polylines, points and anchors are zeroed
// before use and masked out of every attention; a sample whose keys are all padding attends to
// one zeroed padding key instead of none (no NaN). Everything is in the ego frame (batch.h).
#pragma once

#include <torch/torch.h>

#include <cstdint>
#include <vector>

#include "occplan/model/batch.h"
#include "occplan/model/config.h"

namespace occplan::model {

/// A stack of Linear layers with a ReLU after each hidden one (widths in → hidden... → out).
/// `normalize`: a LayerNorm before each of those ReLUs. `activate_output`: the output layer is
/// followed by (LayerNorm and) ReLU too, as for the per-point layers before a max-pool.
class MlpImpl : public torch::nn::Module {
 public:
  MlpImpl(std::int64_t in_width, const std::vector<std::int64_t>& hidden, std::int64_t out_width,
          bool normalize = false, bool activate_output = false);
  /// Applies the layers to the last dimension of `x` ([..., in_width] → [..., out_width]).
  torch::Tensor forward(torch::Tensor x);

 private:
  std::vector<torch::nn::Linear> linears_;
  std::vector<torch::nn::LayerNorm> norms_;  ///< One per activated layer when normalising.
  bool activate_output_ = false;
};
TORCH_MODULE(Mlp);

/// The network. Construct from a validated ModelConfig (the constructor validates it).
class InformerImpl : public torch::nn::Module {
 public:
  explicit InformerImpl(const ModelConfig& config);

  /// Runs the model on a batch (ego frame). Shapes in ModelOutput (batch.h); C = 4 for
  /// MatchInformer, 2 for SceneInformer. Throws std::invalid_argument when the batch's shapes
  /// or dtypes do not match batch.h.
  ModelOutput forward(const SceneBatch& batch);

  /// Eq. 1: rotates local displacements `local` [..., M, T, 2] (agent frame: x forward, y left)
  /// by headings `cos_sin` [..., 2] = (cos θ, sin θ) into the ego frame:
  /// (c·dx − s·dy, s·dx + c·dy). Leading dimensions of the two must match.
  static torch::Tensor RotateLocalTrajectories(const torch::Tensor& local,
                                               const torch::Tensor& cos_sin);

  /// (cos, sin) from raw head outputs [..., 2] scaled onto the unit circle. Vectors shorter than
  /// 1e-3 (no usable direction) become (1, 0); the result has norm 1 within 1e-6 elsewhere.
  static torch::Tensor NormalizeHeading(const torch::Tensor& raw_cos_sin);

  const ModelConfig& config() const { return config_; }

 private:
  /// Encodes agents and polylines: returns memory [B, S, D] and its padding mask [B, S] (true =
  /// padding, LibTorch's convention), S = A + P.
  std::pair<torch::Tensor, torch::Tensor> EncodeScene(const SceneBatch& batch);

  /// The token MLP and the heads on decoded anchor tokens [B, N, D] (anchors [B, N, 2], padding
  /// zeroed): every ModelOutput field but `auxiliary`.
  ModelOutput Heads(const torch::Tensor& decoded, const torch::Tensor& anchors);

  ModelConfig config_;
  std::vector<Mlp> agent_mlps_;  ///< One per type: vehicle, pedestrian, cyclist.
  Mlp polyline_point_mlp_{nullptr};
  Mlp polyline_pooled_mlp_{nullptr};
  Mlp anchor_mlp_{nullptr};
  torch::nn::TransformerEncoder encoder_{nullptr};
  torch::nn::TransformerDecoder decoder_{nullptr};
  Mlp token_mlp_{nullptr};
  Mlp class_head_{nullptr};
  Mlp position_head_{nullptr};  ///< MatchInformer only.
  Mlp trajectory_head_{nullptr};
  Mlp mode_head_{nullptr};
};
TORCH_MODULE(Informer);

/// Number of scalar parameters of `module` and all its submodules (buffers excluded).
std::int64_t CountParameters(const torch::nn::Module& module);

/// Opt-in allocator tuning for programs that run the network many times (inference loops,
/// training, benchmarks). With glibc's defaults every forward pass gets its multi-megabyte
/// attention buffers as fresh pages from the kernel and returns them afterwards; the page faults
/// cost more than the arithmetic (small preset, one scene: about 73 ms → 21 ms, docs/model.md).
/// Sets mallopt M_MMAP_THRESHOLD = 32 MiB (glibc's maximum) and M_TRIM_THRESHOLD = 1 GiB, so
/// freed buffers stay in the process for reuse. Process-wide, through occplan::RetainFreedHeap
/// (include/occplan/scene/allocator.h), which never lowers a setting: it combines with
/// TuneAllocatorForSceneGeneration in either order. Does nothing and returns false when the
/// user set glibc's allocator variables or the C library is not glibc; true when applied.
bool TuneAllocatorForModel();

/// Runs the network on `threads` CPU threads: LibTorch's intra-op pool and, when LibTorch uses
/// OpenBLAS, OpenBLAS's own pool too (left alone, it spins one thread per core against LibTorch's,
/// 1.3-2x slower on two cores, docs/model.md). Throws std::invalid_argument when `threads` < 1.
/// Returns `threads`.
int SetComputeThreads(int threads);

}  // namespace occplan::model

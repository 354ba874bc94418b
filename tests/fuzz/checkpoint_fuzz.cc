// Fuzz target for the checkpoint loader: the input bytes are read as a checkpoint file (a
// LibTorch archive, include/occplan/train/checkpoint.h), from memory, one of three ways, chosen
// by the input's CRC-32 (opening an archive takes LibTorch tens of milliseconds, so each input
// is opened at most twice):
//   - LoadCheckpointFromBytes into a tiny network (kFuzzConfig) without an optimiser, the way
//     a fine-tuning run loads weights (configuration check, weights, generator state);
//   - the same with the network's AdamW optimiser, the way a resumed training run loads;
//   - ReadCheckpointConfigFromBytes (what `occplan predict` and the evaluator read first), then
//     LoadModelForInferenceFromBytes (what the learned predictors load) when the stored
//     configuration is kFuzzConfig's network: any other valid configuration builds a network of
//     that size, which for the large presets takes seconds and hundreds of megabytes, and is not
//     a property of the reader.
// Each input is tried twice: as it is, and with the CRC-32 of every zip entry recomputed
// (WithFixedCrcs), so that mutations inside the records (the pickles, the tensor data) reach
// LibTorch's unpickler instead of stopping at occplan's CRC check.
// The library documents std::runtime_error naming the file for every bad checkpoint; it is
// caught here. Anything else (a crash, a sanitizer report, any other exception escaping) is a
// bug. LibTorch itself is not instrumented (Debian's build); the sanitizers check occplan's code
// and what it hands to LibTorch.
//
// Seeds: tests/fuzz/corpus/checkpoint/, written by this program: run it with the environment
// variable OCCPLAN_FUZZ_WRITE_CHECKPOINT_SEEDS=<directory> and it writes the valid seeds
// (model_only.pt, with_optimizer.pt) there and exits. The invalid seeds are edits of those.
// With OCCPLAN_FUZZ_VERBOSE=1 in the environment every refusal is printed (for triage).
// Built with -DOCCPLAN_FUZZ_STANDALONE_MAIN the file has its own main() that runs the target
// once per file named on the command line (to replay a corpus without libFuzzer).
#include <torch/torch.h>

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <iostream>
#include <memory>
#include <stdexcept>
#include <string>

#include "occplan/model/config.h"
#include "occplan/model/informer.h"
#include "occplan/train/checkpoint.h"
#include "train/archive_framing.h"

namespace {

/// The smallest network of each part: a checkpoint of it is a few tens of kilobytes, and loading
/// it is fast enough to fuzz.
occplan::model::ModelConfig FuzzConfig() {
  occplan::model::ModelConfig c;
  c.variant = occplan::model::Variant::kMatchInformer;
  c.d_model = 4;
  c.heads = 1;
  c.feedforward_width = 4;
  c.encoder_layers = 1;
  c.decoder_layers = 1;
  c.dropout = 0.1;  // the generator state matters
  c.agent_mlp_hidden = {};
  c.polyline_point_widths = {4};
  c.polyline_pooled_hidden = {};
  c.anchor_mlp_hidden = {};
  c.token_mlp_width = 4;
  c.token_mlp_hidden = {};
  c.trajectory_head_hidden = {};
  c.mode_head_hidden = {};
  c.class_head_hidden = {};
  c.position_head_hidden = {};
  c.num_modes = 1;
  return c;
}

/// The network configuration without the training schedule, for comparisons.
occplan::model::ModelConfig Network(occplan::model::ModelConfig config) {
  config.train = occplan::model::TrainConfig{};
  return config;
}

struct Target {
  occplan::model::ModelConfig config = FuzzConfig();
  occplan::model::Informer network{config};
  std::unique_ptr<torch::optim::AdamW> optimizer;

  Target() {
    // As train::MakeOptimizer builds it.
    optimizer = std::make_unique<torch::optim::AdamW>(
        network->parameters(),
        torch::optim::AdamWOptions(config.train.lr_peak).weight_decay(config.train.weight_decay));
  }
};

Target* target = nullptr;
bool verbose = false;

void Refused(const char* what, const std::exception& e) {
  if (verbose) std::cerr << what << ": " << e.what() << "\n";
}

/// The little-endian number of `width` bytes at `at` of `bytes` (the caller checks the bounds).
std::uint64_t Le(const std::string& bytes, std::size_t at, int width) {
  std::uint64_t value = 0;
  for (int i = width - 1; i >= 0; --i)
    value = (value << 8) | static_cast<unsigned char>(bytes[at + static_cast<std::size_t>(i)]);
  return value;
}

/// `bytes` with the CRC-32 in every zip central directory header of a stored entry whose data
/// lies in the file set to the CRC-32 of that data.
std::string WithFixedCrcs(std::string bytes) {
  const std::string signature = "PK\x01\x02";
  for (std::size_t at = bytes.find(signature); at != std::string::npos && at + 46 <= bytes.size();
       at = bytes.find(signature, at + 4)) {
    if (Le(bytes, at + 10, 2) != 0) continue;  // deflated (LibTorch's code records)
    const std::uint64_t size = Le(bytes, at + 20, 4);
    const std::uint64_t local = Le(bytes, at + 42, 4);
    if (local + 30 > bytes.size()) continue;
    const std::uint64_t data = local + 30 + Le(bytes, local + 26, 2) + Le(bytes, local + 28, 2);
    if (data > bytes.size() || size > bytes.size() - data) continue;
    const std::uint32_t crc = occplan::train::Crc32(bytes.data() + data, size);
    for (int k = 0; k < 4; ++k) bytes[at + 16 + k] = static_cast<char>((crc >> (8 * k)) & 0xFF);
  }
  return bytes;
}

/// Writes the valid seeds into `dir`: the fresh network alone, and after one optimiser step with
/// its optimiser state.
void WriteSeeds(const std::string& dir) {
  torch::manual_seed(3);
  Target t;
  occplan::train::SaveCheckpoint(dir + "/model_only.pt", t.config, t.network, nullptr, {0, 0});
  for (auto& p : t.network->parameters()) p.mutable_grad() = torch::ones_like(p);
  t.optimizer->step();
  occplan::train::SaveCheckpoint(dir + "/with_optimizer.pt", t.config, t.network, t.optimizer.get(),
                                 {1, 2});
}

/// Reads `bytes` one of the three ways the file header lists.
void Load(const std::string& bytes) {
  const std::uint32_t way = occplan::train::Crc32(bytes.data(), bytes.size()) % 3;
  if (way < 2) {
    try {
      occplan::train::LoadCheckpointFromBytes(bytes, "fuzz.pt", target->config, target->network,
                                              way == 0 ? nullptr : target->optimizer.get());
    } catch (const std::runtime_error& e) {
      Refused("LoadCheckpointFromBytes", e);
      // Documented: not a readable checkpoint, a damaged header, another network, missing or
      // misshapen tensors, no optimiser state.
    }
    return;
  }
  occplan::model::ModelConfig stored;
  try {
    stored = occplan::train::ReadCheckpointConfigFromBytes(bytes, "fuzz.pt");
  } catch (const std::runtime_error& e) {
    Refused("ReadCheckpointConfigFromBytes", e);
    return;  // Documented: not a readable checkpoint, or a damaged header.
  }
  if (!(Network(stored) == Network(target->config))) return;
  try {
    const occplan::train::InferenceModel loaded =
        occplan::train::LoadModelForInferenceFromBytes(bytes, "fuzz.pt");
    if (!(Network(loaded.config) == Network(target->config))) std::abort();
  } catch (const std::runtime_error& e) {
    Refused("LoadModelForInferenceFromBytes", e);
    // Documented: as LoadCheckpoint.
  }
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  torch::set_num_threads(1);
  if (const char* dir = std::getenv("OCCPLAN_FUZZ_WRITE_CHECKPOINT_SEEDS")) {
    WriteSeeds(dir);
    std::cout << "wrote the checkpoint seeds to " << dir << "\n";
    std::exit(0);
  }
  verbose = std::getenv("OCCPLAN_FUZZ_VERBOSE") != nullptr;
  target = new Target;  // Lives for the whole run.
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  Load(bytes);
  const std::string fixed = WithFixedCrcs(bytes);
  if (fixed != bytes) Load(fixed);
  return 0;
}

#ifdef OCCPLAN_FUZZ_STANDALONE_MAIN
// The standalone main() below does not call LLVMFuzzerInitialize.
namespace {
const int initialized = LLVMFuzzerInitialize(nullptr, nullptr);
}  // namespace
#endif

#include "standalone_main.h"

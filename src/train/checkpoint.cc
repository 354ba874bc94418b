#include "occplan/train/checkpoint.h"

#include <ATen/CPUGeneratorImpl.h>

#include <filesystem>
#include <mutex>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "occplan/scene/atomic_file.h"
#include "archive_framing.h"

namespace occplan::train {
namespace {

/// Archive keys (see the layout in checkpoint.h).
constexpr const char* kVersionKey = "format_version";
constexpr const char* kConfigKey = "config_yaml";
constexpr const char* kStepKey = "step";
constexpr const char* kNextSampleKey = "next_sample";
constexpr const char* kRngKey = "rng_state";
constexpr const char* kModelKey = "model";
constexpr const char* kOptimizerKey = "optimizer";
constexpr const char* kNamesKey = "names";

[[noreturn]] void Fail(const std::string& path, const std::string& what) {
  throw std::runtime_error("checkpoint " + path + ": " + what);
}

/// The first line of an exception message (LibTorch appends backtraces).
std::string FirstLine(const std::string& text) {
  return text.substr(0, text.find('\n'));
}

/// Every parameter then every buffer of `module`, as (name, tensor), in registration order.
std::vector<std::pair<std::string, torch::Tensor>> NamedTensors(const torch::nn::Module& module) {
  std::vector<std::pair<std::string, torch::Tensor>> named;
  for (const auto& p : module.named_parameters(/*recurse=*/true))
    named.emplace_back("parameter " + p.key(), p.value());
  for (const auto& b : module.named_buffers(/*recurse=*/true))
    named.emplace_back("buffer " + b.key(), b.value());
  return named;
}

std::string ShapeText(const torch::Tensor& t) {
  std::string text = "[";
  for (int64_t d = 0; d < t.dim(); ++d) text += (d ? ", " : "") + std::to_string(t.size(d));
  return text + "]";
}

/// The network part of a configuration as YAML lines (the training schedule left out).
std::vector<std::string> NetworkYamlLines(model::ModelConfig config) {
  config.train = model::TrainConfig{};
  std::vector<std::string> lines;
  std::istringstream in(model::ModelConfigToYaml(config));
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

/// An opened checkpoint archive with its header fields checked.
struct OpenedCheckpoint {
  torch::serialize::InputArchive archive;
  model::ModelConfig config;
  TrainingProgress progress;
};

/// Reads and checks the header of the checkpoint held in `bytes` (read from `path`).
OpenedCheckpoint OpenBytes(const std::string& bytes, const std::string& path) {
  OpenedCheckpoint opened;
  try {
    // LibTorch's reader is not safe on every damaged archive (archive_framing.h).
    CheckArchiveFraming(bytes);
  } catch (const std::exception& e) {
    Fail(path,
         std::string("not a readable checkpoint archive (truncated or corrupt?): ") + e.what());
  }
  try {
    opened.archive.load_from(bytes.data(), bytes.size());
  } catch (const std::exception& e) {
    Fail(path, "not a readable checkpoint archive (truncated or corrupt?): " + FirstLine(e.what()));
  }
  c10::IValue value;
  try {
    opened.archive.read(kVersionKey, value);
  } catch (const std::exception& e) {
    Fail(path, "no format_version entry: not an occplan checkpoint");
  }
  if (!value.isInt() || value.toInt() != kCheckpointFormatVersion) {
    Fail(path, "format version " + (value.isInt() ? std::to_string(value.toInt()) : "?") +
                   ", this build reads version " + std::to_string(kCheckpointFormatVersion));
  }
  try {
    opened.archive.read(kConfigKey, value);
    const std::string yaml = value.toStringRef();
    opened.archive.read(kStepKey, value);
    opened.progress.step = value.toInt();
    opened.archive.read(kNextSampleKey, value);
    opened.progress.next_sample = value.toInt();
    opened.config = model::ParseModelConfigYaml(yaml, path + " (stored config)");
  } catch (const std::exception& e) {
    Fail(path, "damaged header: " + FirstLine(e.what()));
  }
  if (opened.progress.step < 0 || opened.progress.next_sample < 0)
    Fail(path, "negative step or sample index in the header");
  return opened;
}

/// Reads and checks the header of the checkpoint at `path` (see checkpoint.h for the errors).
OpenedCheckpoint Open(const std::string& path) {
  if (!std::filesystem::exists(path)) Fail(path, "file does not exist");
  std::string bytes;
  try {
    bytes = ReadWholeFile(path);
  } catch (const std::exception& e) {
    Fail(path, std::string("cannot be read: ") + e.what());
  }
  return OpenBytes(bytes, path);
}

/// LoadCheckpoint's work on an opened checkpoint.
TrainingProgress Load(OpenedCheckpoint& opened, const std::string& path,
                      const model::ModelConfig& config, model::Informer& model,
                      torch::optim::Optimizer* optimizer);

/// Throws naming the first differing network settings when `stored` and `wanted` differ in
/// anything but the training schedule.
void CheckSameNetwork(const std::string& path, const model::ModelConfig& stored,
                      const model::ModelConfig& wanted) {
  const std::vector<std::string> a = NetworkYamlLines(stored), b = NetworkYamlLines(wanted);
  std::string differences;
  int count = 0;
  for (std::size_t i = 0; i < std::max(a.size(), b.size()) && count < 3; ++i) {
    const std::string left = i < a.size() ? a[i] : "(nothing)";
    const std::string right = i < b.size() ? b[i] : "(nothing)";
    if (left == right) continue;
    differences += (count ? "; " : "") + std::string("checkpoint has '") + left + "', the model '" +
                   right + "'";
    ++count;
  }
  if (count > 0)
    Fail(path, "configuration does not match the model (another preset?): " + differences);
}

/// Copies the stored tensors into `module` after checking names and shapes.
void LoadTensors(const std::string& path, torch::serialize::InputArchive& archive,
                 torch::nn::Module& module) {
  torch::serialize::InputArchive tensors;
  c10::IValue names_value;
  try {
    archive.read(kModelKey, tensors);
    tensors.read(kNamesKey, names_value);
  } catch (const std::exception& e) {
    Fail(path, "no model weights: " + FirstLine(e.what()));
  }
  if (!names_value.isString()) Fail(path, "the model's tensor names are not text");
  const auto named = NamedTensors(module);
  std::vector<std::string> stored_names;
  {
    std::istringstream in(names_value.toStringRef());
    for (std::string line; std::getline(in, line);) stored_names.push_back(line);
  }
  if (stored_names.size() != named.size()) {
    Fail(path, "holds " + std::to_string(stored_names.size()) + " tensors, the model has " +
                   std::to_string(named.size()));
  }
  torch::NoGradGuard no_grad;
  for (std::size_t i = 0; i < named.size(); ++i) {
    if (stored_names[i] != named[i].first)
      Fail(path, "tensor " + std::to_string(i) + " is " + stored_names[i] + ", the model's " +
                     named[i].first);
    torch::Tensor stored;
    try {
      tensors.read("t" + std::to_string(i), stored);
    } catch (const std::exception& e) {
      Fail(path, "missing " + named[i].first + ": " + FirstLine(e.what()));
    }
    if (!stored.sizes().equals(named[i].second.sizes()))
      Fail(path, named[i].first + " has shape " + ShapeText(stored) + ", the model's " +
                     ShapeText(named[i].second));
    named[i].second.copy_(stored);
  }
}

}  // namespace

void SaveCheckpoint(const std::string& path, const model::ModelConfig& config,
                    model::Informer& model, const torch::optim::Optimizer* optimizer,
                    const TrainingProgress& progress) {
  torch::serialize::OutputArchive archive;
  archive.write(kVersionKey, c10::IValue(kCheckpointFormatVersion));
  archive.write(kConfigKey, c10::IValue(model::ModelConfigToYaml(config)));
  archive.write(kStepKey, c10::IValue(progress.step));
  archive.write(kNextSampleKey, c10::IValue(progress.next_sample));
  {
    at::Generator generator = at::detail::getDefaultCPUGenerator();
    std::lock_guard<std::mutex> lock(generator.mutex());
    archive.write(kRngKey, generator.get_state());
  }
  torch::serialize::OutputArchive tensors;
  std::string names;
  const auto named = NamedTensors(*model);
  for (std::size_t i = 0; i < named.size(); ++i) {
    names += named[i].first + "\n";
    tensors.write("t" + std::to_string(i), named[i].second.detach().to(torch::kCPU));
  }
  tensors.write(kNamesKey, c10::IValue(names));
  archive.write(kModelKey, tensors);
  if (optimizer != nullptr) {
    torch::serialize::OutputArchive optimizer_archive;
    optimizer->save(optimizer_archive);
    archive.write(kOptimizerKey, optimizer_archive);
  }
  std::ostringstream bytes;
  try {
    archive.save_to(bytes);
  } catch (const std::exception& e) {
    Fail(path, "cannot be serialised: " + FirstLine(e.what()));
  }
  WriteFileAtomically(path, bytes.str());
}

model::ModelConfig ReadCheckpointConfig(const std::string& path) {
  return Open(path).config;
}

model::ModelConfig ReadCheckpointConfigFromBytes(const std::string& bytes,
                                                const std::string& name) {
  return OpenBytes(bytes, name).config;
}

TrainingProgress LoadCheckpoint(const std::string& path, const model::ModelConfig& config,
                                model::Informer& model, torch::optim::Optimizer* optimizer) {
  OpenedCheckpoint opened = Open(path);
  return Load(opened, path, config, model, optimizer);
}

TrainingProgress LoadCheckpointFromBytes(const std::string& bytes, const std::string& name,
                                         const model::ModelConfig& config, model::Informer& model,
                                         torch::optim::Optimizer* optimizer) {
  OpenedCheckpoint opened = OpenBytes(bytes, name);
  return Load(opened, name, config, model, optimizer);
}

namespace {

TrainingProgress Load(OpenedCheckpoint& opened, const std::string& path,
                      const model::ModelConfig& config, model::Informer& model,
                      torch::optim::Optimizer* optimizer) {
  CheckSameNetwork(path, opened.config, config);
  torch::Tensor rng_state;
  try {
    opened.archive.read(kRngKey, rng_state);
  } catch (const std::exception& e) {
    Fail(path, "no generator state: " + FirstLine(e.what()));
  }
  LoadTensors(path, opened.archive, *model);
  if (optimizer != nullptr) {
    torch::serialize::InputArchive optimizer_archive;
    if (!opened.archive.try_read(kOptimizerKey, optimizer_archive))
      Fail(path, "has no optimiser state (a model-only checkpoint cannot resume training)");
    try {
      optimizer->load(optimizer_archive);
    } catch (const std::exception& e) {
      Fail(path, "optimiser state does not fit: " + FirstLine(e.what()));
    }
  }
  try {
    at::Generator generator = at::detail::getDefaultCPUGenerator();
    std::lock_guard<std::mutex> lock(generator.mutex());
    generator.set_state(rng_state);
  } catch (const std::exception& e) {
    Fail(path, "bad generator state: " + FirstLine(e.what()));
  }
  return opened.progress;
}

/// LoadModelForInference's work on an opened checkpoint.
InferenceModel LoadForInference(OpenedCheckpoint& opened, const std::string& path) {
  InferenceModel result;
  result.config = opened.config;
  // Building the network draws initial weights from torch's generator: put its state back.
  at::Generator generator = at::detail::getDefaultCPUGenerator();
  torch::Tensor saved_state;
  {
    std::lock_guard<std::mutex> lock(generator.mutex());
    saved_state = generator.get_state();
  }
  try {
    result.network = model::Informer(opened.config);
  } catch (const std::exception& e) {
    Fail(path, "stored configuration cannot build a model: " + FirstLine(e.what()));
  }
  {
    std::lock_guard<std::mutex> lock(generator.mutex());
    generator.set_state(saved_state);
  }
  LoadTensors(path, opened.archive, *result.network);
  result.network->eval();
  result.step = opened.progress.step;
  return result;
}

}  // namespace

InferenceModel LoadModelForInference(const std::string& path) {
  OpenedCheckpoint opened = Open(path);
  return LoadForInference(opened, path);
}

InferenceModel LoadModelForInferenceFromBytes(const std::string& bytes, const std::string& name) {
  OpenedCheckpoint opened = OpenBytes(bytes, name);
  return LoadForInference(opened, name);
}

}  // namespace occplan::train

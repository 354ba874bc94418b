// SampleSource and MakeBatch: indexed, reproducible samples for training and evaluation.
#include "occplan/train/dataset.h"

#include <algorithm>
#include <cmath>
#include <exception>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <utility>

#include "occplan/scenario/layout.h"

namespace occplan::train {
namespace {

constexpr std::uint64_t kGolden = 0x9E3779B97F4A7C15ULL;
constexpr std::uint64_t kBillion = 1000000000ULL;
constexpr std::int64_t kEvaluationSplitSize = 1000000;

std::string IndexError(Split split, std::int64_t index) {
  const SeedRange range = SplitSeedRange(split);
  return std::string("sample index ") + std::to_string(index) + " is outside the " +
         SplitName(split) + " split [0, " + std::to_string(range.size) + ")";
}

}  // namespace

const char* SplitName(Split split) {
  switch (split) {
    case Split::kTrain:
      return "train";
    case Split::kValidation:
      return "validation";
    case Split::kTest:
      return "test";
  }
  return "unknown";
}

SeedRange SplitSeedRange(Split split) {
  switch (split) {
    case Split::kTrain:
      return {0, static_cast<std::int64_t>(kBillion)};
    case Split::kValidation:
      return {kBillion, kEvaluationSplitSize};
    case Split::kTest:
      return {2 * kBillion, kEvaluationSplitSize};
  }
  throw std::invalid_argument("SplitSeedRange: unknown split " +
                              std::to_string(static_cast<int>(split)));
}

std::uint64_t SplitMix64(std::uint64_t x) {
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ULL;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBULL;
  return x ^ (x >> 31);
}

SampleDraw DrawSample(Split split, std::int64_t index) {
  const SeedRange range = SplitSeedRange(split);
  if (index < 0 || index >= range.size)
    throw std::out_of_range("DrawSample: " + IndexError(split, index));
  SampleDraw draw;
  draw.key = range.begin + static_cast<std::uint64_t>(index);
  draw.level_draw = SplitMix64(draw.key + kGolden);
  draw.observation_seed = SplitMix64(draw.key + 2 * kGolden);
  return draw;
}

void ValidateDataOptions(const DataOptions& options) {
  if (options.occlusion_levels.empty()) {
    throw std::invalid_argument("DataOptions.occlusion_levels is empty: give at least one level");
  }
  for (std::size_t k = 0; k < options.occlusion_levels.size(); ++k) {
    const double level = options.occlusion_levels[k];
    if (!std::isfinite(level) || level < 0.0 || level > 1.0) {
      std::ostringstream message;
      message << "DataOptions.occlusion_levels[" << k << "] = " << level << ": must be in [0, 1]";
      throw std::invalid_argument(message.str());
    }
  }
  if (options.source == DataOptions::Source::kWomd && options.womd_files.empty()) {
    throw std::invalid_argument(
        "DataOptions.womd_files is empty: the WOMD source needs at least one file or glob");
  }
  if (options.source == DataOptions::Source::kGenerated)
    ValidateGeneratorOptions(options.generator);
  ObservationOptions observation = options.observation;
  observation.occlusion_level = options.occlusion_levels.front();
  ValidateObservationOptions(observation);
  model::ValidateFeatureOptions(options.features);
}

SampleSource::SampleSource(Split split, DataOptions options)
    : split_(split), options_(std::move(options)) {
  SplitSeedRange(split_);  // rejects an unknown split
  ValidateDataOptions(options_);
  if (options_.source == DataOptions::Source::kGenerated) {
    TuneAllocatorForSceneGeneration();  // a data pipeline builds scenes by the thousand
  }
  if (options_.source == DataOptions::Source::kWomd) {
    womd_scenes_ = LoadWomdScenes(options_.womd_files, options_.womd_convert,
                                  options_.womd_skip_bad, &womd_report_);
    if (womd_scenes_.empty()) {
      std::string files;
      for (const std::string& f : options_.womd_files) files += (files.empty() ? "" : ", ") + f;
      // Skipped records (skip-bad mode) say why: name the first.
      const std::string why =
          womd_report_.errors.empty()
              ? ""
              : " (" + std::to_string(womd_report_.errors.size()) +
                    " record(s) skipped; first: " + womd_report_.errors.front() + ")";
      throw std::invalid_argument("SampleSource: no WOMD scene could be loaded from " + files +
                                  why);
    }
  }
}

std::int64_t SampleSource::num_scenes() const {
  if (options_.source == DataOptions::Source::kWomd) {
    return static_cast<std::int64_t>(womd_scenes_.size());
  }
  return SplitSeedRange(split_).size;
}

Scene SampleSource::SceneFor(std::int64_t index) const {
  const SampleDraw draw = DrawSample(split_, index);
  if (options_.source == DataOptions::Source::kWomd) {
    return womd_scenes_[static_cast<std::size_t>(index) % womd_scenes_.size()];
  }
  return GenerateScene(options_.generator, draw.key);
}

Example SampleSource::Get(std::int64_t index) const {
  if (index < 0 || index >= SplitSeedRange(split_).size) {
    throw std::out_of_range("SampleSource::Get: " + IndexError(split_, index));
  }
  const SampleDraw draw = DrawSample(split_, index);
  const bool womd = options_.source == DataOptions::Source::kWomd;
  const std::uint64_t scene_seed =
      womd ? static_cast<std::uint64_t>(index) % womd_scenes_.size() : draw.key;
  try {
    const Scene scene =
        womd ? womd_scenes_[scene_seed] : GenerateScene(options_.generator, draw.key);
    ObservationOptions observation = options_.observation;
    observation.occlusion_level =
        options_.occlusion_levels[draw.level_draw % options_.occlusion_levels.size()];
    const Observation seen = Observe(scene, observation, draw.observation_seed);
    Example example;
    example.input = model::MakeSceneSample(scene, seen, options_.features);
    example.targets = model::MakeSampleTargets(scene, seen, example.input);
    example.occlusion_level = observation.occlusion_level;
    example.scene_seed = scene_seed;
    return example;
  } catch (const std::exception& e) {
    throw std::runtime_error(std::string("SampleSource::Get: ") + SplitName(split_) + " sample " +
                             std::to_string(index) + (womd ? " (WOMD scene " : " (scene seed ") +
                             std::to_string(scene_seed) + "): " + e.what());
  }
}

Batch MakeBatch(const SampleSource& source, std::int64_t first_index, int batch_size, int threads) {
  if (batch_size < 1) {
    throw std::invalid_argument("MakeBatch: batch_size = " + std::to_string(batch_size) +
                                ": must be >= 1");
  }
  if (threads < 1) {
    throw std::invalid_argument("MakeBatch: threads = " + std::to_string(threads) +
                                ": must be >= 1");
  }
  const int workers = std::min(threads, batch_size);
  std::vector<Example> examples(static_cast<std::size_t>(batch_size));
  std::vector<std::exception_ptr> errors(static_cast<std::size_t>(batch_size));
  // Sample k goes to worker k mod workers; each result lands in its own slot, so the batch does
  // not depend on the thread count or on scheduling.
  auto work = [&](int worker) {
    for (int k = worker; k < batch_size; k += workers) {
      try {
        examples[k] = source.Get(first_index + k);
      } catch (...) {
        errors[k] = std::current_exception();
      }
    }
  };
  if (workers == 1) {
    work(0);
  } else {
    std::vector<std::thread> pool;
    pool.reserve(static_cast<std::size_t>(workers));
    for (int w = 0; w < workers; ++w) pool.emplace_back(work, w);
    for (std::thread& t : pool) t.join();
  }
  for (const std::exception_ptr& error : errors) {
    if (error) std::rethrow_exception(error);
  }

  std::vector<model::SceneSample> inputs;
  std::vector<model::SampleTargets> targets;
  Batch batch;
  inputs.reserve(examples.size());
  targets.reserve(examples.size());
  for (Example& e : examples) {
    inputs.push_back(std::move(e.input));
    targets.push_back(std::move(e.targets));
    batch.occlusion_levels.push_back(e.occlusion_level);
    batch.scene_seeds.push_back(e.scene_seed);
  }
  batch.input = model::CollateScenes(inputs);
  batch.targets = model::CollateTargets(targets);
  batch.first_index = first_index;
  return batch;
}

}  // namespace occplan::train

// The training data source: indexed, reproducible samples and their batches.
//
// A SampleSource turns a sample index into an Example (scene → Observation → SceneSample and
// SampleTargets) deterministically: sample i of a split is the same whatever the thread count,
// the batch size or the point a run resumed from. Scenes come from the procedural generator
// (each split its own disjoint range of generator seeds) or from WOMD shards. The occlusion level
// and the observation seed of each sample are drawn from a SplitMix64 stream keyed by the split
// and the index. docs/model-inputs.md states the seed rule and the distributions.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "occplan/model/batch.h"
#include "occplan/model/features.h"
#include "occplan/perception/observation.h"
#include "occplan/scenario/generator.h"
#include "occplan/scene/scene.h"
#include "occplan/womd/convert.h"

namespace occplan::train {

/// Which part of the data a source serves.
enum class Split { kTrain, kValidation, kTest };

/// "train", "validation" or "test".
const char* SplitName(Split split);

/// A split's sample keys: sample index i has key begin + i, for 0 <= i < size. For generated
/// data the key is the generator seed, so the splits never share a scene:
///   train       [0, 10^9)
///   validation  [10^9, 10^9 + 10^6)
///   test        [2 * 10^9, 2 * 10^9 + 10^6)
struct SeedRange {
  std::uint64_t begin = 0;  ///< Key of sample 0.
  std::int64_t size = 0;    ///< Number of samples the split can serve.
};

/// The seed range of `split` (see SeedRange).
SeedRange SplitSeedRange(Split split);

/// SplitMix64's output function (Steele, Lea, Flood 2014): a bijective 64-bit mix of `x`.
/// The n-th output (n = 1, 2, ...) of the SplitMix64 stream seeded with s is
/// SplitMix64(s + n * 0x9E3779B97F4A7C15) — SampleSource draws are that stream.
std::uint64_t SplitMix64(std::uint64_t x);

/// The per-sample draws of sample `index` of `split`: key = SplitSeedRange(split).begin + index;
/// the first output of the SplitMix64 stream seeded with the key picks the occlusion level
/// (output mod levels), the second is the Observe seed.
struct SampleDraw {
  std::uint64_t key = 0;               ///< The sample key (the generator seed for generated data).
  std::uint64_t level_draw = 0;        ///< Stream output 1.
  std::uint64_t observation_seed = 0;  ///< Stream output 2: Observe's seed.
};
/// Throws std::out_of_range naming the split and the index when index is outside [0, size).
SampleDraw DrawSample(Split split, std::int64_t index);

/// Where scenes come from and how samples are made.
struct DataOptions {
  /// Scene source.
  enum class Source {
    kGenerated,  ///< GenerateScene(generator, key).
    kWomd,       ///< WOMD shards: sample i reads record (i mod record count), in glob order.
  };
  Source source = Source::kGenerated;  ///< Scene source.
  /// WOMD only: TFRecord files or glob patterns (expanded as LoadWomdScenes does). Every scene
  /// is loaded (converted) when the SampleSource is made.
  std::vector<std::string> womd_files;
  /// WOMD only: how scenarios become Scenes (the frame is irrelevant to the model: samples are
  /// re-expressed in the ego frame).
  WomdConvertOptions womd_convert;
  /// WOMD only: skip damaged records and bad scenarios (counted in SampleSource::womd_report)
  /// instead of throwing.
  bool womd_skip_bad = true;
  /// Occlusion levels (ObservationOptions::occlusion_level), each sample drawing one uniformly
  /// from this list: SceneInformer's evaluation levels by default. One entry fixes the level
  /// (evaluation at one level). Each in [0, 1]; not empty.
  std::vector<double> occlusion_levels = {0.0, 0.25, 0.5, 0.75, 1.0};
  /// Scene generator settings (generated source).
  GeneratorOptions generator;
  /// Observation settings; occlusion_level is replaced by each sample's draw.
  ObservationOptions observation;
  /// Tensor encoding settings.
  model::FeatureOptions features;
};

/// Throws std::invalid_argument naming the field and its value when an option is out of range
/// (generator, observation and feature options included).
void ValidateDataOptions(const DataOptions& options);

/// One sample.
struct Example {
  model::SceneSample input;      ///< Model input (ego frame).
  model::SampleTargets targets;  ///< Labels (ego frame).
  double occlusion_level = 0.0;  ///< The occlusion level drawn for this sample.
  /// The generator seed of the scene (generated source), or the WOMD record index (0-based,
  /// over all files in glob order) (WOMD source).
  std::uint64_t scene_seed = 0;
};

/// Indexed, deterministic samples of one split. Get() is const and thread-safe.
///
/// Samples with no grid anchor (nothing occluded) or no ground-truth agent are kept: the model
/// must learn "nothing hidden" too, and the collation pads every size to at least 1.
class SampleSource {
 public:
  /// Validates the options; for WOMD loads every scene of `options.womd_files` (throws
  /// WomdError / TfRecordError naming the file, or std::invalid_argument when no scene loads).
  /// A generated source calls TuneAllocatorForSceneGeneration() (process-wide, see layout.h).
  SampleSource(Split split, DataOptions options);

  /// Sample `index` (>= 0). Throws std::out_of_range for an index outside the split's seed
  /// range; generator or observation errors propagate with the scene seed in the message.
  Example Get(std::int64_t index) const;
  /// The scene sample `index` is made from.
  Scene SceneFor(std::int64_t index) const;

  Split split() const { return split_; }
  const DataOptions& options() const { return options_; }
  /// Number of distinct scenes: the split's range size (generated) or the WOMD scene count.
  std::int64_t num_scenes() const;
  /// What loading the WOMD shards read and skipped (empty for generated data).
  const WomdLoadReport& womd_report() const { return womd_report_; }

 private:
  Split split_;
  DataOptions options_;
  std::vector<Scene> womd_scenes_;
  WomdLoadReport womd_report_;
};

/// Samples first_index .. first_index + batch_size - 1, padded into one batch.
struct Batch {
  model::SceneBatch input;                 ///< CollateScenes of the samples.
  model::TargetBatch targets;              ///< CollateTargets of the samples.
  std::vector<double> occlusion_levels;    ///< Per sample: the level drawn.
  std::vector<std::uint64_t> scene_seeds;  ///< Per sample: Example::scene_seed.
  std::int64_t first_index = 0;            ///< Index of the batch's first sample.
};

/// Makes samples [first_index, first_index + batch_size) on `threads` std::threads (>= 1; the
/// result is identical for any thread count) and collates them. Throws std::invalid_argument
/// for batch_size < 1 or threads < 1; the first sample error (lowest index) is rethrown.
Batch MakeBatch(const SampleSource& source, std::int64_t first_index, int batch_size, int threads);

}  // namespace occplan::train

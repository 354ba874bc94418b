// SampleSource and MakeBatch: seed ranges, draws, determinism, thread-count independence, WOMD.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "occplan/model/features.h"
#include "occplan/perception/observation.h"
#include "occplan/train/dataset.h"
#include "occplan/womd/convert.h"
#include "test_utils.h"

namespace occplan::train {
namespace {

class TrainDatasetTest : public ::testing::Test {
 protected:
  void SetUp() override { torch::set_num_threads(1); }
};

template <typename F>
std::string ErrorOf(F&& f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

void ExpectSameTensors(const std::vector<torch::Tensor>& a, const std::vector<torch::Tensor>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t k = 0; k < a.size(); ++k) {
    ASSERT_EQ(a[k].sizes(), b[k].sizes()) << "tensor " << k;
    EXPECT_TRUE(torch::equal(a[k], b[k])) << "tensor " << k;
  }
}

std::vector<torch::Tensor> AllTensors(const Batch& b) {
  return {b.input.agent_features, b.input.agent_type,        b.input.agent_mask,
          b.input.map_features,   b.input.map_point_mask,    b.input.map_mask,
          b.input.anchors,        b.input.anchor_mask,       b.input.anchor_is_grid,
          b.targets.gt_position,  b.targets.gt_heading,      b.targets.gt_class,
          b.targets.gt_future,    b.targets.gt_future_valid, b.targets.gt_mask,
          b.targets.gt_hidden,    b.targets.gt_label_anchor};
}

TEST_F(TrainDatasetTest, SplitSeedRangesAreDisjointAndIndexTheKeys) {
  const std::array<Split, 3> splits = {Split::kTrain, Split::kValidation, Split::kTest};
  for (std::size_t i = 0; i < splits.size(); ++i) {
    const SeedRange a = SplitSeedRange(splits[i]);
    EXPECT_GT(a.size, 0);
    for (std::size_t j = i + 1; j < splits.size(); ++j) {
      const SeedRange b = SplitSeedRange(splits[j]);
      const bool disjoint = a.begin + static_cast<std::uint64_t>(a.size) <= b.begin ||
                            b.begin + static_cast<std::uint64_t>(b.size) <= a.begin;
      EXPECT_TRUE(disjoint) << SplitName(splits[i]) << " / " << SplitName(splits[j]);
    }
    EXPECT_EQ(DrawSample(splits[i], 0).key, a.begin);
    EXPECT_EQ(DrawSample(splits[i], 12345).key, a.begin + 12345);
    EXPECT_EQ(DrawSample(splits[i], a.size - 1).key, a.begin + a.size - 1);
    EXPECT_THROW(DrawSample(splits[i], -1), std::out_of_range);
    EXPECT_THROW(DrawSample(splits[i], a.size), std::out_of_range);
  }
  EXPECT_EQ(SplitSeedRange(Split::kTrain).begin, 0u);
  EXPECT_EQ(SplitSeedRange(Split::kValidation).begin, 1000000000u);
  EXPECT_EQ(SplitSeedRange(Split::kTest).begin, 2000000000u);
}

TEST_F(TrainDatasetTest, DrawsAreTheSplitMix64Stream) {
  // SplitMix64's reference outputs from state 0 (Vigna's splitmix64.c).
  const SampleDraw draw = DrawSample(Split::kTrain, 0);
  EXPECT_EQ(draw.level_draw, 0xE220A8397B1DCDAFULL);
  EXPECT_EQ(draw.observation_seed, 0x6E789E6AA1B965F4ULL);
  EXPECT_EQ(SplitMix64(3 * 0x9E3779B97F4A7C15ULL), 0x06C45D188009454FULL);
}

TEST_F(TrainDatasetTest, OcclusionLevelsAreDrawnUniformlyFromTheList) {
  const std::vector<double> levels = {0.0, 0.25, 0.5, 0.75, 1.0};
  std::array<int, 5> counts{};
  for (int i = 0; i < 1000; ++i) ++counts[DrawSample(Split::kTrain, i).level_draw % levels.size()];
  // Expected 200 each; the bounds are 5 standard deviations (sd ≈ 12.6).
  for (int c : counts) {
    EXPECT_GT(c, 137);
    EXPECT_LT(c, 263);
  }
  DataOptions options;
  const SampleSource source(Split::kTrain, options);
  for (int i = 0; i < 6; ++i) {
    const Example e = source.Get(i);
    EXPECT_EQ(e.occlusion_level, levels[DrawSample(Split::kTrain, i).level_draw % levels.size()]);
  }
  options.occlusion_levels = {0.5};
  const SampleSource fixed(Split::kTest, options);
  for (int i = 0; i < 3; ++i) EXPECT_EQ(fixed.Get(i).occlusion_level, 0.5);
}

TEST_F(TrainDatasetTest, ExampleIsTheObservationOfTheSeededScene) {
  const SampleSource source(Split::kValidation, DataOptions{});
  const std::int64_t index = 4;
  const Example e = source.Get(index);
  EXPECT_EQ(e.scene_seed, SplitSeedRange(Split::kValidation).begin + index);
  // Rebuild the sample by hand from the documented rule.
  const SampleDraw draw = DrawSample(Split::kValidation, index);
  const Scene scene = GenerateScene(GeneratorOptions{}, draw.key);
  EXPECT_EQ(scene, source.SceneFor(index));
  ObservationOptions observation;
  observation.occlusion_level = e.occlusion_level;
  const Observation seen = Observe(scene, observation, draw.observation_seed);
  const model::SceneSample sample = model::MakeSceneSample(scene, seen);
  ASSERT_EQ(e.input.agents.size(), sample.agents.size());
  ASSERT_EQ(e.input.anchors.size(), sample.anchors.size());
  EXPECT_EQ(e.input.polylines.size(), sample.polylines.size());
  EXPECT_EQ(e.targets.agents.size(), seen.hidden_agents.size() + seen.observed_agents.size());
  EXPECT_EQ(e.input.ego_position, scene.ego().states[scene.current_index()].position());
  // Different splits give different scenes for the same index.
  const SampleSource train(Split::kTrain, DataOptions{});
  EXPECT_FALSE(train.SceneFor(index) == source.SceneFor(index));
}

TEST_F(TrainDatasetTest, MakeBatchIsTheSameForAnyThreadCountBatchSizeAndOrder) {
  const SampleSource source(Split::kTrain, DataOptions{});
  const Batch one = MakeBatch(source, 20, 6, 1);
  const Batch two = MakeBatch(source, 20, 6, 2);
  const Batch four = MakeBatch(source, 20, 6, 4);
  ExpectSameTensors(AllTensors(one), AllTensors(two));
  ExpectSameTensors(AllTensors(one), AllTensors(four));
  EXPECT_EQ(one.scene_seeds, four.scene_seeds);
  EXPECT_EQ(one.occlusion_levels, four.occlusion_levels);
  EXPECT_EQ(one.first_index, 20);
  ASSERT_EQ(one.scene_seeds.size(), 6u);
  for (int k = 0; k < 6; ++k) EXPECT_EQ(one.scene_seeds[k], 20u + k);

  // Sample 23 alone (a "resumed" run, batch size 1, after other samples were made) is row 3 of
  // the batch, up to padding.
  MakeBatch(source, 0, 2, 2);
  const Batch single = MakeBatch(source, 23, 1, 3);
  auto row = [](const torch::Tensor& batch_tensor, const torch::Tensor& single_tensor) {
    torch::Tensor r = batch_tensor[3];
    for (std::int64_t d = 0; d < single_tensor.dim() - 1; ++d) {
      r = r.narrow(d, 0, single_tensor.size(d + 1));
    }
    return r;
  };
  for (const auto& [b, s] : std::vector<std::pair<torch::Tensor, torch::Tensor>>{
           {one.input.agent_features, single.input.agent_features},
           {one.input.map_features, single.input.map_features},
           {one.input.map_point_mask, single.input.map_point_mask},
           {one.input.anchors, single.input.anchors},
           {one.input.anchor_is_grid, single.input.anchor_is_grid},
           {one.targets.gt_future, single.targets.gt_future},
           {one.targets.gt_label_anchor, single.targets.gt_label_anchor}}) {
    EXPECT_TRUE(torch::equal(row(b, s), s[0]));
  }
  EXPECT_EQ(single.scene_seeds[0], 23u);
}

TEST_F(TrainDatasetTest, BatchMasksAndLabelsAreConsistent) {
  const SampleSource source(Split::kTrain, DataOptions{});
  const int batch_size = 8;
  const Batch batch = MakeBatch(source, 100, batch_size, 2);
  int hidden_total = 0;
  for (int b = 0; b < batch_size; ++b) {
    const Example e = source.Get(100 + b);
    EXPECT_EQ(batch.input.agent_mask[b].sum().item<std::int64_t>(),
              static_cast<std::int64_t>(e.input.agents.size()));
    EXPECT_EQ(batch.input.anchor_mask[b].sum().item<std::int64_t>(),
              static_cast<std::int64_t>(e.input.anchors.size()));
    EXPECT_EQ(batch.targets.gt_mask[b].sum().item<std::int64_t>(),
              static_cast<std::int64_t>(e.targets.agents.size()));
    EXPECT_TRUE(batch.input.agent_mask[b][0].item<bool>());  // the ego
    for (std::size_t g = 0; g < e.targets.agents.size(); ++g) {
      const std::int64_t anchor = batch.targets.gt_label_anchor[b][g].item<std::int64_t>();
      const bool hidden = batch.targets.gt_hidden[b][g].item<bool>();
      hidden_total += hidden;
      if (anchor < 0) {
        EXPECT_TRUE(hidden) << "an observed agent always has its own anchor";
        continue;
      }
      EXPECT_TRUE(batch.input.anchor_mask[b][anchor].item<bool>());
      EXPECT_EQ(batch.input.anchor_is_grid[b][anchor].item<bool>(), hidden);
    }
  }
  EXPECT_GT(hidden_total, 0);
}

TEST_F(TrainDatasetTest, WomdSourceCyclesRecordsWithItsOwnDraws) {
  const std::string path = occplan::testing::TempDir() + "/two.tfrecord";
  SaveWomdScenes({GenerateScene(GeneratorOptions{}, 5), GenerateScene(GeneratorOptions{}, 6)},
                 path);
  DataOptions options;
  options.source = DataOptions::Source::kWomd;
  options.womd_files = {path};
  const SampleSource source(Split::kTrain, options);
  EXPECT_EQ(source.num_scenes(), 2);
  const Example e0 = source.Get(0), e1 = source.Get(1), e2 = source.Get(2);
  EXPECT_EQ(e0.scene_seed, 0u);
  EXPECT_EQ(e1.scene_seed, 1u);
  EXPECT_EQ(e2.scene_seed, 0u);
  EXPECT_EQ(source.SceneFor(2), source.SceneFor(0));
  EXPECT_FALSE(source.SceneFor(1) == source.SceneFor(0));
  EXPECT_NE(DrawSample(Split::kTrain, 2).observation_seed,
            DrawSample(Split::kTrain, 0).observation_seed);
  // The WOMD scenes are ego-centred: the ego sits at the origin heading +x.
  EXPECT_NEAR(e0.input.ego_position.Norm(), 0.0, 1e-9);
  ExpectSameTensors(AllTensors(MakeBatch(source, 0, 3, 1)), AllTensors(MakeBatch(source, 0, 3, 3)));

  options.womd_files = {occplan::testing::TempDir() + "/missing.tfrecord"};
  EXPECT_ANY_THROW(SampleSource(Split::kTrain, options));
}

TEST_F(TrainDatasetTest, BadOptionsAndArgumentsAreRejected) {
  DataOptions options;
  options.occlusion_levels = {};
  EXPECT_NE(ErrorOf([&] { SampleSource(Split::kTrain, options); }).find("occlusion_levels"),
            std::string::npos);
  options.occlusion_levels = {0.0, 1.5};
  EXPECT_NE(ErrorOf([&] { ValidateDataOptions(options); }).find("occlusion_levels[1] = 1.5"),
            std::string::npos);
  options = DataOptions{};
  options.source = DataOptions::Source::kWomd;
  EXPECT_NE(ErrorOf([&] { ValidateDataOptions(options); }).find("womd_files"), std::string::npos);
  options = DataOptions{};
  options.features.max_agents = 0;
  EXPECT_NE(ErrorOf([&] { ValidateDataOptions(options); }).find("max_agents"), std::string::npos);

  const SampleSource source(Split::kValidation, DataOptions{});
  EXPECT_THROW(source.Get(-1), std::out_of_range);
  EXPECT_NE(
      ErrorOf([&] { source.Get(SplitSeedRange(Split::kValidation).size); }).find("validation"),
      std::string::npos);
  EXPECT_THROW(MakeBatch(source, 0, 0, 1), std::invalid_argument);
  EXPECT_THROW(MakeBatch(source, 0, 2, 0), std::invalid_argument);
  // A sample error inside a worker thread reaches the caller.
  EXPECT_THROW(MakeBatch(source, SplitSeedRange(Split::kValidation).size - 1, 3, 2),
               std::out_of_range);
}

}  // namespace
}  // namespace occplan::train

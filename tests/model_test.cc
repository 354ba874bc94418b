// Tests of the prediction network (MatchInformer and SceneInformer configurations) and of its
// configuration files.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cmath>
#include <filesystem>
#include <iostream>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "occplan/model/batch.h"
#include "occplan/model/config.h"
#include "occplan/model/informer.h"
#include "test_utils.h"

namespace occplan::model {
namespace {

using ::testing::HasSubstr;
using torch::indexing::Slice;

class ModelTest : public ::testing::Test {
 protected:
  void SetUp() override {
    torch::set_num_threads(1);
    torch::manual_seed(7);
  }
};

/// A config small enough for fast tests; every width distinct so shape mix-ups fail.
ModelConfig TinyConfig(Variant variant) {
  ModelConfig c;
  c.variant = variant;
  c.d_model = 16;
  c.heads = 2;
  c.feedforward_width = 24;
  c.encoder_layers = 1;
  c.decoder_layers = 2;
  c.agent_mlp_hidden = {20};
  c.polyline_point_widths = {12, 14};
  c.polyline_pooled_hidden = {18};
  c.anchor_mlp_hidden = {10};
  c.token_mlp_width = 22;
  c.token_mlp_hidden = {26};
  c.trajectory_head_hidden = {28};
  c.mode_head_hidden = {9};
  c.class_head_hidden = {11};
  c.position_head_hidden = {13};
  c.num_modes = 3;
  return c;
}

/// Sizes of the real content of one sample.
struct SampleSizes {
  int agents = 3;
  int polylines = 4;
  int points = 5;  ///< Real points of every real polyline.
  int anchors = 6;
};

/// A batch whose sample b has sizes[b] real entries, padded to the slot counts given; padding
/// holds garbage (NaN and large values) so that any leak of it shows. Real content depends only
/// on `seed` and the sample's sizes, not on the padding.
SceneBatch MakeBatch(const std::vector<SampleSizes>& sizes, int agent_slots, int polyline_slots,
                     int point_slots, int anchor_slots, std::uint64_t seed = 1) {
  const int64_t B = static_cast<int64_t>(sizes.size());
  SceneBatch batch;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  batch.agent_features = torch::full({B, agent_slots, kHistorySteps, kAgentStepFeatures}, nan);
  batch.agent_type = torch::full({B, agent_slots}, 2, torch::kLong);
  batch.agent_mask = torch::zeros({B, agent_slots}, torch::kBool);
  batch.map_features = torch::full({B, polyline_slots, point_slots, kMapPointFeatures}, 1e6f);
  batch.map_point_mask = torch::zeros({B, polyline_slots, point_slots}, torch::kBool);
  batch.map_mask = torch::zeros({B, polyline_slots}, torch::kBool);
  batch.anchors = torch::full({B, anchor_slots, 2}, nan);
  batch.anchor_mask = torch::zeros({B, anchor_slots}, torch::kBool);
  batch.anchor_is_grid = torch::zeros({B, anchor_slots}, torch::kBool);
  for (int64_t b = 0; b < B; ++b) {
    const SampleSizes& s = sizes[b];
    torch::Generator gen = at::detail::createCPUGenerator(seed * 1000 + b);
    const auto real = [&](std::vector<int64_t> shape, double scale) {
      return torch::randn(shape, gen, torch::TensorOptions().dtype(torch::kFloat)) * scale;
    };
    if (s.agents > 0) {
      batch.agent_features.index_put_({b, Slice(0, s.agents)},
                                      real({s.agents, kHistorySteps, kAgentStepFeatures}, 3.0));
      batch.agent_type.index_put_({b, Slice(0, s.agents)},
                                  torch::arange(s.agents, torch::kLong).remainder(3));
      batch.agent_mask.index_put_({b, Slice(0, s.agents)}, true);
    }
    if (s.polylines > 0) {
      batch.map_features.index_put_({b, Slice(0, s.polylines), Slice(0, s.points)},
                                    real({s.polylines, s.points, kMapPointFeatures}, 5.0));
      batch.map_point_mask.index_put_({b, Slice(0, s.polylines), Slice(0, s.points)}, true);
      batch.map_mask.index_put_({b, Slice(0, s.polylines)}, true);
    }
    if (s.anchors > 0) {
      batch.anchors.index_put_({b, Slice(0, s.anchors)}, real({s.anchors, 2}, 10.0));
      batch.anchor_mask.index_put_({b, Slice(0, s.anchors)}, true);
      batch.anchor_is_grid.index_put_({b, Slice(0, s.anchors)}, true);
    }
  }
  return batch;
}

bool AllFinite(const ModelOutput& out) {
  for (const torch::Tensor& t :
       {out.class_logits, out.position, out.heading, out.trajectories, out.mode_logits}) {
    if (!torch::isfinite(t).all().item<bool>()) return false;
  }
  return true;
}

double MaxAbsDiff(const torch::Tensor& a, const torch::Tensor& b) {
  return (a - b).abs().max().item<double>();
}

TEST_F(ModelTest, OutputShapesForBothVariants) {
  const SceneBatch batch = MakeBatch({{}, {2, 3, 4, 5}}, 4, 5, 6, 7);
  for (const Variant variant : {Variant::kMatchInformer, Variant::kSceneInformer}) {
    SCOPED_TRACE(VariantName(variant));
    Informer model(TinyConfig(variant));
    model->eval();
    const ModelOutput out = model->forward(batch);
    const int64_t classes = variant == Variant::kMatchInformer ? kNumClasses : 2;
    EXPECT_EQ(out.class_logits.sizes(), (std::vector<int64_t>{2, 7, classes}));
    EXPECT_EQ(out.position.sizes(), (std::vector<int64_t>{2, 7, 2}));
    EXPECT_EQ(out.heading.sizes(), (std::vector<int64_t>{2, 7, 2}));
    EXPECT_EQ(out.trajectories.sizes(), (std::vector<int64_t>{2, 7, 3, kFutureSteps, 2}));
    EXPECT_EQ(out.mode_logits.sizes(), (std::vector<int64_t>{2, 7, 3}));
    EXPECT_EQ(out.OccupancyProbability().sizes(), (std::vector<int64_t>{2, 7}));
    EXPECT_TRUE(AllFinite(out));
  }
}

TEST_F(ModelTest, MatchInformerHeadingsLieOnTheUnitCircle) {
  Informer model(TinyConfig(Variant::kMatchInformer));
  model->eval();
  const SceneBatch batch = MakeBatch({{}, {3, 2, 5, 6}}, 3, 4, 5, 6);
  const ModelOutput out = model->forward(batch);
  const torch::Tensor norm = out.heading.norm(2, -1);
  EXPECT_LT((norm - 1.0).abs().max().item<double>(), 1e-5);
  // The positional head moves the anchors: position is not just the anchor.
  EXPECT_GT(MaxAbsDiff(out.position.index({0}), batch.anchors.index({0})), 1e-6);
}

TEST_F(ModelTest, NormalizeHeadingScalesOntoTheCircleAndFallsBackForZero) {
  const torch::Tensor raw =
      torch::tensor({{3.0f, 4.0f}, {0.0f, 0.0f}, {-1e-4f, 0.0f}, {0.0f, -2.0f}});
  const torch::Tensor unit = InformerImpl::NormalizeHeading(raw);
  const torch::Tensor expected =
      torch::tensor({{0.6f, 0.8f}, {1.0f, 0.0f}, {1.0f, 0.0f}, {0.0f, -1.0f}});
  EXPECT_LT(MaxAbsDiff(unit, expected), 1e-6);
}

TEST_F(ModelTest, RotateLocalTrajectoriesIsEquationOne) {
  // Heading 30° and two steps of local displacement; compared with R(θ)·d worked by hand.
  const double theta = M_PI / 6.0;
  const float c = static_cast<float>(std::cos(theta));
  const float s = static_cast<float>(std::sin(theta));
  const torch::Tensor cos_sin = torch::tensor({c, s}).reshape({1, 1, 2});  // [B, N, 2]
  const torch::Tensor local = torch::tensor({2.0f, 0.0f, 1.0f, -3.0f}).reshape({1, 1, 1, 2, 2});
  const torch::Tensor rotated = InformerImpl::RotateLocalTrajectories(local, cos_sin);
  // (2, 0) → (2c, 2s); (1, −3) → (c + 3s, s − 3c).
  const torch::Tensor expected =
      torch::tensor({2 * c, 2 * s, c + 3 * s, s - 3 * c}).reshape({1, 1, 1, 2, 2});
  EXPECT_LT(MaxAbsDiff(rotated, expected), 1e-6);
  // A 90° heading turns "forward" into +y.
  const torch::Tensor up =
      InformerImpl::RotateLocalTrajectories(torch::tensor({1.0f, 0.0f}).reshape({1, 1, 1, 2}),
                                            torch::tensor({0.0f, 1.0f}).reshape({1, 2}));
  EXPECT_LT(MaxAbsDiff(up, torch::tensor({0.0f, 1.0f}).reshape({1, 1, 1, 2})), 1e-7);
  EXPECT_THROW(InformerImpl::RotateLocalTrajectories(local, torch::ones({1, 2, 2})),
               std::invalid_argument);
}

TEST_F(ModelTest, TrajectoriesArePositionPlusRotatedLocalDisplacements) {
  // The same weights with and without heading decoupling: the "w/o yaw" model's trajectory minus
  // its position is the raw displacement d; the decoupled model must give position + R(θ)·d.
  ModelConfig with_yaw = TinyConfig(Variant::kMatchInformer);
  ModelConfig without_yaw = with_yaw;
  without_yaw.heading_decoupling = false;
  torch::manual_seed(11);
  Informer rotated(with_yaw);
  torch::manual_seed(11);
  Informer direct(without_yaw);
  rotated->eval();
  direct->eval();
  const SceneBatch batch = MakeBatch({{3, 2, 5, 6}}, 3, 2, 5, 6);
  const ModelOutput a = rotated->forward(batch);
  const ModelOutput b = direct->forward(batch);
  ASSERT_LT(MaxAbsDiff(a.position, b.position), 1e-6);
  const torch::Tensor local = b.trajectories - b.position.unsqueeze(2).unsqueeze(3);
  const torch::Tensor c = a.heading.select(-1, 0).unsqueeze(-1).unsqueeze(-1);
  const torch::Tensor s = a.heading.select(-1, 1).unsqueeze(-1).unsqueeze(-1);
  const torch::Tensor dx = local.select(-1, 0), dy = local.select(-1, 1);
  const torch::Tensor manual =
      a.position.unsqueeze(2).unsqueeze(3) + torch::stack({c * dx - s * dy, s * dx + c * dy}, -1);
  EXPECT_LT(MaxAbsDiff(a.trajectories, manual), 1e-4);
  // And the rotation matters (the headings are not all (1, 0)).
  EXPECT_GT(MaxAbsDiff(a.trajectories, b.trajectories), 1e-3);
}

TEST_F(ModelTest, SceneInformerPredictsOffsetsFromTheAnchor) {
  Informer model(TinyConfig(Variant::kSceneInformer));
  model->eval();
  const SceneBatch batch = MakeBatch({{3, 2, 5, 6}}, 3, 2, 5, 6);
  const ModelOutput out = model->forward(batch);
  EXPECT_LT(MaxAbsDiff(out.position, batch.anchors), 1e-7);
  EXPECT_EQ(out.heading.select(-1, 0).eq(1.0).all().item<bool>(), true);
  EXPECT_EQ(out.heading.select(-1, 1).eq(0.0).all().item<bool>(), true);
}

TEST_F(ModelTest, RealOutputsDoNotDependOnPadding) {
  // One sample alone at its exact size vs the same sample beside another, padded with extra
  // anchors, agents, polylines and points full of garbage: real outputs must agree.
  const SampleSizes real{3, 4, 5, 6};
  for (const Variant variant : {Variant::kMatchInformer, Variant::kSceneInformer})
  for (const bool position_code : {false, true}) {
    SCOPED_TRACE(VariantName(variant) + (position_code ? " with memory position encoding" : ""));
    ModelConfig config = TinyConfig(variant);
    config.memory_position_encoding = position_code;
    Informer model(config);
    model->eval();
    torch::NoGradGuard no_grad;
    const ModelOutput alone = model->forward(MakeBatch({real}, 3, 4, 5, 6));
    const ModelOutput padded = model->forward(MakeBatch({real, {7, 9, 8, 20}, {}}, 7, 9, 8, 20));
    const auto real_part = [](const torch::Tensor& t) { return t.index({0, Slice(0, 6)}); };
    EXPECT_LT(MaxAbsDiff(real_part(alone.class_logits), real_part(padded.class_logits)), 1e-5);
    EXPECT_LT(MaxAbsDiff(real_part(alone.position), real_part(padded.position)), 1e-5);
    EXPECT_LT(MaxAbsDiff(real_part(alone.heading), real_part(padded.heading)), 1e-5);
    EXPECT_LT(MaxAbsDiff(real_part(alone.trajectories), real_part(padded.trajectories)), 1e-5);
    EXPECT_LT(MaxAbsDiff(real_part(alone.mode_logits), real_part(padded.mode_logits)), 1e-5);
    EXPECT_TRUE(AllFinite(padded));
  }
}

TEST_F(ModelTest, MemoryPositionEncodingChangesTheOutputButNotTheParameters) {
  ModelConfig config = TinyConfig(Variant::kMatchInformer);
  torch::manual_seed(3);
  Informer plain(config);
  config.memory_position_encoding = true;
  torch::manual_seed(3);
  Informer coded(config);
  EXPECT_EQ(CountParameters(*plain), CountParameters(*coded));  // the anchor MLP is shared
  plain->eval();
  coded->eval();
  torch::NoGradGuard no_grad;
  const SceneBatch batch = MakeBatch({{3, 4, 5, 6}}, 3, 4, 5, 6);
  EXPECT_GT(MaxAbsDiff(plain->forward(batch).class_logits, coded->forward(batch).class_logits),
            1e-4);
}

TEST_F(ModelTest, AuxiliaryOutputsAreTheHeadsOnEachEarlierDecoderLayer) {
  for (const Variant variant : {Variant::kMatchInformer, Variant::kSceneInformer}) {
    SCOPED_TRACE(VariantName(variant));
    ModelConfig config = TinyConfig(variant);
    config.dropout = 0.0;  // training mode is then the same function as eval mode
    config.decoder_layers = 3;
    config.auxiliary_losses = true;
    Informer deep(config);
    const SceneBatch batch = MakeBatch({{3, 4, 5, 6}, {2, 3, 4, 5}}, 3, 4, 5, 6);
    torch::NoGradGuard no_grad;
    deep->train();
    const ModelOutput trained = deep->forward(batch);
    ASSERT_EQ(trained.auxiliary.size(), 2u);
    for (const ModelOutput& layer : trained.auxiliary) {
      EXPECT_EQ(layer.class_logits.sizes(), trained.class_logits.sizes());
      EXPECT_EQ(layer.trajectories.sizes(), trained.trajectories.sizes());
      EXPECT_TRUE(layer.auxiliary.empty());
    }
    deep->eval();
    const ModelOutput evaluated = deep->forward(batch);
    EXPECT_TRUE(evaluated.auxiliary.empty());  // inference never computes them
    EXPECT_LT(MaxAbsDiff(evaluated.class_logits, trained.class_logits), 1e-6);
    EXPECT_LT(MaxAbsDiff(evaluated.trajectories, trained.trajectories), 1e-5);

    // The first auxiliary output is what a one-layer decoder with the same first layer (and
    // the same heads) predicts, and the second differs from both its neighbours.
    ModelConfig one_layer_config = config;
    one_layer_config.decoder_layers = 1;
    Informer shallow(one_layer_config);
    const auto deep_parameters = deep->named_parameters();
    for (auto& p : shallow->named_parameters()) p.value().copy_(deep_parameters[p.key()]);
    shallow->eval();
    const ModelOutput first = shallow->forward(batch);
    EXPECT_LT(MaxAbsDiff(first.class_logits, trained.auxiliary[0].class_logits), 1e-6);
    EXPECT_LT(MaxAbsDiff(first.position, trained.auxiliary[0].position), 1e-6);
    EXPECT_LT(MaxAbsDiff(first.trajectories, trained.auxiliary[0].trajectories), 1e-5);
    EXPECT_LT(MaxAbsDiff(first.mode_logits, trained.auxiliary[0].mode_logits), 1e-6);
    EXPECT_GT(MaxAbsDiff(trained.auxiliary[1].class_logits, trained.auxiliary[0].class_logits),
              1e-4);
    EXPECT_GT(MaxAbsDiff(trained.auxiliary[1].class_logits, trained.class_logits), 1e-4);

    // Without the setting, training mode computes none either.
    config.auxiliary_losses = false;
    Informer plain(config);
    plain->train();
    EXPECT_TRUE(plain->forward(batch).auxiliary.empty());
  }
}

TEST_F(ModelTest, PaddingRegressionCatchesAMissingMask) {
  // The padding test above must be able to fail: with the agent mask claiming a padded slot is
  // real, the garbage reaches the outputs.
  Informer model(TinyConfig(Variant::kMatchInformer));
  model->eval();
  torch::NoGradGuard no_grad;
  SceneBatch clean = MakeBatch({{3, 4, 5, 6}}, 4, 4, 5, 6);
  clean.agent_features.index_put_({0, 3}, 0.0);
  SceneBatch leaky = clean;
  leaky.agent_features = clean.agent_features.clone();
  leaky.agent_features.index_put_({0, 3}, 50.0);
  leaky.agent_mask = clean.agent_mask.clone();
  leaky.agent_mask.index_put_({0, 3}, true);
  EXPECT_GT(MaxAbsDiff(model->forward(clean).class_logits, model->forward(leaky).class_logits),
            1e-4);
}

TEST_F(ModelTest, AgentTypesUseTheirOwnEncoders) {
  Informer model(TinyConfig(Variant::kMatchInformer));
  model->eval();
  torch::NoGradGuard no_grad;
  SceneBatch batch = MakeBatch({{3, 2, 5, 6}}, 3, 2, 5, 6);
  batch.agent_type = torch::zeros({1, 3}, torch::kLong);
  const torch::Tensor vehicles = model->forward(batch).class_logits;
  batch.agent_type.index_put_({0, 1}, 1);
  EXPECT_GT(MaxAbsDiff(model->forward(batch).class_logits, vehicles), 1e-5);
  batch.agent_type.index_put_({0, 1}, 7);  // "other" is encoded as a vehicle
  EXPECT_LT(MaxAbsDiff(model->forward(batch).class_logits, vehicles), 1e-7);
}

TEST_F(ModelTest, AllPaddingSampleRunsWithoutNaNInOutputsOrGradients) {
  for (const Variant variant : {Variant::kMatchInformer, Variant::kSceneInformer})
  for (const bool position_code : {false, true}) {
    SCOPED_TRACE(VariantName(variant) + (position_code ? " with memory position encoding" : ""));
    ModelConfig config = TinyConfig(variant);
    config.memory_position_encoding = position_code;
    Informer model(config);
    model->train();
    // Sample 1 has no anchors, agents or polylines at all; sample 2 has anchors only.
    const SceneBatch batch = MakeBatch({{2, 3, 4, 5}, {0, 0, 0, 0}, {0, 0, 0, 4}}, 3, 4, 5, 6);
    const ModelOutput out = model->forward(batch);
    EXPECT_TRUE(AllFinite(out));
    const torch::Tensor loss = out.class_logits.square().sum() + out.trajectories.square().mean() +
                               out.position.square().sum() + out.mode_logits.square().sum() +
                               out.heading.sum();
    loss.backward();
    for (const torch::Tensor& p : model->parameters()) {
      ASSERT_TRUE(!p.grad().defined() || torch::isfinite(p.grad()).all().item<bool>());
    }
  }
  // A batch with no agent, polyline or anchor slots at all.
  Informer model(TinyConfig(Variant::kMatchInformer));
  model->eval();
  const ModelOutput empty = model->forward(MakeBatch({{0, 0, 0, 0}}, 0, 0, 0, 3));
  EXPECT_TRUE(AllFinite(empty));
}

TEST_F(ModelTest, RejectsBatchesWithWrongShapes) {
  Informer model(TinyConfig(Variant::kMatchInformer));
  SceneBatch batch = MakeBatch({{3, 2, 5, 6}}, 3, 2, 5, 6);
  batch.agent_features = torch::zeros({1, 3, 10, kAgentStepFeatures});
  try {
    model->forward(batch);
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), HasSubstr("agent_features"));
    EXPECT_THAT(e.what(), HasSubstr("[1, 3, 10, 11]"));
  }
  batch = MakeBatch({{3, 2, 5, 6}}, 3, 2, 5, 6);
  batch.anchor_mask = torch::ones({1, 6}, torch::kLong);
  EXPECT_THROW(model->forward(batch), std::invalid_argument);
}

// --- Configuration -------------------------------------------------------------------------

std::string ErrorOf(const std::string& yaml) {
  try {
    ParseModelConfigYaml(yaml, "test.yaml");
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(ModelConfigTest, YamlRoundTripIsExact) {
  ModelConfig c;
  EXPECT_EQ(ParseModelConfigYaml(ModelConfigToYaml(c), "default"), c);
  c.variant = Variant::kSceneInformer;
  c.d_model = 96;
  c.heads = 3;
  c.dropout = 0.123456789012345;
  c.agent_mlp_hidden = {7, 8, 9};
  c.polyline_pooled_hidden = {};
  c.heading_decoupling = false;
  c.trajectory_loss = false;
  c.lambda_class = 1.0 / 3.0;
  c.auxiliary_losses = true;
  c.no_class_weight = 1e-7;
  c.sceneinformer_class_weights = {0.5, 123.25};
  c.train.seed = 18446744073709551615ull;
  c.train.lr_peak = 3.14159e-5;
  c.train.grad_clip_norm = 0.0;
  const std::string text = ModelConfigToYaml(c);
  const ModelConfig back = ParseModelConfigYaml(text, "round-trip");
  EXPECT_EQ(back, c);
  EXPECT_EQ(ModelConfigToYaml(back), text);
  EXPECT_EQ(back.dropout, c.dropout);
  EXPECT_EQ(back.train.seed, c.train.seed);
  EXPECT_NE(back, ModelConfig());
}

TEST(ModelConfigTest, AbsentKeysKeepDefaults) {
  const ModelConfig c = ParseModelConfigYaml("d_model: 32\ntrain:\n  steps: 5\n", "t");
  ModelConfig expected;
  expected.d_model = 32;
  expected.train.steps = 5;
  EXPECT_EQ(c, expected);
  EXPECT_EQ(ParseModelConfigYaml("", "empty"), ModelConfig());
}

TEST(ModelConfigTest, StrictParsingNamesLineFieldAndValue) {
  std::string e = ErrorOf("d_model: 64\nhaeds: 4\n");
  EXPECT_THAT(e, HasSubstr("test.yaml:2"));
  EXPECT_THAT(e, HasSubstr("unknown key 'haeds'"));
  e = ErrorOf("d_model: 64\ntrain:\n  steps: 10\n  lr: 0.1\n");
  EXPECT_THAT(e, HasSubstr("test.yaml:4"));
  EXPECT_THAT(e, HasSubstr("unknown key 'train.lr'"));
  e = ErrorOf("encoder_layers: two\n");
  EXPECT_THAT(e, HasSubstr("test.yaml:1"));
  EXPECT_THAT(e, HasSubstr("encoder_layers"));
  EXPECT_THAT(e, HasSubstr("'two'"));
  e = ErrorOf("# comment\nagent_mlp_hidden: 128\n");
  EXPECT_THAT(e, HasSubstr("test.yaml:2"));
  EXPECT_THAT(e, HasSubstr("agent_mlp_hidden"));
  e = ErrorOf("agent_mlp_hidden: [128, x]\n");
  EXPECT_THAT(e, HasSubstr("agent_mlp_hidden[1]"));
  e = ErrorOf("heading_decoupling: maybe\n");
  EXPECT_THAT(e, HasSubstr("heading_decoupling"));
  EXPECT_THAT(e, HasSubstr("'maybe'"));
  e = ErrorOf("variant: detr\n");
  EXPECT_THAT(e, HasSubstr("test.yaml:1"));
  EXPECT_THAT(e, HasSubstr("'detr'"));
  e = ErrorOf("train:\n  seed: -1\n");
  EXPECT_THAT(e, HasSubstr("test.yaml:2"));
  EXPECT_THAT(e, HasSubstr("train.seed"));
  e = ErrorOf("d_model: 64\nd_model: 32\n");
  EXPECT_THAT(e, HasSubstr("repeated key 'd_model'"));
  e = ErrorOf("d_model: [64\n");
  EXPECT_THAT(e, HasSubstr("malformed YAML"));
}

TEST(ModelConfigTest, OutOfRangeValuesAreRejectedWithTheirLine) {
  std::string e = ErrorOf("d_model: 64\n\ndropout: 1.5\n");
  EXPECT_THAT(e, HasSubstr("test.yaml:3"));
  EXPECT_THAT(e, HasSubstr("dropout = 1.5"));
  e = ErrorOf("d_model: 64\nheads: 5\n");
  EXPECT_THAT(e, HasSubstr("test.yaml:2"));
  EXPECT_THAT(e, HasSubstr("heads = 5"));
  EXPECT_THAT(e, HasSubstr("divide d_model = 64"));
  e = ErrorOf("num_modes: 0\n");
  EXPECT_THAT(e, HasSubstr("num_modes = 0"));
  e = ErrorOf("polyline_point_widths: []\n");
  EXPECT_THAT(e, HasSubstr("polyline_point_widths = []"));
  e = ErrorOf("trajectory_head_hidden: [256, -3]\n");
  EXPECT_THAT(e, HasSubstr("trajectory_head_hidden = [256, -3]"));
  e = ErrorOf("sceneinformer_class_weights: [1, 50, 3]\n");
  EXPECT_THAT(e, HasSubstr("sceneinformer_class_weights"));
  e = ErrorOf("no_class_weight: 0\n");
  EXPECT_THAT(e, HasSubstr("no_class_weight = 0"));
  e = ErrorOf("train:\n  batch_size: 8\n  lr_peak: -1e-4\n");
  EXPECT_THAT(e, HasSubstr("test.yaml:3"));
  EXPECT_THAT(e, HasSubstr("train.lr_peak = -0.0001"));
  e = ErrorOf("lambda_pos: .nan\n");
  EXPECT_THAT(e, HasSubstr("lambda_pos"));
  ModelConfig bad;
  bad.heads = 0;
  EXPECT_THROW(ValidateModelConfig(bad), std::invalid_argument);
  EXPECT_THROW({ Informer model(bad); }, std::invalid_argument);
}

TEST(ModelConfigTest, LoadNamesTheMissingFile) {
  try {
    LoadModelConfigYaml("/nonexistent/model.yaml");
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), HasSubstr("/nonexistent/model.yaml"));
  }
}

std::string ConfigPath(const std::string& name) {
  return occplan::testing::SourceDir() + "/configs/" + name;
}

TEST_F(ModelTest, EveryPresetLoadsBuildsAndRuns) {
  int presets = 0;
  for (const auto& entry : std::filesystem::directory_iterator(ConfigPath(""))) {
    const std::string name = entry.path().filename().string();
    const bool model_preset =
        name.rfind("matchinformer", 0) == 0 || name.rfind("sceneinformer", 0) == 0;
    if (entry.path().extension() != ".yaml" || !model_preset) {
      continue;
    }
    SCOPED_TRACE(name);
    ++presets;
    const ModelConfig config = LoadModelConfigYaml(entry.path().string());
    EXPECT_EQ(ParseModelConfigYaml(ModelConfigToYaml(config), name), config);
    Informer model(config);
    model->eval();
    torch::NoGradGuard no_grad;
    const ModelOutput out = model->forward(MakeBatch({{3, 2, 5, 4}}, 3, 2, 5, 4));
    EXPECT_EQ(out.trajectories.size(2), config.num_modes);
    EXPECT_TRUE(AllFinite(out));
    std::cout << name << ": " << CountParameters(*model) << " parameters\n";
  }
  EXPECT_GE(presets, 6);
}

TEST_F(ModelTest, SmallPresetsShareWidthAndDepthAndDifferOnlyInVariant) {
  const ModelConfig match = LoadModelConfigYaml(ConfigPath("matchinformer-small.yaml"));
  ModelConfig scene = LoadModelConfigYaml(ConfigPath("sceneinformer-small.yaml"));
  EXPECT_EQ(match.variant, Variant::kMatchInformer);
  EXPECT_EQ(scene.variant, Variant::kSceneInformer);
  EXPECT_EQ(match.num_modes, 6);
  scene.variant = Variant::kMatchInformer;
  // The class term's weight is MatchInformer's own (SceneInformer's loss has none; docs/results.md,
  // "The class term's weight").
  EXPECT_EQ(match.omega_class, 10.0);
  EXPECT_EQ(scene.omega_class, 1.0);
  scene.omega_class = match.omega_class;
  EXPECT_EQ(scene, match);
  ModelConfig no_traj = LoadModelConfigYaml(ConfigPath("matchinformer-small-no-traj.yaml"));
  EXPECT_FALSE(no_traj.trajectory_loss);
  no_traj.trajectory_loss = true;
  EXPECT_EQ(no_traj, match);
  ModelConfig no_yaw = LoadModelConfigYaml(ConfigPath("matchinformer-small-no-yaw.yaml"));
  EXPECT_FALSE(no_yaw.heading_decoupling);
  no_yaw.heading_decoupling = true;
  EXPECT_EQ(no_yaw, match);
}

TEST_F(ModelTest, PaperPresetsMatchThePublishedSizesWithinTenPercent) {
  // Published: MatchInformer 2.5 M parameters, SceneInformer 11.3 M (MatchInformer paper, §IV-C).
  const std::vector<std::pair<std::string, double>> published = {
      {"matchinformer-paper.yaml", 2.5e6}, {"sceneinformer-paper.yaml", 11.3e6}};
  for (const auto& [name, size] : published) {
    SCOPED_TRACE(name);
    Informer model(LoadModelConfigYaml(ConfigPath(name)));
    const double count = static_cast<double>(CountParameters(*model));
    EXPECT_NEAR(count / size, 1.0, 0.10) << count << " parameters";
  }
}

TEST_F(ModelTest, CountParametersCountsEveryWeight) {
  // Linear(3 → 4): 3·4 + 4 = 16; Linear(4 → 2): 4·2 + 2 = 10.
  Mlp mlp(3, std::vector<std::int64_t>{4}, 2);
  EXPECT_EQ(CountParameters(*mlp), 26);
  // With LayerNorm on the hidden layer: + 2·4.
  Mlp normed(3, std::vector<std::int64_t>{4}, 2, /*normalize=*/true);
  EXPECT_EQ(CountParameters(*normed), 34);
}

}  // namespace
}  // namespace occplan::model

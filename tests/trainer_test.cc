// Tests of the trainer and its checkpoints on a tiny configuration: resuming equals an
// uninterrupted run, checkpoints round-trip (weights, optimiser, generator, progress) and
// refuse bad files, the schedule's shape, and a one-batch overfit that shows the losses, the
// matching and the optimiser work together.
#include <ATen/CPUGeneratorImpl.h>
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cmath>
#include <filesystem>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "occplan/train/checkpoint.h"
#include "occplan/train/dataset.h"
#include "occplan/train/losses.h"
#include "occplan/train/trainer.h"
#include "test_utils.h"

namespace occplan::train {
namespace {

model::ModelConfig TinyConfig() { return testing::TinyTrainingConfig(); }

/// Small samples: few anchors, agents and polylines.
DataOptions TinyData() {
  DataOptions d;
  d.features.max_anchors = 48;
  d.features.max_agents = 12;
  d.features.max_polylines = 24;
  return d;
}

TrainOptions TinyRun(const std::string& out_dir) {
  TrainOptions o;
  o.config = TinyConfig();
  o.data = TinyData();
  o.out_dir = out_dir;
  o.threads = 1;
  o.validation_samples = 2;
  o.progress = false;
  return o;
}

/// The train rows of a CSV log without the elapsed-time column.
std::vector<std::string> TrainRows(const std::string& path) {
  std::vector<std::string> rows;
  std::istringstream in(occplan::testing::ReadFile(path));
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("train,", 0) != 0) continue;
    rows.push_back(line.substr(0, line.rfind(',')));
  }
  return rows;
}

double MaxParameterDifference(model::Informer& a, model::Informer& b) {
  const auto pa = a->parameters(), pb = b->parameters();
  EXPECT_EQ(pa.size(), pb.size());
  double worst = 0.0;
  for (std::size_t i = 0; i < pa.size() && i < pb.size(); ++i)
    worst = std::max(worst, (pa[i] - pb[i]).abs().max().item<double>());
  return worst;
}

/// Whether `f` throws std::runtime_error with every one of `parts` in its message.
template <typename F>
void ExpectRuntimeError(F f, const std::vector<std::string>& parts) {
  try {
    f();
    ADD_FAILURE() << "expected std::runtime_error";
  } catch (const std::runtime_error& e) {
    for (const std::string& part : parts) {
      EXPECT_NE(std::string(e.what()).find(part), std::string::npos)
          << "'" << part << "' missing from: " << e.what();
    }
  }
}

class TrainerTest : public ::testing::Test {
 protected:
  void SetUp() override { torch::set_num_threads(1); }
};

TEST_F(TrainerTest, LearningRateWarmsUpThenDecaysLinearly) {
  model::TrainConfig s;
  s.lr_peak = 1.0;
  s.warmup_steps = 2;
  EXPECT_DOUBLE_EQ(LearningRate(s, 6, 0), 0.5);
  EXPECT_DOUBLE_EQ(LearningRate(s, 6, 1), 1.0);
  EXPECT_DOUBLE_EQ(LearningRate(s, 6, 2), 1.0);  // first decay step: 4 of 4 left
  EXPECT_DOUBLE_EQ(LearningRate(s, 6, 3), 0.75);
  EXPECT_DOUBLE_EQ(LearningRate(s, 6, 5), 0.25);  // the last step never has lr 0
  s.warmup_steps = 0;
  EXPECT_DOUBLE_EQ(LearningRate(s, 4, 0), 1.0);
  EXPECT_DOUBLE_EQ(LearningRate(s, 4, 3), 0.25);
}

TEST_F(TrainerTest, IdenticalRunsGiveIdenticalWeights) {
  const std::string root = occplan::testing::TempDir();
  const TrainResult a = Train(TinyRun(root + "/a"));
  const TrainResult b = Train(TinyRun(root + "/b"));
  InferenceModel ma = LoadModelForInference(a.checkpoint_path);
  InferenceModel mb = LoadModelForInference(b.checkpoint_path);
  EXPECT_EQ(MaxParameterDifference(ma.network, mb.network), 0.0);
  EXPECT_EQ(TrainRows(a.log_path), TrainRows(b.log_path));
}

TEST_F(TrainerTest, ResumedRunEqualsUninterruptedRun) {
  const std::string root = occplan::testing::TempDir();
  const TrainResult whole = Train(TinyRun(root + "/whole"));
  EXPECT_EQ(whole.first_step, 0);
  EXPECT_EQ(whole.steps_done, 6);

  TrainOptions first = TinyRun(root + "/split");
  first.stop_at_step = 3;
  const TrainResult half = Train(first);
  EXPECT_EQ(half.steps_done, 3);
  TrainOptions second = TinyRun(root + "/split");
  second.resume = true;
  const TrainResult rest = Train(second);
  EXPECT_EQ(rest.first_step, 3);
  EXPECT_EQ(rest.steps_done, 6);

  InferenceModel a = LoadModelForInference(whole.checkpoint_path);
  InferenceModel b = LoadModelForInference(rest.checkpoint_path);
  EXPECT_EQ(a.step, 6);
  EXPECT_EQ(b.step, 6);
  // Bit for bit: the resumed run computes exactly what the uninterrupted one did.
  EXPECT_EQ(MaxParameterDifference(a.network, b.network), 0.0);
  // The loss curve (every logged term of every step) is the same.
  const std::vector<std::string> rows_whole = TrainRows(whole.log_path);
  const std::vector<std::string> rows_split = TrainRows(rest.log_path);
  ASSERT_EQ(rows_whole.size(), 6u);
  EXPECT_EQ(rows_whole, rows_split);
  // Validation rows carry the redundancy figure.
  const std::string log = occplan::testing::ReadFile(rest.log_path);
  EXPECT_NE(log.find("positives_per_hidden_agent"), std::string::npos);
  EXPECT_NE(log.find("\nvalidation,3,"), std::string::npos);
  EXPECT_NE(log.find("\nvalidation,6,"), std::string::npos);
  ASSERT_TRUE(rest.last_validation.has_value());
  EXPECT_EQ(rest.last_validation->samples, 2);
}

TEST_F(TrainerTest, RefusesToOverwriteARunWithoutResume) {
  const std::string root = occplan::testing::TempDir();
  TrainOptions o = TinyRun(root + "/run");
  o.stop_at_step = 1;
  o.validation_samples = 0;
  Train(o);
  ExpectRuntimeError([&] { Train(o); }, {"checkpoint.pt", "--resume"});
}

TEST_F(TrainerTest, FineTuneStartsFromTheCheckpointsWeightsOnNewSamplesWithItsOwnLoss) {
  const std::string root = occplan::testing::TempDir();
  TrainOptions base_run = TinyRun(root + "/base");
  base_run.config.dropout = 0.0;  // the first step's loss is then a function of the weights
  base_run.validation_samples = 0;
  const TrainResult base = Train(base_run);
  const int batch_size = static_cast<int>(base_run.config.train.batch_size);
  const std::int64_t base_samples = base.steps_done * batch_size;

  TrainOptions tune = TinyRun(root + "/tune");
  tune.config = base_run.config;
  tune.config.no_class_weight = 0.4;  // a loss setting: may differ
  tune.config.train.steps = 2;
  tune.validation_samples = 0;
  tune.init_from = base.checkpoint_path;
  const TrainResult tuned = Train(tune);
  EXPECT_EQ(tuned.first_step, 0);
  EXPECT_EQ(tuned.steps_done, 2);

  // Its first step's loss (taken before the update) is the base model's loss on the samples
  // after the base run's, under the fine-tune's no-class weight.
  InferenceModel start = LoadModelForInference(base.checkpoint_path);
  start.network->train();
  const SampleSource source(Split::kTrain, TinyData());
  const Batch batch = MakeBatch(source, base_samples, batch_size, 1);
  torch::NoGradGuard no_grad;
  const LossValues expected = ToValues(ComputeLoss(tune.config, start.network->forward(batch.input),
                                                   batch.input, batch.targets));
  model::ModelConfig base_loss_config = tune.config;
  base_loss_config.no_class_weight = base_run.config.no_class_weight;
  const LossValues with_base_weight = ToValues(ComputeLoss(
      base_loss_config, start.network->forward(batch.input), batch.input, batch.targets));
  const std::vector<std::string> rows = TrainRows(tuned.log_path);
  ASSERT_EQ(rows.size(), 2u);
  std::vector<std::string> fields;
  std::istringstream row(rows[0]);
  for (std::string f; std::getline(row, f, ',');) fields.push_back(f);
  ASSERT_GE(fields.size(), 4u);
  const double logged_total = std::stod(fields[3]);
  EXPECT_NEAR(logged_total, expected.total, 1e-6 * std::max(1.0, std::fabs(expected.total)));
  // The weight matters here, so the comparison above tells the two losses apart.
  EXPECT_GT(std::fabs(with_base_weight.total - expected.total), 1e-4);

  // The fine-tune's checkpoint holds its own loss settings and data position.
  const InferenceModel end = LoadModelForInference(tuned.checkpoint_path);
  EXPECT_EQ(end.config.no_class_weight, 0.4);
  EXPECT_EQ(end.step, 2);

  // A different network, or a fine-tune that also resumes, is refused before anything is made.
  TrainOptions wider = tune;
  wider.out_dir = root + "/wider";
  wider.config.d_model *= 2;
  ExpectRuntimeError([&] { Train(wider); }, {base.checkpoint_path, "d_model"});
  EXPECT_FALSE(std::filesystem::exists(wider.out_dir));
  TrainOptions both = tune;
  both.resume = true;
  EXPECT_THROW(Train(both), std::invalid_argument);
}

TEST_F(TrainerTest, AuxiliaryLossesAddEachEarlierLayersLossOnItsOwnMatching) {
  for (const model::Variant variant :
       {model::Variant::kMatchInformer, model::Variant::kSceneInformer}) {
    SCOPED_TRACE(model::VariantName(variant));
    model::ModelConfig config = TinyConfig();
    config.variant = variant;
    config.dropout = 0.0;
    config.decoder_layers = 3;
    config.auxiliary_losses = true;
    torch::manual_seed(5);
    model::Informer network(config);
    network->train();
    const SampleSource source(Split::kTrain, TinyData());
    const Batch batch = MakeBatch(source, 0, 4, 1);
    torch::NoGradGuard no_grad;
    const model::ModelOutput output = network->forward(batch.input);
    ASSERT_EQ(output.auxiliary.size(), 2u);
    const LossValues all = ToValues(ComputeLoss(config, output, batch.input, batch.targets));

    model::ModelOutput last = output;
    last.auxiliary.clear();
    const LossValues last_only = ToValues(ComputeLoss(config, last, batch.input, batch.targets));
    double sum = last_only.total;
    for (const model::ModelOutput& layer : output.auxiliary) {
      sum += ToValues(ComputeLoss(config, layer, batch.input, batch.targets)).total;
    }
    EXPECT_NEAR(all.total, sum, 1e-5 * std::max(1.0, std::fabs(sum)));
    EXPECT_GT(all.total - last_only.total, 1e-3);  // the auxiliary terms are really added
    // The reported terms are the last layer's.
    EXPECT_EQ(all.classification, last_only.classification);
    EXPECT_EQ(all.position, last_only.position);
    EXPECT_EQ(all.trajectory, last_only.trajectory);
  }
}

TEST_F(TrainerTest, CheckpointRoundTripRestoresWeightsOptimizerAndProgress) {
  const model::ModelConfig config = TinyConfig();
  const SampleSource source(Split::kTrain, TinyData());
  const Batch batch = MakeBatch(source, 0, 2, 1);
  torch::manual_seed(11);
  model::Informer original(config);
  torch::optim::AdamW optimizer = MakeOptimizer(config, original);
  TrainStep(original, optimizer, config, batch, 1e-3);
  const std::string path = occplan::testing::TempDir() + "/checkpoint.pt";
  SaveCheckpoint(path, config, original, &optimizer, {1, 2});

  // Inference: same outputs in eval mode.
  InferenceModel loaded = LoadModelForInference(path);
  EXPECT_TRUE(loaded.config == config);
  EXPECT_FALSE(loaded.network->is_training());
  original->eval();
  {
    torch::NoGradGuard no_grad;
    const model::ModelOutput x = original->forward(batch.input);
    const model::ModelOutput y = loaded.network->forward(batch.input);
    EXPECT_LE((x.class_logits - y.class_logits).abs().max().item<double>(), 1e-6);
    EXPECT_LE((x.position - y.position).abs().max().item<double>(), 1e-6);
    EXPECT_LE((x.trajectories - y.trajectories).abs().max().item<double>(), 1e-6);
    EXPECT_LE((x.mode_logits - y.mode_logits).abs().max().item<double>(), 1e-6);
  }

  // Training state: a further step from the loaded state equals one from the original.
  torch::manual_seed(999);  // a different initialisation, overwritten by the load
  model::Informer resumed(config);
  torch::optim::AdamW resumed_optimizer = MakeOptimizer(config, resumed);
  const TrainingProgress progress = LoadCheckpoint(path, config, resumed, &resumed_optimizer);
  EXPECT_EQ(progress.step, 1);
  EXPECT_EQ(progress.next_sample, 2);
  at::Generator generator = at::detail::getDefaultCPUGenerator();
  const torch::Tensor state = generator.get_state();
  TrainStep(resumed, resumed_optimizer, config, batch, 1e-3);
  generator.set_state(state);
  TrainStep(original, optimizer, config, batch, 1e-3);
  EXPECT_LE(MaxParameterDifference(original, resumed), 1e-6);
}

TEST_F(TrainerTest, BadCheckpointsAreRefusedWithTheFileAndTheReason) {
  const model::ModelConfig config = TinyConfig();
  const std::string dir = occplan::testing::TempDir();
  torch::manual_seed(3);
  model::Informer network(config);
  const std::string good = dir + "/good.pt";
  SaveCheckpoint(good, config, network, nullptr, {0, 0});
  const std::string bytes = occplan::testing::ReadFile(good);

  const std::string missing = dir + "/missing.pt";
  ExpectRuntimeError([&] { LoadModelForInference(missing); }, {missing, "does not exist"});

  const std::string truncated = dir + "/truncated.pt";
  occplan::testing::WriteFile(truncated, bytes.substr(0, bytes.size() / 2));
  ExpectRuntimeError([&] { LoadModelForInference(truncated); }, {truncated});

  const std::string garbage = dir + "/garbage.pt";
  occplan::testing::WriteFile(garbage, std::string(4096, 'x'));
  ExpectRuntimeError([&] { LoadModelForInference(garbage); }, {garbage});

  // Another preset: the variant and a width differ.
  model::ModelConfig other = config;
  other.variant = model::Variant::kSceneInformer;
  model::Informer other_network(other);
  ExpectRuntimeError([&] { LoadCheckpoint(good, other, other_network, nullptr); },
                     {good, "variant"});
  model::ModelConfig wider = config;
  wider.d_model = 32;
  model::Informer wider_network(wider);
  ExpectRuntimeError([&] { LoadCheckpoint(good, wider, wider_network, nullptr); },
                     {good, "d_model: 16", "d_model: 32"});

  // A model-only checkpoint cannot resume training.
  torch::optim::AdamW optimizer = MakeOptimizer(config, network);
  ExpectRuntimeError([&] { LoadCheckpoint(good, config, network, &optimizer); },
                     {good, "optimiser"});
}

TEST_F(TrainerTest, OneBatchOverfitLearnsTheHiddenAgent) {
  model::ModelConfig config = TinyConfig();
  config.dropout = 0.0;
  config.d_model = 32;
  config.train.lr_peak = 3e-3;
  config.train.weight_decay = 0.0;
  const SampleSource source(Split::kTrain, TinyData());
  // The first training sample with a hidden agent that has a label anchor.
  std::int64_t index = -1;
  for (std::int64_t i = 0; i < 60 && index < 0; ++i) {
    const Example e = source.Get(i);
    for (const model::TargetAgent& agent : e.targets.agents)
      if (agent.hidden && agent.label_anchor >= 0) index = i;
  }
  ASSERT_GE(index, 0) << "no training sample among the first 60 has a hidden agent";
  const Batch batch = MakeBatch(source, index, 1, 1);

  torch::manual_seed(17);
  model::Informer network(config);
  torch::optim::AdamW optimizer = MakeOptimizer(config, network);
  const double first = TrainStep(network, optimizer, config, batch, 3e-3).loss.total;
  double last = first;
  // 2,000 steps: trained to convergence. At 400 the positions were still settling, and whether
  // each matched one was within 0.5 m depended on centimetres of the sample's inputs (it failed
  // when driver headings were made continuous through corners; 1,500–3,000 steps all pass).
  for (int step = 1; step < 2000; ++step)
    last = TrainStep(network, optimizer, config, batch, 3e-3).loss.total;
  EXPECT_LE(last, 0.1 * first) << "first " << first << ", last " << last;

  network->eval();
  torch::NoGradGuard no_grad;
  const model::ModelOutput out = network->forward(batch.input);
  const torch::Tensor sigma = HungarianMatch(out, batch.input.anchor_mask, batch.targets,
                                             {config.lambda_pos, config.lambda_class});
  int checked = 0;
  for (int64_t n = 0; n < sigma.size(1); ++n) {
    const int64_t g = sigma[0][n].item<int64_t>();
    if (g < 0 || !batch.targets.gt_hidden[0][g].item<bool>()) continue;
    const double dx =
        out.position[0][n][0].item<double>() - batch.targets.gt_position[0][g][0].item<double>();
    const double dy =
        out.position[0][n][1].item<double>() - batch.targets.gt_position[0][g][1].item<double>();
    EXPECT_LT(std::hypot(dx, dy), 0.5) << "hidden agent " << g << " at anchor " << n;
    ++checked;
  }
  EXPECT_GE(checked, 1);
}

}  // namespace
}  // namespace occplan::train

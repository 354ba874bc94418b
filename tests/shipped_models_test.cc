// The checkpoints shipped in models/: they load on the CPU, match their names, predict, beat an
// untrained network on held-out data, and show the paper's point on the same test samples:
// MatchInformer predicts fewer positives per hidden agent than SceneInformer.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <string>

#include "occplan/model/informer.h"
#include "occplan/perception/observation.h"
#include "occplan/predict/predictor.h"
#include "occplan/scenario/io.h"
#include "occplan/train/checkpoint.h"
#include "occplan/train/dataset.h"
#include "occplan/train/trainer.h"
#include "test_utils.h"

namespace occplan {
namespace {

namespace fs = std::filesystem;

constexpr int kTestSamples = 48;  ///< Test-split samples 0..47 (seeds 2·10^9 + i).

std::string ModelPath(const std::string& name) {
  return testing::SourceDir() + "/models/" + name + ".pt";
}

#define REQUIRE_SHIPPED(name)                                                       \
  do {                                                                              \
    if (!fs::exists(ModelPath(name))) GTEST_SKIP() << ModelPath(name) << " absent"; \
  } while (0)

class ShippedModelsTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    model::SetComputeThreads(1);
    model::TuneAllocatorForModel();
  }
  static train::ValidationResult Evaluate(const std::string& path) {
    train::InferenceModel loaded = train::LoadModelForInference(path);
    const train::SampleSource test(train::Split::kTest, train::DataOptions{});
    return train::Validate(loaded.network, loaded.config, test, kTestSamples, 8, 1);
  }
};

TEST_F(ShippedModelsTest, LoadMatchTheirNamesAndPredict) {
  for (const char* name : {"matchinformer-small", "sceneinformer-small"}) {
    SCOPED_TRACE(name);
    if (!fs::exists(ModelPath(name))) {
      GTEST_SKIP() << ModelPath(name) << " absent";
    }
    EXPECT_LT(fs::file_size(ModelPath(name)), 20u << 20);
    const std::string variant = std::string(name).substr(0, std::string(name).find('-'));
    PredictorOptions options;
    options.learned.checkpoint = ModelPath(name);
    const auto predictor = MakePredictor(variant, options);
    const Scene scene =
        LoadSceneFile(testing::SourceDir() + "/scenarios/cyclist-behind-parked-van.yaml");
    const Observation obs = Observe(scene, ObservationOptions{}, 0);
    const Prediction p = predictor->Predict(scene, obs);
    ASSERT_FALSE(p.anchors.empty());
    for (const AnchorPrediction& a : p.anchors) {
      ASSERT_TRUE(std::isfinite(a.occupancy));
      for (const PredictedMode& m : a.modes)
        for (const Vec2& q : m.points) ASSERT_TRUE(std::isfinite(q.x) && std::isfinite(q.y));
    }
  }
}

TEST_F(ShippedModelsTest, BeatAnUntrainedNetworkOnTestSamples) {
  for (const char* name : {"matchinformer-small", "sceneinformer-small"}) {
    SCOPED_TRACE(name);
    if (!fs::exists(ModelPath(name))) {
      GTEST_SKIP() << ModelPath(name) << " absent";
    }
    const train::ValidationResult trained = Evaluate(ModelPath(name));
    // The same configuration, freshly initialised.
    const model::ModelConfig config = train::ReadCheckpointConfig(ModelPath(name));
    torch::manual_seed(1);
    model::Informer fresh(config);
    const train::SampleSource test(train::Split::kTest, train::DataOptions{});
    const train::ValidationResult untrained =
        train::Validate(fresh, config, test, kTestSamples, 8, 1);
    std::printf(
        "%s on %d test samples: loss %.3f (untrained %.3f), classification %.3f, "
        "trajectory %.3f, positives per hidden agent %.2f\n",
        name, kTestSamples, trained.loss.total, untrained.loss.total, trained.loss.classification,
        trained.loss.trajectory, trained.positives_per_hidden_agent);
    EXPECT_LT(trained.loss.total, 0.5 * untrained.loss.total);
    EXPECT_LT(trained.loss.classification, untrained.loss.classification);
    EXPECT_LT(trained.loss.trajectory, untrained.loss.trajectory);
  }
}

TEST_F(ShippedModelsTest, MatchInformerIsLessRedundantThanSceneInformer) {
  REQUIRE_SHIPPED("matchinformer-small");
  REQUIRE_SHIPPED("sceneinformer-small");
  const train::ValidationResult match = Evaluate(ModelPath("matchinformer-small"));
  const train::ValidationResult scene = Evaluate(ModelPath("sceneinformer-small"));
  ASSERT_EQ(match.hidden_agents, scene.hidden_agents);  // the same samples
  ASSERT_GT(match.hidden_agents, 0);
  std::printf(
      "positives per hidden agent on %d test samples (%lld hidden agents): "
      "matchinformer %.2f, sceneinformer %.2f\n",
      kTestSamples, static_cast<long long>(match.hidden_agents), match.positives_per_hidden_agent,
      scene.positives_per_hidden_agent);
  EXPECT_LT(match.positives_per_hidden_agent, scene.positives_per_hidden_agent);
}

}  // namespace
}  // namespace occplan

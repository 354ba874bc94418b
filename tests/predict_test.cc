// The Predictor seam: LearnedPredictor, MakePredictor, the Prediction's JSON, the prediction
// picture layers and `occplan predict`.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "occplan/model/config.h"
#include "occplan/model/features.h"
#include "occplan/model/informer.h"
#include "occplan/perception/observation.h"
#include "occplan/predict/predictor.h"
#include "occplan/render/picture.h"
#include "occplan/render/prediction_layers.h"
#include "occplan/scenario/generator.h"
#include "occplan/scenario/layout.h"
#include "occplan/train/checkpoint.h"
#include "test_utils.h"

namespace occplan {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

using testing::SaveFreshCheckpoint;

class PredictTest : public ::testing::Test {
 protected:
  void SetUp() override {
    model::SetComputeThreads(1);
    dir_ = testing::TempDir();
    GeneratorOptions generator;
    generator.layout = LayoutKind::kTJunction;
    scene_ = std::make_unique<Scene>(GenerateScene(generator, 31));
    ObservationOptions observe;
    observe.occlusion_level = 1.0;
    observation_ = Observe(*scene_, observe, 4);
  }
  std::string dir_;
  std::unique_ptr<Scene> scene_;
  Observation observation_;
};

TEST_F(PredictTest, MatchInformerPredictionIsWellFormedAndInTheSceneFrame) {
  LearnedPredictorOptions options;
  options.checkpoint = SaveFreshCheckpoint("matchinformer-small", dir_ + "/mi.pt");
  const LearnedPredictor predictor(options);
  EXPECT_EQ(predictor.name(), "matchinformer");
  const Prediction p = predictor.Predict(*scene_, observation_);
  EXPECT_EQ(p.model, "matchinformer");
  EXPECT_EQ(p.scenario_id, scene_->scenario_id());
  EXPECT_EQ(p.current_step, observation_.current_step);

  const model::SceneSample sample = model::MakeSceneSample(*scene_, observation_);
  ASSERT_EQ(p.anchors.size(), sample.anchors.size());
  ASSERT_GT(p.anchors.size(), 0u);
  // The reference: the network's own ego-frame output on the same input.
  torch::NoGradGuard no_grad;
  train::InferenceModel reference = train::LoadModelForInference(options.checkpoint);
  const model::ModelOutput out = reference.network->forward(model::CollateScenes({sample}));

  for (std::size_t n = 0; n < p.anchors.size(); ++n) {
    const AnchorPrediction& a = p.anchors[n];
    const auto& observed = observation_.anchors[sample.anchors[n].observation_index];
    EXPECT_NEAR(a.anchor.x, observed.position.x, 1e-4);
    EXPECT_NEAR(a.anchor.y, observed.position.y, 1e-4);
    EXPECT_EQ(a.is_grid, sample.anchors[n].is_grid);
    EXPECT_GE(a.occupancy, 0.0);
    EXPECT_LE(a.occupancy, 1.0);
    EXPECT_NEAR(a.occupancy, out.OccupancyProbability()[0][n].item<double>(), 1e-6);
    ASSERT_TRUE(a.class_given_occupied.has_value());
    EXPECT_NEAR(
        (*a.class_given_occupied)[0] + (*a.class_given_occupied)[1] + (*a.class_given_occupied)[2],
        1.0, 1e-9);
    ASSERT_TRUE(a.has_pose);
    // Back to the ego frame with the features' own transform: the network's position.
    const Vec2 ego = sample.ToEgoFrame(a.position);
    EXPECT_NEAR(ego.x, out.position[0][n][0].item<double>(), 1e-4);
    EXPECT_NEAR(ego.y, out.position[0][n][1].item<double>(), 1e-4);
    const double ego_heading =
        std::atan2(out.heading[0][n][1].item<double>(), out.heading[0][n][0].item<double>());
    EXPECT_NEAR(std::remainder(a.heading - sample.ego_heading - ego_heading, 2 * M_PI), 0.0, 1e-5);
    ASSERT_EQ(a.modes.size(), 6u);
    double total = 0.0;
    for (std::size_t m = 0; m < a.modes.size(); ++m) {
      total += a.modes[m].probability;
      if (m > 0) {
        EXPECT_GE(a.modes[m - 1].probability, a.modes[m].probability);
      }
      ASSERT_EQ(a.modes[m].points.size(), static_cast<std::size_t>(model::kFutureSteps));
    }
    EXPECT_NEAR(total, 1.0, 1e-9);
  }
  // The most likely mode's last point, back in the ego frame, is one of the network's modes.
  const AnchorPrediction& first = p.anchors.front();
  const Vec2 end = sample.ToEgoFrame(first.modes.front().points.back());
  double best = 1e9;
  for (int m = 0; m < 6; ++m) {
    best = std::min(best, std::hypot(end.x - out.trajectories[0][0][m][39][0].item<double>(),
                                     end.y - out.trajectories[0][0][m][39][1].item<double>()));
  }
  EXPECT_LT(best, 1e-3);  // the JSON rounds to mm; the struct keeps full precision
}

TEST_F(PredictTest, SceneInformerHasNoClassesAndNoPose) {
  PredictorOptions options;
  options.learned.checkpoint = SaveFreshCheckpoint("sceneinformer-small", dir_ + "/si.pt");
  const auto predictor = MakePredictor("sceneinformer", options);
  const Prediction p = predictor->Predict(*scene_, observation_);
  ASSERT_FALSE(p.anchors.empty());
  for (const AnchorPrediction& a : p.anchors) {
    EXPECT_FALSE(a.class_given_occupied.has_value());
    EXPECT_FALSE(a.has_pose);
    EXPECT_EQ(a.position, a.anchor);
  }
}

TEST_F(PredictTest, PositivesAreSortedAndAboveTheThreshold) {
  Prediction p;
  for (double occ : {0.2, 0.9, 0.51, 0.5, 0.7}) {
    AnchorPrediction a;
    a.occupancy = occ;
    p.anchors.push_back(a);
  }
  EXPECT_EQ(p.Positives(0.5), (std::vector<int>{1, 4, 2}));
  EXPECT_TRUE(p.Positives(0.95).empty());
}

TEST_F(PredictTest, JsonHoldsEveryAnchor) {
  LearnedPredictorOptions options;
  options.checkpoint = SaveFreshCheckpoint("matchinformer-small", dir_ + "/mi.pt");
  const Prediction p = LearnedPredictor(options).Predict(*scene_, observation_);
  const auto j = nlohmann::json::parse(PredictionToJson(p));
  EXPECT_EQ(j["model"], "matchinformer");
  EXPECT_EQ(j["frame"], "scene");
  ASSERT_EQ(j["anchors"].size(), p.anchors.size());
  const auto& a = j["anchors"][0];
  EXPECT_NEAR(a["occupancy"].get<double>(), p.anchors[0].occupancy, 1e-12);
  EXPECT_NEAR(a["position"][0].get<double>(), p.anchors[0].position.x, 1e-3);
  EXPECT_EQ(a["modes"].size(), 6u);
  EXPECT_EQ(a["modes"][0]["points"].size(), static_cast<std::size_t>(model::kFutureSteps));
  EXPECT_EQ(j["positives"].size(), p.Positives(0.5).size());
}

TEST_F(PredictTest, BadCheckpointsAreClearErrors) {
  LearnedPredictorOptions options;
  options.checkpoint = dir_ + "/missing.pt";
  try {
    LearnedPredictor{options};
    FAIL() << "a missing checkpoint loaded";
  } catch (const std::runtime_error& e) {
    EXPECT_THAT(e.what(), HasSubstr("missing.pt"));
  }
  testing::WriteFile(dir_ + "/corrupt.pt", "not a checkpoint at all");
  options.checkpoint = dir_ + "/corrupt.pt";
  EXPECT_THROW(LearnedPredictor{options}, std::runtime_error);

  PredictorOptions by_name;
  by_name.learned.checkpoint = SaveFreshCheckpoint("matchinformer-small", dir_ + "/mi.pt");
  try {
    MakePredictor("sceneinformer", by_name);
    FAIL() << "a MatchInformer checkpoint was accepted as SceneInformer";
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), HasSubstr("holds a matchinformer model"));
  }
  try {
    MakePredictor("crystal-ball", by_name);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), HasSubstr("crystal-ball"));
    EXPECT_THAT(e.what(), HasSubstr("matchinformer"));
  }
}

TEST(PredictionLayersTest, OccupancyRunsFromWhiteToRed) {
  const Color zero = OccupancyLayer::ColorOf(0.0), one = OccupancyLayer::ColorOf(1.0);
  EXPECT_DOUBLE_EQ(zero.r, 1.0);
  EXPECT_DOUBLE_EQ(zero.g, 1.0);
  EXPECT_DOUBLE_EQ(zero.b, 1.0);
  EXPECT_GT(one.r, 0.8);
  EXPECT_LT(one.g, 0.2);
  EXPECT_LT(one.b, 0.2);
  EXPECT_THROW(OccupancyLayer({}, 0.0), std::invalid_argument);

  // Drawn: the pixel at a p = 1 anchor is red, at a p = 0 anchor white.
  RenderOptions options;
  options.width_px = options.height_px = 200;
  options.view_radius_m = 10.0;
  options.legend = options.scale_bar = false;
  options.view_center = Vec2{0.0, 0.0};
  Picture picture(options);
  picture.Add(std::make_unique<OccupancyLayer>(
      std::vector<OccupancyPoint>{{{-5.0, 0.0}, 1.0}, {{5.0, 0.0}, 0.0}}, 1.0));
  const RasterImage image = picture.Rasterize();
  const auto pixel = [&](const Vec2& world) {
    const Vec2 px = picture.WorldToPixel(world);
    const std::size_t i =
        4 * (static_cast<std::size_t>(px.y) * image.width + static_cast<std::size_t>(px.x));
    return std::array<int, 3>{image.rgba[i], image.rgba[i + 1], image.rgba[i + 2]};
  };
  const auto red = pixel({-5.0, 0.0}), white = pixel({5.0, 0.0});
  EXPECT_GT(red[0], 180);
  EXPECT_LT(red[1], 80);
  EXPECT_GT(white[0], 240);
  EXPECT_GT(white[1], 240);
  EXPECT_GT(white[2], 240);
}

TEST(PredictCliTest, WritesJsonAndPicture) {
  const std::string dir = testing::TempDir();
  const std::string model = SaveFreshCheckpoint("matchinformer-small", dir + "/mi.pt");
  const std::string scenario = testing::SourceDir() + "/scenarios/cyclist-behind-parked-van.yaml";
  const auto r = testing::RunCli({"predict", scenario, "--model", model, "--out", dir + "/p.json",
                                  "--picture", dir + "/p.png", "--occlusion-level", "1"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("matchinformer"));
  const auto j = nlohmann::json::parse(testing::ReadFile(dir + "/p.json"));
  EXPECT_GT(j["anchors"].size(), 0u);
  EXPECT_GT(fs::file_size(dir + "/p.png"), 1000u);
}

TEST(PredictCliTest, BadInputIsOneLineNamingIt) {
  const std::string dir = testing::TempDir();
  const std::string scenario = testing::SourceDir() + "/scenarios/cyclist-behind-parked-van.yaml";
  auto r =
      testing::RunCli({"predict", scenario, "--model", dir + "/nope.pt", "--out", dir + "/p.json"});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr("nope.pt"));
  EXPECT_EQ(r.err.find('\n'), r.err.size() - 1) << r.err;
  EXPECT_FALSE(fs::exists(dir + "/p.json"));

  const std::string model = SaveFreshCheckpoint("sceneinformer-small", dir + "/si.pt");
  r = testing::RunCli({"predict", scenario, "--model", model, "--out", dir + "/p.txt"});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr("p.txt"));
  r = testing::RunCli({"predict", scenario, "--model", model, "--out", dir + "/p.json",
                       "--occlusion-level", "1.5"});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr("occlusion"));
}

}  // namespace
}  // namespace occplan

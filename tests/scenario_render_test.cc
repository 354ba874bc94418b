// Every hand-written scenario in scenarios/ loads, validates (the Scene constructor), is observed
// and renders to PNG and SVG. One test per file, so a broken scenario is named in the output.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>

#include "occplan/perception/observation.h"
#include "occplan/render/picture.h"
#include "occplan/scenario/io.h"
#include "test_utils.h"

namespace occplan {
namespace {
namespace fs = std::filesystem;

using testing::ScenarioFiles;

class ScenarioRenderTest : public ::testing::TestWithParam<std::string> {};

TEST_P(ScenarioRenderTest, LoadsValidatesObservesAndRenders) {
  const Scene scene = LoadSceneFile(GetParam());
  EXPECT_EQ(scene.num_steps(), 91);
  ASSERT_TRUE(scene.goal().has_value());
  ObservationOptions options;  // occlusion level 1: every agent occludes
  const Observation obs = Observe(scene, options, 0);
  EXPECT_EQ(obs.observed_tracks.size(), scene.tracks().size());
  RenderOptions render;
  render.width_px = 400;
  render.height_px = 400;
  const Picture picture = MakeScenePicture(scene, &obs, render);
  const std::string png = picture.EncodePng();
  ASSERT_GT(png.size(), 8u);
  EXPECT_EQ(png.substr(1, 3), "PNG");
  EXPECT_NE(picture.EncodeSvg().find("<svg"), std::string::npos);
}

INSTANTIATE_TEST_SUITE_P(Scenarios, ScenarioRenderTest, ::testing::ValuesIn(ScenarioFiles()),
                         [](const ::testing::TestParamInfo<std::string>& param_info) {
                           std::string name = fs::path(param_info.param).stem().string();
                           for (char& c : name)
                             if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
                           return name;
                         });

}  // namespace
}  // namespace occplan

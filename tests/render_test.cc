#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <memory>

#include "occplan/render/chart.h"
#include "occplan/render/layers.h"
#include "occplan/render/painter.h"
#include "occplan/render/picture.h"
#include "occplan/render/style.h"
#include "test_utils.h"

namespace occplan {
namespace {
namespace fs = std::filesystem;
using ::testing::HasSubstr;
using testing::MakeSceneData;
using testing::MakeState;
using testing::MakeStaticTrack;

constexpr double kRangeM = 50.0;
constexpr double kGridSpacingM = 1.5;

// Track indices of the fixture scene.
constexpr int kEgo = 0;
constexpr int kParkedCar = 1;    // Parked beside the road; the focal occluder.
constexpr int kVisiblePed = 2;   // On the near sidewalk, in plain view.
constexpr int kHiddenPed = 3;    // Behind the parked car, about to cross.
constexpr int kOncomingCar = 4;  // Driving towards the ego in the other lane.
constexpr int kFarCyclist = 5;   // Beyond the sensor range.

const Vec2 kParkedCarCenter{12.0, 6.5};
const Vec2 kVisiblePedCenter{8.0, -4.0};
const Vec2 kHiddenPedNow{20.0, 9.5};
// A building whose shadow overlaps the parked car's (x 25..40, y 12..22).
const std::vector<Vec2> kBuilding{{25, 12}, {40, 12}, {40, 22}, {25, 22}};

// A track moving with constant velocity that is at `now` at the current step (10).
Track MakeMovingTrack(std::int64_t id, AgentType type, Vec2 now, double heading, double speed,
                      double length, double width) {
  Track t;
  t.id = id;
  t.type = type;
  const Vec2 v{speed * std::cos(heading), speed * std::sin(heading)};
  for (int s = 0; s < kWomdNumSteps; ++s) {
    const double dt = (s - kWomdCurrentIndex) * kWomdStepSeconds;
    t.states.push_back(
        MakeState(now.x + v.x * dt, now.y + v.y * dt, heading, length, width, v.x, v.y));
  }
  return t;
}

MapFeature Feature(std::int64_t id, MapFeatureType type, std::vector<Vec2> points) {
  MapFeature f;
  f.id = id;
  f.type = type;
  f.points = std::move(points);
  if (type == MapFeatureType::kLaneCenter) f.speed_limit_mps = 13.9;
  return f;
}

// A two-lane street along x: ego lane y = 0 (+x), oncoming lane y = 3.6 (-x), parking strip
// y 5.4..7.6 and sidewalk y 7.6..11.6 on the left, sidewalk y -1.8..-5.8 on the right.
Scene MakeStreetScene() {
  SceneData d = MakeSceneData({
      MakeStaticTrack(1, AgentType::kVehicle, MakeState(kParkedCarCenter.x, kParkedCarCenter.y)),
      MakeStaticTrack(2, AgentType::kPedestrian,
                      MakeState(kVisiblePedCenter.x, kVisiblePedCenter.y, 1.57, 0.6, 0.6)),
      MakeMovingTrack(3, AgentType::kPedestrian, kHiddenPedNow, -1.5708, 1.2, 0.6, 0.6),
      MakeMovingTrack(4, AgentType::kVehicle, {-15.0, 3.6}, 3.14159, 8.0, 4.6, 1.9),
      MakeStaticTrack(5, AgentType::kCyclist, MakeState(55.0, 0.5, 3.14159, 1.8, 0.7)),
  });
  d.tracks[kEgo] = MakeMovingTrack(0, AgentType::kVehicle, {0.0, 0.0}, 0.0, 8.0, 4.8, 1.9);
  int id = 100;
  d.map_features = {
      Feature(id++, MapFeatureType::kLaneCenter, {{-80, 0}, {80, 0}}),
      Feature(id++, MapFeatureType::kLaneCenter, {{80, 3.6}, {-80, 3.6}}),
      Feature(id++, MapFeatureType::kRoadLine, {{-80, 1.8}, {80, 1.8}}),
      Feature(id++, MapFeatureType::kRoadEdge, {{-80, -1.8}, {80, -1.8}}),
      Feature(id++, MapFeatureType::kRoadEdge, {{-80, 7.6}, {80, 7.6}}),
      Feature(id++, MapFeatureType::kSidewalk, {{-80, 7.6}, {80, 7.6}, {80, 11.6}, {-80, 11.6}}),
      Feature(id++, MapFeatureType::kSidewalk, {{-80, -5.8}, {80, -5.8}, {80, -1.8}, {-80, -1.8}}),
      Feature(id++, MapFeatureType::kCrosswalk, {{28, -1.8}, {32, -1.8}, {32, 7.6}, {28, 7.6}}),
      Feature(id++, MapFeatureType::kStaticObstacle, kBuilding),
  };
  for (int k = 0; k < 6; ++k) {
    const double x = 2.0 + 6.0 * k;
    d.map_features.push_back(Feature(id++, MapFeatureType::kParkingSpace,
                                     {{x, 5.4}, {x + 6, 5.4}, {x + 6, 7.6}, {x, 7.6}}));
  }
  PlanningGoal goal;
  goal.position = {45.0, 0.0};
  goal.route = {{0, 0}, {20, 0}, {45, 0}};
  d.goal = goal;
  return Scene(std::move(d));
}

// The shadow of a convex outline seen from `sensor` (all of it within one half-plane):
// silhouette corners pushed out to twice the range, with points along the far arc.
std::vector<Vec2> ShadowOf(const std::vector<Vec2>& outline, Vec2 sensor) {
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  Vec2 lo_corner, hi_corner;
  for (const Vec2& p : outline) {
    const double a = std::atan2(p.y - sensor.y, p.x - sensor.x);
    if (a < lo) lo = a, lo_corner = p;
    if (a > hi) hi = a, hi_corner = p;
  }
  std::vector<Vec2> polygon{lo_corner};
  for (int k = 0; k <= 8; ++k) {
    const double a = lo + (hi - lo) * k / 8.0;
    polygon.push_back(sensor + Vec2{std::cos(a), std::sin(a)} * (2.0 * kRangeM));
  }
  polygon.push_back(hi_corner);
  return polygon;
}

std::vector<Vec2> Outline(const OrientedBox& box) {
  const auto c = box.Corners();
  return {c.begin(), c.end()};
}

// An Observation built by hand (what Observe would produce for the fixture at occlusion 1).
Observation MakeStreetObservation(const Scene& scene) {
  Observation obs;
  obs.first_step = 0;
  obs.current_step = kWomdCurrentIndex;
  obs.sensor_range_m = kRangeM;
  for (int s = 0; s <= kWomdCurrentIndex; ++s)
    obs.sensor_positions.push_back(scene.ego().states[s].position());
  obs.focal_occluder = kParkedCar;
  obs.occluding_tracks = {kParkedCar};
  const int n = static_cast<int>(scene.tracks().size());
  obs.visible.assign(n, std::vector<std::uint8_t>(kWomdCurrentIndex + 1, 1));
  obs.visible[kHiddenPed].assign(kWomdCurrentIndex + 1, 0);
  obs.visible[kFarCyclist].assign(kWomdCurrentIndex + 1, 0);
  const Vec2 sensor = obs.sensor_positions.back();
  obs.current_shadows.push_back(
      {ShadowOf(Outline(scene.track(kParkedCar).states[10].box()), sensor), kParkedCar, -1});
  obs.current_shadows.push_back({ShadowOf(kBuilding, sensor), -1, 8});
  for (int t : {kParkedCar, kVisiblePed, kOncomingCar}) {
    obs.observed_agents.push_back(t);
    obs.anchors.push_back({scene.track(t).states[10].position(), AnchorKind::kObservedAgent, t});
  }
  // Grid anchors at odd multiples of half the spacing, so that multiples of the spacing (where
  // the pixel probes below sit) are never under a dot.
  for (double x = -kRangeM + kGridSpacingM / 2; x < kRangeM; x += kGridSpacingM) {
    for (double y = -kRangeM + kGridSpacingM / 2; y < kRangeM; y += kGridSpacingM) {
      const Vec2 p{x, y};
      if (Distance(p, sensor) > kRangeM || PointInPolygon(p, kBuilding)) continue;
      bool shadowed = false;
      for (const Shadow& s : obs.current_shadows) shadowed |= PointInPolygon(p, s.polygon);
      if (shadowed) obs.anchors.push_back({p, AnchorKind::kGrid, -1});
    }
  }
  obs.num_grid_anchors = static_cast<int>(obs.anchors.size()) - 3;
  int nearest = -1;
  for (int k = 3; k < static_cast<int>(obs.anchors.size()); ++k) {
    if (nearest < 0 || Distance(obs.anchors[k].position, kHiddenPedNow) <
                           Distance(obs.anchors[nearest].position, kHiddenPedNow))
      nearest = k;
  }
  obs.hidden_agents.push_back({kHiddenPed, nearest});
  return obs;
}

// Pixel of a world point in a raster drawn with `view`.
Color PixelAt(const RasterImage& image, const ViewTransform& view, Vec2 world) {
  const Vec2 px = view.WorldToPixel(world);
  return image.At(static_cast<int>(std::floor(px.x)), static_cast<int>(std::floor(px.y)));
}

double Luminance(const Color& c) {
  return 0.2126 * c.r + 0.7152 * c.g + 0.0722 * c.b;
}

// Colours of an 8-bit PNG match a palette colour to within rounding.
void ExpectColorNear(const Color& actual, const Color& expected, const std::string& what) {
  const double tolerance = 1.5 / 255.0;
  EXPECT_NEAR(actual.r, expected.r, tolerance) << what;
  EXPECT_NEAR(actual.g, expected.g, tolerance) << what;
  EXPECT_NEAR(actual.b, expected.b, tolerance) << what;
}

class RenderTest : public ::testing::Test {
 protected:
  RenderTest() : scene_(MakeStreetScene()), obs_(MakeStreetObservation(scene_)) {}
  Scene scene_;
  Observation obs_;
};

std::uint32_t BigEndian32(const std::string& bytes, std::size_t offset) {
  std::uint32_t v = 0;
  for (int k = 0; k < 4; ++k) v = (v << 8) | static_cast<unsigned char>(bytes[offset + k]);
  return v;
}

TEST_F(RenderTest, PngHasSignatureAndRequestedSize) {
  RenderOptions options;
  options.width_px = 640;
  options.height_px = 480;
  const std::string png = MakeScenePicture(scene_, &obs_, options).EncodePng();
  ASSERT_GT(png.size(), 33u);
  EXPECT_EQ(png.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
  EXPECT_EQ(png.substr(12, 4), "IHDR");
  EXPECT_EQ(BigEndian32(png, 16), 640u);
  EXPECT_EQ(BigEndian32(png, 20), 480u);
  const RasterImage image = DecodePng(png);
  EXPECT_EQ(image.width, 640);
  EXPECT_EQ(image.height, 480);
}

TEST_F(RenderTest, PixelsShowAgentsShadowsAndBackground) {
  RenderOptions options;
  options.title = "street";
  options.legend = false;  // The legend box would cover probes in the top-right quarter.
  const Picture picture = MakeScenePicture(scene_, &obs_, options);
  // The view centres on the ego by default.
  EXPECT_NEAR(picture.WorldToPixel({0, 0}).x, 600.0, 1e-9);
  EXPECT_NEAR(picture.WorldToPixel({0, 0}).y, 600.0, 1e-9);
  const RasterImage image = DecodePng(picture.EncodePng());
  const ViewTransform& view = picture.view();

  ExpectColorNear(PixelAt(image, view, kVisiblePedCenter), palette::kPedestrian,
                  "visible pedestrian centre");
  ExpectColorNear(PixelAt(image, view, Vec2{-1.5, 0.0}), palette::kEgo,
                  "ego body behind its heading arrow");

  // Mirror-image probes over the same bare background: one behind the parked car, one in view.
  const Vec2 in_shadow{19.5, 13.5}, in_view{19.5, -13.5};
  ASSERT_TRUE(PointInPolygon(in_shadow, obs_.current_shadows[0].polygon));
  ASSERT_FALSE(PointInPolygon(in_view, obs_.current_shadows[0].polygon));
  const Color shadow = PixelAt(image, view, in_shadow), visible = PixelAt(image, view, in_view);
  EXPECT_LT(Luminance(shadow), Luminance(visible) - 0.1);
  // The visible area is tinted, not bare background.
  const Color bg = options.background;
  EXPECT_GT(std::abs(visible.b - bg.b) + std::abs(visible.r - bg.r) + std::abs(visible.g - bg.g),
            0.03);

  // Where the two shadows overlap the shade is the same as under one of them (union fill).
  const Vec2 both{37.5, 25.5};
  ASSERT_TRUE(PointInPolygon(both, obs_.current_shadows[0].polygon));
  ASSERT_TRUE(PointInPolygon(both, obs_.current_shadows[1].polygon));
  ASSERT_LT(Distance(both, {0, 0}), kRangeM);
  ExpectColorNear(PixelAt(image, view, both), shadow, "overlap of two shadows");

  // Beyond the range circle the shadow is clipped away: bare background.
  const Vec2 shadow_beyond_range{48.0, 28.5};
  ASSERT_TRUE(PointInPolygon(shadow_beyond_range, obs_.current_shadows[0].polygon));
  ASSERT_GT(Distance(shadow_beyond_range, {0, 0}), kRangeM + 1.0);
  ExpectColorNear(PixelAt(image, view, shadow_beyond_range), bg, "shadow beyond the range");
  ExpectColorNear(PixelAt(image, view, {-51.0, 39.0}), bg, "far corner");

  // With the legend, its white box covers the top-right corner.
  options.legend = true;
  const RasterImage with_legend = MakeScenePicture(scene_, &obs_, options).Rasterize();
  ExpectColorNear(image.At(options.width_px - 20, 20), bg, "corner without a legend");
  EXPECT_GT(Luminance(with_legend.At(options.width_px - 20, 20)), Luminance(bg) + 0.02);

  // Buildings stay dark under the visible-area tint.
  EXPECT_LT(Luminance(PixelAt(image, view, {27.0, 14.0})), Luminance(visible) - 0.2);
}

TEST_F(RenderTest, HiddenAgentGetsRedMarkerAndStatuses) {
  const AgentLayer layer(scene_, kWomdCurrentIndex, &obs_);
  EXPECT_EQ(layer.StatusOf(kEgo), AgentLayer::Status::kEgo);
  EXPECT_EQ(layer.StatusOf(kParkedCar), AgentLayer::Status::kObserved);
  EXPECT_EQ(layer.StatusOf(kHiddenPed), AgentLayer::Status::kHidden);
  EXPECT_EQ(layer.StatusOf(kFarCyclist), AgentLayer::Status::kOutOfRange);
  EXPECT_EQ(layer.StatusOf(99), AgentLayer::Status::kAbsent);

  const AgentLayer without_observation(scene_, kWomdCurrentIndex, nullptr);
  EXPECT_EQ(without_observation.StatusOf(kHiddenPed), AgentLayer::Status::kObserved);

  // The ring is drawn at half the diagonal plus 6 px around the hidden agent.
  RenderOptions options;
  const Picture picture = MakeScenePicture(scene_, &obs_, options);
  const RasterImage image = picture.Rasterize();
  const Vec2 c = picture.WorldToPixel(kHiddenPedNow);
  const double ring_px = 0.5 * std::hypot(0.6, 0.6) * picture.view().pixels_per_metre() + 6.0;
  const Color marker = image.At(static_cast<int>(c.x), static_cast<int>(c.y + ring_px));
  EXPECT_GT(marker.r, 0.6);
  EXPECT_LT(marker.g, 0.4);
  EXPECT_LT(marker.b, 0.4);
}

TEST_F(RenderTest, LegendMergesEqualLabelsAcrossLayers) {
  const Picture picture = MakeScenePicture(scene_, &obs_, RenderOptions{});
  const auto entries = picture.LegendEntries();
  auto count = [&](const std::string& label) {
    return std::count_if(entries.begin(), entries.end(),
                         [&](const LegendEntry& e) { return e.label == label; });
  };
  EXPECT_EQ(count("Pedestrian"), 1);
  EXPECT_EQ(count("occluded (in shadow)"), 1);
  EXPECT_EQ(count("hidden agent (true position)"), 1);
  EXPECT_EQ(count("label anchor of a hidden agent"), 1);
  EXPECT_EQ(count("building / static obstacle"), 1);
  EXPECT_EQ(count("Other"), 0);  // No agent of that type in the scene.
}

// A layer written outside the library: the extension point later layers use.
class DiscLayer : public Layer {
 public:
  DiscLayer(Vec2 center, Color color) : center_(center), color_(color) {}
  void Draw(Painter& painter) const override {
    painter.Circle(center_, 3.0, LengthUnit::kMetres, color_, std::nullopt);
  }
  std::vector<LegendEntry> Legend() const override {
    return {{"disc", LegendSymbol::kGradient, Color::Rgb(255, 255, 255), std::nullopt, color_}};
  }
  std::string name() const override { return "disc"; }

 private:
  Vec2 center_;
  Color color_;
};

TEST(RenderLayerTest, CustomLayersDrawInOrderAddedAndShareTheLegend) {
  RenderOptions options;
  options.width_px = 200;
  options.height_px = 100;
  options.view_center = Vec2{0.0, 0.0};
  options.view_radius_m = 10.0;
  options.legend = false;
  options.scale_bar = false;
  Picture picture(options);
  const Color red = Color::Rgb(200, 0, 0), blue = Color::Rgb(0, 0, 200);
  picture.Add(std::make_unique<DiscLayer>(Vec2{0.0, 0.0}, red));
  picture.Add(std::make_unique<DiscLayer>(Vec2{2.0, 0.0}, blue));  // Drawn over the red one.
  EXPECT_EQ(picture.LegendEntries().size(), 1u);
  const RasterImage image = picture.Rasterize();
  ExpectColorNear(PixelAt(image, picture.view(), {-2.0, 0.0}), red, "first layer only");
  ExpectColorNear(PixelAt(image, picture.view(), {1.0, 0.0}), blue, "second over first");
  ExpectColorNear(PixelAt(image, picture.view(), {-8.0, 3.5}), options.background, "outside");
  EXPECT_THROW(picture.Add(nullptr), std::invalid_argument);
}

TEST(RenderLayerTest, ViewTransformIsYUpAndInvertible) {
  const ViewTransform view(400, 200, {10.0, 5.0}, 20.0);
  EXPECT_DOUBLE_EQ(view.pixels_per_metre(), 10.0);
  const Vec2 centre = view.WorldToPixel({10.0, 5.0});
  EXPECT_DOUBLE_EQ(centre.x, 200.0);
  EXPECT_DOUBLE_EQ(centre.y, 100.0);
  const Vec2 up = view.WorldToPixel({10.0, 6.0});
  EXPECT_DOUBLE_EQ(up.y, 90.0);  // One metre north is ten pixels up.
  const Vec2 back = view.PixelToWorld(view.WorldToPixel({-3.25, 7.5}));
  EXPECT_NEAR(back.x, -3.25, 1e-12);
  EXPECT_NEAR(back.y, 7.5, 1e-12);
  EXPECT_THROW(ViewTransform(0, 10, {0, 0}, 1.0), std::invalid_argument);
}

TEST(RenderLayerTest, ScaleBarLengthsAreRound) {
  EXPECT_DOUBLE_EQ(RoundScaleLength(37.0), 20.0);
  EXPECT_DOUBLE_EQ(RoundScaleLength(60.0), 50.0);
  EXPECT_DOUBLE_EQ(RoundScaleLength(9.99), 5.0);
  EXPECT_DOUBLE_EQ(RoundScaleLength(10.0), 10.0);
  EXPECT_DOUBLE_EQ(RoundScaleLength(120.0), 100.0);
  EXPECT_DOUBLE_EQ(RoundScaleLength(0.3), 0.2);
}

TEST(RenderLayerTest, InvalidOptionsNameTheField) {
  RenderOptions options;
  options.width_px = 0;
  try {
    Picture picture(options);
    FAIL() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), HasSubstr("width_px"));
    EXPECT_THAT(e.what(), HasSubstr("0"));
  }
  options = RenderOptions{};
  options.view_radius_m = -1.0;
  EXPECT_THROW(Picture{options}, std::invalid_argument);
  options = RenderOptions{};
  options.view_center = Vec2{std::nan(""), 0.0};
  EXPECT_THROW(Picture{options}, std::invalid_argument);
}

TEST_F(RenderTest, SvgIsAnSvgDocument) {
  RenderOptions options;
  options.width_px = 300;
  options.height_px = 200;
  const std::string svg = MakeScenePicture(scene_, &obs_, options).EncodeSvg();
  EXPECT_EQ(svg.rfind("<?xml", 0), 0u);
  EXPECT_THAT(svg, HasSubstr("<svg"));
  EXPECT_THAT(svg, HasSubstr("width=\"300"));
  EXPECT_THAT(svg, HasSubstr("</svg>"));
}

TEST_F(RenderTest, EncodingIsDeterministic) {
  RenderOptions options;
  options.width_px = 320;
  options.height_px = 320;
  const Picture picture = MakeScenePicture(scene_, &obs_, options);
  EXPECT_EQ(picture.EncodePng(), picture.EncodePng());
  EXPECT_EQ(picture.EncodePng(), MakeScenePicture(scene_, &obs_, options).EncodePng());
}

TEST_F(RenderTest, SavePicksTheFormatByExtension) {
  const std::string dir = testing::TempDir();
  RenderOptions options;
  options.width_px = 200;
  options.height_px = 150;
  const Picture picture = MakeScenePicture(scene_, &obs_, options);
  picture.Save(dir + "/scene.PNG");
  EXPECT_EQ(DecodePng(testing::ReadFile(dir + "/scene.PNG")).width, 200);
  picture.Save(dir + "/scene.Svg");
  EXPECT_EQ(testing::ReadFile(dir + "/scene.Svg").rfind("<?xml", 0), 0u);

  for (const std::string bad : {"/scene.jpg", "/scene", "/scene.png.txt"}) {
    try {
      picture.Save(dir + bad);
      ADD_FAILURE() << "no exception for " << bad;
    } catch (const std::invalid_argument& e) {
      EXPECT_THAT(e.what(), HasSubstr(dir + bad));
      EXPECT_THAT(e.what(), HasSubstr(".png"));
      EXPECT_THAT(e.what(), HasSubstr(".svg"));
    }
    EXPECT_FALSE(fs::exists(dir + bad));
  }
}

TEST_F(RenderTest, SaveIntoMissingDirectoryThrowsAndLeavesNoFile) {
  const std::string dir = testing::TempDir();
  const std::string path = dir + "/no-such-dir/scene.png";
  const Picture picture = MakeScenePicture(scene_, &obs_, RenderOptions{});
  try {
    picture.Save(path);
    FAIL() << "no exception";
  } catch (const std::runtime_error& e) {
    EXPECT_THAT(e.what(), HasSubstr("no-such-dir"));
  }
  EXPECT_FALSE(fs::exists(dir + "/no-such-dir"));
  EXPECT_TRUE(fs::is_empty(dir));
}

TEST(RenderLayerTest, EmptyRegionAndEmptyObservationRender) {
  const Scene scene(MakeSceneData({}));
  const Observation empty;  // No sensor positions, shadows, anchors or visibility.
  RenderOptions options;
  options.width_px = 64;
  options.height_px = 48;
  options.view_center = Vec2{1000.0, -1000.0};
  options.view_radius_m = 5.0;
  options.title = "nothing here";
  const Picture picture = MakeScenePicture(scene, &empty, options);
  const RasterImage image = DecodePng(picture.EncodePng());
  EXPECT_EQ(image.width, 64);
  EXPECT_EQ(image.height, 48);
  EXPECT_THAT(picture.EncodeSvg(), HasSubstr("<svg"));
  // Without an observation nothing observation-based is added.
  EXPECT_EQ(MakeScenePicture(scene, nullptr, options).layers().size(), 3u);
}

TEST_F(RenderTest, AgentLayerRejectsMismatchedInputs) {
  EXPECT_THROW(AgentLayer(scene_, kWomdNumSteps, &obs_), std::out_of_range);
  Observation wrong = obs_;
  wrong.visible.pop_back();
  EXPECT_THROW(AgentLayer(scene_, kWomdCurrentIndex, &wrong), std::invalid_argument);
}

// Writes the documentation picture when OCCPLAN_EXAMPLE_PICTURE names a path
// (docs/img/example-scene.png is made this way); otherwise saves it to a temporary file.
TEST_F(RenderTest, ExamplePicture) {
  RenderOptions options;
  options.width_px = 1200;
  options.height_px = 720;
  options.view_radius_m = 44.0;
  options.view_center = Vec2{28.0, 6.0};
  options.title = "Parked car hides a pedestrian (synthetic street, step 10)";
  const Picture picture = MakeScenePicture(scene_, &obs_, options);
  const char* target = std::getenv("OCCPLAN_EXAMPLE_PICTURE");
  const std::string path = target ? target : testing::TempDir() + "/example-scene.png";
  picture.Save(path);
  EXPECT_EQ(DecodePng(testing::ReadFile(path)).width, 1200);
}

TEST(ChartTest, NiceTicksAreRoundAndCoverTheRange) {
  EXPECT_THAT(NiceTicks(0.0, 1.0),
              ::testing::Pointwise(::testing::DoubleNear(1e-12),
                                   std::vector<double>{0, 0.2, 0.4, 0.6, 0.8, 1.0}));
  const std::vector<double> t = NiceTicks(0.283, 0.355);
  EXPECT_NEAR(t.front(), 0.28, 1e-12);
  EXPECT_NEAR(t.back(), 0.36, 1e-12);
  EXPECT_NEAR(t[1] - t[0], 0.02, 1e-12);
  const std::vector<double> flat = NiceTicks(3.0, 3.0);  // Widened, still covers 3.
  ASSERT_GE(flat.size(), 2u);
  EXPECT_LT(flat.front(), 3.0);
  EXPECT_GT(flat.back(), 3.0);
  EXPECT_THROW(NiceTicks(0.0, std::numeric_limits<double>::infinity()), std::invalid_argument);
}

TEST(ChartTest, ValidationNamesTheSeriesAndField) {
  Chart chart;
  EXPECT_THROW(ValidateChart(chart), std::invalid_argument);  // No series.
  chart.series.push_back({"mi", {0.0, 1.0}, {0.5}, std::nullopt});
  try {
    ValidateChart(chart);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), ::testing::HasSubstr("'mi'"));
  }
  chart.kind = ChartKind::kBars;
  chart.categories = {"0 %", "50 %"};
  EXPECT_THROW(ValidateChart(chart), std::invalid_argument);  // 1 value for 2 categories.
  chart.series[0].y = {0.5, 0.25};
  EXPECT_NO_THROW(ValidateChart(chart));
  chart.y_min = 1.0;
  chart.y_max = 0.0;
  EXPECT_THROW(ValidateChart(chart), std::invalid_argument);
}

TEST(ChartTest, BarsAreDrawnWhereTheirValuesSay) {
  const Color teal = Color::Rgb(0, 137, 123);
  Chart chart;
  chart.kind = ChartKind::kBars;
  chart.categories = {"a", "b"};
  chart.series.push_back({"s", {}, {1.0, 0.0}, teal});
  chart.y_min = 0.0;
  chart.y_max = 1.0;
  const RasterImage image = MakeChartPicture(chart).Rasterize();
  ASSERT_EQ(image.width, 900);
  auto is_teal = [&](int x, int y) {
    const Color c = image.At(x, y);
    return std::fabs(c.r - teal.r) < 0.02 && std::fabs(c.g - teal.g) < 0.02 &&
           std::fabs(c.b - teal.b) < 0.02;
  };
  // Half-way up the plot: the full bar of "a" is in the left half, "b" (value 0) has none.
  const int row = 290;
  int left = 0, right = 0;
  for (int x = 100; x < 350; ++x) left += is_teal(x, row);
  for (int x = 420; x < 680; ++x) right += is_teal(x, row);
  EXPECT_GT(left, 50);
  EXPECT_EQ(right, 0);
}

TEST(ChartTest, LinesSkipMissingValuesAndSaveAsPng) {
  Chart chart;
  chart.title = "MCC";
  chart.series.push_back(
      {"a", {0, 25, 50, 75, 100}, {0.3, std::nan(""), 0.32, 0.31, 0.3}, std::nullopt});
  chart.series.push_back({"b", {0, 50, 100}, {0.2, 0.25, 0.22}, std::nullopt});
  const std::string path = testing::TempDir() + "/chart.png";
  MakeChartPicture(chart).Save(path);
  const RasterImage image = DecodePng(testing::ReadFile(path));
  EXPECT_EQ(image.width, 900);
  EXPECT_EQ(image.height, 520);
}

}  // namespace
}  // namespace occplan

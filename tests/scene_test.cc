#include "occplan/scene/scene.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#if defined(__GLIBC__)
#include <malloc.h>
#endif
#include <cstdlib>

#include <cmath>
#include <filesystem>
#include <limits>
#include <string>
#include <vector>

#include "occplan/scene/allocator.h"
#include "occplan/scene/atomic_file.h"
#include "occplan/scene/geometry.h"
#include "test_utils.h"

namespace occplan {
namespace {
using ::testing::HasSubstr;
using testing::MakeSceneData;
using testing::MakeState;
using testing::MakeStaticTrack;

std::string ValidationError(const SceneData& data) {
  try {
    Scene::Validate(data);
  } catch (const InvalidSceneError& e) {
    return e.what();
  }
  return "";
}

TEST(SceneTest, MinimalSceneValidates) {
  const Scene scene(MakeSceneData({}));
  EXPECT_EQ(scene.num_steps(), 91);
  EXPECT_EQ(scene.current_index(), 10);
  EXPECT_EQ(scene.ego().id, 0);
  EXPECT_DOUBLE_EQ(scene.timestamps_s()[90], 9.0);
}

TEST(SceneTest, CopiesShareDataAndCompareEqual) {
  const Scene a(MakeSceneData({MakeStaticTrack(5, AgentType::kPedestrian, MakeState(3, 4))}));
  const Scene b = a;
  EXPECT_EQ(&a.data(), &b.data());
  EXPECT_TRUE(a == b);
  SceneData changed = a.data();
  changed.tracks[1].states[3].x += 1e-12;
  EXPECT_FALSE(a == Scene(changed));
}

TEST(SceneTest, NaNStateNamesTrackStepAndField) {
  SceneData d = MakeSceneData({MakeStaticTrack(7, AgentType::kCyclist, MakeState(1, 1))});
  d.tracks[1].states[42].y = std::numeric_limits<double>::quiet_NaN();
  const std::string error = ValidationError(d);
  EXPECT_THAT(error, HasSubstr("track 1 (id 7) step 42"));
  EXPECT_THAT(error, HasSubstr("y is nan"));
  EXPECT_THROW(Scene{d}, InvalidSceneError);
}

TEST(SceneTest, InvalidStatesMayHoldAnything) {
  SceneData d = MakeSceneData({MakeStaticTrack(7, AgentType::kCyclist, MakeState(1, 1))});
  d.tracks[1].states[42] = AgentState{};
  d.tracks[1].states[42].x = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(ValidationError(d), "");
}

TEST(SceneTest, RejectsNegativeAndZeroSizes) {
  SceneData d = MakeSceneData({MakeStaticTrack(3, AgentType::kVehicle, MakeState(1, 1))});
  d.tracks[1].states[0].length = -4.0;
  EXPECT_THAT(ValidationError(d), HasSubstr("step 0: length is -4"));
  d.tracks[1].states[0].length = 4.0;
  d.tracks[1].states[5].width = 0.0;
  EXPECT_THAT(ValidationError(d), HasSubstr("step 5: width is 0"));
}

TEST(SceneTest, RejectsNonMonotonicTime) {
  SceneData d = MakeSceneData({});
  d.timestamps_s[20] = d.timestamps_s[19];
  EXPECT_THAT(ValidationError(d), HasSubstr("not strictly increasing at step 20"));
}

TEST(SceneTest, RejectsTrackOfWrongLength) {
  SceneData d = MakeSceneData({MakeStaticTrack(3, AgentType::kVehicle, MakeState(1, 1), 80)});
  EXPECT_THAT(ValidationError(d), HasSubstr("has 80 states, expected 91"));
}

TEST(SceneTest, RejectsDuplicateIdsUnknownTypesAndEmptyTracks) {
  SceneData d = MakeSceneData({MakeStaticTrack(0, AgentType::kVehicle, MakeState(9, 9))});
  EXPECT_THAT(ValidationError(d), HasSubstr("duplicate track id 0"));
  d.tracks[1].id = 1;
  d.tracks[1].type = static_cast<AgentType>(9);
  EXPECT_THAT(ValidationError(d), HasSubstr("unknown agent type 9"));
  d.tracks[1].type = AgentType::kOther;
  for (AgentState& s : d.tracks[1].states) s.valid = false;
  EXPECT_THAT(ValidationError(d), HasSubstr("has no valid state"));
}

TEST(SceneTest, RejectsBadIndicesAndInvalidEgo) {
  SceneData d = MakeSceneData({});
  d.current_index = 91;
  EXPECT_THAT(ValidationError(d), HasSubstr("current_index 91 outside [0, 90]"));
  d.current_index = 10;
  d.sdc_index = 2;
  EXPECT_THAT(ValidationError(d), HasSubstr("sdc_index 2"));
  d.sdc_index = 0;
  d.tracks[0].states[10].valid = false;
  EXPECT_THAT(ValidationError(d), HasSubstr("ego (track 0) is not valid at the current step 10"));
}

TEST(SceneTest, RejectsBadMapFeatures) {
  SceneData d = MakeSceneData({});
  MapFeature building{1, MapFeatureType::kStaticObstacle, {{0, 0}, {1, 0}}, 0.0};
  d.map_features.push_back(building);
  EXPECT_THAT(ValidationError(d), HasSubstr("obstacle has 2 points, needs at least 3"));
  d.map_features[0].points.push_back({1, std::numeric_limits<double>::infinity()});
  EXPECT_THAT(ValidationError(d), HasSubstr("point 2: y is inf"));
  d.map_features[0].points[2].y = 1;
  MapFeature lane{1, MapFeatureType::kLaneCenter, {{0, 0}, {10, 0}}, -3.0};
  d.map_features.push_back(lane);
  EXPECT_THAT(ValidationError(d), HasSubstr("duplicate map feature id 1"));
  d.map_features[1].id = 2;
  EXPECT_THAT(ValidationError(d), HasSubstr("speed_limit_mps is -3"));
}

TEST(SceneTest, TypeNamesRoundTripAndUnknownNamesAreNamed) {
  for (AgentType t : {AgentType::kVehicle, AgentType::kPedestrian, AgentType::kCyclist,
                      AgentType::kOther})
    EXPECT_EQ(ParseAgentType(AgentTypeName(t)), t);
  for (int v = 1; v <= 10; ++v) {
    const auto t = static_cast<MapFeatureType>(v);
    EXPECT_EQ(ParseMapFeatureType(MapFeatureTypeName(t)), t);
  }
  try {
    ParseAgentType("tram");
    FAIL() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), HasSubstr("unknown agent type 'tram'"));
  }
}

TEST(GeometryTest, WrapAngleIntoHalfOpenInterval) {
  EXPECT_DOUBLE_EQ(WrapAngle(M_PI), M_PI);
  EXPECT_DOUBLE_EQ(WrapAngle(-M_PI), M_PI);
  EXPECT_NEAR(WrapAngle(3 * M_PI / 2), -M_PI / 2, 1e-12);
  EXPECT_NEAR(WrapAngle(7.0), 7.0 - 2 * M_PI, 1e-12);
}

TEST(GeometryTest, BoxCornersContainmentAndOverlap) {
  const OrientedBox box{{10, 0}, M_PI / 2, 4.0, 2.0};  // 4 m along +y, 2 m along x
  const auto c = box.Corners();
  EXPECT_NEAR(c[0].x, 11, 1e-12);  // front-right
  EXPECT_NEAR(c[0].y, 2, 1e-12);
  EXPECT_GT(SignedArea({c.begin(), c.end()}), 0.0);  // CCW
  EXPECT_NEAR(SignedArea({c.begin(), c.end()}), 8.0, 1e-12);
  EXPECT_TRUE(box.Contains({10.9, 1.9}));
  EXPECT_FALSE(box.Contains({11.1, 0}));
  EXPECT_TRUE(BoxesOverlap(box, OrientedBox{{12.9, 0}, 0, 4.0, 1.0}));
  EXPECT_FALSE(BoxesOverlap(box, OrientedBox{{13.1, 0}, 0, 4.0, 1.0}));
  // Rotated 45 degrees: the corner reaches sqrt(2) from the centre.
  const OrientedBox diamond{{0, 0}, M_PI / 4, 2.0, 2.0};
  EXPECT_TRUE(BoxesOverlap(diamond, OrientedBox{{2.3, 0}, 0, 2.0, 2.0}));
  EXPECT_FALSE(BoxesOverlap(diamond, OrientedBox{{2.5, 0}, 0, 2.0, 2.0}));
}

TEST(GeometryTest, PolygonAndDistances) {
  const std::vector<Vec2> square{{0, 0}, {2, 0}, {2, 2}, {0, 2}};
  EXPECT_TRUE(PointInPolygon({1, 1}, square));
  EXPECT_FALSE(PointInPolygon({3, 1}, square));
  EXPECT_DOUBLE_EQ(PointSegmentDistance({1, 5}, {0, 0}, {2, 0}), 5.0);
  EXPECT_DOUBLE_EQ(PointSegmentDistance({5, 4}, {0, 0}, {2, 0}), 5.0);
  EXPECT_DOUBLE_EQ(PolylineLength({{0, 0}, {3, 4}, {3, 10}}), 11.0);
  EXPECT_DOUBLE_EQ(PointPolylineDistance({4, 7}, {{0, 0}, {3, 4}, {3, 10}}), 1.0);
  // A polygon's distance counts the closing edge (last vertex to first) and is 0 inside.
  EXPECT_DOUBLE_EQ(PointPolygonDistance({1, 1}, square), 0.0);
  EXPECT_DOUBLE_EQ(PointPolygonDistance({-3, 1}, square), 3.0);
  EXPECT_DOUBLE_EQ(PointPolylineDistance({-3, 1}, square), std::hypot(3.0, 1.0));
  EXPECT_DOUBLE_EQ(PointPolygonDistance({5, 6}, square), 5.0);
  EXPECT_TRUE(std::isinf(PointPolygonDistance({0, 0}, {})));
}

TEST(GeometryTest, ArcLengthPathInterpolatesAndProjects) {
  const ArcLengthPath path({{0, 0}, {10, 0}, {10, 0}, {10, 10}});
  EXPECT_EQ(path.points().size(), 3u);  // duplicate dropped
  EXPECT_DOUBLE_EQ(path.length(), 20.0);
  EXPECT_NEAR(path.PointAt(15).x, 10.0, 1e-12);
  EXPECT_NEAR(path.PointAt(15).y, 5.0, 1e-12);
  EXPECT_NEAR(path.HeadingAt(15), M_PI / 2, 1e-12);
  EXPECT_NEAR(path.PointAt(-2).x, -2.0, 1e-12);  // extrapolated before the start
  double s = 0, lateral = 0;
  path.Project({4, 1}, &s, &lateral);
  EXPECT_NEAR(s, 4.0, 1e-12);
  EXPECT_NEAR(lateral, 1.0, 1e-12);  // left of +x is positive
  path.Project({11, 6}, &s, &lateral);
  EXPECT_NEAR(s, 16.0, 1e-12);
  EXPECT_NEAR(lateral, -1.0, 1e-12);  // right of +y
}

/// A U-turn: out along y = 0 to x = 100, across, and back along y = 3.6 (a parking aisle's two
/// lanes). Arc length 100 at the turn, 103.6 where the way back begins.
const std::vector<Vec2> kHairpin = {{0, 0}, {100, 0}, {100, 3.6}, {0, 3.6}};

TEST(GeometryTest, ProjectWithinKeepsToTheWindowWhereALaterLegIsNearer) {
  const ArcLengthPath path(kHairpin);
  double s = 0, lateral = 0;
  // 2 m left of the way out is 1.6 m from the way back: the nearest point overall is there.
  path.Project({10, 2}, &s, &lateral);
  EXPECT_NEAR(s, 193.6, 1e-9);
  path.ProjectWithin({10, 2}, 0.0, 20.0, &s, &lateral);
  EXPECT_NEAR(s, 10.0, 1e-9);
  EXPECT_NEAR(lateral, 2.0, 1e-9);
  // A window that ends inside a segment clips it; one outside the path gives its nearer end.
  path.ProjectWithin({10, 2}, 0.0, 4.0, &s, &lateral);
  EXPECT_NEAR(s, 4.0, 1e-9);
  path.ProjectWithin({10, 2}, 500.0, 600.0, &s, &lateral);
  EXPECT_NEAR(s, path.length(), 1e-9);
  path.ProjectWithin({10, 2}, -50.0, -10.0, &s, &lateral);
  EXPECT_NEAR(s, 0.0, 1e-9);
  // An unbounded window is Project, bit for bit.
  for (const Vec2 p : {Vec2{10, 2}, Vec2{-3, 1}, Vec2{104, 1.5}, Vec2{50, 3.7}}) {
    double s1 = 0, l1 = 0, s2 = 0, l2 = 0;
    path.Project(p, &s1, &l1);
    path.ProjectWithin(p, -1e300, 1e300, &s2, &l2);
    EXPECT_EQ(s1, s2);
    EXPECT_EQ(l1, l2);
  }
}

TEST(GeometryTest, FollowArcStaysOnTheLegItFollows) {
  const ArcLengthPath path(kHairpin);
  // Drifting left along the way out, 0.5 m steps, to 2 m off it at x = 20.
  std::vector<Vec2> drift;
  for (int k = 0; k <= 40; ++k) drift.push_back({0.5 * k, 0.1 * k > 2.0 ? 2.0 : 0.1 * k});
  EXPECT_NEAR(path.FollowArc(drift, 0.0, path.length(), kRouteFollowSlackM), 20.0, 1e-9);
  double s = 0, lateral = 0;
  path.Project(drift.back(), &s, &lateral);
  EXPECT_NEAR(s, 183.6, 1e-9);  // what the nearest point says
  // Round the turn and back: the arc goes on past the turn.
  const std::vector<Vec2> round = {{96, 0}, {99, 0.5}, {100, 1.8}, {99, 3.1}, {96, 3.6}, {90, 3.6}};
  EXPECT_NEAR(path.FollowArc(round, 90.0, 100.0, kRouteFollowSlackM), 113.6, 1e-9);
  EXPECT_EQ(path.FollowArc({}, 0.0, 1.0, 2.0), 0.0);
}

TEST(GeometryTest, FollowStepMovesAtMostTheDistanceMovedPlusTheSlack) {
  const ArcLengthPath path(kHairpin);
  // 2 m left of the way out at x = 10, from arc 9: the way back is nearer but out of reach.
  EXPECT_NEAR(path.FollowStep(9.0, {10, 2}, 1.0, kRouteFollowSlackM), 10.0, 1e-9);
  // A position far ahead of what was moved is held at the window's front edge.
  EXPECT_NEAR(path.FollowStep(9.0, {50, 0}, 1.0, 2.0), 12.0, 1e-9);
  // Behind by more than the slack: held at the window's back edge.
  EXPECT_NEAR(path.FollowStep(9.0, {2, 0}, 1.0, 2.0), 7.0, 1e-9);
  // FollowArc is FollowStep applied in turn.
  const std::vector<Vec2> steps = {{1, 0}, {2, 0.5}, {3, 1.5}, {4, 2.5}};
  double s = path.FollowArc({steps[0]}, 0.0, 5.0, 2.0);
  for (std::size_t i = 1; i < steps.size(); ++i)
    s = path.FollowStep(s, steps[i], Distance(steps[i - 1], steps[i]), 2.0);
  EXPECT_EQ(s, path.FollowArc(steps, 0.0, 5.0, 2.0));
}

TEST(SceneTest, EgoArcOnRouteFollowsTheEgosPast) {
  // The ego drove along the way out and drifted 2 m left, to x = 10 at the current step.
  SceneData d = testing::MakeSceneData({});
  for (int k = 0; k <= d.current_index; ++k)
    d.tracks[0].states[k] = testing::MakeState(1.0 * k, 0.2 * k, 0.0);
  const Scene scene(std::move(d));
  const ArcLengthPath route(kHairpin);
  EXPECT_NEAR(EgoArcOnRoute(scene, route), 10.0, 1e-9);
  EXPECT_EQ(EgoArcOnRoute(scene, ArcLengthPath()), 0.0);
}

TEST(AtomicFileTest, WritesReplacesAndFailsCleanly) {
  namespace fs = std::filesystem;
  const std::string dir = testing::TempDir();
  const std::string path = dir + "/a.txt";
  WriteFileAtomically(path, "first");
  WriteFileAtomically(path, "second");
  EXPECT_EQ(ReadWholeFile(path), "second");
  EXPECT_THROW(WriteFileAtomically(dir + "/missing/b.txt", "x"), std::runtime_error);
  EXPECT_THROW(ReadWholeFile(dir + "/missing.txt"), std::runtime_error);
  int files = 0;
  for (const auto& entry : fs::directory_iterator(dir)) {
    (void)entry;
    ++files;
  }
  EXPECT_EQ(files, 1);  // no temporary left behind
}

// CTest runs one process per test, so a suite that left its scratch files behind would fill the
// temporary directory run after run. A child process of this binary runs the test above (which
// writes into TempDir()) with TMPDIR pointed at an empty directory: when it passes, nothing of it
// may be left there.
TEST(TestScratchTest, APassingTestProcessLeavesNothingInTheTemporaryDirectory) {
  namespace fs = std::filesystem;
  const std::string tmp = testing::TempDir() + "/tmpdir";
  fs::create_directories(tmp);
  const std::string self = fs::read_symlink("/proc/self/exe").string();
  const std::string command = "TMPDIR=" + testing::ShellQuote(tmp) + " " +
                              testing::ShellQuote(self) +
                              " --gtest_filter=AtomicFileTest.WritesReplacesAndFailsCleanly"
                              " >/dev/null 2>&1";
  ASSERT_EQ(std::system(command.c_str()), 0) << command;
  std::vector<std::string> left;
  for (const auto& entry : fs::directory_iterator(tmp)) left.push_back(entry.path().string());
  EXPECT_THAT(left, ::testing::IsEmpty());
}

// AddressSanitizer (gcc defines __SANITIZE_ADDRESS__, clang has the feature) replaces glibc's
// malloc: mallopt refuses every setting there.
#if defined(__SANITIZE_ADDRESS__)
#define OCCPLAN_TEST_ASAN_MALLOC 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define OCCPLAN_TEST_ASAN_MALLOC 1
#endif
#endif

TEST(AllocatorTest, UserSettingsWinAndRepeatedCallsAreHarmless) {
#if defined(OCCPLAN_TEST_ASAN_MALLOC)
  // A refused setting is not taken as applied: asking again (or for less) is refused again,
  // not reported as a success that never happened.
  EXPECT_FALSE(RetainFreedHeap(32u << 20, 1u << 20));
  EXPECT_FALSE(RetainFreedHeap(32u << 20, 1u << 20));
  EXPECT_FALSE(RetainFreedHeap(1u << 20));
  EXPECT_FALSE(RetainFreedHeap(32u << 20, kNeverMmap));
  EXPECT_FALSE(RetainFreedHeap(32u << 20, kNeverMmap));
#elif defined(__GLIBC__)
  ::setenv("MALLOC_TOP_PAD_", "0", 1);
  EXPECT_FALSE(RetainFreedHeap(32u << 20));
  ::unsetenv("MALLOC_TOP_PAD_");
  EXPECT_TRUE(RetainFreedHeap(32u << 20, 1u << 20));
  EXPECT_TRUE(RetainFreedHeap(1u << 20));  // lower: kept as it was, still a success
  ::setenv("MALLOC_MMAP_MAX_", "65536", 1);
  EXPECT_FALSE(RetainFreedHeap(32u << 20, kNeverMmap));
  ::unsetenv("MALLOC_MMAP_MAX_");
  EXPECT_TRUE(RetainFreedHeap(32u << 20, kNeverMmap));
  // With mmap off, a block far above glibc's largest mmap threshold (32 MiB) still comes from
  // the heap, where freeing it keeps it for reuse.
  void* big = std::malloc(std::size_t{64} << 20);
  ASSERT_NE(big, nullptr);
  const struct mallinfo2 before = mallinfo2();
  EXPECT_GE(before.uordblks, std::size_t{64} << 20);  // counted as heap, not as an mmap chunk
  EXPECT_LT(before.hblkhd, std::size_t{64} << 20);
  std::free(big);
#else
  EXPECT_FALSE(RetainFreedHeap(32u << 20));
#endif
}

}  // namespace
}  // namespace occplan

#include "occplan/scene/scene.h"

#include <gtest/gtest.h>

#include "test_utils.h"

namespace occplan {
namespace {
using testing::MakeSceneData;
using testing::MakeState;
using testing::MakeStaticTrack;

TEST(SceneTest, MinimalSceneValidates) {
  const Scene scene(MakeSceneData({}));
  EXPECT_EQ(scene.num_steps(), 91);
  EXPECT_EQ(scene.current_index(), 10);
}
}  // namespace
}  // namespace occplan

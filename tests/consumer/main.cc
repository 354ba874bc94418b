// Builds a scene with the installed library and observes it: exit 0 when all went through.
#include <cstdio>

#include "occplan/perception/observation.h"
#include "occplan/scenario/generator.h"
#include "occplan/scene/scene.h"

int main() {
  occplan::GeneratorOptions options;
  const occplan::Scene scene = occplan::GenerateScene(options, 7);
  const occplan::Observation obs = occplan::Observe(scene, occplan::ObservationOptions{}, 7);
  std::printf("consumer: %s with %zu tracks, %zu anchors\n", scene.scenario_id().c_str(),
              scene.tracks().size(), obs.anchors.size());
  return scene.tracks().empty() ? 1 : 0;
}

// Turns a CLI INPUT argument into a Scene: a file chosen by its extension, or a generated scene.
#pragma once

#include <string>

#include "occplan/scene/scene.h"

namespace occplan::cli {

/// INPUT is one of:
///   FILE.yaml / FILE.yml      a scenario file (behaviours, or an explicit `scene:`);
///   generated:LAYOUT:SEED     a scene from the procedural generator (LAYOUT: straight,
///                             t-junction, intersection, parking-lot, or random).
/// Throws std::runtime_error with one line naming the input and what is wrong.
Scene LoadSceneInput(const std::string& input);

}  // namespace occplan::cli

// The road map of the layout most recently used on this thread, shared by the generator and
// the compiler so that GenerateScene() builds each scene's map once.
#pragma once

#include <memory>

#include "occplan/scenario/layout.h"

namespace occplan {

/// BuildRoadMap(layout), reusing this thread's previous result when it was built from an equal
/// LayoutSpec (BuildRoadMap is a pure function of the spec, so results do not change). The
/// returned map stays valid however the cache moves on.
std::shared_ptr<const RoadMap> SharedRoadMap(const LayoutSpec& layout);

}  // namespace occplan

// CommonRoad 2020a scenario XML as a scene source.
//
// Reads one scenario (lanelets, static and dynamic obstacles, one planning problem) into a
// Scene: lanelets become lane centrelines, road edges, road lines, crosswalks and sidewalks;
// obstacles become tracks resampled onto the scene clock; the planning problem's initial state
// becomes the ego and its goal state the PlanningGoal. Every mapping rule is in
// docs/commonroad.md.
#pragma once

#include <cstdint>
#include <stdexcept>
#include <string>

#include "occplan/scene/scene.h"

namespace occplan {

/// Thrown for a file that cannot be read as a CommonRoad 2020a scenario. The message names the
/// file, the line, the element (with its id) and what is wrong, e.g.
/// "USA_Peach-4_8_T-1.xml:412: dynamicObstacle 325: state 12: missing <position>".
class CommonRoadError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// How a CommonRoad scenario becomes a Scene.
struct CommonRoadOptions {
  /// Id of the <planningProblem> to use when the file holds several; -1 = the first in the file.
  std::int64_t planning_problem_id = -1;
  /// Which <goalState> of that planning problem becomes the PlanningGoal (0 = the first).
  int goal_state_index = 0;
  /// Step of the scene clock [s]; obstacle states are interpolated onto it when the file's
  /// timeStepSize differs. Must be > 0.
  double output_step_s = 0.1;
  /// Most scene steps kept before the ego's initial state (the current step). Fewer are kept
  /// when no obstacle has a state that early. Must be >= 0.
  int max_history_steps = 10;
  /// Most scene steps kept after the current step; -1 = up to the last obstacle state or the
  /// end of the goal's time window, whichever is later.
  int max_future_steps = -1;
  /// Largest spacing of lane centreline points [m]: longer segments are subdivided evenly;
  /// 0 = keep the points the bounds give.
  double centerline_spacing_m = 0.0;
  /// Ego box length [m]. A CommonRoad scenario does not give the ego's size (its vehicle model
  /// belongs to the solution); the default is CommonRoad vehicle type 2 (BMW 320i).
  double ego_length_m = 4.508;
  /// Ego box width [m]; the default is CommonRoad vehicle type 2 (BMW 320i).
  double ego_width_m = 1.610;
  /// Read lane speed limits from the lanelets' maximum-speed traffic signs (0 = unknown when
  /// none applies or when false).
  bool read_speed_limits = true;
};

/// Parses a CommonRoad 2020a scenario from `xml_text`; `source_name` (a path or label) starts
/// every error message. Throws CommonRoadError on anything it cannot read faithfully (never
/// crashes on arbitrary bytes), std::invalid_argument for options out of range.
Scene ParseCommonRoadXml(const std::string& xml_text, const std::string& source_name,
                         const CommonRoadOptions& options = {});

/// Reads the file at `path` and parses it with ParseCommonRoadXml (errors name `path`).
Scene LoadCommonRoadScene(const std::string& path, const CommonRoadOptions& options = {});

}  // namespace occplan

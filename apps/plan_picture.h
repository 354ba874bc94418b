// Pictures of plans and closed-loop episodes, shared by `occplan plan` and `occplan simulate`.
#pragma once

#include <string>
#include <vector>

#include "occplan/planners/planner.h"
#include "occplan/scene/scene.h"
#include "occplan/sim/closed_loop.h"

namespace occplan::cli {

/// True for the predictors that need a checkpoint.
bool IsLearned(const std::string& predictor);

/// The non-empty parts of "a,b,,c" (a, b, c).
std::vector<std::string> SplitComma(const std::string& text);

/// "a, b, c".
std::string JoinNames(const std::vector<std::string>& names);

/// The flags every closed-loop command shares: a known --predictor, a --model for the learned
/// ones, and --occlusion-level in [0, 1]. Throws std::runtime_error naming the flag.
void CheckPredictorFlags(const std::string& predictor, const std::string& model_path,
                         double occlusion_level);

/// "SCENE  —  PREDICTOR: N hypotheses (H hidden), plan STATUS (P m, T ms)".
std::string PlanPictureTitle(const Scene& scene, const planners::PlanningCycleResult& cycle,
                             const std::string& predictor);

/// Scene, occlusion, (learned predictors) occupancy of the hidden hypotheses, hypotheses with
/// their modes (opacity by existence × mode probability) and the plan coloured by speed, as
/// PNG or SVG; `title` empty: PlanPictureTitle.
void SavePlanPicture(const Scene& scene, const planners::PlanningCycleResult& cycle,
                     const planners::PlanningCycleOptions& options, const std::string& picture_path,
                     const std::string& title = "");

/// The episode: map, the true agents' paths and their boxes at the episode's end, and the
/// driven ego path coloured by speed (the ego's box at its end); the title says whether and
/// whom it hit.
void SaveEpisodePicture(const Scene& scene, const sim::EpisodeResult& episode,
                        const planners::VehicleLimits& limits, const std::string& picture_path);

}  // namespace occplan::cli

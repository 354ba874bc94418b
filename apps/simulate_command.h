// `occplan simulate`: one closed-loop episode on one scene (docs/simulation.md).
#pragma once

#include <CLI/CLI.hpp>

#include <functional>
#include <string>

#include "occplan/planners/planner.h"
#include "occplan/scene/scene.h"
#include "occplan/sim/closed_loop.h"

namespace occplan::cli {

/// Adds the `simulate` subcommand to `app`:
///   occplan simulate INPUT --predictor NAME [--model FILE] [--occlusion-level P] [--seed N]
///                    [--replan-every S] [--duration S] [--config planner.yaml]
///                    --out episode.json [--picture episode.png] [--frames DIR]
/// When the command line selects it, parsing sets `*handler` to a function that runs it and
/// returns the exit code (errors are thrown as exceptions naming the flag, file or value).
CLI::App* AddSimulateCommand(CLI::App& app, std::function<int()>* handler);

/// Draws every re-plan of `episode` (simulated with keep_cycles) as frames_dir/frame_NNN.png —
/// the scene as that cycle saw it, its hypotheses and its plan — and writes frames_dir/index.html,
/// a page that plays them. Returns the number of frames.
int SaveEpisodeFrames(const Scene& scene, const sim::EpisodeResult& episode,
                      const planners::PlanningCycleOptions& cycle_options,
                      const std::string& predictor, const std::string& frames_dir);

}  // namespace occplan::cli

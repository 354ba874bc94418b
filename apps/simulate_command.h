// `occplan simulate`: one closed-loop episode on one scene (docs/simulation.md).
#pragma once

#include <CLI/CLI.hpp>

#include <functional>

namespace occplan::cli {

/// Adds the `simulate` subcommand to `app`:
///   occplan simulate INPUT --predictor NAME [--model FILE] [--occlusion-level P] [--seed N]
///                    [--replan-every S] [--duration S] [--config planner.yaml]
///                    --out episode.json [--picture episode.png] [--frames DIR]
/// When the command line selects it, parsing sets `*handler` to a function that runs it and
/// returns the exit code (errors are thrown as exceptions naming the flag, file or value).
CLI::App* AddSimulateCommand(CLI::App& app, std::function<int()>* handler);

}  // namespace occplan::cli

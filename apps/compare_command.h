// `occplan compare`: the same closed-loop episodes for several predictors (docs/simulation.md).
#pragma once

#include <CLI/CLI.hpp>

#include <functional>

namespace occplan::cli {

/// Adds the `compare` subcommand to `app`:
///   occplan compare [--scenarios DIR|FILES] [--generated N --seed S] --predictors LIST
///                   [--models DIR] [--occlusion-level P] [--threads N] [--duration S]
///                   [--config planner.yaml] --out DIR
/// When the command line selects it, parsing sets `*handler` to a function that runs it and
/// returns the exit code (errors are thrown as exceptions naming the flag, file or value).
CLI::App* AddCompareCommand(CLI::App& app, std::function<int()>* handler);

}  // namespace occplan::cli

// `occplan plan`: one planning cycle (observe → predict → plan) on one scene (docs/planner.md).
#pragma once

#include <CLI/CLI.hpp>

#include <functional>

namespace occplan::cli {

/// Adds the `plan` subcommand to `app`:
///   occplan plan INPUT --predictor NAME [--model FILE] [--occlusion-level P] [--seed N]
///                [--deadline-ms D] [--refiner ipopt|nlopt|none] --out plan.json
///                [--picture plan.png]
/// When the command line selects it, parsing sets `*handler` to a function that runs it and
/// returns the exit code (errors are thrown as exceptions naming the flag, file or value).
CLI::App* AddPlanCommand(CLI::App& app, std::function<int()>* handler);

}  // namespace occplan::cli

// `occplan predict`: runs a trained model on one scene (docs/predict.md).
#pragma once

#include <CLI/CLI.hpp>

#include <functional>

namespace occplan::cli {

/// Adds the `predict` subcommand to `app`:
///   occplan predict INPUT --model FILE [--occlusion-level P] [--seed N] [--range M]
///                   --out pred.json [--picture pred.png] [--threshold T] [--threads N]
/// When the command line selects it, parsing sets `*handler` to a function that runs it and
/// returns the exit code (errors are thrown as exceptions naming the file or value).
CLI::App* AddPredictCommand(CLI::App& app, std::function<int()>* handler);

/// Adds `model info FILE...` (configs or checkpoints: variant, sizes, parameter count); the
/// handler as AddPredictCommand's.
CLI::App* AddModelCommand(CLI::App& app, std::function<int()>* handler);

}  // namespace occplan::cli

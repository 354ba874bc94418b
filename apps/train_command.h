// `occplan train`: trains a model configuration (docs/training.md).
#pragma once

#include <CLI/CLI.hpp>

#include <functional>

namespace occplan::cli {

/// Adds the `train` subcommand to `app`:
///   occplan train --config FILE [--steps N] [--out DIR] [--resume] [--threads N] [--seed S]
///                 [--stop-at N] [--validation-samples N] [--womd PATTERN ...]
/// When the command line selects it, parsing sets `*handler` to a function that runs the
/// training and returns the exit code (errors are thrown as exceptions naming the file/value).
/// Returns the subcommand.
CLI::App* AddTrainCommand(CLI::App& app, std::function<int()>* handler);

}  // namespace occplan::cli

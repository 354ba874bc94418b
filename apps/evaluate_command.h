// `occplan evaluate`: the paper's tables for trained models on the same test samples.
#pragma once

#include <CLI/CLI.hpp>

#include <functional>

namespace occplan::cli {

/// Adds the `evaluate` subcommand:
///   occplan evaluate --model FILE [--model FILE ...] [--levels 0,0.25,0.5,0.75,1]
///                    [--samples N] [--threshold T] [--threads N] [--womd GLOB] --out DIR
/// Writes DIR/results.json, DIR/results.csv and DIR/results.md (docs/evaluation.md). The
/// handler as AddTrainCommand's.
CLI::App* AddEvaluateCommand(CLI::App& app, std::function<int()>* handler);

}  // namespace occplan::cli

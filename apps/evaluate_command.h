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
/// With --shard I/N it evaluates that shard only and writes DIR/partial.json.
CLI::App* AddEvaluateCommand(CLI::App& app, std::function<int()>* handler);

/// Adds the `merge` subcommand:
///   occplan merge PART... --out DIR
/// PART: a shard's output directory (its partial.json) or the file. Writes what `evaluate`
/// would have written for the whole evaluation, identical to it.
CLI::App* AddMergeCommand(CLI::App& app, std::function<int()>* handler);

}  // namespace occplan::cli

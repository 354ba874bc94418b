// `occplan evaluate`: the paper's tables for trained models on the same test samples.
#pragma once

#include <CLI/CLI.hpp>

#include <functional>
#include <string>
#include <vector>

namespace occplan::cli {

/// Adds the `evaluate` subcommand:
///   occplan evaluate --model FILE [--model FILE ...] [--levels 0,0.25,0.5,0.75,1]
///                    [--samples N] [--threshold T] [--threads N] [--womd GLOB] --out DIR
/// Writes DIR/results.json, DIR/results.csv and DIR/results.md (docs/evaluation.md). The
/// handler as AddTrainCommand's.
/// With --shard I/N it evaluates that shard only and writes DIR/partial.json.
CLI::App* AddEvaluateCommand(CLI::App& app, std::function<int()>* handler);

/// `occplan merge` of evaluation shards: reads every part (`texts[i]` read from `paths[i]`),
/// merges them and writes what `evaluate` would have written for the whole evaluation,
/// identical to it, into `out_dir`. Throws std::runtime_error naming the part for bad parts.
int WriteMergedEvaluation(const std::vector<std::string>& paths,
                          const std::vector<std::string>& texts, const std::string& out_dir,
                          const std::string& command_line);

}  // namespace occplan::cli

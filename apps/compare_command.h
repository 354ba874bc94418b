// `occplan compare`: the same closed-loop episodes for several predictors (docs/simulation.md).
#pragma once

#include <CLI/CLI.hpp>

#include <functional>
#include <string>
#include <vector>

namespace occplan::cli {

/// Adds the `compare` subcommand to `app`:
///   occplan compare [--scenarios DIR|FILES] [--generated N --seed S] --predictors LIST
///                   [--models DIR] [--occlusion-level P] [--threads N] [--duration S]
///                   [--config planner.yaml] --out DIR
/// When the command line selects it, parsing sets `*handler` to a function that runs it and
/// returns the exit code (errors are thrown as exceptions naming the flag, file or value).
/// With --shard I/N it runs that shard's scenes only and writes DIR/partial.json.
CLI::App* AddCompareCommand(CLI::App& app, std::function<int()>* handler);

/// `occplan merge` of comparison shards: reads every part (`texts[i]` read from `paths[i]`),
/// merges them and writes what `compare` would have written for the whole comparison into
/// `out_dir`. Throws std::runtime_error naming the part for bad parts.
int WriteMergedComparison(const std::vector<std::string>& paths,
                          const std::vector<std::string>& texts, const std::string& out_dir,
                          const std::string& command_line);

}  // namespace occplan::cli

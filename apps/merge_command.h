// `occplan merge`: combines the shards of an evaluation or a comparison (docs/distributed.md).
#pragma once

#include <CLI/CLI.hpp>

#include <functional>

namespace occplan::cli {

/// Adds the `merge` subcommand:
///   occplan merge PART... --out DIR
/// PART: a shard's output directory (its partial.json) or the file, of `occplan evaluate
/// --shard` or of `occplan compare --shard` (all parts of one kind). Writes what the command
/// would have written for the whole job. The handler as AddTrainCommand's.
CLI::App* AddMergeCommand(CLI::App& app, std::function<int()>* handler);

}  // namespace occplan::cli

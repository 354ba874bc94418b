// Shared fixtures and helpers for occplan's tests: small synthetic scenes, paths to the
// source tree and ../shared, and a runner for the occplan CLI.
#pragma once

#include <gtest/gtest.h>

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "occplan/model/config.h"
#include "occplan/scene/scene.h"

namespace occplan::testing {

/// Root of the source tree (for scenarios/, configs/, tests/data/).
std::string SourceDir();
/// ../shared beside the checkout, or "" when it is absent (a user's fresh clone).
std::string SharedDir();

/// Skips the current test with a message when ../shared is absent.
#define OCCPLAN_REQUIRE_SHARED()                                                  \
  do {                                                                            \
    if (::occplan::testing::SharedDir().empty())                                  \
      GTEST_SKIP() << "../shared is absent beside the checkout; skipping a test " \
                      "that reads the shared sample data";                        \
  } while (0)

/// A state at (x, y) with a heading, valid, with a box of the given size.
AgentState MakeState(double x, double y, double heading = 0.0, double length = 4.5,
                     double width = 1.9, double vx = 0.0, double vy = 0.0);

/// A track that stands at the same state for every step.
Track MakeStaticTrack(std::int64_t id, AgentType type, const AgentState& state,
                      int num_steps = kWomdNumSteps);

/// A minimal valid scene: the ego at the origin heading +x, plus `others` (static tracks).
SceneData MakeSceneData(const std::vector<Track>& others, int num_steps = kWomdNumSteps);

/// Result of running the occplan CLI.
struct CliResult {
  int exit_code = -1;    ///< Process exit code; 128+N for a signal N.
  std::string out;       ///< Captured stdout.
  std::string err;       ///< Captured stderr.
};
/// Runs the built `occplan` binary with `args` (shell-quoted here).
CliResult RunCli(const std::vector<std::string>& args);

/// For each (extra flags, expected text) case: runs the CLI with `base` + the flags and expects
/// a non-zero exit, one line on stderr containing the text, and nothing at `output` (a file or
/// directory the command would write).
void ExpectOneLineErrorsAndNoOutput(
    const std::vector<std::string>& base,
    const std::vector<std::pair<std::vector<std::string>, std::string>>& cases,
    const std::string& output);

/// Every scenarios/*.yaml file of the source tree, sorted by path.
std::vector<std::string> ScenarioFiles();

/// A fresh empty temporary directory for the current test, under this process's
/// `occplan-test-PID` directory, which is removed when the process's tests pass.
std::string TempDir();

/// `s` quoted for /bin/sh (single quotes).
std::string ShellQuote(const std::string& s);

/// Reads a whole file; "" when it does not exist.
std::string ReadFile(const std::string& path);
/// Writes a whole file (for bad-input fixtures).
void WriteFile(const std::string& path, const std::string& contents);

/// Saves a freshly initialised model of configs/<preset>.yaml (torch seeded with `seed`) as a
/// checkpoint at `path` and returns `path`: weights for tests that need a loadable model but not
/// a trained one.
std::string SaveFreshCheckpoint(const std::string& preset, const std::string& path,
                                std::uint64_t seed = 5);

/// A MatchInformer configuration small enough to train a few steps in a second on one thread:
/// 6 steps of batch 2, warm-up 2, validation every 3, dropout 0.1 (it exercises the generator
/// state on resume), seed 5. Tests change what they need.
model::ModelConfig TinyTrainingConfig();

}  // namespace occplan::testing

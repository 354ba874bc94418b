#include "compare_command.h"

#include <fmt/format.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "cli_common.h"
#include "occplan/model/informer.h"
#include "occplan/planners/planner_config.h"
#include "occplan/render/chart.h"
#include "occplan/scenario/generator.h"
#include "occplan/scenario/io.h"
#include "occplan/scenario/layout.h"
#include "occplan/scene/atomic_file.h"
#include "occplan/sim/compare.h"
#include "plan_picture.h"
#include "scene_input.h"

namespace occplan::cli {
namespace {

struct CompareFlags {
  std::vector<std::string> scenarios;
  int generated = 0;
  std::uint64_t seed = 0;
  std::string layout = "random";  ///< Layout of the generated scenes, or "random".
  std::string predictors = "none,worst-case,sceneinformer,matchinformer,oracle";
  std::string models_dir = "models";
  double occlusion_level = 1.0;
  int threads = 1;
  double duration_s = 0.0;
  std::string agents = "replay";
  std::string config_path;
  std::string shard;  ///< "I/N", or empty for the whole comparison.
  std::string out_dir;
};

/// Scenario files of --scenarios: each a .yaml file or a directory of them (sorted).
std::vector<sim::ComparisonScene> LoadScenarioScenes(const std::vector<std::string>& inputs) {
  namespace fs = std::filesystem;
  std::vector<std::string> files;
  for (const std::string& input : inputs) {
    std::error_code ec;
    if (fs::is_directory(input, ec)) {
      std::vector<std::string> found;
      for (const auto& entry : fs::directory_iterator(input)) {
        const std::string ext = LowerExtension(entry.path().string());
        if (ext == ".yaml" || ext == ".yml") found.push_back(entry.path().string());
      }
      if (found.empty()) throw std::runtime_error(input + ": no scenario files (*.yaml) in it");
      std::sort(found.begin(), found.end());
      files.insert(files.end(), found.begin(), found.end());
    } else if (fs::exists(input, ec)) {
      files.push_back(input);
    } else {
      throw std::runtime_error(input + ": no such file or directory (--scenarios)");
    }
  }
  std::vector<sim::ComparisonScene> scenes;
  for (const std::string& file : files) {
    sim::ComparisonScene scene{fs::path(file).stem().string(), LoadSceneInput(file), std::nullopt};
    try {
      const ScenarioSpec spec = LoadScenarioSpecYaml(file);
      scene.expectations = spec.expectations;
    } catch (const std::exception&) {
      // An explicit scene file: no expectations.
    }
    scenes.push_back(std::move(scene));
  }
  return scenes;
}

std::string MarkdownTable(const std::vector<sim::ComparisonRow>& rows, bool with_scenario) {
  std::string md = with_scenario ? "| scenario " : "";
  md +=
      "| predictor | episodes | collision rate | mean progress [m] | time to goal [s] | min "
      "clearance, mean / least [m] | planning [ms] median / p95 | world build / sampling / "
      "refinement [ms] median | refiner iterations mean | prediction [ms] median | "
      "hypotheses (hidden) mean / p95 | trajectories mean | collision objects mean / p95 | "
      "collision checks mean / p95 | fallback rate | expectations met |\n";
  md += with_scenario ? "|---" : "";
  md += "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const sim::ComparisonRow& r : rows) {
    if (with_scenario) md += "| " + r.scenario + " ";
    md += fmt::format(
        "| {} | {} | {:.2f} | {:.1f} | {} | {:.2f} / {:.2f} | {:.1f} / {:.1f} | "
        "{:.1f} / {:.1f} / {:.1f} | {:.1f} | {:.1f} | "
        "{:.1f} ({:.1f}) / {:.0f} | {:.1f} | {:.0f} / {:.0f} | {:.0f} / {:.0f} | {:.2f} | {} |\n",
        r.predictor, r.episodes, r.collision_rate, r.mean_progress_m,
        r.time_to_goal_mean_s >= 0.0
            ? fmt::format("{:.1f} ({} reached)", r.time_to_goal_mean_s, r.goals_reached)
            : std::string("—"),
        r.min_clearance_mean_m, r.min_clearance_m, r.planning_ms_median, r.planning_ms_p95,
        r.world_build_ms_median, r.sampling_ms_median, r.refinement_ms_median,
        r.refinement_iterations_mean, r.prediction_ms_median, r.hypotheses_mean,
        r.hidden_hypotheses_mean, r.hypotheses_p95, r.trajectories_mean, r.collision_objects_mean,
        r.collision_objects_p95, r.collision_checks_mean, r.collision_checks_p95, r.fallback_rate,
        r.expectations_checked ? fmt::format("{}/{}", r.expectations_met, r.expectations_checked)
                               : std::string("—"));
  }
  return md;
}

/// The plots: planner load per predictor (three bar charts) and collision rate against
/// progress (one point per predictor). Returns the files written.
std::vector<std::string> WriteComparePlots(const sim::ComparisonResult& result,
                                           const std::string& dir) {
  std::vector<std::string> written;
  auto bars = [&](const std::string& file, const std::string& title, const std::string& y_label,
                  auto value) {
    Chart chart;
    chart.kind = ChartKind::kBars;
    chart.title = title;
    chart.y_label = y_label;
    chart.categories = {"per cycle"};
    for (std::size_t i = 0; i < result.rows.size(); ++i)
      chart.series.push_back({result.rows[i].predictor, {}, {value(result.rows[i])}, std::nullopt});
    MakeChartPicture(chart).Save(dir + file);
    written.push_back(dir + file);
  };
  bars("load_hypotheses.png", "Hypotheses per cycle (mean)", "hypotheses",
       [](const sim::ComparisonRow& r) { return r.hypotheses_mean; });
  bars("load_collision_objects.png", "Collision objects per cycle (mean)", "objects",
       [](const sim::ComparisonRow& r) { return r.collision_objects_mean; });
  bars("load_planning_ms.png", "Planning time per cycle (median)", "ms",
       [](const sim::ComparisonRow& r) { return r.planning_ms_median; });
  Chart scatter;
  scatter.kind = ChartKind::kLine;
  scatter.title = "Collision rate against progress";
  scatter.x_label = "mean progress [m]";
  scatter.y_label = "collision rate";
  scatter.y_min = 0.0;
  for (const sim::ComparisonRow& r : result.rows)
    scatter.series.push_back({r.predictor, {r.mean_progress_m}, {r.collision_rate}, std::nullopt});
  MakeChartPicture(scatter).Save(dir + "collision_vs_progress.png");
  written.push_back(dir + "collision_vs_progress.png");
  return written;
}

/// compare.json, .csv, .md (headed by `header`) and the plots of a whole comparison.
void WriteCompareOutputs(const sim::ComparisonResult& result, const std::string& out_dir,
                         const std::string& header) {
  std::filesystem::create_directories(out_dir);
  const std::string dir = out_dir + "/";
  WriteFileAtomically(dir + "compare.json", sim::ComparisonToJson(result));
  WriteFileAtomically(dir + "compare.csv", sim::ComparisonToCsv(result));
  const std::vector<std::string> plots = WriteComparePlots(result, dir);
  const std::size_t scenes = result.scenarios.size() / std::max<std::size_t>(1, result.rows.size());
  std::string md = "# Planner-load comparison\n\n" + header + "\n\n" +
                   fmt::format("{} scenes × {} predictors, deterministic episodes "
                               "(docs/simulation.md).\n\n## Per predictor\n\n",
                               scenes, result.rows.size()) +
                   MarkdownTable(result.rows, false) + "\n## Per scenario\n\n" +
                   MarkdownTable(result.scenarios, true);
  WriteFileAtomically(dir + "compare.md", md);
  std::fputs(MarkdownTable(result.rows, false).c_str(), stdout);
  std::printf("wrote %scompare.json, compare.csv, compare.md and %zu plots\n", dir.c_str(),
              plots.size());
}

int RunCompare(const CompareFlags& flags, const std::string& settings,
               const std::string& command_line) {
  if (flags.out_dir.empty()) throw std::runtime_error("--out DIR is required");
  if (flags.generated < 0)
    throw std::runtime_error(fmt::format("--generated {} must be >= 0", flags.generated));
  if (flags.scenarios.empty() && flags.generated == 0)
    throw std::runtime_error("nothing to compare: give --scenarios DIR|FILES and/or --generated N");
  if (flags.threads < 1) throw std::runtime_error(fmt::format("--threads {} must be >= 1", flags.threads));
  if (!(flags.occlusion_level >= 0.0 && flags.occlusion_level <= 1.0))
    throw std::runtime_error(
        fmt::format("--occlusion-level {} must be in [0, 1]", flags.occlusion_level));
  if (!(flags.duration_s >= 0.0) || !std::isfinite(flags.duration_s))
    throw std::runtime_error(fmt::format("--duration {} must be >= 0", flags.duration_s));
  sim::ComparisonOptions options;
  options.predictors = SplitComma(flags.predictors);
  if (options.predictors.empty()) throw std::runtime_error("--predictors is empty");
  const std::vector<std::string> known = HypothesisPredictorNames();
  for (const std::string& p : options.predictors) {
    if (std::find(known.begin(), known.end(), p) == known.end())
      throw std::runtime_error(
          fmt::format("--predictors: '{}' is unknown (use {})", p, JoinNames(known)));
    if (IsLearned(p)) {
      const std::string checkpoint = flags.models_dir + "/" + p + "-small.pt";
      if (!std::filesystem::exists(checkpoint))
        throw std::runtime_error(fmt::format(
            "--predictors {} needs {} (--models DIR holds NAME-small.pt checkpoints)", p,
            checkpoint));
      options.checkpoints[p] = checkpoint;
    }
  }
  planners::PlannerConfig config;
  if (!flags.config_path.empty()) config = planners::LoadPlannerConfig(flags.config_path);
  options.simulation.cycle.occlusion_level = flags.occlusion_level;
  options.simulation.cycle.predictor_options.hypotheses = config.hypotheses;
  options.simulation.cycle.predictor_options.worst_case = config.worst_case;
  options.simulation.cycle.planner = config.planner;
  options.simulation.duration_s = flags.duration_s;
  options.simulation.agents = ParseAgentsFlag(flags.agents);
  options.threads = flags.threads;
  options.settings_label = settings;
  if (!flags.shard.empty()) {
    const ShardFlag shard = ParseShardFlag(flags.shard);
    options.shard = {shard.index, shard.count};
  }

  GeneratorOptions generator;
  if (flags.layout != "random") {
    try {
      generator.layout = ParseLayoutKind(flags.layout);
    } catch (const std::invalid_argument& e) {
      throw std::runtime_error(fmt::format("--layout: {}, or random", e.what()));
    }
  }
  std::vector<sim::ComparisonScene> scenes = LoadScenarioScenes(flags.scenarios);
  for (int i = 0; i < flags.generated; ++i) {
    const std::uint64_t seed = flags.seed + static_cast<std::uint64_t>(i);
    Scene scene = GenerateScene(generator, seed);
    // A fixed layout makes other scenes than the random one of the same seed: they keep the
    // generator's own name, gen-LAYOUT-SEED.
    std::string name = flags.layout == "random" ? "gen-" + std::to_string(seed)
                                                : scene.scenario_id();
    scenes.push_back({std::move(name), std::move(scene), std::nullopt});
  }

  const bool tty = isatty(fileno(stderr)) != 0;
  const auto started = std::chrono::steady_clock::now();
  int last_percent = -1;
  options.progress = [&](int done, int total) {
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
    const int percent = 100 * done / total;
    if (!tty && percent == last_percent && done != total) return;
    last_percent = percent;
    std::fprintf(stderr, "%scompare %d/%d episodes (%d %%) | %.1f s | ETA %.0f s%s",
                 tty ? "\r\033[K" : "", done, total, percent, s, (total - done) * s / done,
                 tty ? "" : "\n");
    std::fflush(stderr);
  };
  sim::PartialComparison partial;
  try {
    // One LibTorch thread per worker: the learned predictors' sums, and so the episodes, are
    // then the same on any machine (docs/simulation.md).
    model::SetComputeThreads(1);
    partial = sim::ComparePartial(scenes, options);
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error(e.what());
  }
  if (tty) std::fprintf(stderr, "\n");
  if (!flags.shard.empty()) {
    // One shard: its episodes only; `occplan merge` makes the tables.
    std::filesystem::create_directories(flags.out_dir);
    const std::string path = flags.out_dir + "/partial.json";
    WriteFileAtomically(path, sim::PartialComparisonToJson(partial));
    std::printf("wrote %s (shard %d/%d: %zu episodes); combine the shards with occplan merge\n",
                path.c_str(), partial.shard.index, partial.shard.count, partial.episodes.size());
    return 0;
  }
  const sim::ComparisonResult result = sim::MergeComparisons({partial});

  WriteCompareOutputs(result, flags.out_dir, "Command: `" + command_line + "`");
  return 0;
}
}  // namespace

CLI::App* AddCompareCommand(CLI::App& app, std::function<int()>* handler) {
  auto flags = std::make_shared<CompareFlags>();
  CLI::App* cmd = app.add_subcommand(
      "compare", "Closed-loop episodes for several predictors on the same scenes: safety, "
                 "progress and planner load side by side");
  cmd->add_option("--scenarios", flags->scenarios,
                  "Scenario files or directories of them (e.g. scenarios/)");
  cmd->add_option("--generated", flags->generated, "Also this many generated scenes")
      ->capture_default_str();
  cmd->add_option("--seed", flags->seed, "Seed of the first generated scene (then +1 each)")
      ->capture_default_str()
      ->check(kNonNegative);
  cmd->add_option("--layout", flags->layout,
                  "Layout of the generated scenes: straight, t-junction, intersection, "
                  "parking-lot or random (each seed draws one)")
      ->capture_default_str();
  cmd->add_option("--predictors", flags->predictors, "Comma-separated predictor names")
      ->capture_default_str();
  cmd->add_option("--models", flags->models_dir,
                  "Directory of the learned predictors' NAME-small.pt checkpoints")
      ->capture_default_str();
  cmd->add_option("--occlusion-level", flags->occlusion_level,
                  "Probability in [0, 1] that an agent other than the focal occluder occludes")
      ->capture_default_str();
  cmd->add_option("--threads", flags->threads, "Episodes run in parallel")->capture_default_str();
  cmd->add_option("--duration", flags->duration_s,
                  "Seconds per episode (0: the whole logged future)")
      ->capture_default_str();
  cmd->add_option("--agents", flags->agents, kAgentsHelp)->capture_default_str();
  cmd->add_option("--config", flags->config_path, "Planner configuration YAML");
  cmd->add_option("--shard", flags->shard,
                  "Run shard I of N only (scene k belongs to shard k mod N, with every "
                  "predictor) and write DIR/partial.json for occplan merge");
  cmd->add_option("--out", flags->out_dir, "Output directory (compare.json, .csv, .md, plots)")
      ->required();
  cmd->callback([flags, handler] {
    // The settings: every flag that changes the episodes (what shards must share).
    std::string settings = "occplan compare";
    for (const std::string& s : flags->scenarios) settings += " --scenarios " + s;
    if (flags->generated > 0)
      settings += fmt::format(" --generated {} --seed {}", flags->generated, flags->seed);
    if (flags->generated > 0 && flags->layout != "random") settings += " --layout " + flags->layout;
    settings += " --predictors " + flags->predictors;
    if (flags->models_dir != "models") settings += " --models " + flags->models_dir;
    settings += fmt::format(" --occlusion-level {}", flags->occlusion_level);
    if (flags->duration_s > 0) settings += fmt::format(" --duration {}", flags->duration_s);
    if (flags->agents != "replay") settings += " --agents " + flags->agents;
    if (!flags->config_path.empty()) settings += " --config " + flags->config_path;
    std::string line = settings + fmt::format(" --threads {}", flags->threads);
    if (!flags->shard.empty()) line += " --shard " + flags->shard;
    line += " --out " + flags->out_dir;
    *handler = [flags, settings, line] { return RunCompare(*flags, settings, line); };
  });
  return cmd;
}

int WriteMergedComparison(const std::vector<std::string>& paths,
                          const std::vector<std::string>& texts, const std::string& out_dir,
                          const std::string& command_line) {
  std::vector<sim::PartialComparison> parts;
  sim::ComparisonResult result;
  try {
    for (std::size_t i = 0; i < paths.size(); ++i)
      parts.push_back(sim::PartialComparisonFromJson(texts[i], paths[i]));
    result = sim::MergeComparisons(parts);
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error(e.what());
  }
  WriteCompareOutputs(result, out_dir,
                      fmt::format("Command: `{}`\n\nMerged from {} shards of `{}`.", command_line,
                                  parts.front().shard.count, parts.front().settings));
  return 0;
}

}  // namespace occplan::cli

#include "evaluate_command.h"

#include <fmt/format.h>

#include <unistd.h>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "cli_common.h"
#include "occplan/eval/evaluator.h"
#include "occplan/model/informer.h"
#include "occplan/render/chart.h"
#include "occplan/scene/atomic_file.h"

namespace occplan::cli {
namespace {

struct EvaluateFlags {
  std::vector<std::string> models;
  std::vector<double> levels = {0.0, 0.25, 0.5, 0.75, 1.0};
  int samples = 2000;
  double threshold = 0.5;
  int threads = 1;
  std::vector<std::string> womd;
  std::string split = "test";
  std::string shard;  ///< "I/N", or empty for the whole evaluation.
  std::string out_dir;
  std::string command_line;
};

nlohmann::json ResultsJson(const eval::EvaluationResult& r, const EvaluateFlags& f);
std::string ResultsCsv(const eval::EvaluationResult& r);
std::string ResultsMarkdown(const eval::EvaluationResult& r, const EvaluateFlags& f);
std::vector<std::string> WritePlots(const eval::EvaluationResult& r, double threshold,
                                    const std::string& dir);

std::string DataLabel(const std::vector<std::string>& womd) {
  if (womd.empty()) return "generated";
  std::string label;
  for (const std::string& w : womd) label += (label.empty() ? "" : ",") + w;
  return label;
}

/// The whole result's files (results.json, .csv, .md and the plots) in flags.out_dir.
void WriteResults(const eval::EvaluationResult& result, const EvaluateFlags& flags) {
  std::filesystem::create_directories(flags.out_dir);
  const std::string dir = flags.out_dir + "/";
  WriteFileAtomically(dir + "results.json", ResultsJson(result, flags).dump(1) + "\n");
  WriteFileAtomically(dir + "results.csv", ResultsCsv(result));
  const std::string md = ResultsMarkdown(result, flags);
  WriteFileAtomically(dir + "results.md", md);
  std::string plots;
  for (const std::string& name : WritePlots(result, flags.threshold, dir))
    plots += ", " + dir + name;
  std::printf("%s\nwrote %sresults.md, %sresults.csv, %sresults.json%s\n", md.c_str(), dir.c_str(),
              dir.c_str(), dir.c_str(), plots.c_str());
}

/// NaN (no agent counted) as JSON null.
nlohmann::json Number(double v) {
  return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json();
}
std::string Cell(double v, int digits = 3) {
  return std::isfinite(v) ? fmt::format("{:.{}f}", v, digits) : "–";
}

nlohmann::json ResultsJson(const eval::EvaluationResult& r, const EvaluateFlags& f) {
  nlohmann::json j;
  j["command"] = f.command_line;
  j["split"] = f.split;
  j["samples_per_level"] = f.samples;
  j["threshold"] = f.threshold;
  j["data"] = f.womd.empty() ? nlohmann::json("generated") : nlohmann::json(f.womd);
  j["models"] = nlohmann::json::array();
  for (const eval::EvaluatedModel& m : r.models)
    j["models"].push_back({{"name", m.name},
                           {"file", m.file},
                           {"variant", m.variant},
                           {"parameters", m.parameters},
                           {"trained_steps", m.trained_steps}});
  j["rows"] = nlohmann::json::array();
  for (const eval::LevelResult& row : r.rows) {
    nlohmann::json mcc, counts;
    for (std::size_t k = 0; k < row.tolerances_m.size(); ++k) {
      const std::string key = fmt::format("{:g}", row.tolerances_m[k]);
      mcc[key] = row.confusion[k].Mcc();
      counts[key] = {{"tp", row.confusion[k].tp},
                     {"fp", row.confusion[k].fp},
                     {"fn", row.confusion[k].fn},
                     {"tn", row.confusion[k].tn}};
    }
    j["rows"].push_back({{"model", row.model},
                         {"level", row.level},
                         {"samples", row.samples},
                         {"hidden_agents", row.hidden_agents},
                         {"positives", row.positives},
                         {"mcc", mcc},
                         {"confusion", counts},
                         {"positives_per_hidden", row.PositivesPerHidden()},
                         {"duplicates_per_hidden", row.DuplicatesPerHidden()},
                         {"precision_2m", row.confusion_2m.Precision()},
                         {"sensitivity_2m", row.confusion_2m.Sensitivity()},
                         {"specificity_2m", row.confusion_2m.Specificity()},
                         {"f1_2m", row.confusion_2m.F1()},
                         {"minade_occluded", Number(row.MinAdeOccluded())},
                         {"minade_observed", Number(row.MinAdeObserved())},
                         {"minfde_occluded", Number(row.MinFdeOccluded())},
                         {"minfde_observed", Number(row.MinFdeObserved())},
                         {"trajectory_agents_occluded", row.ade_occluded_count},
                         {"trajectory_agents_observed", row.ade_observed_count}});
  }
  return j;
}

std::string ResultsCsv(const eval::EvaluationResult& r) {
  std::ostringstream out;
  out << "model,level,samples,hidden_agents,positives";
  const std::vector<double>& d = r.rows.front().tolerances_m;
  for (double t : d) out << ",mcc_" << fmt::format("{:g}", t) << "m";
  out << ",positives_per_hidden,duplicates_per_hidden,precision_2m,sensitivity_2m,"
         "specificity_2m,f1_2m,minade_occluded,minade_observed,minfde_occluded,minfde_observed\n";
  for (const eval::LevelResult& row : r.rows) {
    out << row.model << ',' << row.level << ',' << row.samples << ',' << row.hidden_agents << ','
        << row.positives;
    for (const eval::Confusion& c : row.confusion) out << ',' << fmt::format("{:.6f}", c.Mcc());
    for (double v :
         {row.PositivesPerHidden(), row.DuplicatesPerHidden(), row.confusion_2m.Precision(),
          row.confusion_2m.Sensitivity(), row.confusion_2m.Specificity(), row.confusion_2m.F1(),
          row.MinAdeOccluded(), row.MinAdeObserved(), row.MinFdeOccluded(), row.MinFdeObserved()})
      out << ',' << (std::isfinite(v) ? fmt::format("{:.6f}", v) : "");
    out << '\n';
  }
  return out.str();
}

std::string ResultsMarkdown(const eval::EvaluationResult& r, const EvaluateFlags& f) {
  std::ostringstream md;
  md << "# Evaluation\n\n`" << f.command_line << "`\n\n"
     << f.samples << " " << f.split
     << "-split samples per occlusion level, the same for every model; "
     << "threshold " << f.threshold << ". Definitions: docs/evaluation.md.\n\n";
  md << "Plots: mcc_2m_by_level.png, mcc_by_distance.png, positives_per_hidden.png.\n\n";
  md << "| model | file | variant | parameters | trained steps |\n|---|---|---|---|---|\n";
  for (const eval::EvaluatedModel& m : r.models)
    md << "| " << m.name << " | " << m.file << " | " << m.variant << " | " << m.parameters << " | "
       << m.trained_steps << " |\n";
  const std::vector<double>& d = r.rows.front().tolerances_m;
  md << "\n## MCC@d in the occluded area (Table I)\n\n| model | level |";
  for (double t : d) md << " MCC@" << fmt::format("{:g}", t) << " m |";
  md << " hidden agents |\n|---|---|";
  for (std::size_t k = 0; k < d.size(); ++k) md << "---|";
  md << "---|\n";
  for (const eval::LevelResult& row : r.rows) {
    md << "| " << row.model << " | " << fmt::format("{:g}", row.level * 100) << " % |";
    for (const eval::Confusion& c : row.confusion) md << ' ' << Cell(c.Mcc()) << " |";
    md << ' ' << row.hidden_agents << " |\n";
  }
  md << "\n## Redundancy and detection at 2 m\n\n| model | level | positives per hidden agent "
        "| duplicates per hidden agent | precision | sensitivity | specificity | F1 |\n"
        "|---|---|---|---|---|---|---|---|\n";
  for (const eval::LevelResult& row : r.rows)
    md << "| " << row.model << " | " << fmt::format("{:g}", row.level * 100) << " % | "
       << Cell(row.PositivesPerHidden(), 2) << " | " << Cell(row.DuplicatesPerHidden(), 2) << " | "
       << Cell(row.confusion_2m.Precision()) << " | " << Cell(row.confusion_2m.Sensitivity())
       << " | " << Cell(row.confusion_2m.Specificity()) << " | " << Cell(row.confusion_2m.F1())
       << " |\n";
  md << "\n## minADE / minFDE [m] (Table II)\n\n| model | level | minADE occluded | minFDE "
        "occluded | minADE observed | minFDE observed | agents occluded / observed |\n"
        "|---|---|---|---|---|---|---|\n";
  for (const eval::LevelResult& row : r.rows)
    md << "| " << row.model << " | " << fmt::format("{:g}", row.level * 100) << " % | "
       << Cell(row.MinAdeOccluded(), 2) << " | " << Cell(row.MinFdeOccluded(), 2) << " | "
       << Cell(row.MinAdeObserved(), 2) << " | " << Cell(row.MinFdeObserved(), 2) << " | "
       << row.ade_occluded_count << " / " << row.ade_observed_count << " |\n";
  return md.str();
}

/// The three plots: MCC@2m by level, MCC against d (confusions pooled over the levels),
/// positives per hidden agent by level. Returns the file names written into `dir`.
std::vector<std::string> WritePlots(const eval::EvaluationResult& r, double threshold,
                                    const std::string& dir) {
  Chart by_level, by_distance, positives;
  by_level.title = "MCC@2m in the occluded area";
  by_level.x_label = "occlusion level [%]";
  by_level.y_label = "MCC@2m";
  by_distance.title = "MCC@d, all occlusion levels pooled";
  by_distance.x_label = "matching distance d [m]";
  by_distance.y_label = "MCC@d";
  positives.kind = ChartKind::kBars;
  positives.title =
      "Predicted positives per hidden agent (threshold " + fmt::format("{:g}", threshold) + ")";
  positives.x_label = "occlusion level";
  positives.y_label = "positives / hidden agent";
  for (const eval::EvaluatedModel& m : r.models) {
    ChartSeries level_series{m.name, {}, {}, std::nullopt};
    ChartSeries positive_series{m.name, {}, {}, std::nullopt};
    std::vector<eval::Confusion> pooled;
    for (const eval::LevelResult& row : r.rows) {
      if (row.model != m.name) continue;
      level_series.x.push_back(100.0 * row.level);
      level_series.y.push_back(row.confusion_2m.Mcc());
      positive_series.y.push_back(row.PositivesPerHidden());
      if (pooled.empty()) pooled.resize(row.confusion.size());
      for (std::size_t k = 0; k < row.confusion.size(); ++k) pooled[k] += row.confusion[k];
      if (positives.series.empty())
        positives.categories.push_back(fmt::format("{:g} %", 100.0 * row.level));
    }
    ChartSeries distance_series{m.name, {}, {}, std::nullopt};
    const std::vector<double>& d = r.rows.front().tolerances_m;
    for (std::size_t k = 0; k < pooled.size(); ++k) {
      distance_series.x.push_back(d[k]);
      distance_series.y.push_back(pooled[k].Mcc());
    }
    by_level.series.push_back(level_series);
    by_distance.series.push_back(distance_series);
    positives.series.push_back(positive_series);
  }
  const std::vector<std::string> names = {"mcc_2m_by_level.png", "mcc_by_distance.png",
                                          "positives_per_hidden.png"};
  MakeChartPicture(by_level).Save(dir + names[0]);
  MakeChartPicture(by_distance).Save(dir + names[1]);
  MakeChartPicture(positives).Save(dir + names[2]);
  return names;
}

int RunEvaluate(const EvaluateFlags& flags) {
  if (flags.out_dir.empty()) throw std::runtime_error("evaluate: --out DIR is required");
  eval::EvaluationOptions options;
  options.levels = flags.levels;
  options.samples = flags.samples;
  options.threshold = flags.threshold;
  options.threads = flags.threads;
  options.split = flags.split == "validation" ? train::Split::kValidation : train::Split::kTest;
  if (!flags.womd.empty()) {
    options.data.source = train::DataOptions::Source::kWomd;
    options.data.womd_files = flags.womd;
  }
  options.data_label = DataLabel(flags.womd);
  if (!flags.shard.empty()) {
    const ShardFlag shard = ParseShardFlag(flags.shard);
    options.shard = {shard.index, shard.count};
  }
  model::TuneAllocatorForModel();
  const bool tty = isatty(fileno(stderr)) != 0;
  const auto start = std::chrono::steady_clock::now();
  std::int64_t last_printed = -1;
  options.progress = [&](std::int64_t done, std::int64_t total) {
    const double s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    const std::int64_t percent = 100 * done / total;
    if (!tty && percent == last_printed && done != total) return;
    last_printed = percent;
    std::fprintf(stderr, "%sevaluate %lld/%lld samples (%lld %%) | %.1f samples/s | ETA %.0f s%s",
                 tty ? "\r\033[K" : "", static_cast<long long>(done), static_cast<long long>(total),
                 static_cast<long long>(percent), done / s,
                 (total - done) / std::max(1e-9, done / s), tty ? "" : "\n");
    std::fflush(stderr);
  };
  if (!flags.shard.empty()) {
    // One shard: its per-batch figures only; `occplan merge` makes the results.
    const eval::PartialEvaluation partial = eval::EvaluatePartial(flags.models, options);
    if (tty) std::fprintf(stderr, "\n");
    std::filesystem::create_directories(flags.out_dir);
    const std::string path = flags.out_dir + "/partial.json";
    WriteFileAtomically(path, eval::PartialEvaluationToJson(partial));
    std::printf("wrote %s (shard %d/%d: %zu batches); combine the shards with occplan merge\n",
                path.c_str(), partial.shard.index, partial.shard.count, partial.batches.size());
    return 0;
  }
  const eval::EvaluationResult result = eval::Evaluate(flags.models, options);
  if (tty) std::fprintf(stderr, "\n");
  WriteResults(result, flags);
  return 0;
}

}  // namespace

CLI::App* AddEvaluateCommand(CLI::App& app, std::function<int()>* handler) {
  auto flags = std::make_shared<EvaluateFlags>();
  CLI::App* cmd = app.add_subcommand(
      "evaluate", "MCC@d, redundancy and minADE/minFDE of trained models on the same test samples");
  cmd->add_option("--model", flags->models, "Checkpoint (repeat for several models)")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--levels", flags->levels, "Occlusion levels in [0, 1], comma-separated")
      ->delimiter(',')
      ->capture_default_str();
  cmd->add_option("--samples", flags->samples, "Test samples per occlusion level")
      ->capture_default_str()
      ->check(kPositive);
  cmd->add_option("--threshold", flags->threshold, "Occupancy above which an anchor is positive")
      ->capture_default_str();
  cmd->add_option("--threads", flags->threads, "Worker threads (results do not depend on it)")
      ->capture_default_str()
      ->check(kPositive);
  cmd->add_option("--womd", flags->womd, "Evaluate on WOMD shards (files or globs) instead");
  cmd->add_option("--split", flags->split,
                  "Which held-out seeds: test (for reporting) or validation (for choosing "
                  "between models or settings)")
      ->capture_default_str()
      ->check(CLI::IsMember({"test", "validation"}));
  cmd->add_option("--shard", flags->shard,
                  "Evaluate shard I of N only (batch k belongs to shard k mod N) and write "
                  "DIR/partial.json for occplan merge");
  cmd->add_option("--out", flags->out_dir, "Output directory")->required();
  cmd->callback([flags, handler] {
    flags->command_line = "occplan evaluate";
    for (const std::string& m : flags->models) flags->command_line += " --model " + m;
    std::string levels;
    for (double l : flags->levels) levels += (levels.empty() ? "" : ",") + fmt::format("{:g}", l);
    flags->command_line += fmt::format(" --levels {} --samples {} --threshold {:g} --threads {}",
                                       levels, flags->samples, flags->threshold, flags->threads);
    for (const std::string& w : flags->womd) flags->command_line += " --womd '" + w + "'";
    if (flags->split != "test") flags->command_line += " --split " + flags->split;
    if (!flags->shard.empty()) flags->command_line += " --shard " + flags->shard;
    flags->command_line += " --out " + flags->out_dir;
    *handler = [flags] { return RunEvaluate(*flags); };
  });
  return cmd;
}

int WriteMergedEvaluation(const std::vector<std::string>& paths,
                          const std::vector<std::string>& texts, const std::string& out_dir,
                          const std::string& command_line) {
  std::vector<eval::PartialEvaluation> parts;
  eval::EvaluationResult result;
  try {
    for (std::size_t i = 0; i < paths.size(); ++i)
      parts.push_back(eval::PartialEvaluationFromJson(texts[i], paths[i]));
    result = eval::MergeEvaluations(parts);
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error(e.what());
  }
  EvaluateFlags flags;
  flags.command_line = command_line;
  flags.out_dir = out_dir;
  flags.samples = parts.front().samples;
  flags.threshold = parts.front().threshold;
  flags.levels = parts.front().levels;
  flags.split = parts.front().split;
  if (parts.front().data_label != "generated") {
    std::stringstream labels(parts.front().data_label);
    for (std::string w; std::getline(labels, w, ',');) flags.womd.push_back(w);
  }
  WriteResults(result, flags);
  return 0;
}

}  // namespace occplan::cli

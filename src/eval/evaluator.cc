#include "occplan/eval/evaluator.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <filesystem>
#include <limits>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>
#include <thread>

#include "occplan/model/informer.h"
#include "occplan/scene/json_fields.h"
#include "occplan/train/checkpoint.h"
#include "occplan/train/losses.h"

namespace occplan::eval {
namespace {

double Mean(double sum, std::int64_t count) {
  return count > 0 ? sum / static_cast<double>(count) : std::numeric_limits<double>::quiet_NaN();
}

void Validate(const EvaluationOptions& o) {
  if (o.levels.empty()) throw std::invalid_argument("evaluate: no occlusion level given");
  for (double level : o.levels)
    if (!(level >= 0.0 && level <= 1.0))
      throw std::invalid_argument("evaluate: occlusion level " + std::to_string(level) +
                                  " is outside [0, 1]");
  if (o.samples < 1)
    throw std::invalid_argument("evaluate: samples must be >= 1, is " + std::to_string(o.samples));
  if (o.batch_size < 1)
    throw std::invalid_argument("evaluate: batch_size must be >= 1, is " +
                                std::to_string(o.batch_size));
  if (o.threads < 1)
    throw std::invalid_argument("evaluate: threads must be >= 1, is " + std::to_string(o.threads));
  if (!(o.threshold >= 0.0 && o.threshold <= 1.0))
    throw std::invalid_argument("evaluate: threshold must be in [0, 1], is " +
                                std::to_string(o.threshold));
  for (double d : o.tolerances_m)
    if (!(d >= 0.0) || !std::isfinite(d))
      throw std::invalid_argument("evaluate: tolerance " + std::to_string(d) + " m is not >= 0");
}

/// The metrics of one batch, added to `row`.
void ScoreBatch(const train::InferenceModel& model, const train::Batch& batch,
                const EvaluationOptions& options, LevelResult* row) {
  torch::NoGradGuard no_grad;
  model::Informer network = model.network;
  const model::ModelOutput out = network->forward(batch.input);
  const torch::Tensor occupancy = out.OccupancyProbability().to(torch::kFloat64).contiguous();
  const torch::Tensor position = out.position.to(torch::kFloat64).contiguous();
  const torch::Tensor trajectories = out.trajectories.to(torch::kFloat64).contiguous();
  const bool match = model.config.variant == model::Variant::kMatchInformer;
  const torch::Tensor sigma =
      match ? train::HungarianMatch(out, batch.input.anchor_mask, batch.targets,
                                    {model.config.lambda_pos, model.config.lambda_class})
            : train::SceneInformerAssignment(batch.input.anchors, batch.input.anchor_mask,
                                             batch.targets);
  const auto occ = occupancy.accessor<double, 2>();
  const auto pos = position.accessor<double, 3>();
  const auto traj = trajectories.accessor<double, 5>();
  const auto sig = sigma.accessor<std::int64_t, 2>();
  const auto anchor_mask = batch.input.anchor_mask.accessor<bool, 2>();
  const auto is_grid = batch.input.anchor_is_grid.accessor<bool, 2>();
  const auto gt_mask = batch.targets.gt_mask.accessor<bool, 2>();
  const auto gt_hidden = batch.targets.gt_hidden.accessor<bool, 2>();
  const auto gt_label = batch.targets.gt_label_anchor.accessor<std::int64_t, 2>();
  const torch::Tensor gt_position = batch.targets.gt_position.to(torch::kFloat64).contiguous();
  const torch::Tensor gt_future = batch.targets.gt_future.to(torch::kFloat64).contiguous();
  const auto gpos = gt_position.accessor<double, 3>();
  const auto gfut = gt_future.accessor<double, 4>();
  const auto gvalid = batch.targets.gt_future_valid.accessor<bool, 3>();
  const int64_t B = occupancy.size(0), N = occupancy.size(1), G = gt_position.size(1);
  const int64_t M = trajectories.size(2), T = trajectories.size(3);

  for (int64_t b = 0; b < B; ++b) {
    // Occupancy over the grid anchors A.
    std::vector<OccupancyAnchor> anchors;
    std::vector<int> index_in_a(static_cast<std::size_t>(N), -1);
    for (int64_t n = 0; n < N; ++n) {
      if (!anchor_mask[b][n] || !is_grid[b][n]) continue;
      index_in_a[n] = static_cast<int>(anchors.size());
      anchors.push_back({{pos[b][n][0], pos[b][n][1]}, occ[b][n]});
    }
    std::vector<HiddenTruth> hidden;
    for (int64_t g = 0; g < G; ++g) {
      if (!gt_mask[b][g] || !gt_hidden[b][g]) continue;
      const int64_t label = gt_label[b][g];
      hidden.push_back(
          {{gpos[b][g][0], gpos[b][g][1]}, label >= 0 && label < N ? index_in_a[label] : -1});
    }
    std::optional<OccupancyOutcome> at2;  // the 2 m matching, from the table when it has 2 m
    for (std::size_t k = 0; k < options.tolerances_m.size(); ++k) {
      OccupancyOutcome o =
          MatchOccupancy(anchors, hidden, options.tolerances_m[k], options.threshold);
      row->confusion[k] += o.confusion;
      if (options.tolerances_m[k] == 2.0 && !at2) at2 = std::move(o);
    }
    if (!at2) at2 = MatchOccupancy(anchors, hidden, 2.0, options.threshold);
    row->confusion_2m += at2->confusion;
    row->positives += at2->positives;
    row->hidden_agents += at2->hidden_agents;
    row->duplicates += at2->duplicates;

    // Trajectories at the anchor the training assignment gives each agent.
    for (int64_t n = 0; n < N; ++n) {
      const int64_t g = sig[b][n];
      if (g < 0 || !anchor_mask[b][n] || !gt_mask[b][g]) continue;
      std::vector<std::vector<Vec2>> modes(static_cast<std::size_t>(M));
      for (int64_t m = 0; m < M; ++m)
        for (int64_t t = 0; t < T; ++t)
          modes[m].push_back({traj[b][n][m][t][0], traj[b][n][m][t][1]});
      std::vector<Vec2> truth;
      std::vector<bool> valid;
      for (int64_t t = 0; t < T; ++t) {
        truth.push_back({gfut[b][g][t][0], gfut[b][g][t][1]});
        valid.push_back(gvalid[b][g][t]);
      }
      const auto e = MinDisplacementErrors(modes, truth, valid);
      if (!e) continue;
      const bool occluded = gt_hidden[b][g];
      (occluded ? row->ade_occluded_sum : row->ade_observed_sum) += e->min_ade;
      ++(occluded ? row->ade_occluded_count : row->ade_observed_count);
      if (e->min_fde) {
        (occluded ? row->fde_occluded_sum : row->fde_observed_sum) += *e->min_fde;
        ++(occluded ? row->fde_occluded_count : row->fde_observed_count);
      }
    }
  }
}

void Add(LevelResult* into, const LevelResult& part) {
  for (std::size_t k = 0; k < into->confusion.size(); ++k) into->confusion[k] += part.confusion[k];
  into->confusion_2m += part.confusion_2m;
  into->positives += part.positives;
  into->hidden_agents += part.hidden_agents;
  into->duplicates += part.duplicates;
  into->ade_occluded_sum += part.ade_occluded_sum;
  into->ade_observed_sum += part.ade_observed_sum;
  into->fde_occluded_sum += part.fde_occluded_sum;
  into->fde_observed_sum += part.fde_observed_sum;
  into->ade_occluded_count += part.ade_occluded_count;
  into->ade_observed_count += part.ade_observed_count;
  into->fde_occluded_count += part.fde_occluded_count;
  into->fde_observed_count += part.fde_observed_count;
}

}  // namespace

double LevelResult::PositivesPerHidden() const {
  return hidden_agents > 0 ? static_cast<double>(positives) / hidden_agents : 0.0;
}
double LevelResult::DuplicatesPerHidden() const {
  return hidden_agents > 0 ? static_cast<double>(duplicates) / hidden_agents : 0.0;
}
double LevelResult::MinAdeOccluded() const {
  return Mean(ade_occluded_sum, ade_occluded_count);
}
double LevelResult::MinAdeObserved() const {
  return Mean(ade_observed_sum, ade_observed_count);
}
double LevelResult::MinFdeOccluded() const {
  return Mean(fde_occluded_sum, fde_occluded_count);
}
double LevelResult::MinFdeObserved() const {
  return Mean(fde_observed_sum, fde_observed_count);
}

namespace {

LevelResult BlankRow(const std::vector<double>& tolerances_m) {
  LevelResult blank;
  blank.tolerances_m = tolerances_m;
  blank.confusion.assign(tolerances_m.size(), Confusion{});
  return blank;
}

int BatchesPerLevel(int samples, int batch_size) { return (samples + batch_size - 1) / batch_size; }

}  // namespace

PartialEvaluation EvaluatePartial(const std::vector<std::string>& checkpoints,
                                  const EvaluationOptions& options) {
  Validate(options);
  if (checkpoints.empty()) throw std::invalid_argument("evaluate: no model given");
  if (options.shard.count < 1 || options.shard.index < 0 ||
      options.shard.index >= options.shard.count)
    throw std::invalid_argument("evaluate: shard " + std::to_string(options.shard.index) + "/" +
                                std::to_string(options.shard.count) +
                                " is not I/N with 0 <= I < N");
  std::vector<train::InferenceModel> models;
  PartialEvaluation partial;
  for (const std::string& file : checkpoints) {
    models.push_back(train::LoadModelForInference(file));
    EvaluatedModel m;
    m.name = std::filesystem::path(file).stem().string();
    m.file = file;
    m.variant = model::VariantName(models.back().config.variant);
    m.parameters = model::CountParameters(*models.back().network);
    m.trained_steps = models.back().step;
    partial.models.push_back(m);
  }
  partial.levels = options.levels;
  partial.samples = options.samples;
  partial.tolerances_m = options.tolerances_m;
  partial.threshold = options.threshold;
  partial.batch_size = options.batch_size;
  partial.split = train::SplitName(options.split);
  partial.data_label = options.data_label;
  partial.shard = options.shard;
  // Each worker runs LibTorch on its own thread; the intra-op pool stays at one thread so that
  // every batch computes the same way whatever the worker count.
  model::SetComputeThreads(1);

  const std::size_t num_models = models.size();
  const int batches = BatchesPerLevel(options.samples, options.batch_size);
  std::vector<int> mine;  // this shard's batches
  for (int k = options.shard.index; k < batches; k += options.shard.count) mine.push_back(k);
  std::int64_t shard_samples = 0;
  for (int k : mine) shard_samples += std::min(options.batch_size, options.samples - k * options.batch_size);
  const std::int64_t total = static_cast<std::int64_t>(options.levels.size()) * shard_samples *
                             static_cast<std::int64_t>(num_models);
  const LevelResult blank = BlankRow(options.tolerances_m);
  // [model][level][index into mine]
  std::vector<std::vector<std::vector<LevelResult>>> figures(
      num_models, std::vector<std::vector<LevelResult>>(options.levels.size()));
  std::int64_t done = 0;
  std::mutex progress_mutex;
  for (std::size_t li = 0; li < options.levels.size(); ++li) {
    train::DataOptions data = options.data;
    data.occlusion_levels = {options.levels[li]};
    const train::SampleSource source(options.split, data);
    // [model][batch]: each batch is made once and scored by every model.
    std::vector<std::vector<LevelResult>> per_batch(
        num_models, std::vector<LevelResult>(mine.size(), blank));
    std::atomic<int> next{0};
    const int count = static_cast<int>(mine.size());
    std::exception_ptr failure;
    std::mutex failure_mutex;
    const auto work = [&] {
      for (int i = next++; i < count; i = next++) {
        try {
          const int first = mine[i] * options.batch_size;
          const int size = std::min(options.batch_size, options.samples - first);
          const train::Batch batch = train::MakeBatch(source, first, size, 1);
          for (std::size_t mi = 0; mi < num_models; ++mi)
            ScoreBatch(models[mi], batch, options, &per_batch[mi][i]);
          const std::lock_guard<std::mutex> lock(progress_mutex);
          done += static_cast<std::int64_t>(size) * static_cast<std::int64_t>(num_models);
          if (options.progress) options.progress(done, total);
        } catch (...) {
          const std::lock_guard<std::mutex> lock(failure_mutex);
          if (!failure) failure = std::current_exception();
          next = count;
        }
      }
    };
    std::vector<std::thread> workers;
    for (int t = 1; t < options.threads; ++t) workers.emplace_back(work);
    work();
    for (std::thread& w : workers) w.join();
    if (failure) std::rethrow_exception(failure);
    for (std::size_t mi = 0; mi < num_models; ++mi) figures[mi][li] = std::move(per_batch[mi]);
  }
  for (std::size_t mi = 0; mi < num_models; ++mi)
    for (std::size_t li = 0; li < options.levels.size(); ++li)
      for (std::size_t i = 0; i < mine.size(); ++i)
        partial.batches.push_back({static_cast<int>(mi), static_cast<int>(li), mine[i],
                                   std::move(figures[mi][li][i])});
  return partial;
}

EvaluationResult Evaluate(const std::vector<std::string>& checkpoints,
                          const EvaluationOptions& options) {
  if (options.shard.count != 1)
    throw std::invalid_argument("evaluate: shard count " + std::to_string(options.shard.count) +
                                ": Evaluate computes the whole; use EvaluatePartial for a shard");
  return MergeEvaluations({EvaluatePartial(checkpoints, options)});
}

EvaluationResult MergeEvaluations(const std::vector<PartialEvaluation>& parts) {
  if (parts.empty()) throw std::invalid_argument("merge: no partial evaluation given");
  const PartialEvaluation& first = parts.front();
  const int count = first.shard.count;
  std::vector<int> seen(static_cast<std::size_t>(std::max(count, 0)), 0);
  for (std::size_t p = 0; p < parts.size(); ++p) {
    const PartialEvaluation& part = parts[p];
    const std::string which = "merge: part " + std::to_string(p + 1) + " (shard " +
                              std::to_string(part.shard.index) + "/" +
                              std::to_string(part.shard.count) + ")";
    auto same_models = [&] {
      if (part.models.size() != first.models.size()) return false;
      for (std::size_t i = 0; i < part.models.size(); ++i) {
        const EvaluatedModel &a = part.models[i], &b = first.models[i];
        if (a.name != b.name || a.file != b.file || a.variant != b.variant ||
            a.parameters != b.parameters || a.trained_steps != b.trained_steps)
          return false;
      }
      return true;
    };
    if (!same_models()) throw std::invalid_argument(which + " evaluated other models");
    if (part.levels != first.levels) throw std::invalid_argument(which + " has other levels");
    if (part.samples != first.samples)
      throw std::invalid_argument(which + " has " + std::to_string(part.samples) +
                                  " samples per level, the first part " +
                                  std::to_string(first.samples));
    if (part.tolerances_m != first.tolerances_m)
      throw std::invalid_argument(which + " has other tolerances");
    if (part.threshold != first.threshold)
      throw std::invalid_argument(which + " has another threshold");
    if (part.batch_size != first.batch_size)
      throw std::invalid_argument(which + " has another batch size");
    if (part.split != first.split)
      throw std::invalid_argument(which + " is of the " + part.split + " split, the first part of the " + first.split);
    if (part.data_label != first.data_label)
      throw std::invalid_argument(which + " evaluated other data (" + part.data_label + ")");
    if (part.shard.count != count || part.shard.index < 0 || part.shard.index >= count)
      throw std::invalid_argument(which + " is not one of " + std::to_string(count) + " shards");
    if (seen[part.shard.index]++)
      throw std::invalid_argument(which + " is given twice");
  }
  for (int i = 0; i < count; ++i)
    if (!seen[i])
      throw std::invalid_argument("merge: shard " + std::to_string(i) + "/" +
                                  std::to_string(count) + " is missing");

  const std::size_t num_models = first.models.size(), num_levels = first.levels.size();
  const int batches = BatchesPerLevel(first.samples, first.batch_size);
  // [model][level][batch]
  std::vector<std::vector<std::vector<const LevelResult*>>> at(
      num_models, std::vector<std::vector<const LevelResult*>>(
                      num_levels, std::vector<const LevelResult*>(batches, nullptr)));
  for (const PartialEvaluation& part : parts)
    for (const BatchFigures& b : part.batches) {
      if (b.model < 0 || b.model >= static_cast<int>(num_models) || b.level < 0 ||
          b.level >= static_cast<int>(num_levels) || b.batch < 0 || b.batch >= batches ||
          b.batch % count != part.shard.index)
        throw std::invalid_argument("merge: shard " + std::to_string(part.shard.index) +
                                    " holds a batch outside its part (model " +
                                    std::to_string(b.model) + ", level " +
                                    std::to_string(b.level) + ", batch " +
                                    std::to_string(b.batch) + ")");
      if (b.figures.confusion.size() != first.tolerances_m.size())
        throw std::invalid_argument("merge: batch " + std::to_string(b.batch) +
                                    " has the wrong number of confusion matrices");
      const LevelResult*& slot = at[b.model][b.level][b.batch];
      if (slot) throw std::invalid_argument("merge: batch " + std::to_string(b.batch) + " is duplicated");
      slot = &b.figures;
    }
  EvaluationResult result;
  result.models = first.models;
  const LevelResult blank = BlankRow(first.tolerances_m);
  for (std::size_t mi = 0; mi < num_models; ++mi)  // model-major, as documented
    for (std::size_t li = 0; li < num_levels; ++li) {
      LevelResult row = blank;
      row.model = first.models[mi].name;
      row.level = first.levels[li];
      row.samples = first.samples;
      for (int k = 0; k < batches; ++k) {
        if (!at[mi][li][k])
          throw std::invalid_argument("merge: batch " + std::to_string(k) + " of model " +
                                      first.models[mi].name + " at level " +
                                      std::to_string(first.levels[li]) + " is missing");
        Add(&row, *at[mi][li][k]);  // batch order: the same sums as one run
      }
      result.rows.push_back(std::move(row));
    }
  return result;
}

// ---------------------------------------------------------------- JSON

namespace {

using Json = nlohmann::json;

Json ConfusionJson(const Confusion& c) { return Json::array({c.tp, c.fp, c.fn, c.tn}); }

using json_fields::Bad;
using json_fields::Field;
using json_fields::Get;

Confusion ConfusionFrom(const Json& j, const std::string& source, const std::string& path) {
  if (!j.is_array() || j.size() != 4) Bad(source, path + " is not [tp, fp, fn, tn]");
  Confusion c;
  try {
    c.tp = j[0].get<std::int64_t>();
    c.fp = j[1].get<std::int64_t>();
    c.fn = j[2].get<std::int64_t>();
    c.tn = j[3].get<std::int64_t>();
  } catch (const std::exception&) {
    Bad(source, path + " holds a non-integer");
  }
  if (c.tp < 0 || c.fp < 0 || c.fn < 0 || c.tn < 0) Bad(source, path + " holds a negative count");
  return c;
}

/// A count or a sum of distances: a number >= 0.
template <typename T>
T NonNegative(const Json& j, const char* key, const std::string& source, const std::string& path) {
  const T v = Get<T>(j, key, source, path);
  if (!(v >= 0)) Bad(source, path + "." + key + " is " + Json(v).dump() + ", must be >= 0");
  return v;
}

/// A pair [occluded, observed] of numbers >= 0.
template <typename T>
std::vector<T> NonNegativePair(const Json& j, const char* key, const std::string& source,
                               const std::string& path) {
  const std::vector<T> v = Get<std::vector<T>>(j, key, source, path);
  if (v.size() != 2) Bad(source, path + "." + key + " is not [occluded, observed]");
  for (const T x : v)
    if (!(x >= 0)) Bad(source, path + "." + key + " holds " + Json(x).dump() + ", must be >= 0");
  return v;
}

}  // namespace

std::string PartialEvaluationToJson(const PartialEvaluation& p) {
  Json j;
  j["kind"] = "occplan partial evaluation";
  j["models"] = Json::array();
  for (const EvaluatedModel& m : p.models)
    j["models"].push_back({{"name", m.name},
                           {"file", m.file},
                           {"variant", m.variant},
                           {"parameters", m.parameters},
                           {"trained_steps", m.trained_steps}});
  j["levels"] = p.levels;
  j["samples"] = p.samples;
  j["tolerances_m"] = p.tolerances_m;
  j["threshold"] = p.threshold;
  j["batch_size"] = p.batch_size;
  j["split"] = p.split;
  j["data"] = p.data_label;
  j["shard"] = {{"index", p.shard.index}, {"count", p.shard.count}};
  j["batches"] = Json::array();
  for (const BatchFigures& b : p.batches) {
    const LevelResult& f = b.figures;
    Json confusion = Json::array();
    for (const Confusion& c : f.confusion) confusion.push_back(ConfusionJson(c));
    j["batches"].push_back(
        {{"model", b.model},
         {"level", b.level},
         {"batch", b.batch},
         {"confusion", confusion},
         {"confusion_2m", ConfusionJson(f.confusion_2m)},
         {"positives", f.positives},
         {"hidden_agents", f.hidden_agents},
         {"duplicates", f.duplicates},
         {"ade_sums", {f.ade_occluded_sum, f.ade_observed_sum}},
         {"fde_sums", {f.fde_occluded_sum, f.fde_observed_sum}},
         {"ade_counts", {f.ade_occluded_count, f.ade_observed_count}},
         {"fde_counts", {f.fde_occluded_count, f.fde_observed_count}}});
  }
  return j.dump() + "\n";
}

PartialEvaluation PartialEvaluationFromJson(const std::string& text, const std::string& source) {
  Json j;
  try {
    j = Json::parse(text);
  } catch (const std::exception& e) {
    Bad(source, std::string("not JSON (") + e.what() + ")");
  }
  if (!j.is_object() || j.value("kind", std::string()) != "occplan partial evaluation")
    Bad(source, "not an occplan partial evaluation (kind is missing or other)");
  PartialEvaluation p;
  const Json& models = Field(j, "models", source, "");
  if (!models.is_array() || models.empty()) Bad(source, ".models is not a non-empty array");
  for (std::size_t i = 0; i < models.size(); ++i) {
    const std::string path = ".models[" + std::to_string(i) + "]";
    EvaluatedModel m;
    m.name = Get<std::string>(models[i], "name", source, path);
    m.file = Get<std::string>(models[i], "file", source, path);
    m.variant = Get<std::string>(models[i], "variant", source, path);
    m.parameters = Get<std::int64_t>(models[i], "parameters", source, path);
    m.trained_steps = Get<std::int64_t>(models[i], "trained_steps", source, path);
    p.models.push_back(m);
  }
  p.levels = Get<std::vector<double>>(j, "levels", source, "");
  p.samples = Get<int>(j, "samples", source, "");
  p.tolerances_m = Get<std::vector<double>>(j, "tolerances_m", source, "");
  p.threshold = Get<double>(j, "threshold", source, "");
  p.batch_size = Get<int>(j, "batch_size", source, "");
  if (p.samples < 1 || p.batch_size < 1 || p.levels.empty())
    Bad(source, "samples, batch_size and levels must be positive / non-empty");
  for (const double level : p.levels)
    if (!(level >= 0.0 && level <= 1.0))
      Bad(source, ".levels holds " + Json(level).dump() + ", outside [0, 1]");
  for (const double d : p.tolerances_m)
    if (!(d >= 0.0)) Bad(source, ".tolerances_m holds " + Json(d).dump() + ", must be >= 0");
  if (!(p.threshold >= 0.0 && p.threshold <= 1.0))
    Bad(source, ".threshold is " + Json(p.threshold).dump() + ", outside [0, 1]");
  p.split = Get<std::string>(j, "split", source, "");
  p.data_label = Get<std::string>(j, "data", source, "");
  const Json& shard = Field(j, "shard", source, "");
  p.shard.index = Get<int>(shard, "index", source, ".shard");
  p.shard.count = Get<int>(shard, "count", source, ".shard");
  if (p.shard.count < 1 || p.shard.index < 0 || p.shard.index >= p.shard.count)
    Bad(source, ".shard is not I/N with 0 <= I < N");
  const Json& batches = Field(j, "batches", source, "");
  if (!batches.is_array()) Bad(source, ".batches is not an array");
  for (std::size_t i = 0; i < batches.size(); ++i) {
    const Json& b = batches[i];
    const std::string path = ".batches[" + std::to_string(i) + "]";
    BatchFigures f;
    f.model = Get<int>(b, "model", source, path);
    f.level = Get<int>(b, "level", source, path);
    f.batch = Get<int>(b, "batch", source, path);
    f.figures = BlankRow(p.tolerances_m);
    const Json& confusion = Field(b, "confusion", source, path);
    if (!confusion.is_array() || confusion.size() != p.tolerances_m.size())
      Bad(source, path + ".confusion does not hold one matrix per tolerance");
    for (std::size_t k = 0; k < confusion.size(); ++k)
      f.figures.confusion[k] =
          ConfusionFrom(confusion[k], source, path + ".confusion[" + std::to_string(k) + "]");
    f.figures.confusion_2m = ConfusionFrom(Field(b, "confusion_2m", source, path), source,
                                           path + ".confusion_2m");
    f.figures.positives = NonNegative<std::int64_t>(b, "positives", source, path);
    f.figures.hidden_agents = NonNegative<std::int64_t>(b, "hidden_agents", source, path);
    f.figures.duplicates = NonNegative<std::int64_t>(b, "duplicates", source, path);
    const auto ade = NonNegativePair<double>(b, "ade_sums", source, path);
    const auto fde = NonNegativePair<double>(b, "fde_sums", source, path);
    const auto ade_n = NonNegativePair<std::int64_t>(b, "ade_counts", source, path);
    const auto fde_n = NonNegativePair<std::int64_t>(b, "fde_counts", source, path);
    f.figures.ade_occluded_sum = ade[0];
    f.figures.ade_observed_sum = ade[1];
    f.figures.fde_occluded_sum = fde[0];
    f.figures.fde_observed_sum = fde[1];
    f.figures.ade_occluded_count = ade_n[0];
    f.figures.ade_observed_count = ade_n[1];
    f.figures.fde_occluded_count = fde_n[0];
    f.figures.fde_observed_count = fde_n[1];
    p.batches.push_back(std::move(f));
  }
  return p;
}

}  // namespace occplan::eval

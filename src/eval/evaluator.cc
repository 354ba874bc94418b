#include "occplan/eval/evaluator.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <filesystem>
#include <limits>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <thread>

#include "occplan/model/informer.h"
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

EvaluationResult Evaluate(const std::vector<std::string>& checkpoints,
                          const EvaluationOptions& options) {
  Validate(options);
  if (checkpoints.empty()) throw std::invalid_argument("evaluate: no model given");
  std::vector<train::InferenceModel> models;
  EvaluationResult result;
  for (const std::string& file : checkpoints) {
    models.push_back(train::LoadModelForInference(file));
    EvaluatedModel m;
    m.name = std::filesystem::path(file).stem().string();
    m.file = file;
    m.variant = model::VariantName(models.back().config.variant);
    m.parameters = model::CountParameters(*models.back().network);
    m.trained_steps = models.back().step;
    result.models.push_back(m);
  }
  // Each worker runs LibTorch on its own thread; the intra-op pool stays at one thread so that
  // every batch computes the same way whatever the worker count.
  model::SetComputeThreads(1);

  const std::size_t num_models = models.size();
  const std::int64_t total = static_cast<std::int64_t>(options.levels.size()) * options.samples *
                             static_cast<std::int64_t>(num_models);
  const int batches = (options.samples + options.batch_size - 1) / options.batch_size;
  LevelResult blank;
  blank.tolerances_m = options.tolerances_m;
  blank.confusion.assign(options.tolerances_m.size(), Confusion{});
  std::vector<std::vector<LevelResult>> rows(num_models);  // [model][level]
  std::int64_t done = 0;
  std::mutex progress_mutex;
  for (double level : options.levels) {
    train::DataOptions data = options.data;
    data.occlusion_levels = {level};
    const train::SampleSource source(options.split, data);
    // [model][batch]: each batch is made once and scored by every model.
    std::vector<std::vector<LevelResult>> per_batch(
        num_models, std::vector<LevelResult>(static_cast<std::size_t>(batches), blank));
    std::atomic<int> next{0};
    std::exception_ptr failure;
    std::mutex failure_mutex;
    const auto work = [&] {
      for (int k = next++; k < batches; k = next++) {
        try {
          const int first = k * options.batch_size;
          const int size = std::min(options.batch_size, options.samples - first);
          const train::Batch batch = train::MakeBatch(source, first, size, 1);
          for (std::size_t mi = 0; mi < num_models; ++mi)
            ScoreBatch(models[mi], batch, options, &per_batch[mi][k]);
          const std::lock_guard<std::mutex> lock(progress_mutex);
          done += static_cast<std::int64_t>(size) * static_cast<std::int64_t>(num_models);
          if (options.progress) options.progress(done, total);
        } catch (...) {
          const std::lock_guard<std::mutex> lock(failure_mutex);
          if (!failure) failure = std::current_exception();
          next = batches;
        }
      }
    };
    std::vector<std::thread> workers;
    for (int t = 1; t < options.threads; ++t) workers.emplace_back(work);
    work();
    for (std::thread& w : workers) w.join();
    if (failure) std::rethrow_exception(failure);
    for (std::size_t mi = 0; mi < num_models; ++mi) {
      LevelResult row = blank;
      row.model = result.models[mi].name;
      row.level = level;
      row.samples = options.samples;
      for (const LevelResult& part : per_batch[mi]) Add(&row, part);  // batch order: deterministic
      rows[mi].push_back(std::move(row));
    }
  }
  for (std::vector<LevelResult>& of_model : rows)  // model-major, as documented
    for (LevelResult& row : of_model) result.rows.push_back(std::move(row));
  return result;
}

}  // namespace occplan::eval

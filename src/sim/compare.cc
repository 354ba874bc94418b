// The planner-load comparison: episodes in parallel, figures per predictor and per scenario.
#include "occplan/sim/compare.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <mutex>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

namespace occplan::sim {
namespace {

double Mean(const std::vector<double>& values) {
  if (values.empty()) return 0.0;
  double sum = 0.0;
  for (double v : values) sum += v;
  return sum / static_cast<double>(values.size());
}

ComparisonRow Summarise(const std::string& predictor, const std::string& scenario,
                        const std::vector<const ComparisonEpisode*>& episodes) {
  ComparisonRow row;
  row.predictor = predictor;
  row.scenario = scenario;
  row.episodes = static_cast<int>(episodes.size());
  std::vector<double> progress, goal_times, clearances, hypotheses, hidden, trajectories, objects,
      checks, planning, prediction;
  int collisions = 0, fallbacks = 0;
  row.min_clearance_m = INFINITY;
  for (const ComparisonEpisode* e : episodes) {
    const EpisodeResult& r = e->result;
    collisions += r.collision;
    progress.push_back(r.progress_m);
    if (r.time_to_goal_s >= 0.0) goal_times.push_back(r.time_to_goal_s);
    if (std::isfinite(r.min_distance_m)) {
      clearances.push_back(r.min_distance_m);
      row.min_clearance_m = std::min(row.min_clearance_m, r.min_distance_m);
    }
    if (e->expectations_checked) {
      ++row.expectations_checked;
      row.expectations_met += e->broken.empty();
    }
    for (const EpisodeCycle& c : r.cycles) {
      hypotheses.push_back(c.load.hypotheses);
      hidden.push_back(c.load.hidden_hypotheses);
      trajectories.push_back(c.load.trajectories);
      objects.push_back(static_cast<double>(c.load.collision_objects));
      checks.push_back(static_cast<double>(c.load.collision_checks));
      planning.push_back(c.planning_ms);
      prediction.push_back(c.load.prediction_ms);
      fallbacks += c.status == planners::PlanStatus::kFallback;
    }
  }
  if (!std::isfinite(row.min_clearance_m)) row.min_clearance_m = 0.0;
  row.cycles = static_cast<int>(planning.size());
  row.collision_rate = row.episodes ? static_cast<double>(collisions) / row.episodes : 0.0;
  row.mean_progress_m = Mean(progress);
  row.goals_reached = static_cast<int>(goal_times.size());
  row.time_to_goal_mean_s = goal_times.empty() ? -1.0 : Mean(goal_times);
  row.min_clearance_mean_m = Mean(clearances);
  row.hypotheses_mean = Mean(hypotheses);
  row.hypotheses_p95 = Quantile(hypotheses, 0.95);
  row.hidden_hypotheses_mean = Mean(hidden);
  row.trajectories_mean = Mean(trajectories);
  row.trajectories_p95 = Quantile(trajectories, 0.95);
  row.collision_objects_mean = Mean(objects);
  row.collision_objects_p95 = Quantile(objects, 0.95);
  row.collision_checks_mean = Mean(checks);
  row.collision_checks_p95 = Quantile(checks, 0.95);
  row.planning_ms_median = Quantile(planning, 0.5);
  row.planning_ms_p95 = Quantile(planning, 0.95);
  row.prediction_ms_median = Quantile(prediction, 0.5);
  row.fallback_rate = row.cycles ? static_cast<double>(fallbacks) / row.cycles : 0.0;
  return row;
}

nlohmann::ordered_json RowJson(const ComparisonRow& r) {
  nlohmann::ordered_json j;
  j["predictor"] = r.predictor;
  if (!r.scenario.empty()) j["scenario"] = r.scenario;
  j["episodes"] = r.episodes;
  j["cycles"] = r.cycles;
  j["collision_rate"] = r.collision_rate;
  j["mean_progress_m"] = r.mean_progress_m;
  j["time_to_goal_mean_s"] = r.time_to_goal_mean_s >= 0.0
                                 ? nlohmann::ordered_json(r.time_to_goal_mean_s)
                                 : nlohmann::ordered_json(nullptr);
  j["goals_reached"] = r.goals_reached;
  j["min_clearance_mean_m"] = r.min_clearance_mean_m;
  j["min_clearance_m"] = r.min_clearance_m;
  j["hypotheses_mean"] = r.hypotheses_mean;
  j["hypotheses_p95"] = r.hypotheses_p95;
  j["hidden_hypotheses_mean"] = r.hidden_hypotheses_mean;
  j["trajectories_mean"] = r.trajectories_mean;
  j["trajectories_p95"] = r.trajectories_p95;
  j["collision_objects_mean"] = r.collision_objects_mean;
  j["collision_objects_p95"] = r.collision_objects_p95;
  j["collision_checks_mean"] = r.collision_checks_mean;
  j["collision_checks_p95"] = r.collision_checks_p95;
  j["planning_ms_median"] = r.planning_ms_median;
  j["planning_ms_p95"] = r.planning_ms_p95;
  j["prediction_ms_median"] = r.prediction_ms_median;
  j["fallback_rate"] = r.fallback_rate;
  j["expectations_met"] = r.expectations_met;
  j["expectations_checked"] = r.expectations_checked;
  return j;
}

}  // namespace

ComparisonResult Compare(const std::vector<ComparisonScene>& scenes,
                         const ComparisonOptions& options) {
  if (scenes.empty()) throw std::invalid_argument("Compare: no scenes");
  if (options.predictors.empty()) throw std::invalid_argument("Compare: no predictors");
  if (options.threads < 1)
    throw std::invalid_argument("ComparisonOptions.threads = " + std::to_string(options.threads) +
                                ": must be >= 1");
  const std::vector<std::string> known = HypothesisPredictorNames();
  for (const std::string& p : options.predictors) {
    if (std::find(known.begin(), known.end(), p) == known.end())
      throw std::invalid_argument("Compare: unknown predictor '" + p + "'");
    if ((p == "matchinformer" || p == "sceneinformer") && !options.checkpoints.count(p))
      throw std::invalid_argument("Compare: predictor '" + p + "' needs a checkpoint");
  }
  for (const ComparisonScene& s : scenes) {
    try {
      ValidateSimulationOptions(options.simulation, s.scene);
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(s.name + ": " + e.what());
    }
  }

  // Every episode, scenario-major; each worker takes the next index and writes its own slot.
  const int total = static_cast<int>(scenes.size() * options.predictors.size());
  ComparisonResult result;
  result.episodes.resize(total);
  std::atomic<int> next{0}, done{0};
  std::mutex failure_mutex, progress_mutex;
  std::string failure;
  auto work = [&] {
    for (int i = next++; i < total; i = next++) {
      const ComparisonScene& scene = scenes[i / options.predictors.size()];
      const std::string& predictor = options.predictors[i % options.predictors.size()];
      try {
        SimulationOptions simulation = options.simulation;
        simulation.cycle.predictor = predictor;
        const auto checkpoint = options.checkpoints.find(predictor);
        if (checkpoint != options.checkpoints.end())
          simulation.cycle.predictor_options.checkpoint = checkpoint->second;
        simulation.keep_cycles = false;
        simulation.progress = nullptr;
        ComparisonEpisode& episode = result.episodes[i];
        episode.scenario = scene.name;
        episode.predictor = predictor;
        episode.result = SimulateEpisode(scene.scene, simulation);
        if (scene.expectations) {
          episode.broken = CheckExpectations(*scene.expectations, episode.result);
          const auto& only = scene.expectations->predictors;
          episode.expectations_checked =
              only.empty() || std::find(only.begin(), only.end(), predictor) != only.end();
        }
      } catch (const std::exception& e) {
        std::lock_guard<std::mutex> lock(failure_mutex);
        if (failure.empty()) failure = scene.name + " with " + predictor + ": " + e.what();
        next = total;  // Stop handing out work.
      }
      const int finished = ++done;
      if (options.progress) {
        std::lock_guard<std::mutex> lock(progress_mutex);
        options.progress(finished, total);
      }
    }
  };
  std::vector<std::thread> workers;
  for (int t = 1; t < options.threads; ++t) workers.emplace_back(work);
  work();
  for (std::thread& w : workers) w.join();
  if (!failure.empty()) throw std::runtime_error(failure);

  for (const std::string& p : options.predictors) {
    std::vector<const ComparisonEpisode*> group;
    for (const ComparisonEpisode& e : result.episodes)
      if (e.predictor == p) group.push_back(&e);
    result.rows.push_back(Summarise(p, "", group));
  }
  for (const ComparisonScene& s : scenes)
    for (const std::string& p : options.predictors) {
      std::vector<const ComparisonEpisode*> group;
      for (const ComparisonEpisode& e : result.episodes)
        if (e.predictor == p && e.scenario == s.name) group.push_back(&e);
      result.scenarios.push_back(Summarise(p, s.name, group));
    }
  return result;
}

std::string ComparisonToJson(const ComparisonResult& result) {
  nlohmann::ordered_json j;
  j["rows"] = nlohmann::ordered_json::array();
  for (const ComparisonRow& r : result.rows) j["rows"].push_back(RowJson(r));
  j["scenarios"] = nlohmann::ordered_json::array();
  for (const ComparisonRow& r : result.scenarios) j["scenarios"].push_back(RowJson(r));
  j["episodes"] = nlohmann::ordered_json::array();
  for (const ComparisonEpisode& e : result.episodes) {
    const EpisodeResult& r = e.result;
    j["episodes"].push_back(
        {{"scenario", e.scenario},
         {"predictor", e.predictor},
         {"collision", r.collision},
         {"collision_agent_type", r.collision ? nlohmann::ordered_json(r.collision_agent_type)
                                              : nlohmann::ordered_json(nullptr)},
         {"progress_m", r.progress_m},
         {"min_distance_m", std::isfinite(r.min_distance_m) ? nlohmann::ordered_json(r.min_distance_m)
                                                             : nlohmann::ordered_json(nullptr)},
         {"planning_ms_median", r.planning_ms_median},
         {"fallback_rate", r.fallback_rate},
         {"expectations", e.expectations_checked ? nlohmann::ordered_json(e.broken)
                                                 : nlohmann::ordered_json(nullptr)}});
  }
  return j.dump(1) + "\n";
}

std::string ComparisonToCsv(const ComparisonResult& result) {
  std::ostringstream out;
  out.precision(10);
  out << "predictor,scenario,episodes,cycles,collision_rate,mean_progress_m,time_to_goal_mean_s,"
         "min_clearance_mean_m,hypotheses_mean,hypotheses_p95,hidden_hypotheses_mean,"
         "trajectories_mean,collision_objects_mean,collision_objects_p95,collision_checks_mean,"
         "collision_checks_p95,planning_ms_median,planning_ms_p95,prediction_ms_median,"
         "fallback_rate,expectations_met,expectations_checked\n";
  auto line = [&out](const ComparisonRow& r) {
    out << r.predictor << ',' << r.scenario << ',' << r.episodes << ',' << r.cycles << ','
        << r.collision_rate << ',' << r.mean_progress_m << ','
        << (r.time_to_goal_mean_s >= 0.0 ? std::to_string(r.time_to_goal_mean_s) : "") << ','
        << r.min_clearance_mean_m << ',' << r.hypotheses_mean << ',' << r.hypotheses_p95 << ','
        << r.hidden_hypotheses_mean << ',' << r.trajectories_mean << ','
        << r.collision_objects_mean << ',' << r.collision_objects_p95 << ','
        << r.collision_checks_mean << ',' << r.collision_checks_p95 << ','
        << r.planning_ms_median << ',' << r.planning_ms_p95 << ',' << r.prediction_ms_median
        << ',' << r.fallback_rate << ',' << r.expectations_met << ',' << r.expectations_checked
        << '\n';
  };
  for (const ComparisonRow& r : result.rows) line(r);
  for (const ComparisonRow& r : result.scenarios) line(r);
  return out.str();
}

}  // namespace occplan::sim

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

#include "occplan/scene/json_fields.h"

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
      checks, planning, world_build, sampling, refinement, iterations, prediction, delays;
  int collisions = 0, fallbacks = 0;
  row.min_clearance_m = INFINITY;
  for (const ComparisonEpisode* e : episodes) {
    const EpisodeResult& r = e->result;
    collisions += r.collision;
    progress.push_back(r.progress_m);
    delays.push_back(r.max_agent_delay_s);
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
      world_build.push_back(c.load.world_build_ms);
      sampling.push_back(c.load.sampling_ms);
      refinement.push_back(c.load.refinement_ms);
      iterations.push_back(c.load.refinement_iterations);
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
  row.world_build_ms_median = Quantile(world_build, 0.5);
  row.sampling_ms_median = Quantile(sampling, 0.5);
  row.refinement_ms_median = Quantile(refinement, 0.5);
  row.refinement_iterations_mean = Mean(iterations);
  row.prediction_ms_median = Quantile(prediction, 0.5);
  row.fallback_rate = row.cycles ? static_cast<double>(fallbacks) / row.cycles : 0.0;
  row.agent_delay_mean_s = Mean(delays);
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
  j["world_build_ms_median"] = r.world_build_ms_median;
  j["sampling_ms_median"] = r.sampling_ms_median;
  j["refinement_ms_median"] = r.refinement_ms_median;
  j["refinement_iterations_mean"] = r.refinement_iterations_mean;
  j["prediction_ms_median"] = r.prediction_ms_median;
  j["fallback_rate"] = r.fallback_rate;
  j["agent_delay_mean_s"] = r.agent_delay_mean_s;
  j["expectations_met"] = r.expectations_met;
  j["expectations_checked"] = r.expectations_checked;
  return j;
}

/// The figures of an episode a comparison keeps (PartialComparison::episodes): no trajectory,
/// and of each cycle what the rows are made of.
EpisodeResult KeptFigures(EpisodeResult episode) {
  episode.trajectory = {};
  for (EpisodeCycle& c : episode.cycles) {
    EpisodeCycle kept;
    kept.status = c.status;
    kept.planning_ms = c.planning_ms;
    kept.load.hypotheses = c.load.hypotheses;
    kept.load.hidden_hypotheses = c.load.hidden_hypotheses;
    kept.load.trajectories = c.load.trajectories;
    kept.load.collision_objects = c.load.collision_objects;
    kept.load.collision_checks = c.load.collision_checks;
    kept.load.prediction_ms = c.load.prediction_ms;
    kept.load.world_build_ms = c.load.world_build_ms;
    kept.load.sampling_ms = c.load.sampling_ms;
    kept.load.refinement_ms = c.load.refinement_ms;
    kept.load.refinement_iterations = c.load.refinement_iterations;
    c = std::move(kept);
  }
  return episode;
}

using Json = nlohmann::ordered_json;
using json_fields::Bad;
using json_fields::Field;
using json_fields::Get;

constexpr const char* kPartialKind = "occplan partial comparison";
/// The columns of a partial comparison's per-cycle rows.
const std::vector<std::string> kCycleColumns = {
    "fallback",          "hypotheses",       "hidden_hypotheses", "trajectories",
    "collision_objects", "collision_checks", "planning_ms",       "prediction_ms",
    "world_build_ms",    "sampling_ms",      "refinement_ms",     "refinement_iterations"};

/// +inf (no agent was ever valid) as null.
Json FiniteOrNull(double v) { return std::isfinite(v) ? Json(v) : Json(nullptr); }

}  // namespace

PartialComparison ComparePartial(const std::vector<ComparisonScene>& scenes,
                                 const ComparisonOptions& options) {
  if (scenes.empty()) throw std::invalid_argument("Compare: no scenes");
  if (options.predictors.empty()) throw std::invalid_argument("Compare: no predictors");
  if (options.threads < 1)
    throw std::invalid_argument("ComparisonOptions.threads = " + std::to_string(options.threads) +
                                ": must be >= 1");
  if (options.shard.count < 1 || options.shard.index < 0 ||
      options.shard.index >= options.shard.count)
    throw std::invalid_argument("ComparisonOptions.shard = " + std::to_string(options.shard.index) +
                                "/" + std::to_string(options.shard.count) +
                                ": must be I/N with 0 <= I < N");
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

  PartialComparison partial;
  partial.predictors = options.predictors;
  for (const ComparisonScene& s : scenes) partial.scenes.push_back(s.name);
  partial.settings = options.settings_label;
  partial.shard = options.shard;
  std::vector<std::size_t> mine;  // This shard's scenes.
  for (std::size_t k = 0; k < scenes.size(); ++k)
    if (static_cast<int>(k % options.shard.count) == options.shard.index) mine.push_back(k);

  // Every episode of the shard, scenario-major; each worker takes the next index and writes
  // its own slot.
  const std::size_t num_predictors = options.predictors.size();
  const int total = static_cast<int>(mine.size() * num_predictors);
  partial.episodes.resize(total);
  std::atomic<int> next{0}, done{0};
  std::mutex failure_mutex, progress_mutex;
  std::string failure;
  auto work = [&] {
    for (int i = next++; i < total; i = next++) {
      const ComparisonScene& scene = scenes[mine[i / num_predictors]];
      const std::string& predictor = options.predictors[i % num_predictors];
      try {
        SimulationOptions simulation = options.simulation;
        simulation.cycle.predictor = predictor;
        const auto checkpoint = options.checkpoints.find(predictor);
        if (checkpoint != options.checkpoints.end())
          simulation.cycle.predictor_options.checkpoint = checkpoint->second;
        simulation.keep_cycles = false;
        simulation.progress = nullptr;
        ComparisonEpisode& episode = partial.episodes[i];
        episode.scenario = scene.name;
        episode.predictor = predictor;
        episode.result = KeptFigures(SimulateEpisode(scene.scene, simulation));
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
  return partial;
}

ComparisonResult Compare(const std::vector<ComparisonScene>& scenes,
                         const ComparisonOptions& options) {
  if (options.shard.count != 1)
    throw std::invalid_argument("Compare: the shard " + std::to_string(options.shard.index) + "/" +
                                std::to_string(options.shard.count) +
                                " is a part (ComparePartial), not the whole comparison");
  return MergeComparisons({ComparePartial(scenes, options)});
}

ComparisonResult MergeComparisons(const std::vector<PartialComparison>& parts) {
  if (parts.empty()) throw std::invalid_argument("merge: no partial comparison given");
  const PartialComparison& first = parts.front();
  const int count = first.shard.count;
  std::vector<const PartialComparison*> by_shard(static_cast<std::size_t>(std::max(count, 0)),
                                                 nullptr);
  for (std::size_t p = 0; p < parts.size(); ++p) {
    const PartialComparison& part = parts[p];
    const std::string which = "merge: part " + std::to_string(p + 1) + " (shard " +
                              std::to_string(part.shard.index) + "/" +
                              std::to_string(part.shard.count) + ")";
    if (part.predictors != first.predictors)
      throw std::invalid_argument(which + " ran other predictors");
    if (part.scenes != first.scenes) throw std::invalid_argument(which + " has other scenes");
    if (part.settings != first.settings)
      throw std::invalid_argument(which + " has other settings (" + part.settings + ")");
    if (part.shard.count != count || part.shard.index < 0 || part.shard.index >= count)
      throw std::invalid_argument(which + " is not one of " + std::to_string(count) + " shards");
    if (by_shard[part.shard.index]) throw std::invalid_argument(which + " is given twice");
    by_shard[part.shard.index] = &part;
  }
  for (int i = 0; i < count; ++i)
    if (!by_shard[i])
      throw std::invalid_argument("merge: shard " + std::to_string(i) + "/" +
                                  std::to_string(count) + " is missing");

  // Each part holds its scenes in order × every predictor; put them back scenario-major.
  const std::size_t num_predictors = first.predictors.size();
  std::vector<std::size_t> taken(count, 0);
  ComparisonResult result;
  for (std::size_t k = 0; k < first.scenes.size(); ++k) {
    const int shard = static_cast<int>(k % count);
    const PartialComparison& part = *by_shard[shard];
    for (std::size_t p = 0; p < num_predictors; ++p) {
      const std::size_t at = taken[shard]++;
      if (at >= part.episodes.size() || part.episodes[at].scenario != first.scenes[k] ||
          part.episodes[at].predictor != first.predictors[p])
        throw std::invalid_argument("merge: shard " + std::to_string(shard) + "/" +
                                    std::to_string(count) + " lacks the episode of " +
                                    first.scenes[k] + " with " + first.predictors[p] +
                                    " in its place");
      result.episodes.push_back(part.episodes[at]);
    }
  }
  for (int i = 0; i < count; ++i)
    if (taken[i] != by_shard[i]->episodes.size())
      throw std::invalid_argument("merge: shard " + std::to_string(i) + "/" +
                                  std::to_string(count) + " holds " +
                                  std::to_string(by_shard[i]->episodes.size() - taken[i]) +
                                  " episodes outside its part");

  for (const std::string& p : first.predictors) {
    std::vector<const ComparisonEpisode*> group;
    for (const ComparisonEpisode& e : result.episodes)
      if (e.predictor == p) group.push_back(&e);
    result.rows.push_back(Summarise(p, "", group));
  }
  for (const std::string& s : first.scenes)
    for (const std::string& p : first.predictors) {
      std::vector<const ComparisonEpisode*> group;
      for (const ComparisonEpisode& e : result.episodes)
        if (e.predictor == p && e.scenario == s) group.push_back(&e);
      result.scenarios.push_back(Summarise(p, s, group));
    }
  return result;
}

std::string ComparisonToJson(const ComparisonResult& result) {
  nlohmann::ordered_json j;
  j["agents"] = AgentBehaviourName(result.episodes.empty() ? AgentBehaviour::kReplay
                                                           : result.episodes.front().result.agents);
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
         {"collision_ego_face", r.collision ? nlohmann::ordered_json(r.collision_ego_face)
                                            : nlohmann::ordered_json(nullptr)},
         {"collision_ego_speed_mps", r.collision
                                         ? nlohmann::ordered_json(r.collision_ego_speed_mps)
                                         : nlohmann::ordered_json(nullptr)},
         {"progress_m", r.progress_m},
         {"min_distance_m", std::isfinite(r.min_distance_m) ? nlohmann::ordered_json(r.min_distance_m)
                                                             : nlohmann::ordered_json(nullptr)},
         {"planning_ms_median", r.planning_ms_median},
         {"fallback_rate", r.fallback_rate},
         {"max_agent_delay_s", r.max_agent_delay_s},
         {"expectations", e.expectations_checked ? nlohmann::ordered_json(e.broken)
                                                 : nlohmann::ordered_json(nullptr)}});
  }
  return j.dump(1) + "\n";
}

std::string PartialComparisonToJson(const PartialComparison& p) {
  Json j;
  j["kind"] = kPartialKind;
  j["predictors"] = p.predictors;
  j["scenes"] = p.scenes;
  j["settings"] = p.settings;
  j["shard"] = {{"index", p.shard.index}, {"count", p.shard.count}};
  j["cycle_columns"] = kCycleColumns;
  j["episodes"] = Json::array();
  for (const ComparisonEpisode& e : p.episodes) {
    const EpisodeResult& r = e.result;
    Json cycles = Json::array();
    for (const EpisodeCycle& c : r.cycles)
      cycles.push_back(Json::array(
          {c.status == planners::PlanStatus::kFallback ? 1 : 0, c.load.hypotheses,
           c.load.hidden_hypotheses, c.load.trajectories, c.load.collision_objects,
           c.load.collision_checks, c.planning_ms, c.load.prediction_ms, c.load.world_build_ms,
           c.load.sampling_ms, c.load.refinement_ms, c.load.refinement_iterations}));
    j["episodes"].push_back({{"scenario", e.scenario},
                             {"predictor", e.predictor},
                             {"expectations_checked", e.expectations_checked},
                             {"broken", e.broken},
                             {"scenario_id", r.scenario_id},
                             {"result_predictor", r.predictor},
                             {"collision", r.collision},
                             {"collision_time_s", r.collision_time_s},
                             {"collision_agent_id", r.collision_agent_id},
                             {"collision_agent_type", r.collision_agent_type},
                             {"collision_agent_hidden", r.collision_agent_hidden},
                             {"collision_ego_speed_mps", r.collision_ego_speed_mps},
                             {"collision_agent_speed_mps", r.collision_agent_speed_mps},
                             {"collision_ego_face", r.collision_ego_face},
                             {"min_distance_m", FiniteOrNull(r.min_distance_m)},
                             {"min_distance_agent_id", r.min_distance_agent_id},
                             {"progress_m", r.progress_m},
                             {"time_to_goal_s", r.time_to_goal_s},
                             {"duration_s", r.duration_s},
                             {"mean_speed_mps", r.mean_speed_mps},
                             {"max_deceleration_mps2", r.max_deceleration_mps2},
                             {"max_jerk_mps3", r.max_jerk_mps3},
                             {"planning_ms_median", r.planning_ms_median},
                             {"planning_ms_p95", r.planning_ms_p95},
                             {"planning_ms_max", r.planning_ms_max},
                             {"prediction_ms_median", r.prediction_ms_median},
                             {"fallback_rate", r.fallback_rate},
                             {"end_reason", r.end_reason},
                             {"agents", AgentBehaviourName(r.agents)},
                             {"max_agent_delay_s", r.max_agent_delay_s},
                             {"cycles", cycles}});
  }
  return j.dump() + "\n";
}

PartialComparison PartialComparisonFromJson(const std::string& text, const std::string& source) {
  Json j;
  try {
    j = Json::parse(text);
  } catch (const std::exception& e) {
    Bad(source, std::string("not JSON (") + e.what() + ")");
  }
  if (!j.is_object() || j.value("kind", std::string()) != kPartialKind)
    Bad(source, "not an occplan partial comparison (kind is missing or other)");
  PartialComparison p;
  p.predictors = Get<std::vector<std::string>>(j, "predictors", source, "");
  p.scenes = Get<std::vector<std::string>>(j, "scenes", source, "");
  if (p.predictors.empty() || p.scenes.empty())
    Bad(source, ".predictors and .scenes must not be empty");
  p.settings = Get<std::string>(j, "settings", source, "");
  const Json& shard = Field(j, "shard", source, "");
  p.shard.index = Get<int>(shard, "index", source, ".shard");
  p.shard.count = Get<int>(shard, "count", source, ".shard");
  if (p.shard.count < 1 || p.shard.index < 0 || p.shard.index >= p.shard.count)
    Bad(source, ".shard is not I/N with 0 <= I < N");
  if (Get<std::vector<std::string>>(j, "cycle_columns", source, "") != kCycleColumns)
    Bad(source, ".cycle_columns are not " + Json(kCycleColumns).dump());
  const Json& episodes = Field(j, "episodes", source, "");
  if (!episodes.is_array()) Bad(source, ".episodes is not an array");
  for (std::size_t i = 0; i < episodes.size(); ++i) {
    const Json& e = episodes[i];
    const std::string path = ".episodes[" + std::to_string(i) + "]";
    ComparisonEpisode episode;
    episode.scenario = Get<std::string>(e, "scenario", source, path);
    episode.predictor = Get<std::string>(e, "predictor", source, path);
    episode.expectations_checked = Get<bool>(e, "expectations_checked", source, path);
    episode.broken = Get<std::vector<std::string>>(e, "broken", source, path);
    EpisodeResult& r = episode.result;
    r.scenario_id = Get<std::string>(e, "scenario_id", source, path);
    r.predictor = Get<std::string>(e, "result_predictor", source, path);
    r.collision = Get<bool>(e, "collision", source, path);
    r.collision_time_s = Get<double>(e, "collision_time_s", source, path);
    r.collision_agent_id = Get<std::int64_t>(e, "collision_agent_id", source, path);
    r.collision_agent_type = Get<std::string>(e, "collision_agent_type", source, path);
    r.collision_agent_hidden = Get<bool>(e, "collision_agent_hidden", source, path);
    r.collision_ego_speed_mps = Get<double>(e, "collision_ego_speed_mps", source, path);
    r.collision_agent_speed_mps = Get<double>(e, "collision_agent_speed_mps", source, path);
    r.collision_ego_face = Get<std::string>(e, "collision_ego_face", source, path);
    const Json& min_distance = Field(e, "min_distance_m", source, path);
    r.min_distance_m = min_distance.is_null() ? INFINITY
                                              : Get<double>(e, "min_distance_m", source, path);
    r.min_distance_agent_id = Get<std::int64_t>(e, "min_distance_agent_id", source, path);
    r.progress_m = Get<double>(e, "progress_m", source, path);
    r.time_to_goal_s = Get<double>(e, "time_to_goal_s", source, path);
    r.duration_s = Get<double>(e, "duration_s", source, path);
    r.mean_speed_mps = Get<double>(e, "mean_speed_mps", source, path);
    r.max_deceleration_mps2 = Get<double>(e, "max_deceleration_mps2", source, path);
    r.max_jerk_mps3 = Get<double>(e, "max_jerk_mps3", source, path);
    r.planning_ms_median = Get<double>(e, "planning_ms_median", source, path);
    r.planning_ms_p95 = Get<double>(e, "planning_ms_p95", source, path);
    r.planning_ms_max = Get<double>(e, "planning_ms_max", source, path);
    r.prediction_ms_median = Get<double>(e, "prediction_ms_median", source, path);
    r.fallback_rate = Get<double>(e, "fallback_rate", source, path);
    r.end_reason = Get<std::string>(e, "end_reason", source, path);
    try {
      r.agents = AgentBehaviourFromName(Get<std::string>(e, "agents", source, path));
    } catch (const std::invalid_argument& error) {
      Bad(source, path + ".agents: " + error.what());
    }
    r.max_agent_delay_s = Get<double>(e, "max_agent_delay_s", source, path);
    const Json& cycles = Field(e, "cycles", source, path);
    if (!cycles.is_array()) Bad(source, path + ".cycles is not an array");
    for (std::size_t k = 0; k < cycles.size(); ++k) {
      const Json& row = cycles[k];
      const std::string at = path + ".cycles[" + std::to_string(k) + "]";
      if (!row.is_array() || row.size() != kCycleColumns.size())
        Bad(source, at + " does not hold one value per cycle column");
      for (const Json& v : row)
        if (!v.is_number()) Bad(source, at + " holds a value that is not a number");
      EpisodeCycle c;
      try {
        const int fallback = row[0].get<int>();
        if (fallback != 0 && fallback != 1) Bad(source, at + ": fallback is not 0 or 1");
        c.status = fallback ? planners::PlanStatus::kFallback : planners::PlanStatus::kOk;
        c.load.hypotheses = row[1].get<int>();
        c.load.hidden_hypotheses = row[2].get<int>();
        c.load.trajectories = row[3].get<int>();
        c.load.collision_objects = row[4].get<std::int64_t>();
        c.load.collision_checks = row[5].get<std::int64_t>();
        c.planning_ms = row[6].get<double>();
        c.load.prediction_ms = row[7].get<double>();
        c.load.world_build_ms = row[8].get<double>();
        c.load.sampling_ms = row[9].get<double>();
        c.load.refinement_ms = row[10].get<double>();
        c.load.refinement_iterations = row[11].get<int>();
      } catch (const nlohmann::json::exception&) {
        Bad(source, at + " holds a value of the wrong type");
      }
      r.cycles.push_back(std::move(c));
    }
    p.episodes.push_back(std::move(episode));
  }
  return p;
}

const std::vector<std::string>& MeasuredTimeKeys() {
  static const std::vector<std::string> keys = {"planning_ms_median",   "planning_ms_p95",
                                                "prediction_ms_median", "world_build_ms_median",
                                                "sampling_ms_median",   "refinement_ms_median"};
  return keys;
}

std::string ComparisonToCsv(const ComparisonResult& result) {
  std::ostringstream out;
  out.precision(10);
  out << "predictor,scenario,episodes,cycles,collision_rate,mean_progress_m,time_to_goal_mean_s,"
         "min_clearance_mean_m,hypotheses_mean,hypotheses_p95,hidden_hypotheses_mean,"
         "trajectories_mean,collision_objects_mean,collision_objects_p95,collision_checks_mean,"
         "collision_checks_p95,planning_ms_median,planning_ms_p95,prediction_ms_median,"
         "fallback_rate,expectations_met,expectations_checked,agent_delay_mean_s,"
         "world_build_ms_median,sampling_ms_median,refinement_ms_median,"
         "refinement_iterations_mean\n";
  auto line = [&out](const ComparisonRow& r) {
    out << r.predictor << ',' << r.scenario << ',' << r.episodes << ',' << r.cycles << ','
        << r.collision_rate << ',' << r.mean_progress_m << ','
        << (r.time_to_goal_mean_s >= 0.0 ? std::to_string(r.time_to_goal_mean_s) : "") << ','
        << r.min_clearance_mean_m << ',' << r.hypotheses_mean << ',' << r.hypotheses_p95 << ','
        << r.hidden_hypotheses_mean << ',' << r.trajectories_mean << ',' << r.collision_objects_mean
        << ',' << r.collision_objects_p95 << ',' << r.collision_checks_mean << ','
        << r.collision_checks_p95 << ',' << r.planning_ms_median << ',' << r.planning_ms_p95 << ','
        << r.prediction_ms_median << ',' << r.fallback_rate << ',' << r.expectations_met << ','
        << r.expectations_checked << ',' << r.agent_delay_mean_s << ',' << r.world_build_ms_median
        << ',' << r.sampling_ms_median << ',' << r.refinement_ms_median << ','
        << r.refinement_iterations_mean << '\n';
  };
  for (const ComparisonRow& r : result.rows) line(r);
  for (const ComparisonRow& r : result.scenarios) line(r);
  return out.str();
}

}  // namespace occplan::sim

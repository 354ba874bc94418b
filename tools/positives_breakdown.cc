// positives_breakdown: where a model's predicted positives lie, by the kind of hidden agent
// and by the map. A diagnostic for docs/results.md ("Where the positives lie"), not a test.
//
//   positives_breakdown --model A.pt [--model B.pt ...] [--levels 0,0.5,1] [--samples N]
//                       [--split validation|test] [--threshold 0.5] --out FILE.json
//
// For every model and occlusion level it scores generated samples as `occplan evaluate` does
// (the same samples, the same one-to-one matching at 2 m, eval/metrics.h) and splits:
//  - the hidden agents by kind (a vehicle that never moves in the scene, a moving vehicle, a
//    pedestrian, a cyclist): how many, and how many of them are matched (sensitivity);
//  - the positives: matched ones by the kind of the agent they match; unmatched ones within
//    2 m of a hidden agent (duplicates) by that agent's kind; the rest ("far") by where the
//    predicted position lies: inside a building (static obstacle), in a parking space, on a
//    sidewalk, within 1.8 m of a lane centre, elsewhere; and by the distance to the nearest hidden
//    agent.
// It also bins every grid anchor by q and counts how often the training assignment
// (train::HungarianMatch, or SceneInformer's label anchors) gives it a hidden agent, beside the
// frequency a model at the minimum of its own weighted class loss would have at that q, and
// counts the grid anchors in the generator's alleys (their q, how often the assignment gives
// them a hidden agent, how often one is within 2 m): how likely the data makes an agent there.
// It prints one table per model and writes every count to FILE.json (atomically). `--list K`
// also prints, for the first model, the first K samples' counts with the `occplan predict`
// arguments that draw them.
#include <torch/torch.h>

#include <cmath>
#include <cstdio>
#include <iostream>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "occplan/eval/metrics.h"
#include "occplan/model/informer.h"
#include "occplan/scenario/generator.h"
#include "occplan/scenario/layout.h"
#include "occplan/scene/atomic_file.h"
#include "occplan/scene/geometry.h"
#include "occplan/train/checkpoint.h"
#include "occplan/train/dataset.h"
#include "occplan/train/losses.h"

namespace {

using namespace occplan;

enum Kind { kStandingVehicle, kMovingVehicle, kPedestrian, kCyclist, kNumKinds };
const char* KindName(int k) {
  static const char* names[] = {"standing_vehicle", "moving_vehicle", "pedestrian", "cyclist"};
  return names[k];
}
enum Place { kBuilding, kParkingSpace, kSidewalk, kLane, kElsewhere, kNumPlaces };
const char* PlaceName(int p) {
  static const char* names[] = {"building", "parking_space", "sidewalk", "lane", "elsewhere"};
  return names[p];
}
constexpr int kNumBins = 5;  // q in [0, 0.3], (0.3, 0.5], (0.5, 0.6], (0.6, 0.8], (0.8, 1]
int BinOf(double q) {
  return q <= 0.3 ? 0 : q <= 0.5 ? 1 : q <= 0.6 ? 2 : q <= 0.8 ? 3 : 4;
}
const char* BinName(int b) {
  static const char* names[] = {"0-0.3", "0.3-0.5", "0.5-0.6", "0.6-0.8", "0.8-1"};
  return names[b];
}
constexpr int kNumDistanceBins = 3;  // 2-4 m, 4-8 m, > 8 m
const char* DistanceBinName(int b) {
  static const char* names[] = {"2-4m", "4-8m", "over8m"};
  return names[b];
}

int KindOf(const Track& track) {
  if (track.type == AgentType::kPedestrian) return kPedestrian;
  if (track.type == AgentType::kCyclist) return kCyclist;
  double max_speed = 0.0;
  for (const AgentState& s : track.states)
    if (s.valid) max_speed = std::max(max_speed, std::hypot(s.vx, s.vy));
  return max_speed < 0.2 ? kStandingVehicle : kMovingVehicle;
}

struct Counts {
  std::int64_t samples = 0, grid_anchors = 0, positives = 0;
  std::int64_t hidden[kNumKinds] = {}, matched[kNumKinds] = {};
  std::int64_t duplicates_near[kNumKinds] = {};
  std::int64_t far_at[kNumPlaces] = {};
  std::int64_t far_distance[kNumDistanceBins] = {};
  std::int64_t far_near_observed = 0;    // far positives within 3 m of an observed agent
  std::int64_t far_probability[3] = {};  // q in (t, 0.6], (0.6, 0.8], (0.8, 1]
  std::int64_t far_offset[3] = {};       // |p̂ - anchor| <= 1 m, 1-3 m, > 3 m
  std::int64_t far_on_past = 0;          // within 2 m of where some agent was in the last 1 s
  std::int64_t far_on_future = 0;        // within 2 m of where some agent will be in the next 8 s
  double probability_sum = 0.0;          // Σ q over the grid anchors
  // Calibration against the training assignment (HungarianMatch for MatchInformer, the label
  // anchors for SceneInformer): grid anchors by q bin, how many, how many the assignment gives a
  // hidden agent, and Σ of the frequency a calibrated model of this loss would have at that q.
  std::int64_t bin_anchors[kNumBins] = {}, bin_assigned[kNumBins] = {};
  double bin_expected[kNumBins] = {};
  std::int64_t lane_bin_anchors[kNumBins] = {}, lane_bin_assigned[kNumBins] = {};
  // Grid anchors in an alley (within kAlleyHalfWidthM of an alley's middle line, generated
  // scenes only): how many, by q bin, Σ q, how many the assignment gives a hidden agent and how
  // many have one within 2 m; and the hidden agents standing in an alley.
  std::int64_t alley_anchors = 0, alley_assigned = 0, alley_near_hidden = 0, alley_hidden = 0;
  std::int64_t alley_bin_anchors[kNumBins] = {};
  double alley_probability_sum = 0.0;
};

/// Half the width of the generator's alleys [m] (docs/generator.md, "Out of an alley").
constexpr double kAlleyHalfWidthM = 2.0;

bool InAlley(const Vec2& p, const std::vector<std::vector<Vec2>>& alley_paths) {
  for (const std::vector<Vec2>& path : alley_paths)
    if (PointPolylineDistance(p, path) <= kAlleyHalfWidthM) return true;
  return false;
}

/// A number of flag `flag`; throws std::invalid_argument naming the flag and the text.
double ParseNumber(const std::string& flag, const std::string& text) {
  std::size_t used = 0;
  double value = 0.0;
  try {
    value = std::stod(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used == 0 || used != text.size() || !std::isfinite(value))
    throw std::invalid_argument(flag + " " + text + " is not a number");
  return value;
}

int ParseCount(const std::string& flag, const std::string& text) {
  const double value = ParseNumber(flag, text);
  if (value != std::floor(value) || value < 0 || value > 1e7)
    throw std::invalid_argument(flag + " " + text + " is not a count");
  return static_cast<int>(value);
}

std::vector<double> ParseLevels(const std::string& text) {
  std::vector<double> values;
  std::stringstream in(text);
  std::string item;
  while (std::getline(in, item, ',')) {
    values.push_back(ParseNumber("--levels", item));
    if (values.back() < 0.0 || values.back() > 1.0)
      throw std::invalid_argument("--levels: " + item + " is outside [0, 1]");
  }
  if (values.empty()) throw std::invalid_argument("--levels is empty");
  return values;
}

int PlaceOf(const Vec2& p, const Scene& scene) {
  for (const MapFeature& f : scene.map_features())
    if (f.type == MapFeatureType::kStaticObstacle && PointInPolygon(p, f.points)) return kBuilding;
  for (const MapFeature& f : scene.map_features())
    if (f.type == MapFeatureType::kParkingSpace && PointInPolygon(p, f.points))
      return kParkingSpace;
  for (const MapFeature& f : scene.map_features())
    if (f.type == MapFeatureType::kSidewalk && PointInPolygon(p, f.points)) return kSidewalk;
  for (const MapFeature& f : scene.map_features())
    if (f.type == MapFeatureType::kLaneCenter && PointPolylineDistance(p, f.points) < 1.8)
      return kLane;
  return kElsewhere;
}

void Score(const train::InferenceModel& model, const train::Example& example, const Scene& scene,
           const std::vector<std::vector<Vec2>>& alley_paths, double threshold, Counts* c) {
  torch::NoGradGuard no_grad;
  model::Informer network = model.network;
  const model::SceneBatch batch = model::CollateScenes({example.input});
  const model::ModelOutput out = network->forward(batch);
  const model::TargetBatch targets = model::CollateTargets({example.targets});
  const bool match = model.config.variant == model::Variant::kMatchInformer;
  const torch::Tensor sigma =
      match ? train::HungarianMatch(out, batch.anchor_mask, targets,
                                    {model.config.lambda_pos, model.config.lambda_class})
            : train::SceneInformerAssignment(batch.anchors, batch.anchor_mask, targets);
  const auto assigned_to = sigma.accessor<std::int64_t, 2>();
  // The frequency of "assigned" at which the weighted cross-entropy is minimised by q.
  const auto expected_frequency = [&](double q) {
    if (match) {
      const double w = model.config.no_class_weight;
      return w * q / (1.0 - q + w * q);
    }
    const double w_free = model.config.sceneinformer_class_weights[0];
    const double w_occupied = model.config.sceneinformer_class_weights[1];
    return w_free * q / (w_occupied * (1.0 - q) + w_free * q);
  };
  const torch::Tensor q = out.OccupancyProbability().to(torch::kFloat64).contiguous();
  const torch::Tensor position = out.position.to(torch::kFloat64).contiguous();
  const auto occ = q.accessor<double, 2>();
  const auto pos = position.accessor<double, 3>();
  const model::SceneSample& sample = example.input;
  const model::EgoToScene to_scene = sample.SceneFrame();
  std::vector<eval::OccupancyAnchor> anchors;
  std::vector<int> anchor_of_index(sample.anchors.size(), -1);
  std::vector<Vec2> anchor_points;       // the grid anchors themselves [m], ego frame
  std::vector<Vec2> predicted_in_scene;  // their predicted positions [m], scene frame
  std::vector<int> places;               // PlaceOf(predicted_in_scene), -1 until asked
  const auto place_of = [&](std::size_t a) {
    if (places[a] < 0) places[a] = PlaceOf(predicted_in_scene[a], scene);
    return places[a];
  };
  for (std::size_t n = 0; n < sample.anchors.size(); ++n) {
    if (!sample.anchors[n].is_grid) continue;
    anchor_of_index[n] = static_cast<int>(anchors.size());
    anchors.push_back({{pos[0][n][0], pos[0][n][1]}, occ[0][n]});
    anchor_points.push_back({sample.anchors[n].x, sample.anchors[n].y});
    predicted_in_scene.push_back(to_scene.Point(anchors.back().predicted_position));
    places.push_back(-1);
    const std::int64_t g = assigned_to[0][n];
    const bool assigned_hidden = g >= 0 &&
                                 g < static_cast<std::int64_t>(example.targets.agents.size()) &&
                                 example.targets.agents[g].hidden;
    const int bin = BinOf(occ[0][n]);
    ++c->bin_anchors[bin];
    c->bin_assigned[bin] += assigned_hidden;
    c->bin_expected[bin] += expected_frequency(occ[0][n]);
    if (bin >= 2 && place_of(anchors.size() - 1) == kLane) {
      ++c->lane_bin_anchors[bin];
      c->lane_bin_assigned[bin] += assigned_hidden;
    }
    c->probability_sum += occ[0][n];
    if (!alley_paths.empty() && InAlley(to_scene.Point(anchor_points.back()), alley_paths)) {
      ++c->alley_anchors;
      ++c->alley_bin_anchors[bin];
      c->alley_probability_sum += occ[0][n];
      c->alley_assigned += assigned_hidden;
      for (const model::TargetAgent& a : example.targets.agents)
        if (a.hidden && Distance(a.position, anchor_points.back()) <= 2.0) {
          ++c->alley_near_hidden;
          break;
        }
    }
  }
  if (!alley_paths.empty())
    for (const model::TargetAgent& a : example.targets.agents)
      if (a.hidden && InAlley(to_scene.Point(a.position), alley_paths)) ++c->alley_hidden;
  c->grid_anchors += static_cast<std::int64_t>(anchors.size());
  std::vector<eval::HiddenTruth> hidden;
  std::vector<int> kinds;
  std::vector<Vec2> observed;
  for (const model::TargetAgent& a : example.targets.agents) {
    if (!a.hidden) {
      observed.push_back(a.position);
      continue;
    }
    const int label = a.label_anchor >= 0 ? anchor_of_index[a.label_anchor] : -1;
    hidden.push_back({a.position, label});
    kinds.push_back(KindOf(scene.track(a.track_index)));
  }
  const eval::OccupancyOutcome o = eval::MatchOccupancy(anchors, hidden, 2.0, threshold);
  ++c->samples;
  c->positives += o.positives;
  std::vector<bool> matched_anchor(anchors.size(), false);
  for (std::size_t g = 0; g < hidden.size(); ++g) {
    ++c->hidden[kinds[g]];
    if (o.match[g] >= 0) {
      ++c->matched[kinds[g]];
      matched_anchor[o.match[g]] = true;
    }
  }
  std::int64_t split_positives = 0;  // matched + duplicates + far: must give o.positives
  for (std::size_t a = 0; a < anchors.size(); ++a) {
    if (!(anchors[a].probability > threshold)) continue;
    ++split_positives;
    if (matched_anchor[a]) continue;
    double nearest = std::numeric_limits<double>::infinity();
    int nearest_kind = -1;
    for (std::size_t g = 0; g < hidden.size(); ++g) {
      const double d = Distance(anchors[a].predicted_position, hidden[g].position);
      if (d < nearest) nearest = d, nearest_kind = kinds[g];
    }
    if (nearest <= 2.0) {
      ++c->duplicates_near[nearest_kind];
      continue;
    }
    const Vec2& e = anchors[a].predicted_position;
    const double prob = anchors[a].probability;
    ++c->far_probability[prob <= 0.6 ? 0 : prob <= 0.8 ? 1 : 2];
    const double offset = Distance(e, anchor_points[a]);
    ++c->far_offset[offset <= 1.0 ? 0 : offset <= 3.0 ? 1 : 2];
    double nearest_observed = std::numeric_limits<double>::infinity();
    for (const Vec2& seen : observed)
      nearest_observed = std::min(nearest_observed, Distance(e, seen));
    if (nearest_observed <= 3.0) ++c->far_near_observed;
    const Vec2& in_scene = predicted_in_scene[a];
    ++c->far_at[place_of(a)];
    bool on_past = false, on_future = false;
    const int now = scene.current_index();
    for (std::size_t t = 0; t < scene.tracks().size(); ++t) {
      if (static_cast<int>(t) == scene.sdc_index()) continue;
      const auto& states = scene.tracks()[t].states;
      for (int k = 0; k < static_cast<int>(states.size()); ++k) {
        if (!states[k].valid || Distance(states[k].position(), in_scene) > 2.0) continue;
        if (k <= now && k >= now - 10) on_past = true;
        if (k > now) on_future = true;
      }
    }
    c->far_on_past += on_past;
    c->far_on_future += on_future;
    ++c->far_distance[nearest <= 4.0 ? 0 : nearest <= 8.0 ? 1 : 2];
  }
  if (split_positives != o.positives) {
    // Every matched anchor is a positive (eval/metrics.h), so the split must add up.
    std::fprintf(stderr, "positives_breakdown: %lld positives split, MatchOccupancy counts %lld\n",
                 static_cast<long long>(split_positives), static_cast<long long>(o.positives));
    std::abort();
  }
}

nlohmann::json ToJson(const Counts& c) {
  nlohmann::json j;
  j["samples"] = c.samples;
  j["grid_anchors"] = c.grid_anchors;
  j["positives"] = c.positives;
  j["probability_sum"] = c.probability_sum;
  for (int k = 0; k < kNumKinds; ++k) {
    j["hidden"][KindName(k)] = c.hidden[k];
    j["matched"][KindName(k)] = c.matched[k];
    j["duplicates_near"][KindName(k)] = c.duplicates_near[k];
  }
  for (int p = 0; p < kNumPlaces; ++p) j["far_at"][PlaceName(p)] = c.far_at[p];
  for (int b = 0; b < kNumDistanceBins; ++b)
    j["far_distance"][DistanceBinName(b)] = c.far_distance[b];
  j["far_near_observed"] = c.far_near_observed;
  j["far_probability"] = {c.far_probability[0], c.far_probability[1], c.far_probability[2]};
  for (int b = 0; b < kNumBins; ++b) {
    nlohmann::json& bin = j["calibration"][BinName(b)];
    bin["anchors"] = c.bin_anchors[b];
    bin["assigned_hidden"] = c.bin_assigned[b];
    bin["expected_assigned"] = c.bin_expected[b];
    bin["lane_anchors"] = c.lane_bin_anchors[b];
    bin["lane_assigned_hidden"] = c.lane_bin_assigned[b];
  }
  j["far_on_past"] = c.far_on_past;
  j["far_on_future"] = c.far_on_future;
  j["far_offset"] = {c.far_offset[0], c.far_offset[1], c.far_offset[2]};
  nlohmann::json& alley = j["alley"];
  alley["grid_anchors"] = c.alley_anchors;
  alley["probability_sum"] = c.alley_probability_sum;
  alley["assigned_hidden"] = c.alley_assigned;
  alley["hidden_within_2m"] = c.alley_near_hidden;
  alley["hidden_agents"] = c.alley_hidden;
  for (int b = 0; b < kNumBins; ++b) alley["anchors_by_q"][BinName(b)] = c.alley_bin_anchors[b];
  return j;
}

void Print(const std::string& name, double level, const Counts& c) {
  std::int64_t hidden = 0, matched = 0, dup = 0, far = 0;
  for (int k = 0; k < kNumKinds; ++k)
    hidden += c.hidden[k], matched += c.matched[k], dup += c.duplicates_near[k];
  for (int p = 0; p < kNumPlaces; ++p) far += c.far_at[p];
  const double h = hidden > 0 ? static_cast<double>(hidden) : 1.0;
  std::printf(
      "%s level %.2f: %lld samples, %.1f grid anchors/sample, %.2f hidden/sample, "
      "positives/hidden %.2f (matched %.2f, duplicates %.2f, far %.2f), Σq/hidden %.2f\n",
      name.c_str(), level, static_cast<long long>(c.samples),
      static_cast<double>(c.grid_anchors) / c.samples, hidden / static_cast<double>(c.samples),
      c.positives / h, matched / h, dup / h, far / h, c.probability_sum / h);
  for (int k = 0; k < kNumKinds; ++k)
    std::printf("  %-17s hidden %6lld  sensitivity %.3f  duplicates per agent %.2f\n", KindName(k),
                static_cast<long long>(c.hidden[k]),
                c.hidden[k] ? static_cast<double>(c.matched[k]) / c.hidden[k] : 0.0,
                c.hidden[k] ? static_cast<double>(c.duplicates_near[k]) / c.hidden[k] : 0.0);
  std::printf("  far positives per hidden agent:");
  for (int p = 0; p < kNumPlaces; ++p) std::printf(" %s %.2f", PlaceName(p), c.far_at[p] / h);
  std::printf(" | by distance:");
  for (int b = 0; b < kNumDistanceBins; ++b)
    std::printf(" %s %.2f", DistanceBinName(b), c.far_distance[b] / h);
  std::printf(
      "\n  far: within 3 m of an observed agent %.2f | q (t,0.6] %.2f (0.6,0.8] %.2f >0.8 %.2f | "
      "offset <=1 %.2f 1-3 %.2f >3 %.2f\n",
      c.far_near_observed / h, c.far_probability[0] / h, c.far_probability[1] / h,
      c.far_probability[2] / h, c.far_offset[0] / h, c.far_offset[1] / h, c.far_offset[2] / h);
  std::printf(
      "  calibration (q bin: anchors, assigned a hidden agent, expected of a calibrated model):");
  for (int b = 0; b < kNumBins; ++b)
    std::printf(" %s: %lld %.3f %.3f", BinName(b), static_cast<long long>(c.bin_anchors[b]),
                c.bin_anchors[b] ? static_cast<double>(c.bin_assigned[b]) / c.bin_anchors[b] : 0.0,
                c.bin_anchors[b] ? c.bin_expected[b] / c.bin_anchors[b] : 0.0);
  std::printf("\n  on lanes (q bin: anchors, assigned):");
  for (int b = 2; b < kNumBins; ++b)
    std::printf(" %s: %lld %.3f", BinName(b), static_cast<long long>(c.lane_bin_anchors[b]),
                c.lane_bin_anchors[b]
                    ? static_cast<double>(c.lane_bin_assigned[b]) / c.lane_bin_anchors[b]
                    : 0.0);
  std::printf("\n");
  std::printf("  far: on an agent's last 1 s %.2f, on an agent's next 8 s %.2f\n",
              c.far_on_past / h, c.far_on_future / h);
  const double alley = c.alley_anchors > 0 ? static_cast<double>(c.alley_anchors) : 1.0;
  std::printf(
      "  in alleys: %lld grid anchors, mean q %.3f, q > 0.5 %lld, assigned a hidden agent %.4f, a "
      "hidden agent within 2 m %.4f; hidden agents in alleys %lld\n",
      static_cast<long long>(c.alley_anchors), c.alley_probability_sum / alley,
      static_cast<long long>(c.alley_bin_anchors[2] + c.alley_bin_anchors[3] +
                             c.alley_bin_anchors[4]),
      c.alley_assigned / alley, c.alley_near_hidden / alley,
      static_cast<long long>(c.alley_hidden));
}

int Run(int argc, char** argv) {
  std::vector<std::string> models;
  std::vector<double> levels = {0.0, 0.25, 0.5, 0.75, 1.0};
  int samples = 400;
  double threshold = 0.5;
  std::string split = "validation", out;
  int list = 0;  // print the first `list` samples' counts for the first model
  for (int i = 1; i < argc; ++i) {
    const std::string flag = argv[i];
    if (i + 1 >= argc) throw std::invalid_argument(flag + " needs a value");
    const std::string value = argv[++i];
    if (flag == "--model")
      models.push_back(value);
    else if (flag == "--levels")
      levels = ParseLevels(value);
    else if (flag == "--samples")
      samples = ParseCount(flag, value);
    else if (flag == "--threshold")
      threshold = ParseNumber(flag, value);
    else if (flag == "--split")
      split = value;
    else if (flag == "--out")
      out = value;
    else if (flag == "--list")
      list = ParseCount(flag, value);
    else
      throw std::invalid_argument("unknown flag " + flag);
  }
  if (models.empty() || out.empty()) throw std::invalid_argument("--model and --out are required");
  if (samples < 1) throw std::invalid_argument("--samples must be >= 1");
  if (!(threshold >= 0.0 && threshold <= 1.0))
    throw std::invalid_argument("--threshold must be in [0, 1]");
  const train::Split which = split == "test" ? train::Split::kTest
                             : split == "validation"
                                 ? train::Split::kValidation
                                 : throw std::invalid_argument("--split " + split + " is unknown");
  model::SetComputeThreads(1);
  std::vector<train::InferenceModel> loaded;
  for (const std::string& file : models) loaded.push_back(train::LoadModelForInference(file));
  nlohmann::json report;
  report["split"] = split;
  report["threshold"] = threshold;
  report["samples_per_level"] = samples;
  std::vector<std::vector<Counts>> counts(models.size(), std::vector<Counts>(levels.size()));
  for (std::size_t li = 0; li < levels.size(); ++li) {
    train::DataOptions data;
    data.occlusion_levels = {levels[li]};
    const train::SampleSource source(which, data);
    for (int i = 0; i < samples; ++i) {
      const train::Example example = source.Get(i);
      const Scene scene = source.SceneFor(i);
      const std::vector<std::vector<Vec2>> alley_paths =
          BuildRoadMap(GenerateScenarioSpec(data.generator, example.scene_seed).layout).alley_paths;
      const Counts before = counts[0][li];
      for (std::size_t m = 0; m < models.size(); ++m)
        Score(loaded[m], example, scene, alley_paths, threshold, &counts[m][li]);
      if (i < list) {
        const Counts& after = counts[0][li];
        std::int64_t far = 0, hidden = 0;
        for (int p = 0; p < kNumPlaces; ++p) far += after.far_at[p] - before.far_at[p];
        for (int k = 0; k < kNumKinds; ++k) hidden += after.hidden[k] - before.hidden[k];
        const train::SampleDraw draw = train::DrawSample(which, i);
        std::printf(
            "sample %d: generated:random:%llu --seed %llu --occlusion-level %g  hidden %lld "
            "positives %lld far %lld\n",
            i, static_cast<unsigned long long>(draw.key),
            static_cast<unsigned long long>(draw.observation_seed), levels[li],
            static_cast<long long>(hidden),
            static_cast<long long>(after.positives - before.positives),
            static_cast<long long>(far));
      }
      if ((i + 1) % 100 == 0)
        std::fprintf(stderr, "level %.2f: %d/%d\n", levels[li], i + 1, samples);
    }
  }
  for (std::size_t m = 0; m < models.size(); ++m) {
    nlohmann::json model_json;
    model_json["file"] = models[m];
    for (std::size_t li = 0; li < levels.size(); ++li) {
      Print(models[m], levels[li], counts[m][li]);
      nlohmann::json row = ToJson(counts[m][li]);
      row["level"] = levels[li];
      model_json["levels"].push_back(row);
    }
    report["models"].push_back(model_json);
  }
  WriteFileAtomically(out, report.dump(2) + "\n");
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return Run(argc, argv);
  } catch (const std::exception& e) {
    std::cerr << "positives_breakdown: " << e.what() << "\n";
    return 1;
  }
}

// Observation → SceneSample / SampleTargets, and their collation into padded batches.
#include "occplan/model/features.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>

namespace occplan::model {
namespace {

/// The ego frame of one sample: p' = R(-h) (p - origin).
struct EgoFrame {
  Vec2 origin;
  double heading = 0.0;
  double cos_h = 1.0;
  double sin_h = 0.0;

  EgoFrame(const Vec2& o, double h)
      : origin(o), heading(h), cos_h(std::cos(h)), sin_h(std::sin(h)) {}
  Vec2 Point(const Vec2& p) const { return Vector(p - origin); }
  Vec2 Vector(const Vec2& v) const {
    return {cos_h * v.x + sin_h * v.y, -sin_h * v.x + cos_h * v.y};
  }
  double Heading(double h) const { return WrapAngle(h - heading); }
};

template <typename T>
std::string ValueText(const T& value) {
  std::ostringstream out;
  out << value;
  return out.str();
}

[[noreturn]] void BadOption(const std::string& field, const std::string& value,
                            const std::string& rule) {
  throw std::invalid_argument("FeatureOptions." + field + " = " + value + ": " + rule);
}

// ---- Agents.

/// Fills one agent's per-step features from its observed history (right-aligned so that the
/// last history entry is the current step).
SampleAgent EncodeAgent(const Track& observed, int track_index, const EgoFrame& frame) {
  SampleAgent agent;
  agent.track_index = track_index;
  agent.type = AgentTypeIndex(observed.type);
  const int history = static_cast<int>(observed.states.size());
  const int skip = std::max(0, history - kHistorySteps);  // entries older than the window
  const int offset = kHistorySteps - (history - skip);    // leading steps with no entry
  for (int h = skip; h < history; ++h) {
    const AgentState& s = observed.states[h];
    if (!s.valid) continue;
    auto& f = agent.features[offset + h - skip];
    const Vec2 p = frame.Point(s.position());
    const Vec2 v = frame.Vector({s.vx, s.vy});
    f[kAgentX] = static_cast<float>(p.x);
    f[kAgentY] = static_cast<float>(p.y);
    f[kAgentHeading] = static_cast<float>(frame.Heading(s.heading));
    f[kAgentVx] = static_cast<float>(v.x);
    f[kAgentVy] = static_cast<float>(v.y);
    f[kAgentValid] = 1.0f;
    f[kAgentWidth] = static_cast<float>(s.width);
    f[kAgentLength] = static_cast<float>(s.length);
    if (h > skip && observed.states[h - 1].valid) {
      const AgentState& prev = observed.states[h - 1];
      const Vec2 q = frame.Point(prev.position());
      f[kAgentDx] = static_cast<float>(p.x - q.x);
      f[kAgentDy] = static_cast<float>(p.y - q.y);
      f[kAgentDheading] = static_cast<float>(WrapAngle(s.heading - prev.heading));
    }
  }
  return agent;
}

// ---- Map.

/// Thins `points` to consecutive distances >= min_spacing (the last point always kept, taking
/// the place of a too-close predecessor other than the first point), then splits segments longer
/// than max_spacing evenly.
std::vector<Vec2> ThinAndDensify(const std::vector<Vec2>& points, double min_spacing,
                                 double max_spacing) {
  std::vector<Vec2> kept;
  if (points.empty()) return kept;
  kept.push_back(points.front());
  std::size_t last_kept = 0;
  for (std::size_t k = 1; k < points.size(); ++k) {
    if (Distance(points[k], kept.back()) >= min_spacing) {
      kept.push_back(points[k]);
      last_kept = k;
    }
  }
  if (points.size() > 1 && last_kept != points.size() - 1) {
    if (kept.size() >= 2) {
      kept.back() = points.back();
    } else {
      kept.push_back(points.back());
    }
  }
  std::vector<Vec2> dense;
  dense.reserve(kept.size());
  dense.push_back(kept.front());
  for (std::size_t k = 1; k < kept.size(); ++k) {
    const Vec2 a = kept[k - 1];
    const Vec2 b = kept[k];
    const double length = Distance(a, b);
    if (length > max_spacing) {
      const int pieces = static_cast<int>(std::ceil(length / max_spacing));
      for (int j = 1; j < pieces; ++j)
        dense.push_back(a + (b - a) * (static_cast<double>(j) / pieces));
    }
    dense.push_back(b);
  }
  return dense;
}

/// Appends the chunks of one map feature (points already in the ego frame) to `out`.
void AppendPolylineChunks(const std::vector<Vec2>& points, int feature_index, MapSlot slot,
                          const FeatureOptions& options, std::vector<SamplePolyline>* out) {
  const std::size_t n = points.size();
  const double range_squared = options.map_range_m * options.map_range_m;
  SamplePolyline chunk;
  auto flush = [&]() {
    if (!chunk.points.empty()) out->push_back(std::move(chunk));
    chunk = SamplePolyline{};
  };
  for (std::size_t k = 0; k < n; ++k) {
    const Vec2& p = points[k];
    const double squared = p.SquaredNorm();
    if (squared > range_squared) {
      flush();  // a dropped point cuts the polyline
      continue;
    }
    Vec2 direction;
    if (k + 1 < n) {
      direction = points[k + 1] - p;
    } else if (k > 0) {
      direction = p - points[k - 1];
    }
    std::array<float, kMapPointFeatures> f{};
    f[kMapX] = static_cast<float>(p.x);
    f[kMapY] = static_cast<float>(p.y);
    f[kMapDx] = static_cast<float>(direction.x);
    f[kMapDy] = static_cast<float>(direction.y);
    f[kMapOneHot + static_cast<int>(slot)] = 1.0f;
    const float distance = static_cast<float>(std::sqrt(squared));
    if (chunk.points.empty()) {
      chunk.feature_index = feature_index;
      chunk.closest_distance_m = distance;
    } else {
      chunk.closest_distance_m = std::min(chunk.closest_distance_m, distance);
    }
    chunk.points.push_back(f);
    if (static_cast<int>(chunk.points.size()) == options.max_points_per_polyline) flush();
  }
  flush();
}

std::vector<SamplePolyline> EncodeMap(const Scene& scene, const EgoFrame& frame,
                                      const FeatureOptions& options) {
  std::vector<SamplePolyline> chunks;
  if (options.max_polylines == 0) return chunks;
  const auto& features = scene.map_features();
  std::vector<Vec2> points;
  for (std::size_t i = 0; i < features.size(); ++i) {
    const MapFeature& feature = features[i];
    points.clear();
    points.reserve(feature.points.size() + 1);
    for (const Vec2& p : feature.points) points.push_back(frame.Point(p));
    // A polygon's closing edge is part of its outline.
    if (IsPolygonType(feature.type) && points.size() >= 3 && points.front() != points.back()) {
      points.push_back(points.front());
    }
    const std::vector<Vec2> thinned =
        ThinAndDensify(points, options.min_point_spacing_m, options.max_point_spacing_m);
    AppendPolylineChunks(thinned, static_cast<int>(i), MapTypeSlot(feature.type), options, &chunks);
  }
  // Nearest first; ties keep the map's order, so the result does not depend on the sort.
  std::stable_sort(chunks.begin(), chunks.end(),
                   [](const SamplePolyline& a, const SamplePolyline& b) {
                     return a.closest_distance_m < b.closest_distance_m;
                   });
  if (chunks.size() > static_cast<std::size_t>(options.max_polylines)) {
    chunks.resize(static_cast<std::size_t>(options.max_polylines));
  }
  return chunks;
}

// ---- Anchors.

std::vector<SampleAnchor> EncodeAnchors(const Observation& observation, const EgoFrame& frame,
                                        const FeatureOptions& options) {
  const auto& all = observation.anchors;
  std::vector<int> chosen;
  if (options.max_anchors == 0 || all.size() <= static_cast<std::size_t>(options.max_anchors)) {
    chosen.resize(all.size());
    for (std::size_t k = 0; k < all.size(); ++k) chosen[k] = static_cast<int>(k);
  } else {
    std::vector<int> grid;
    for (std::size_t k = 0; k < all.size(); ++k) {
      if (all[k].kind == AnchorKind::kGrid) {
        grid.push_back(static_cast<int>(k));
      } else if (chosen.size() < static_cast<std::size_t>(options.max_anchors)) {
        chosen.push_back(static_cast<int>(k));
      }
    }
    const std::size_t room = static_cast<std::size_t>(options.max_anchors) - chosen.size();
    for (std::size_t j = 0; j < room && !grid.empty(); ++j) {
      chosen.push_back(grid[j * grid.size() / room]);
    }
    std::sort(chosen.begin(), chosen.end());
  }
  std::vector<SampleAnchor> anchors;
  anchors.reserve(chosen.size());
  for (int k : chosen) {
    const Anchor& a = all[k];
    const Vec2 p = frame.Point(a.position);
    SampleAnchor anchor;
    anchor.x = static_cast<float>(p.x);
    anchor.y = static_cast<float>(p.y);
    anchor.is_grid = a.kind == AnchorKind::kGrid;
    anchor.observation_index = k;
    anchor.track_index = a.kind == AnchorKind::kObservedAgent ? a.track_index : -1;
    anchors.push_back(anchor);
  }
  return anchors;
}

void CheckObservationFits(const Scene& scene, const Observation& observation) {
  const std::size_t tracks = scene.tracks().size();
  if (observation.observed_tracks.size() != tracks) {
    throw std::invalid_argument("MakeSceneSample: the observation has " +
                                std::to_string(observation.observed_tracks.size()) +
                                " observed tracks but scene '" + scene.scenario_id() + "' has " +
                                std::to_string(tracks) +
                                " tracks (an observation of another scene?)");
  }
  if (observation.current_step != scene.current_index()) {
    throw std::invalid_argument("MakeSceneSample: observation current_step " +
                                std::to_string(observation.current_step) + " differs from scene '" +
                                scene.scenario_id() + "' current_index " +
                                std::to_string(scene.current_index()));
  }
  for (std::size_t k = 0; k < observation.anchors.size(); ++k) {
    const Anchor& a = observation.anchors[k];
    if (a.kind == AnchorKind::kObservedAgent &&
        (a.track_index < 0 || static_cast<std::size_t>(a.track_index) >= tracks)) {
      throw std::invalid_argument("MakeSceneSample: anchor " + std::to_string(k) + " names track " +
                                  std::to_string(a.track_index) + ", outside scene '" +
                                  scene.scenario_id() + "'");
    }
  }
}

int CheckedTrack(const Scene& scene, int track_index, const char* what) {
  if (track_index < 0 || track_index >= static_cast<int>(scene.tracks().size())) {
    throw std::invalid_argument(std::string("MakeSampleTargets: ") + what + " track index " +
                                std::to_string(track_index) + " is outside scene '" +
                                scene.scenario_id() + "'");
  }
  return track_index;
}

TargetAgent EncodeTarget(const Scene& scene, int track_index, bool hidden, const EgoFrame& frame) {
  const Track& track = scene.track(track_index);
  const int current = scene.current_index();
  const AgentState& now = track.states[current];
  if (!now.valid) {
    throw std::invalid_argument("MakeSampleTargets: track " + std::to_string(track.id) +
                                " of scene '" + scene.scenario_id() +
                                "' is a label but not valid at the current step");
  }
  TargetAgent target;
  target.track_index = track_index;
  target.position = frame.Point(now.position());
  target.heading = frame.Heading(now.heading);
  target.class_index = AgentTypeIndex(track.type);
  target.hidden = hidden;
  for (int t = 0; t < kFutureSteps; ++t) {
    const int step = current + 1 + t;
    if (step >= scene.num_steps()) break;
    const AgentState& s = track.states[step];
    if (!s.valid) continue;
    target.future[t] = frame.Point(s.position());
    target.future_valid[t] = true;
  }
  return target;
}

}  // namespace

MapSlot MapTypeSlot(MapFeatureType type) {
  switch (type) {
    case MapFeatureType::kLaneCenter:
      return MapSlot::kLane;
    case MapFeatureType::kRoadLine:
      return MapSlot::kRoadLine;
    case MapFeatureType::kRoadEdge:
      return MapSlot::kRoadEdge;
    case MapFeatureType::kCrosswalk:
    case MapFeatureType::kSidewalk:
      return MapSlot::kWalkway;
    case MapFeatureType::kStopSign:
    case MapFeatureType::kSpeedBump:
    case MapFeatureType::kDriveway:
    case MapFeatureType::kParkingSpace:
      return MapSlot::kOther;
    case MapFeatureType::kStaticObstacle:
      return MapSlot::kStaticObstacle;
  }
  throw std::invalid_argument("MapTypeSlot: unknown map feature type " +
                              std::to_string(static_cast<int>(type)));
}

int AgentTypeIndex(AgentType type) {
  switch (type) {
    case AgentType::kPedestrian:
      return 1;
    case AgentType::kCyclist:
      return 2;
    case AgentType::kVehicle:
    case AgentType::kOther:
      return 0;
  }
  return 0;
}

void ValidateFeatureOptions(const FeatureOptions& o) {
  if (o.max_agents < 1) BadOption("max_agents", ValueText(o.max_agents), "must be >= 1");
  if (o.max_polylines < 0) BadOption("max_polylines", ValueText(o.max_polylines), "must be >= 0");
  if (o.max_points_per_polyline < 2) {
    BadOption("max_points_per_polyline", ValueText(o.max_points_per_polyline), "must be >= 2");
  }
  if (!std::isfinite(o.min_point_spacing_m) || o.min_point_spacing_m <= 0.0) {
    BadOption("min_point_spacing_m", ValueText(o.min_point_spacing_m), "must be finite and > 0");
  }
  if (!std::isfinite(o.max_point_spacing_m) ||
      o.max_point_spacing_m < 2.0 * o.min_point_spacing_m) {
    BadOption("max_point_spacing_m", ValueText(o.max_point_spacing_m),
              "must be finite and >= 2 * min_point_spacing_m (" +
                  ValueText(2.0 * o.min_point_spacing_m) + ")");
  }
  if (!std::isfinite(o.map_range_m) || o.map_range_m <= 0.0) {
    BadOption("map_range_m", ValueText(o.map_range_m), "must be finite and > 0");
  }
  if (o.max_anchors < 0) BadOption("max_anchors", ValueText(o.max_anchors), "must be >= 0");
}

EgoToScene::EgoToScene(const Vec2& ego_position, double ego_heading)
    : origin(ego_position),
      heading(ego_heading),
      cos_h(std::cos(ego_heading)),
      sin_h(std::sin(ego_heading)) {}

Vec2 EgoToScene::Point(const Vec2& e) const {
  return {origin.x + cos_h * e.x - sin_h * e.y, origin.y + sin_h * e.x + cos_h * e.y};
}

double EgoToScene::Heading(double ego_heading_rad) const {
  return WrapAngle(ego_heading_rad + heading);
}

Vec2 SceneSample::ToEgoFrame(const Vec2& scene_point) const {
  return EgoFrame(ego_position, ego_heading).Point(scene_point);
}

int SceneSample::AnchorOf(int observation_index) const {
  const auto it = std::lower_bound(
      anchors.begin(), anchors.end(), observation_index,
      [](const SampleAnchor& a, int index) { return a.observation_index < index; });
  if (it == anchors.end() || it->observation_index != observation_index) return -1;
  return static_cast<int>(it - anchors.begin());
}

SceneSample MakeSceneSample(const Scene& scene, const Observation& observation,
                            const FeatureOptions& options) {
  ValidateFeatureOptions(options);
  CheckObservationFits(scene, observation);
  const int ego = scene.sdc_index();
  const AgentState& ego_now = scene.ego().states[scene.current_index()];
  SceneSample sample;
  sample.ego_position = ego_now.position();
  sample.ego_heading = ego_now.heading;
  const EgoFrame frame(sample.ego_position, sample.ego_heading);

  // Agents: the ego, then every other agent observed at some history step, nearest first.
  sample.agents.push_back(EncodeAgent(observation.observed_tracks[ego], ego, frame));
  std::vector<std::pair<double, int>> others;
  for (std::size_t i = 0; i < observation.observed_tracks.size(); ++i) {
    if (static_cast<int>(i) == ego) continue;
    const auto& states = observation.observed_tracks[i].states;
    for (auto it = states.rbegin(); it != states.rend(); ++it) {
      if (it->valid) {
        others.emplace_back(frame.Point(it->position()).Norm(), static_cast<int>(i));
        break;
      }
    }
  }
  std::sort(others.begin(), others.end());
  const std::size_t keep =
      std::min(others.size(), static_cast<std::size_t>(options.max_agents - 1));
  for (std::size_t k = 0; k < keep; ++k) {
    const int i = others[k].second;
    sample.agents.push_back(EncodeAgent(observation.observed_tracks[i], i, frame));
  }

  sample.polylines = EncodeMap(scene, frame, options);
  sample.anchors = EncodeAnchors(observation, frame, options);
  return sample;
}

SampleTargets MakeSampleTargets(const Scene& scene, const Observation& observation,
                                const SceneSample& sample) {
  const EgoFrame frame(sample.ego_position, sample.ego_heading);
  SampleTargets targets;
  targets.agents.reserve(observation.hidden_agents.size() + observation.observed_agents.size());
  for (const HiddenAgent& hidden : observation.hidden_agents) {
    TargetAgent target =
        EncodeTarget(scene, CheckedTrack(scene, hidden.track_index, "hidden agent"), true, frame);
    if (hidden.label_anchor >= 0) target.label_anchor = sample.AnchorOf(hidden.label_anchor);
    if (target.label_anchor < 0) {
      // The Observation's label anchor was capped away: the nearest grid anchor that was kept
      // (same rule as Observe: squared distance in the scene frame, ties to the lower index).
      const Vec2 p = scene.track(hidden.track_index).states[scene.current_index()].position();
      double best = std::numeric_limits<double>::infinity();
      for (std::size_t n = 0; n < sample.anchors.size(); ++n) {
        const SampleAnchor& a = sample.anchors[n];
        if (!a.is_grid) continue;
        const double d = (observation.anchors[a.observation_index].position - p).SquaredNorm();
        if (d < best) {
          best = d;
          target.label_anchor = static_cast<int>(n);
        }
      }
    }
    targets.agents.push_back(target);
  }
  for (int track_index : observation.observed_agents) {
    if (track_index == scene.sdc_index()) continue;
    TargetAgent target =
        EncodeTarget(scene, CheckedTrack(scene, track_index, "observed agent"), false, frame);
    for (std::size_t k = 0; k < observation.anchors.size(); ++k) {
      const Anchor& a = observation.anchors[k];
      if (a.kind == AnchorKind::kObservedAgent && a.track_index == track_index) {
        target.label_anchor = sample.AnchorOf(static_cast<int>(k));
        break;
      }
    }
    targets.agents.push_back(target);
  }
  return targets;
}

SceneBatch CollateScenes(const std::vector<SceneSample>& samples) {
  if (samples.empty()) throw std::invalid_argument("CollateScenes: no samples to collate");
  const std::int64_t B = static_cast<std::int64_t>(samples.size());
  std::int64_t A = 1, P = 1, L = 1, N = 1;
  for (const SceneSample& s : samples) {
    A = std::max<std::int64_t>(A, static_cast<std::int64_t>(s.agents.size()));
    P = std::max<std::int64_t>(P, static_cast<std::int64_t>(s.polylines.size()));
    N = std::max<std::int64_t>(N, static_cast<std::int64_t>(s.anchors.size()));
    for (const SamplePolyline& p : s.polylines) {
      L = std::max<std::int64_t>(L, static_cast<std::int64_t>(p.points.size()));
    }
  }
  const auto f32 = torch::TensorOptions().dtype(torch::kFloat32);
  const auto i64 = torch::TensorOptions().dtype(torch::kInt64);
  const auto boolean = torch::TensorOptions().dtype(torch::kBool);
  SceneBatch batch;
  batch.agent_features = torch::zeros({B, A, kHistorySteps, kAgentStepFeatures}, f32);
  batch.agent_type = torch::zeros({B, A}, i64);
  batch.agent_mask = torch::zeros({B, A}, boolean);
  batch.map_features = torch::zeros({B, P, L, kMapPointFeatures}, f32);
  batch.map_point_mask = torch::zeros({B, P, L}, boolean);
  batch.map_mask = torch::zeros({B, P}, boolean);
  batch.anchors = torch::zeros({B, N, 2}, f32);
  batch.anchor_mask = torch::zeros({B, N}, boolean);
  batch.anchor_is_grid = torch::zeros({B, N}, boolean);

  float* agent_features = batch.agent_features.data_ptr<float>();
  std::int64_t* agent_type = batch.agent_type.data_ptr<std::int64_t>();
  bool* agent_mask = batch.agent_mask.data_ptr<bool>();
  float* map_features = batch.map_features.data_ptr<float>();
  bool* map_point_mask = batch.map_point_mask.data_ptr<bool>();
  bool* map_mask = batch.map_mask.data_ptr<bool>();
  float* anchors = batch.anchors.data_ptr<float>();
  bool* anchor_mask = batch.anchor_mask.data_ptr<bool>();
  bool* anchor_is_grid = batch.anchor_is_grid.data_ptr<bool>();
  constexpr std::int64_t kAgentStride = kHistorySteps * kAgentStepFeatures;
  for (std::int64_t b = 0; b < B; ++b) {
    const SceneSample& s = samples[b];
    for (std::size_t a = 0; a < s.agents.size(); ++a) {
      const std::int64_t row = b * A + static_cast<std::int64_t>(a);
      float* out = agent_features + row * kAgentStride;
      for (int h = 0; h < kHistorySteps; ++h) {
        std::copy(s.agents[a].features[h].begin(), s.agents[a].features[h].end(),
                  out + h * kAgentStepFeatures);
      }
      agent_type[row] = s.agents[a].type;
      agent_mask[row] = true;
    }
    for (std::size_t p = 0; p < s.polylines.size(); ++p) {
      const std::int64_t row = b * P + static_cast<std::int64_t>(p);
      const auto& points = s.polylines[p].points;
      for (std::size_t k = 0; k < points.size(); ++k) {
        const std::int64_t point = row * L + static_cast<std::int64_t>(k);
        std::copy(points[k].begin(), points[k].end(), map_features + point * kMapPointFeatures);
        map_point_mask[point] = true;
      }
      map_mask[row] = true;
    }
    for (std::size_t n = 0; n < s.anchors.size(); ++n) {
      const std::int64_t row = b * N + static_cast<std::int64_t>(n);
      anchors[row * 2] = s.anchors[n].x;
      anchors[row * 2 + 1] = s.anchors[n].y;
      anchor_mask[row] = true;
      anchor_is_grid[row] = s.anchors[n].is_grid;
    }
  }
  return batch;
}

TargetBatch CollateTargets(const std::vector<SampleTargets>& targets) {
  if (targets.empty()) throw std::invalid_argument("CollateTargets: no samples to collate");
  const std::int64_t B = static_cast<std::int64_t>(targets.size());
  std::int64_t G = 1;
  for (const SampleTargets& t : targets) {
    G = std::max<std::int64_t>(G, static_cast<std::int64_t>(t.agents.size()));
  }
  const auto f32 = torch::TensorOptions().dtype(torch::kFloat32);
  const auto i64 = torch::TensorOptions().dtype(torch::kInt64);
  const auto boolean = torch::TensorOptions().dtype(torch::kBool);
  TargetBatch batch;
  batch.gt_position = torch::zeros({B, G, 2}, f32);
  batch.gt_heading = torch::zeros({B, G}, f32);
  batch.gt_class = torch::zeros({B, G}, i64);
  batch.gt_future = torch::zeros({B, G, kFutureSteps, 2}, f32);
  batch.gt_future_valid = torch::zeros({B, G, kFutureSteps}, boolean);
  batch.gt_mask = torch::zeros({B, G}, boolean);
  batch.gt_hidden = torch::zeros({B, G}, boolean);
  batch.gt_label_anchor = torch::full({B, G}, -1, i64);

  float* position = batch.gt_position.data_ptr<float>();
  float* heading = batch.gt_heading.data_ptr<float>();
  std::int64_t* class_index = batch.gt_class.data_ptr<std::int64_t>();
  float* future = batch.gt_future.data_ptr<float>();
  bool* future_valid = batch.gt_future_valid.data_ptr<bool>();
  bool* mask = batch.gt_mask.data_ptr<bool>();
  bool* hidden = batch.gt_hidden.data_ptr<bool>();
  std::int64_t* label_anchor = batch.gt_label_anchor.data_ptr<std::int64_t>();
  for (std::int64_t b = 0; b < B; ++b) {
    const auto& agents = targets[b].agents;
    for (std::size_t g = 0; g < agents.size(); ++g) {
      const TargetAgent& t = agents[g];
      const std::int64_t row = b * G + static_cast<std::int64_t>(g);
      position[row * 2] = static_cast<float>(t.position.x);
      position[row * 2 + 1] = static_cast<float>(t.position.y);
      heading[row] = static_cast<float>(t.heading);
      class_index[row] = t.class_index;
      for (int k = 0; k < kFutureSteps; ++k) {
        const std::int64_t step = row * kFutureSteps + k;
        if (!t.future_valid[k]) continue;
        future[step * 2] = static_cast<float>(t.future[k].x);
        future[step * 2 + 1] = static_cast<float>(t.future[k].y);
        future_valid[step] = true;
      }
      mask[row] = true;
      hidden[row] = t.hidden;
      label_anchor[row] = t.label_anchor;
    }
  }
  return batch;
}

}  // namespace occplan::model

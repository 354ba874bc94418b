// Observe: bird's-eye occlusion from the ego sensor, observed histories, anchors and labels.
// The rules, and why each is what it is, are written down in docs/occlusion.md.
#include "occplan/perception/observation.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

#include "occlusion_geometry.h"

namespace occplan {
namespace {

using perception_internal::BearingIndex;
using perception_internal::Occluder;
using perception_internal::PrepareOccluder;
using perception_internal::UnitFromBits;

/// Shadows reach this far beyond the sensor range [m], so that a shadow polygon clipped to the
/// range disc covers the whole occluded part of the disc.
constexpr double kShadowMarginM = 1.0;

/// SplitMix64 finaliser: derives the anchor subsample's seed from the observation seed, so that
/// the two random streams are unrelated.
std::uint64_t MixSeed(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ULL;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ULL;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBULL;
  return x ^ (x >> 31);
}

double NextUnit(std::mt19937_64& rng) {
  return UnitFromBits(rng());
}

/// Index in [0, n) from a uniform draw in [0, 1).
std::size_t PickIndex(double unit, std::size_t n) {
  return std::min(static_cast<std::size_t>(unit * static_cast<double>(n)), n - 1);
}

/// Sensor position for an ego state: its centre moved along its heading.
Vec2 SensorOf(const AgentState& ego, double forward_offset_m) {
  return ego.position() + Vec2{std::cos(ego.heading), std::sin(ego.heading)} * forward_offset_m;
}

/// Boxes of the occluding agents valid at `step` and the occluding static obstacles, prepared
/// for `sensor`; shapes that cannot reach within the range (or that contain the sensor) are
/// left out, which changes no answer within the range.
std::vector<Occluder> OccludersAt(const Scene& scene, int step, const Vec2& sensor,
                                  const std::vector<std::uint8_t>& track_occludes,
                                  const std::vector<int>& obstacle_features, double range_m) {
  std::vector<Occluder> occluders;
  const auto& tracks = scene.tracks();
  for (std::size_t i = 0; i < tracks.size(); ++i) {
    if (!track_occludes[i]) continue;
    const AgentState& state = tracks[i].states[step];
    if (!state.valid) continue;
    Occluder o;
    o.is_box = true;
    o.box = state.box();
    o.track = static_cast<int>(i);
    if (PrepareOccluder(sensor, &o) && o.min_distance <= range_m) occluders.push_back(o);
  }
  for (int feature : obstacle_features) {
    Occluder o;
    o.is_box = false;
    o.polygon = &scene.map_features()[feature].points;
    o.feature = feature;
    if (PrepareOccluder(sensor, &o) && o.min_distance <= range_m) occluders.push_back(o);
  }
  return occluders;
}

}  // namespace

bool Observation::IsOccludedNow(const Vec2& p) const {
  const Vec2& sensor = current_sensor_position;
  if (Distance(p, sensor) > sensor_range_m) return false;
  for (const OrientedBox& box : current_occluder_boxes) {
    if (perception_internal::SegmentTouchesBox(sensor, p, box)) return true;
  }
  for (const std::vector<Vec2>& polygon : current_occluder_polygons) {
    if (perception_internal::SegmentTouchesPolygon(sensor, p, polygon)) return true;
  }
  return false;
}

bool SightLineClear(const Vec2& from, const Vec2& to, const std::vector<OrientedBox>& boxes,
                    const std::vector<const std::vector<Vec2>*>& polygons) {
  for (const OrientedBox& box : boxes)
    if (perception_internal::SegmentTouchesBox(from, to, box)) return false;
  for (const std::vector<Vec2>* polygon : polygons)
    if (perception_internal::SegmentTouchesPolygon(from, to, *polygon)) return false;
  return true;
}

Observation Observe(const Scene& scene, const ObservationOptions& options, std::uint64_t seed) {
  ValidateObservationOptions(options);
  const auto& tracks = scene.tracks();
  const int num_tracks = static_cast<int>(tracks.size());
  const int ego = scene.sdc_index();
  const int current = scene.current_index();
  const double range = options.sensor_range_m;

  Observation obs;
  obs.current_step = current;
  obs.first_step = std::max(0, current - options.history_steps + 1);
  obs.sensor_range_m = range;
  const int history = current - obs.first_step + 1;

  // Sensor per history entry. Where the ego is untracked nothing is sensed; its entry repeats
  // the next tracked position so the array stays meaningful (the current step is always tracked).
  std::vector<std::uint8_t> sensor_valid(history, 0);
  obs.sensor_positions.assign(history, Vec2{});
  for (int h = history - 1; h >= 0; --h) {
    const AgentState& ego_state = tracks[ego].states[obs.first_step + h];
    sensor_valid[h] = ego_state.valid;
    obs.sensor_positions[h] = ego_state.valid ? SensorOf(ego_state, options.sensor_forward_offset_m)
                                              : obs.sensor_positions[h + 1];
  }
  const Vec2 sensor_now = obs.sensor_positions.back();
  obs.current_sensor_position = sensor_now;

  std::vector<int> obstacle_features;
  if (options.static_obstacles_occlude) {
    for (std::size_t f = 0; f < scene.map_features().size(); ++f) {
      if (scene.map_features()[f].type == MapFeatureType::kStaticObstacle) {
        obstacle_features.push_back(static_cast<int>(f));
      }
    }
  }

  auto in_range_now = [&](int i) {
    const AgentState& s = tracks[i].states[current];
    return s.valid && Distance(s.position(), sensor_now) <= range;
  };

  // ---- Focal occluder candidates and which of them hide another agent now.
  std::vector<Occluder> candidates;
  for (int i = 0; i < num_tracks; ++i) {
    const AgentState& s = tracks[i].states[current];
    if (i == ego || !s.valid) continue;
    if (Distance(s.position(), sensor_now) > options.focal_occluder_radius_m) continue;
    Occluder o;
    o.box = s.box();
    o.track = i;
    if (PrepareOccluder(sensor_now, &o)) candidates.push_back(o);
  }
  std::vector<std::uint8_t> hides(candidates.size(), 0);
  {
    const BearingIndex index(sensor_now, candidates);
    for (int j = 0; j < num_tracks; ++j) {
      if (j == ego || !in_range_now(j)) continue;
      index.ForEachTouching(tracks[j].states[current].position(), j, [&hides](int c) {
        hides[c] = 1;
        return true;
      });
    }
  }

  // ---- The draw: focal occluder (two draws), then one draw per track in track order.
  std::mt19937_64 occluder_rng(seed);
  const double mode_draw = NextUnit(occluder_rng);
  const double pick_draw = NextUnit(occluder_rng);
  std::vector<int> pool;
  for (std::size_t c = 0; c < candidates.size(); ++c) {
    if (hides[c]) pool.push_back(candidates[c].track);
  }
  if (mode_draw >= 0.5 || pool.empty()) {
    pool.clear();
    for (const Occluder& c : candidates) pool.push_back(c.track);
  }
  if (!pool.empty()) obs.focal_occluder = pool[PickIndex(pick_draw, pool.size())];
  std::vector<std::uint8_t> track_occludes(num_tracks, 0);
  for (int i = 0; i < num_tracks; ++i) {
    const double draw = NextUnit(occluder_rng);
    track_occludes[i] = i != ego && (i == obs.focal_occluder || draw < options.occlusion_level);
    if (track_occludes[i]) obs.occluding_tracks.push_back(i);
  }

  // ---- Visibility at every history step.
  obs.visible.assign(num_tracks, std::vector<std::uint8_t>(history, 0));
  std::vector<Occluder> occluders_now;
  for (int h = 0; h < history; ++h) {
    const int step = obs.first_step + h;
    if (!sensor_valid[h]) continue;
    const Vec2 sensor = obs.sensor_positions[h];
    std::vector<Occluder> occluders =
        OccludersAt(scene, step, sensor, track_occludes, obstacle_features, range);
    const BearingIndex index(sensor, occluders);
    for (int i = 0; i < num_tracks; ++i) {
      const AgentState& s = tracks[i].states[step];
      if (!s.valid) continue;
      if (i == ego) {
        obs.visible[i][h] = 1;
        continue;
      }
      if (Distance(s.position(), sensor) > range) continue;
      obs.visible[i][h] = !index.AnyTouching(s.position(), i);
    }
    if (h == history - 1) occluders_now = std::move(occluders);
  }
  // The ego is fully observed, whatever the state of its sensor.
  for (int h = 0; h < history; ++h) {
    obs.visible[ego][h] = tracks[ego].states[obs.first_step + h].valid;
  }

  // ---- Observed histories: hidden states carry no information at all.
  obs.observed_tracks.resize(num_tracks);
  for (int i = 0; i < num_tracks; ++i) {
    Track& t = obs.observed_tracks[i];
    t.id = tracks[i].id;
    t.type = tracks[i].type;
    t.states.resize(history);
    for (int h = 0; h < history; ++h) {
      if (obs.visible[i][h]) t.states[h] = tracks[i].states[obs.first_step + h];
    }
  }

  // ---- Current occluder geometry and shadows.
  for (const Occluder& o : occluders_now) {
    if (o.is_box) {
      obs.current_occluder_boxes.push_back(o.box);
      obs.current_occluder_box_tracks.push_back(o.track);
    } else {
      obs.current_occluder_polygons.push_back(*o.polygon);
    }
    Shadow shadow;
    shadow.polygon = perception_internal::ShadowPolygon(sensor_now, o, range + kShadowMarginM);
    shadow.occluder_track = o.track;
    shadow.occluder_feature = o.feature;
    if (!shadow.polygon.empty()) obs.current_shadows.push_back(std::move(shadow));
  }

  // ---- Observed and hidden agents now.
  for (int i = 0; i < num_tracks; ++i) {
    if (i == ego || !in_range_now(i)) continue;
    if (obs.visible[i][history - 1]) {
      obs.observed_agents.push_back(i);
    } else {
      obs.hidden_agents.push_back(HiddenAgent{i, -1});
    }
  }

  // ---- Anchors: observed agents first, then the occluded grid points.
  for (int i : obs.observed_agents) {
    obs.anchors.push_back(
        Anchor{tracks[i].states[current].position(), AnchorKind::kObservedAgent, i});
  }
  const std::size_t first_grid_anchor = obs.anchors.size();
  {
    const BearingIndex index(sensor_now, occluders_now);
    const double spacing = options.anchor_spacing_m;
    // One extra ring so that a point at exactly the range is never lost to rounding in floor.
    const int half_width = static_cast<int>(std::floor(range / spacing)) + 1;
    const double range_squared_low = range * range * (1.0 - 1e-9);
    const double range_squared_high = range * range * (1.0 + 1e-9);
    // Static obstacles to keep anchors out of (whether or not they occlude): no agent stands
    // inside a building, so an anchor there only thins the cap over open ground.
    std::vector<const std::vector<Vec2>*> interiors;
    if (!options.anchors_inside_static_obstacles) {
      for (const MapFeature& feature : scene.map_features())
        if (feature.type == MapFeatureType::kStaticObstacle) interiors.push_back(&feature.points);
    }
    auto inside_obstacle = [&](const Vec2& p) {
      for (const std::vector<Vec2>* polygon : interiors)
        if (PointInPolygon(p, *polygon)) return true;
      return false;
    };
    std::vector<Vec2> grid;
    for (int j = -half_width; j <= half_width; ++j) {
      for (int i = -half_width; i <= half_width; ++i) {
        const Vec2 p{sensor_now.x + i * spacing, sensor_now.y + j * spacing};
        // Cheap squared test first; the exact rule (as in IsOccludedNow) only near the circle.
        const double squared = (i * i + j * j) * spacing * spacing;
        if (squared > range_squared_high) continue;
        if (squared >= range_squared_low && Distance(p, sensor_now) > range) continue;
        if (index.AnyTouching(p, -1) && !inside_obstacle(p)) grid.push_back(p);
      }
    }
    const std::size_t cap = static_cast<std::size_t>(options.max_grid_anchors);
    if (grid.size() > cap) {
      // Selection sampling: each point is kept with probability needed / remaining, which keeps
      // exactly `cap` points, uniformly, in grid order.
      std::mt19937_64 anchor_rng(MixSeed(seed));
      std::size_t needed = cap, kept = 0;
      for (std::size_t k = 0; k < grid.size() && needed > 0; ++k) {
        const double remaining = static_cast<double>(grid.size() - k);
        if (NextUnit(anchor_rng) * remaining < static_cast<double>(needed)) {
          grid[kept++] = grid[k];
          --needed;
        }
      }
      grid.resize(kept);
    }
    for (const Vec2& p : grid) obs.anchors.push_back(Anchor{p, AnchorKind::kGrid, -1});
    obs.num_grid_anchors = static_cast<int>(grid.size());
  }

  // ---- Labels: each hidden agent's nearest grid anchor (ties to the lower index).
  for (HiddenAgent& hidden : obs.hidden_agents) {
    const Vec2 p = tracks[hidden.track_index].states[current].position();
    double best = std::numeric_limits<double>::infinity();
    for (std::size_t k = first_grid_anchor; k < obs.anchors.size(); ++k) {
      const double d = (obs.anchors[k].position - p).SquaredNorm();
      if (d < best) {
        best = d;
        hidden.label_anchor = static_cast<int>(k);
      }
    }
  }
  return obs;
}

}  // namespace occplan

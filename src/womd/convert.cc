#include "occplan/womd/convert.h"

#include <google/protobuf/arena.h>
#include <google/protobuf/unknown_field_set.h>

#include <cmath>
#include <limits>
#include <optional>
#include <utility>

#include "occplan/scene/geometry.h"
#include "womd_scenario.pb.h"

namespace occplan {
namespace {

namespace pb = womd_proto;

/// Metres per second in one mile per hour (exact by definition of the international mile).
constexpr double kMpsPerMph = 0.44704;

AgentType ToAgentType(pb::Track::ObjectType type) {
  switch (type) {
    case pb::Track::TYPE_VEHICLE:
      return AgentType::kVehicle;
    case pb::Track::TYPE_PEDESTRIAN:
      return AgentType::kPedestrian;
    case pb::Track::TYPE_CYCLIST:
      return AgentType::kCyclist;
    case pb::Track::TYPE_OTHER:
    case pb::Track::TYPE_UNSET:
      break;
  }
  // TYPE_UNSET is an agent of unknown class. (A value the schema lacks reads as unset too,
  // proto2 enums being closed; ScenarioToScene rejects it, see UnknownObjectType.)
  return AgentType::kOther;
}

/// The object_type of `track` when it is a value the schema lacks: proto2 enums are closed, so
/// the parser keeps such a value as an unknown field and the field reads as TYPE_UNSET.
std::optional<std::int64_t> UnknownObjectType(const pb::Track& track) {
  const google::protobuf::UnknownFieldSet& unknown = track.unknown_fields();
  for (int i = 0; i < unknown.field_count(); ++i) {
    const google::protobuf::UnknownField& field = unknown.field(i);
    if (field.number() == pb::Track::kObjectTypeFieldNumber &&
        field.type() == google::protobuf::UnknownField::TYPE_VARINT)
      return static_cast<std::int64_t>(field.varint());
  }
  return std::nullopt;
}

pb::Track::ObjectType ToObjectType(AgentType type) {
  switch (type) {
    case AgentType::kVehicle:
      return pb::Track::TYPE_VEHICLE;
    case AgentType::kPedestrian:
      return pb::Track::TYPE_PEDESTRIAN;
    case AgentType::kCyclist:
      return pb::Track::TYPE_CYCLIST;
    case AgentType::kOther:
      break;
  }
  return pb::Track::TYPE_OTHER;
}

/// The mph value whose product with kMpsPerMph is exactly `mps` when one exists within a few
/// ulps of the quotient (always so for a value read from WOMD), else the quotient.
double MpsToMph(double mps) {
  const double mph = mps / kMpsPerMph;
  if (mph * kMpsPerMph == mps) return mph;
  double up = mph;
  double down = mph;
  for (int i = 0; i < 8; ++i) {
    up = std::nextafter(up, std::numeric_limits<double>::infinity());
    if (up * kMpsPerMph == mps) return up;
    down = std::nextafter(down, -std::numeric_limits<double>::infinity());
    if (down * kMpsPerMph == mps) return down;
  }
  return mph;
}

template <typename Points>
void AppendPoints(const Points& points, std::vector<Vec2>* out) {
  out->reserve(out->size() + static_cast<std::size_t>(points.size()));
  for (const pb::MapPoint& p : points) out->push_back({p.x(), p.y()});
}

/// Minimum points of a Scene map feature of `type` (Scene::Validate's rule).
std::size_t MinPoints(MapFeatureType type) { return IsPolygonType(type) ? 3 : 1; }

/// Converts one map feature; false when it has no feature data.
bool ConvertMapFeature(const pb::MapFeature& in, MapFeature* out) {
  out->id = in.id();
  switch (in.feature_data_case()) {
    case pb::MapFeature::kLane:
      out->type = MapFeatureType::kLaneCenter;
      out->speed_limit_mps = in.lane().speed_limit_mph() * kMpsPerMph;
      AppendPoints(in.lane().polyline(), &out->points);
      return true;
    case pb::MapFeature::kRoadLine:
      out->type = MapFeatureType::kRoadLine;
      AppendPoints(in.road_line().polyline(), &out->points);
      return true;
    case pb::MapFeature::kRoadEdge:
      out->type = MapFeatureType::kRoadEdge;
      AppendPoints(in.road_edge().polyline(), &out->points);
      return true;
    case pb::MapFeature::kStopSign:
      out->type = MapFeatureType::kStopSign;
      if (in.stop_sign().has_position())
        out->points.push_back({in.stop_sign().position().x(), in.stop_sign().position().y()});
      return true;
    case pb::MapFeature::kCrosswalk:
      out->type = MapFeatureType::kCrosswalk;
      AppendPoints(in.crosswalk().polygon(), &out->points);
      return true;
    case pb::MapFeature::kSpeedBump:
      out->type = MapFeatureType::kSpeedBump;
      AppendPoints(in.speed_bump().polygon(), &out->points);
      return true;
    case pb::MapFeature::kDriveway:
      out->type = MapFeatureType::kDriveway;
      AppendPoints(in.driveway().polygon(), &out->points);
      return true;
    case pb::MapFeature::FEATURE_DATA_NOT_SET:
      break;
  }
  return false;
}

void CountRead(const pb::MapFeature& in, WomdConvertStats* stats) {
  switch (in.feature_data_case()) {
    case pb::MapFeature::kLane:
      ++stats->lanes_read;
      break;
    case pb::MapFeature::kRoadLine:
      ++stats->road_lines_read;
      break;
    case pb::MapFeature::kRoadEdge:
      ++stats->road_edges_read;
      break;
    case pb::MapFeature::kStopSign:
      ++stats->stop_signs_read;
      break;
    case pb::MapFeature::kCrosswalk:
      ++stats->crosswalks_read;
      break;
    case pb::MapFeature::kSpeedBump:
      ++stats->speed_bumps_read;
      break;
    case pb::MapFeature::kDriveway:
      ++stats->driveways_read;
      break;
    case pb::MapFeature::FEATURE_DATA_NOT_SET:
      break;
  }
}

/// Rigid transform into the ego-centred frame (see WomdConvertOptions::Frame::kEgoCentred).
struct EgoFrame {
  double x0 = 0.0;
  double y0 = 0.0;
  double heading0 = 0.0;
  double c = 1.0;
  double s = 0.0;

  Vec2 Point(double x, double y) const {
    const double dx = x - x0;
    const double dy = y - y0;
    return {c * dx + s * dy, -s * dx + c * dy};
  }
  Vec2 Vector(double vx, double vy) const { return {c * vx + s * vy, -s * vx + c * vy}; }
};

void ToEgoFrame(const EgoFrame& frame, SceneData* d) {
  for (Track& track : d->tracks) {
    for (AgentState& st : track.states) {
      if (!st.valid) continue;  // Invalid states carry no information: kept as read.
      const Vec2 p = frame.Point(st.x, st.y);
      const Vec2 v = frame.Vector(st.vx, st.vy);
      st.x = p.x;
      st.y = p.y;
      st.vx = v.x;
      st.vy = v.y;
      st.heading = WrapAngle(st.heading - frame.heading0);
    }
  }
  for (MapFeature& feature : d->map_features)
    for (Vec2& p : feature.points) p = frame.Point(p.x, p.y);
}

std::string Describe(const std::string& source, const std::string& scenario_id) {
  return source + " (scenario '" + scenario_id + "')";
}

bool IsZero(double v) {
  return v == 0.0 && !std::signbit(v);
}

/// Whether `v` converts to float without overflow (a finite double beyond the float range
/// would become infinite: undefined behaviour in C++). Non-finite values convert as they are.
bool FitsFloat(double v) {
  return !std::isfinite(v) || std::fabs(v) <= std::numeric_limits<float>::max();
}

}  // namespace

Scene ScenarioToScene(const std::string& serialized_scenario, const WomdConvertOptions& options,
                      const std::string& source_for_errors, WomdConvertStats* stats) {
  google::protobuf::Arena arena;
  auto* scenario = google::protobuf::Arena::CreateMessage<pb::Scenario>(&arena);
  if (!scenario->ParseFromString(serialized_scenario))
    throw WomdError(source_for_errors + ": not a valid WOMD Scenario protobuf (" +
                    std::to_string(serialized_scenario.size()) + " bytes)");
  const std::string where = Describe(source_for_errors, scenario->scenario_id());

  WomdConvertStats local_stats;
  SceneData d;
  d.scenario_id = scenario->scenario_id();
  d.timestamps_s.assign(scenario->timestamps_seconds().begin(),
                        scenario->timestamps_seconds().end());
  d.current_index = scenario->current_time_index();
  d.sdc_index = scenario->sdc_track_index();

  d.tracks.reserve(static_cast<std::size_t>(scenario->tracks_size()));
  for (const pb::Track& in : scenario->tracks()) {
    if (const std::optional<std::int64_t> type = UnknownObjectType(in))
      throw WomdError(where + " track " + std::to_string(d.tracks.size()) + " (id " +
                      std::to_string(in.id()) + "): object_type " + std::to_string(*type) +
                      " is not a WOMD object type (0 unset, 1 vehicle, 2 pedestrian, 3 cyclist, "
                      "4 other)");
    Track track;
    track.id = in.id();
    track.type = ToAgentType(in.object_type());
    track.states.reserve(static_cast<std::size_t>(in.states_size()));
    for (const pb::ObjectState& s : in.states()) {
      AgentState st;
      st.x = s.center_x();
      st.y = s.center_y();
      st.heading = s.heading();
      st.vx = s.velocity_x();
      st.vy = s.velocity_y();
      st.length = s.length();
      st.width = s.width();
      st.valid = s.valid();
      track.states.push_back(st);
    }
    d.tracks.push_back(std::move(track));
  }
  local_stats.tracks = static_cast<int>(d.tracks.size());

  d.map_features.reserve(static_cast<std::size_t>(scenario->map_features_size()));
  for (int f = 0; f < scenario->map_features_size(); ++f) {
    const pb::MapFeature& in = scenario->map_features(f);
    MapFeature feature;
    const bool has_data = ConvertMapFeature(in, &feature);
    CountRead(in, &local_stats);
    if (!has_data || feature.points.size() < MinPoints(feature.type)) {
      if (!options.drop_degenerate_map_features)
        throw WomdError(where + ": map feature " + std::to_string(f) + " (id " +
                        std::to_string(in.id()) + ") " +
                        (has_data ? std::string("is a ") + MapFeatureTypeName(feature.type) +
                                        " with " + std::to_string(feature.points.size()) +
                                        " points, fewer than the " +
                                        std::to_string(MinPoints(feature.type)) + " it needs"
                                  : std::string("has no feature data")));
      ++local_stats.map_features_dropped;
      local_stats.dropped_map_feature_ids.push_back(in.id());
      continue;
    }
    d.map_features.push_back(std::move(feature));
  }
  local_stats.map_features_read = scenario->map_features_size();
  local_stats.map_features = static_cast<int>(d.map_features.size());
  local_stats.dynamic_map_states_dropped = scenario->dynamic_map_states_size();
  for (const pb::DynamicMapState& state : scenario->dynamic_map_states())
    local_stats.traffic_signal_states_dropped += state.lane_states_size();

  d.tracks_to_predict.reserve(static_cast<std::size_t>(scenario->tracks_to_predict_size()));
  for (const pb::RequiredPrediction& p : scenario->tracks_to_predict())
    d.tracks_to_predict.push_back(p.track_index());
  d.objects_of_interest.assign(scenario->objects_of_interest().begin(),
                               scenario->objects_of_interest().end());

  if (options.frame == WomdConvertOptions::Frame::kEgoCentred) {
    // Out-of-range indices or an invalid ego are reported by Scene::Validate below.
    const bool indices_ok = d.sdc_index >= 0 && d.sdc_index < static_cast<int>(d.tracks.size()) &&
                            d.current_index >= 0 &&
                            d.current_index < static_cast<int>(d.timestamps_s.size()) &&
                            d.current_index < static_cast<int>(d.tracks[d.sdc_index].states.size());
    if (indices_ok) {
      const AgentState& ego = d.tracks[d.sdc_index].states[d.current_index];
      if (!ego.valid)
        throw WomdError(where + ": the SDC (track " + std::to_string(d.sdc_index) +
                        ") is not valid at the current step " + std::to_string(d.current_index) +
                        ", so the ego-centred frame is undefined");
      EgoFrame frame;
      frame.x0 = ego.x;
      frame.y0 = ego.y;
      frame.heading0 = ego.heading;
      frame.c = std::cos(ego.heading);
      frame.s = std::sin(ego.heading);
      ToEgoFrame(frame, &d);
    }
  }

  try {
    Scene scene(std::move(d));
    if (stats != nullptr) *stats = local_stats;
    return scene;
  } catch (const InvalidSceneError& e) {
    throw WomdError(where + ": " + e.what());
  }
}

std::string SceneToScenario(const Scene& scene, const WomdExportOptions& options,
                            WomdExportStats* stats) {
  const std::string where = "scene '" + scene.scenario_id() + "'";
  WomdExportStats local_stats;
  google::protobuf::Arena arena;
  auto* out = google::protobuf::Arena::CreateMessage<pb::Scenario>(&arena);
  out->set_scenario_id(scene.scenario_id());
  for (double t : scene.timestamps_s()) out->add_timestamps_seconds(t);
  out->set_current_time_index(scene.current_index());
  out->set_sdc_track_index(scene.sdc_index());

  constexpr std::int64_t kInt32Min = std::numeric_limits<std::int32_t>::min();
  constexpr std::int64_t kInt32Max = std::numeric_limits<std::int32_t>::max();
  for (std::size_t t = 0; t < scene.tracks().size(); ++t) {
    const Track& in = scene.tracks()[t];
    if (in.id < kInt32Min || in.id > kInt32Max)
      throw WomdError(where + " track " + std::to_string(t) + ": id " + std::to_string(in.id) +
                      " does not fit WOMD's int32 track id");
    pb::Track* track = out->add_tracks();
    track->set_id(static_cast<std::int32_t>(in.id));
    track->set_object_type(ToObjectType(in.type));
    for (std::size_t k = 0; k < in.states.size(); ++k) {
      const AgentState& st = in.states[k];
      // The sizes, heading and velocities are float in the schema.
      const auto to_float = [&](double v, const char* field) {
        if (!FitsFloat(v))
          throw WomdError(where + " track " + std::to_string(t) + " step " + std::to_string(k) +
                          ": " + field + " " + std::to_string(v) +
                          " does not fit WOMD's float field");
        return static_cast<float>(v);
      };
      pb::ObjectState* s = track->add_states();
      // Invalid states get only their non-zero fields, as WOMD writes them.
      if (st.valid || !IsZero(st.x)) s->set_center_x(st.x);
      if (st.valid || !IsZero(st.y)) s->set_center_y(st.y);
      if (st.valid || !IsZero(st.length)) s->set_length(to_float(st.length, "length"));
      if (st.valid || !IsZero(st.width)) s->set_width(to_float(st.width, "width"));
      if (st.valid || !IsZero(st.heading)) s->set_heading(to_float(st.heading, "heading"));
      if (st.valid || !IsZero(st.vx)) s->set_velocity_x(to_float(st.vx, "vx"));
      if (st.valid || !IsZero(st.vy)) s->set_velocity_y(to_float(st.vy, "vy"));
      s->set_valid(st.valid);
    }
  }

  for (std::size_t f = 0; f < scene.map_features().size(); ++f) {
    const MapFeature& in = scene.map_features()[f];
    const auto add_points = [&in](auto* repeated) {
      for (const Vec2& p : in.points) {
        pb::MapPoint* point = repeated->Add();
        point->set_x(p.x);
        point->set_y(p.y);
      }
    };
    switch (in.type) {
      case MapFeatureType::kLaneCenter: {
        pb::MapFeature* feature = out->add_map_features();
        feature->set_id(in.id);
        pb::LaneCenter* lane = feature->mutable_lane();
        lane->set_speed_limit_mph(MpsToMph(in.speed_limit_mps));
        add_points(lane->mutable_polyline());
        break;
      }
      case MapFeatureType::kRoadEdge: {
        pb::MapFeature* feature = out->add_map_features();
        feature->set_id(in.id);
        add_points(feature->mutable_road_edge()->mutable_polyline());
        break;
      }
      case MapFeatureType::kRoadLine: {
        pb::MapFeature* feature = out->add_map_features();
        feature->set_id(in.id);
        add_points(feature->mutable_road_line()->mutable_polyline());
        break;
      }
      case MapFeatureType::kCrosswalk: {
        pb::MapFeature* feature = out->add_map_features();
        feature->set_id(in.id);
        add_points(feature->mutable_crosswalk()->mutable_polygon());
        break;
      }
      case MapFeatureType::kSpeedBump: {
        pb::MapFeature* feature = out->add_map_features();
        feature->set_id(in.id);
        add_points(feature->mutable_speed_bump()->mutable_polygon());
        break;
      }
      case MapFeatureType::kDriveway: {
        pb::MapFeature* feature = out->add_map_features();
        feature->set_id(in.id);
        add_points(feature->mutable_driveway()->mutable_polygon());
        break;
      }
      case MapFeatureType::kStopSign: {
        if (in.points.size() != 1)
          throw WomdError(where + " map feature " + std::to_string(f) + " (id " +
                          std::to_string(in.id) + "): a stop sign with " +
                          std::to_string(in.points.size()) +
                          " points (WOMD's StopSign holds exactly one position)");
        pb::MapFeature* feature = out->add_map_features();
        feature->set_id(in.id);
        pb::MapPoint* position = feature->mutable_stop_sign()->mutable_position();
        position->set_x(in.points[0].x);
        position->set_y(in.points[0].y);
        break;
      }
      case MapFeatureType::kStaticObstacle:
      case MapFeatureType::kSidewalk:
      case MapFeatureType::kParkingSpace:
        if (!options.drop_unsupported_map_features)
          throw WomdError(where + " map feature " + std::to_string(f) + " (id " +
                          std::to_string(in.id) + "): WOMD has no map feature of type '" +
                          MapFeatureTypeName(in.type) + "'");
        ++local_stats.map_features_dropped;
        break;
    }
  }

  for (int index : scene.data().tracks_to_predict)
    out->add_tracks_to_predict()->set_track_index(index);
  for (std::int64_t id : scene.data().objects_of_interest) {
    if (id < kInt32Min || id > kInt32Max)
      throw WomdError(where + ": objects_of_interest id " + std::to_string(id) +
                      " does not fit WOMD's int32 track id");
    out->add_objects_of_interest(static_cast<std::int32_t>(id));
  }
  local_stats.goal_dropped = scene.goal().has_value();
  if (stats != nullptr) *stats = local_stats;
  return out->SerializeAsString();
}

std::vector<Scene> LoadWomdScenes(const std::vector<std::string>& files_or_globs,
                                  const WomdConvertOptions& options, bool skip_bad,
                                  WomdLoadReport* report) {
  WomdLoadReport local_report;
  TfRecordMultiReader reader(files_or_globs, skip_bad);
  local_report.files = reader.files();
  std::vector<Scene> scenes;
  std::string record;
  std::size_t damage_seen = 0;
  const auto collect_damage = [&] {
    for (; damage_seen < reader.damage().size(); ++damage_seen)
      local_report.errors.push_back(reader.damage()[damage_seen].message);
  };
  while (reader.Next(&record)) {
    collect_damage();
    ++local_report.records_read;
    const std::string source =
        reader.current_file() + " record " + std::to_string(reader.current_record_index());
    try {
      WomdConvertStats stats;
      scenes.push_back(ScenarioToScene(record, options, source, &stats));
      local_report.map_features_dropped += stats.map_features_dropped;
      local_report.dynamic_map_states_dropped += stats.dynamic_map_states_dropped;
      local_report.traffic_signal_states_dropped += stats.traffic_signal_states_dropped;
    } catch (const WomdError& e) {
      if (!skip_bad) throw;
      ++local_report.scenarios_skipped;
      local_report.errors.push_back(e.what());
    }
  }
  collect_damage();
  local_report.damaged_records_skipped = reader.records_skipped();
  local_report.scenes_loaded = static_cast<std::int64_t>(scenes.size());
  if (report != nullptr) *report = std::move(local_report);
  return scenes;
}

Scene LoadWomdScene(const std::string& file, int record_index, const WomdConvertOptions& options) {
  TfRecordReader reader(file);
  std::string record;
  bool found = false;
  while (reader.Next(&record)) {
    if (reader.records_read() - 1 == record_index) {
      found = true;
      break;
    }
  }
  if (!found) {
    while (reader.Next(&record)) {
    }
    const std::int64_t count = reader.records_read();
    throw WomdError(file + ": record index " + std::to_string(record_index) +
                    " is out of range: the file holds " + std::to_string(count) + " records" +
                    (count > 0 ? " (valid indices 0 to " + std::to_string(count - 1) + ")" : ""));
  }
  return ScenarioToScene(record, options, file + " record " + std::to_string(record_index));
}

void SaveWomdScenes(const std::vector<Scene>& scenes, const std::string& path) {
  TfRecordWriter writer(path);
  for (std::size_t i = 0; i < scenes.size(); ++i) {
    std::string bytes;
    try {
      bytes = SceneToScenario(scenes[i]);
    } catch (const WomdError& e) {
      throw WomdError(path + ": scene " + std::to_string(i) + ": " + e.what());
    }
    writer.Write(bytes);
  }
  writer.Close();
}

}  // namespace occplan

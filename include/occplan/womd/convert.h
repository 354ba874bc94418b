// Waymo Open Motion Dataset scenarios as occplan Scenes, and Scenes back as WOMD scenarios.
//
// ScenarioToScene() parses one serialized Scenario protobuf (one TFRecord record of a WOMD
// shard) and converts it; LoadWomdScenes() / LoadWomdScene() do the same for whole shards;
// SceneToScenario() / SaveWomdScenes() write Scenes in the same format. docs/womd.md lists
// exactly what is read, what is dropped, the frames and the float round-trip caveat.
#pragma once

#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "occplan/scene/scene.h"
#include "occplan/womd/tfrecord.h"

namespace occplan {

/// A scenario that cannot be parsed or that breaks the Scene model, or a Scene that cannot be
/// written as a WOMD scenario. The message names the source, the record and the scenario id.
class WomdError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// How WOMD scenarios become Scenes.
struct WomdConvertOptions {
  /// The frame of the Scene.
  enum class Frame {
    /// WOMD's own per-scenario global frame, values as read (positions in metres, the file's
    /// headings unchanged).
    kGlobal,
    /// Origin at the SDC's position at current_time_index, +x along its heading there:
    /// p' = R(-h0) (p - p0) for positions and map points, v' = R(-h0) v for velocities,
    /// heading' = heading - h0 wrapped into (-pi, pi]. Invalid states are copied as read.
    kEgoCentred,
  };
  /// The frame of the Scene's positions, headings, velocities and map points.
  Frame frame = Frame::kEgoCentred;
  /// Map features with too few points for their Scene type (a polygon with under 3, a lane,
  /// line, edge or stop sign without any point) or with no feature data:
  /// true drops them and counts them in WomdConvertStats; false makes them a WomdError.
  bool drop_degenerate_map_features = true;
};

/// What one conversion read and left out.
struct WomdConvertStats {
  int tracks = 0;                ///< Tracks converted.
  int map_features_read = 0;     ///< MapFeature messages in the scenario.
  int lanes_read = 0;            ///< Of which lanes (LaneCenter).
  int road_lines_read = 0;       ///< Of which road lines.
  int road_edges_read = 0;       ///< Of which road edges.
  int stop_signs_read = 0;       ///< Of which stop signs.
  int crosswalks_read = 0;       ///< Of which crosswalks.
  int speed_bumps_read = 0;      ///< Of which speed bumps.
  int driveways_read = 0;        ///< Of which driveways.
  int map_features = 0;          ///< Map features in the Scene.
  int map_features_dropped = 0;  ///< Degenerate map features dropped (see options).
  std::vector<std::int64_t> dropped_map_feature_ids;  ///< Their ids, in file order.
  int dynamic_map_states_dropped = 0;     ///< DynamicMapState messages (one per step) not kept.
  int traffic_signal_states_dropped = 0;  ///< TrafficSignalLaneState messages not kept.
};

/// Parses one serialized WOMD Scenario and converts it to a Scene. Unknown fields are skipped;
/// packed and unpacked repeated fields are both accepted. `source_for_errors` (e.g.
/// "shard.tfrecord record 3") starts every error message. Throws WomdError for bytes that are
/// not a Scenario, for a scenario that breaks the Scene model (the message then also names the
/// scenario id), and in the ego-centred frame for an SDC that is not valid at the current step.
Scene ScenarioToScene(const std::string& serialized_scenario, const WomdConvertOptions& options,
                      const std::string& source_for_errors, WomdConvertStats* stats = nullptr);

/// How Scenes become WOMD scenarios.
struct WomdExportOptions {
  /// Scene map features of types WOMD has no message for (kStaticObstacle, kSidewalk,
  /// kParkingSpace): true drops them and counts them in WomdExportStats; false makes them a
  /// WomdError naming the feature.
  bool drop_unsupported_map_features = true;
};

/// What one export left out.
struct WomdExportStats {
  int map_features_dropped = 0;  ///< Map features of types WOMD lacks, dropped.
  bool goal_dropped = false;     ///< The Scene had a planning goal (WOMD has no such field).
};

/// Serialises a Scene as a WOMD Scenario (the bytes of one TFRecord record). Length, width,
/// heading and velocities are written as float (as in the schema); positions, timestamps and
/// map points as double; center_z, height and map z as 0. Throws WomdError for a track id
/// outside int32 and, unless dropped by `options`, for a map feature of a type WOMD lacks.
std::string SceneToScenario(const Scene& scene, const WomdExportOptions& options = {},
                            WomdExportStats* stats = nullptr);

/// What LoadWomdScenes read and skipped.
struct WomdLoadReport {
  std::vector<std::string> files;            ///< Files read, in order (globs expanded).
  std::int64_t records_read = 0;             ///< Intact TFRecord records read.
  std::int64_t scenes_loaded = 0;            ///< Scenes returned.
  std::int64_t damaged_records_skipped = 0;  ///< Damaged framings skipped (skip-bad mode).
  std::int64_t scenarios_skipped = 0;        ///< Intact records whose scenario failed (skip-bad).
  std::vector<std::string> errors;           ///< One message per skipped record, in order.
  std::int64_t map_features_dropped = 0;     ///< Degenerate map features dropped, all scenes.
  std::int64_t dynamic_map_states_dropped = 0;     ///< DynamicMapStates not kept, all scenes.
  std::int64_t traffic_signal_states_dropped = 0;  ///< Signal lane states not kept, all scenes.
};

/// Loads every scenario of the given files / glob patterns (ExpandTfRecordPaths order).
/// Without `skip_bad`, the first damaged record (TfRecordError) or bad scenario (WomdError)
/// throws. With `skip_bad`, a damaged framing skips the rest of its file (see
/// TfRecordMultiReader) and a bad scenario in an intact record skips that record only; both
/// are counted in `report` (may be null). Files that cannot be opened always throw.
std::vector<Scene> LoadWomdScenes(const std::vector<std::string>& files_or_globs,
                                  const WomdConvertOptions& options, bool skip_bad,
                                  WomdLoadReport* report = nullptr);

/// Loads the scenario at `record_index` (0-based) of one file, reading (not converting) the
/// records before it. Throws WomdError naming the file and its record count when the index is
/// out of range, TfRecordError for damage met on the way.
Scene LoadWomdScene(const std::string& file, int record_index, const WomdConvertOptions& options);

/// Writes `scenes` to one TFRecord file atomically (SceneToScenario with default options).
/// Throws WomdError or TfRecordError naming the path; an existing file is then untouched.
void SaveWomdScenes(const std::vector<Scene>& scenes, const std::string& path);

}  // namespace occplan

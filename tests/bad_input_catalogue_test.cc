// The bad-input catalogue (docs/bad-input-catalogue.md): malformed inputs of every format and
// every command, one row each. Every row must give a one-line error that names what is wrong, a
// non-zero exit that is not a signal, and leave no output (nor a temporary file) behind. Every
// input is written by the test itself, so nothing here needs ../shared.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <functional>
#include <limits>
#include <map>
#include <string>
#include <vector>

#include "protobuf_wire.h"
#include "occplan/scene/scene.h"
#include "occplan/womd/convert.h"
#include "occplan/womd/tfrecord.h"
#include "test_utils.h"

namespace occplan {
namespace {
namespace fs = std::filesystem;
using testing::ReadFile;
using testing::RunCli;
using testing::SourceDir;
using testing::WriteFile;

/// `text` with the one occurrence of `from` replaced by `to` (a test failure when `from` does
/// not occur exactly once, so that a fixture can never silently stay valid).
std::string Replace(const std::string& text, const std::string& from, const std::string& to) {
  const std::size_t at = text.find(from);
  if (at == std::string::npos || text.find(from, at + 1) != std::string::npos) {
    ADD_FAILURE() << "fixture: '" << from << "' does not occur exactly once";
    return text;
  }
  return text.substr(0, at) + to + text.substr(at + from.size());
}

std::string Half(const std::string& text) { return text.substr(0, text.size() / 2); }

/// Bytes that are no format at all: NUL, high bytes and a newline.
const std::string kBinary("\x00\x01\x7f\x80\xff\xfe\n\x00\x89PNG\r\n\x1a\n\x00\x00", 17);

// ------------------------------------------------------------------ scenario spec (YAML)

const char* const kSpec = R"(name: catalogue
description: A parked car and a pedestrian on a straight road.
layout:
  kind: straight
  lane_width_m: 3.5
ego:
  id: 0
  route: {lanes: [east_1]}
  start_s: 40
  speed_mps: 8
agents:
  - id: 1
    type: vehicle
    behavior: parked
    length_m: 4.5
    width_m: 1.9
    pose: {center: [0, -4.7], heading_deg: 0}
  - id: 2
    type: pedestrian
    behavior: walk
    length_m: 0.6
    width_m: 0.6
    route: {points: [[3, -7.15], [3, 7.15]]}
    speed_mps: 1.4
    start_time_s: 0.4
    stops: [{at_s: 5, duration_s: 1}, {at_s: 10, duration_s: .inf}]
)";

// ------------------------------------------------------------------ explicit scene (YAML)

const char* const kExplicitScene = R"(scene:
  scenario_id: catalogue-explicit
  timestamps_s: [0, 0.1, 0.2]
  current_index: 1
  sdc_index: 0
  tracks:
    - id: 0
      type: vehicle
      states:
        - [0, 0, 0, 8, 0, 4.8, 2, true]
        - [0.8, 0, 0, 8, 0, 4.8, 2, true]
        - [1.6, 0, 0, 8, 0, 4.8, 2, true]
    - id: 7
      type: pedestrian
      states:
        - [10, 5, 0, 0, 0, 0.6, 0.6, true]
        - [10.1, 5, 0, 0, 0, 0.6, 0.6, true]
        - [10.2, 5, 0, 0, 0, 0.6, 0.6, true]
  map_features:
    - id: 1
      type: lane
      speed_limit_mps: 13.9
      points: [[-70, 0], [70, 0]]
)";

// ------------------------------------------------------------------ WOMD (protobuf wire)

using testing::BytesField;
using testing::DoubleField;
using testing::FloatField;
using testing::VarintField;

/// A Scenario.tracks entry (field 2): `num_states` valid states at (x, 5) of the given length.
std::string TrackField(int id, int object_type, int num_states, double x = 20.0,
                       float length = 0.6f) {
  std::string state = DoubleField(2, x) + DoubleField(3, 5.0) + FloatField(5, length) +
                      FloatField(6, 0.6f) + FloatField(8, 0.0f) + VarintField(11, 1);
  std::string track = VarintField(1, static_cast<std::uint64_t>(id)) +
                      VarintField(2, static_cast<std::uint64_t>(object_type));
  for (int k = 0; k < num_states; ++k) track += BytesField(3, state);
  return BytesField(2, track);
}

/// A valid Scenario (the ego and a pedestrian of id 5 over 91 steps), serialized. Fields
/// appended to it add to its repeated fields and replace its optional ones, as protobuf merges.
std::string WomdScenario() {
  const Scene scene(testing::MakeSceneData(
      {testing::MakeStaticTrack(5, AgentType::kPedestrian, testing::MakeState(10, 5, 0, 0.6, 0.6))}));
  return SceneToScenario(scene);
}

// ------------------------------------------------------------------ CommonRoad (XML)

const char* const kCommonRoad = R"(<?xml version="1.0"?>
<commonRoad commonRoadVersion="2020a" benchmarkID="ZAM_Catalogue-1_1_T-1" timeStepSize="0.1">
  <lanelet id="1">
    <leftBound><point><x>-50</x><y>2</y></point><point><x>50</x><y>2</y></point></leftBound>
    <rightBound><point><x>-50</x><y>-2</y></point><point><x>50</x><y>-2</y></point></rightBound>
  </lanelet>
  <dynamicObstacle id="5">
    <type>car</type>
    <shape><rectangle><length>4.5</length><width>1.9</width></rectangle></shape>
    <initialState><position><point><x>10.5</x><y>0</y></point></position><orientation><exact>0</exact></orientation><time><exact>0</exact></time><velocity><exact>5</exact></velocity></initialState>
    <trajectory>
      <state><position><point><x>11</x><y>0</y></point></position><orientation><exact>0</exact></orientation><time><exact>1</exact></time><velocity><exact>5</exact></velocity></state>
      <state><position><point><x>11.5</x><y>0</y></point></position><orientation><exact>0</exact></orientation><time><exact>2</exact></time><velocity><exact>5</exact></velocity></state>
    </trajectory>
  </dynamicObstacle>
  <planningProblem id="9">
    <initialState><position><point><x>-20</x><y>0</y></point></position><orientation><exact>0</exact></orientation><time><exact>0</exact></time><velocity><exact>5</exact></velocity><yawRate><exact>0</exact></yawRate><slipAngle><exact>0</exact></slipAngle></initialState>
    <goalState><time><intervalStart>20</intervalStart><intervalEnd>30</intervalEnd></time></goalState>
  </planningProblem>
</commonRoad>
)";

// ------------------------------------------------------------------ partial evaluation (JSON)

const char* const kPartial = R"({"kind": "occplan partial evaluation",
 "models": [{"name": "m", "file": "m.pt", "variant": "matchinformer", "parameters": 10,
             "trained_steps": 0}],
 "levels": [0.5], "samples": 2, "tolerances_m": [2], "threshold": 0.5, "batch_size": 2,
 "split": "test", "data": "generated", "shard": {"index": 0, "count": 1},
 "batches": [{"model": 0, "level": 0, "batch": 0, "confusion": [[1, 0, 0, 3]],
              "confusion_2m": [1, 0, 0, 3], "positives": 1, "hidden_agents": 1, "duplicates": 0,
              "ade_sums": [0.5, 0.25], "fde_sums": [1.0, 0.5], "ade_counts": [1, 1],
              "fde_counts": [1, 1]}]}
)";

// ------------------------------------------------------------------ the rows

std::string Config(const std::string& name) { return SourceDir() + "/configs/" + name + ".yaml"; }

/// One malformed input: `command` writes the row's inputs into a fresh directory and returns the
/// command line; the error line must contain every `expected` text; `outputs` (relative to the
/// directory) must not exist afterwards.
struct Row {
  std::string name;
  std::function<std::vector<std::string>(const std::string& dir)> command;
  std::vector<std::string> expected;
  std::vector<std::string> outputs;
};

std::ostream& operator<<(std::ostream& os, const Row& row) { return os << row.name; }

using Args = std::vector<std::string>;

/// `scene convert FILE --out out.yaml` on `contents` written to dir/FILE.
std::function<Args(const std::string&)> ConvertOf(const std::string& file, std::string contents,
                                                  const std::string& out = "out.yaml") {
  return [file, contents, out](const std::string& dir) {
    WriteFile(dir + "/" + file, contents);
    return Args{"scene", "convert", dir + "/" + file, "--out", dir + "/" + out};
  };
}

/// A fixed command line; an argument starting with "@/" names a path in the row's directory.
std::function<Args(const std::string&)> Cli(Args args) {
  return [args](const std::string& dir) {
    Args out;
    for (const std::string& a : args) out.push_back(a.rfind("@/", 0) == 0 ? dir + a.substr(1) : a);
    return out;
  };
}

/// `plan` on a generated scene with the planner configuration `config` written to dir/c.yaml.
std::function<Args(const std::string&)> PlanWithConfig(std::string config) {
  return [config](const std::string& dir) {
    WriteFile(dir + "/c.yaml", config);
    return Args{"plan", "generated:straight:3", "--predictor", "none", "--config",
                dir + "/c.yaml", "--out", dir + "/plan.json"};
  };
}

/// `train` with the model configuration `config` written to dir/m.yaml.
std::function<Args(const std::string&)> TrainWithConfig(std::string config) {
  return [config](const std::string& dir) {
    WriteFile(dir + "/m.yaml", config);
    return Args{"train", "--config", dir + "/m.yaml", "--out", dir + "/run"};
  };
}

/// `merge` of the partial evaluation `partial` written to dir/p/partial.json.
std::function<Args(const std::string&)> MergeOf(std::string partial) {
  return [partial](const std::string& dir) {
    fs::create_directories(dir + "/p");
    WriteFile(dir + "/p/partial.json", partial);
    return Args{"merge", dir + "/p", "--out", dir + "/merged"};
  };
}

/// `predict` of a generated scene with the checkpoint `make(dir)` returns.
std::function<Args(const std::string&)> PredictWithModel(
    std::function<std::string(const std::string&)> make) {
  return [make](const std::string& dir) {
    return Args{"predict", "generated:straight:3", "--model", make(dir), "--out",
                dir + "/p.json"};
  };
}

std::string Checkpoint(const std::string& preset, const std::string& path) {
  static std::map<std::string, std::string> bytes;  // built once per process and preset
  if (!bytes.count(preset)) {
    const std::string first = path + ".first";
    testing::SaveFreshCheckpoint(preset, first);
    bytes[preset] = ReadFile(first);
    fs::remove(first);
  }
  WriteFile(path, bytes[preset]);
  return path;
}

std::string MatchInformerCheckpoint(const std::string& dir) {
  return Checkpoint("matchinformer-small", dir + "/matchinformer.pt");
}
std::string SceneInformerCheckpoint(const std::string& dir) {
  return Checkpoint("sceneinformer-small", dir + "/sceneinformer.pt");
}

/// A WOMD file holding `records` (each a serialized Scenario, framed) at dir/FILE.
std::string WomdFile(const std::string& dir, const std::string& file,
                     const std::vector<std::string>& records) {
  std::string bytes;
  for (const std::string& r : records) bytes += EncodeTfRecord(r);
  WriteFile(dir + "/" + file, bytes);
  return dir + "/" + file;
}

/// `scene info` of one WOMD record: the valid scenario with `extra` fields appended.
std::function<Args(const std::string&)> WomdInfo(std::string extra) {
  return [extra](const std::string& dir) {
    return Args{"scene", "info", WomdFile(dir, "s.tfrecord", {WomdScenario() + extra})};
  };
}

const std::vector<Row>& Rows() {
  static const std::vector<Row> rows = [] {
    const std::string spec = kSpec, scene = kExplicitScene, cr = kCommonRoad, partial = kPartial;
    const std::string planner = ReadFile(Config("planner")),
                      model = ReadFile(Config("matchinformer-small"));
    std::vector<Row> r;

    // --- scenario spec YAML -------------------------------------------------------------
    r.push_back({"SpecEmptyFileConvert", ConvertOf("empty.yaml", "", "out.tfrecord"),
                 {"empty.yaml"}, {"out.tfrecord"}});
    r.push_back({"SpecBinaryFileRender", [](const std::string& dir) {
                   WriteFile(dir + "/binary.yaml", kBinary);
                   return Args{"scene", "render", dir + "/binary.yaml", "--out", dir + "/s.png"};
                 }, {"binary.yaml"}, {"s.png"}});
    r.push_back({"SpecTruncatedFile", ConvertOf("cut.yaml", spec.substr(0, spec.find("ego:"))),
                 {"cut.yaml", "ego", "missing"}, {"out.yaml"}});
    r.push_back({"SpecTruncatedMidToken",
                 ConvertOf("cut.yaml", spec.substr(0, spec.find("heading_deg: 0}") + 8)),
                 {"cut.yaml", "YAML syntax error"}, {"out.yaml"}});
    r.push_back({"SpecNanSpeed",
                 ConvertOf("nan.yaml", Replace(spec, "speed_mps: 1.4", "speed_mps: .nan")),
                 {"nan.yaml", "agents[1].speed_mps", "finite"}, {"out.yaml"}});
    r.push_back({"SpecInfiniteLength",
                 ConvertOf("inf.yaml", Replace(spec, "length_m: 4.5", "length_m: .inf")),
                 {"inf.yaml", "agents[0].length_m"}, {"out.yaml"}});
    r.push_back({"SpecNegativeWidth",
                 ConvertOf("neg.yaml", Replace(spec, "width_m: 1.9", "width_m: -1.9")),
                 {"neg.yaml", "agents[0].width_m", "> 0"}, {"out.yaml"}});
    r.push_back({"SpecNegativeStartTime",
                 ConvertOf("neg.yaml", Replace(spec, "start_time_s: 0.4", "start_time_s: -0.4")),
                 {"neg.yaml", "agents[1].start_time_s"}, {"out.yaml"}});
    r.push_back({"SpecUnknownAgentType",
                 ConvertOf("type.yaml", Replace(spec, "type: pedestrian", "type: dinosaur")),
                 {"type.yaml", "agents[1].type", "dinosaur"}, {"out.yaml"}});
    r.push_back({"SpecDuplicateId", ConvertOf("dup.yaml", Replace(spec, "id: 2", "id: 1")),
                 {"dup.yaml", "agents[1].id", "already used"}, {"out.yaml"}});
    r.push_back({"SpecEgoIdUsedByAgent", ConvertOf("dup.yaml", Replace(spec, "id: 0", "id: 2")),
                 {"dup.yaml", "id 2", "already used"}, {"out.yaml"}});
    r.push_back({"SpecMisspelledKey",
                 ConvertOf("key.yaml", Replace(spec, "speed_mps: 1.4", "sped_mps: 1.4")),
                 {"key.yaml", "sped_mps", "unknown key"}, {"out.yaml"}});
    r.push_back({"SpecUnknownLayout",
                 ConvertOf("layout.yaml", Replace(spec, "kind: straight", "kind: roundabout")),
                 {"layout.yaml", "layout.kind", "roundabout"}, {"out.yaml"}});
    r.push_back({"SpecStopsNotIncreasing",
                 ConvertOf("stops.yaml", Replace(spec, "at_s: 10", "at_s: 3")),
                 {"stops.yaml", "agents[1].stops", "at_s"}, {"out.yaml"}});
    r.push_back({"SpecAgentOffTheMap",
                 ConvertOf("off.yaml", Replace(spec, "center: [0, -4.7]", "center: [0, -800]")),
                 {"off.yaml", "agents[0]", "off the map"}, {"out.yaml"}});
    r.push_back({"SpecLaneWidthOutOfRange",
                 ConvertOf("lane.yaml", Replace(spec, "lane_width_m: 3.5", "lane_width_m: 35")),
                 {"lane.yaml", "lane_width_m"}, {"out.yaml"}});
    r.push_back({"SpecUnknownLane",
                 ConvertOf("route.yaml", Replace(spec, "lanes: [east_1]", "lanes: [north_7]")),
                 {"route.yaml", "north_7"}, {"out.yaml"}});
    r.push_back({"SpecTextForNumber",
                 ConvertOf("text.yaml", Replace(spec, "speed_mps: 8", "speed_mps: fast")),
                 {"text.yaml", "ego.speed_mps", "fast"}, {"out.yaml"}});

    // --- explicit scene YAML ------------------------------------------------------------
    r.push_back({"SceneTimeNotIncreasing",
                 ConvertOf("time.yaml", Replace(scene, "[0, 0.1, 0.2]", "[0, 0.2, 0.1]")),
                 {"time.yaml", "time is not strictly increasing at step 2"}, {"out.yaml"}});
    r.push_back({"SceneTrackOfWrongLength",
                 ConvertOf("short.yaml",
                           Replace(scene, "        - [10.2, 5, 0, 0, 0, 0.6, 0.6, true]\n", "")),
                 {"short.yaml", "id 7", "has 2 states, expected 3"}, {"out.yaml"}});
    r.push_back({"SceneDuplicateTrackId",
                 ConvertOf("dup.yaml", Replace(scene, "id: 7", "id: 0")),
                 {"dup.yaml", "duplicate track id 0"}, {"out.yaml"}});
    r.push_back({"SceneUnknownAgentType",
                 ConvertOf("type.yaml", Replace(scene, "type: pedestrian", "type: spaceship")),
                 {"type.yaml", "scene.tracks[1].type", "spaceship"}, {"out.yaml"}});
    r.push_back({"SceneNanPosition",
                 ConvertOf("nan.yaml", Replace(scene, "[10.1, 5,", "[.nan, 5,")),
                 {"nan.yaml", "scene.tracks[1].states[1]"}, {"out.yaml"}});
    r.push_back({"SceneNegativeLength",
                 ConvertOf("neg.yaml", Replace(scene, "[0.8, 0, 0, 8, 0, 4.8,", "[0.8, 0, 0, 8, 0, -4.8,")),
                 {"neg.yaml", "scene.tracks[0].states[1]", "length"}, {"out.yaml"}});
    r.push_back({"SceneStateOfSevenValues",
                 ConvertOf("seven.yaml", Replace(scene, "[1.6, 0, 0, 8, 0, 4.8, 2, true]",
                                                 "[1.6, 0, 0, 8, 0, 4.8, true]")),
                 {"seven.yaml", "scene.tracks[0].states[2]"}, {"out.yaml"}});
    r.push_back({"SceneSdcIndexOutOfRange",
                 ConvertOf("sdc.yaml", Replace(scene, "sdc_index: 0", "sdc_index: 5")),
                 {"sdc.yaml", "sdc_index 5"}, {"out.yaml"}});
    r.push_back({"SceneCurrentIndexOutOfRange",
                 ConvertOf("now.yaml", Replace(scene, "current_index: 1", "current_index: 3")),
                 {"now.yaml", "current_index 3"}, {"out.yaml"}});
    r.push_back({"SceneTracksToPredictOutOfRange",
                 ConvertOf("predict.yaml", scene + "  tracks_to_predict: [4]\n"),
                 {"predict.yaml", "tracks_to_predict", "4"}, {"out.yaml"}});
    r.push_back({"SceneEgoInvalidNow",
                 ConvertOf("ego.yaml", Replace(scene, "[0.8, 0, 0, 8, 0, 4.8, 2, true]",
                                               "[0.8, 0, 0, 8, 0, 4.8, 2, false]")),
                 {"ego.yaml", "not valid at the current step 1"}, {"out.yaml"}});
    r.push_back({"SceneTwoTopLevelKeys",
                 ConvertOf("two.yaml", scene + "name: other\n"),
                 {"two.yaml", "name"}, {"out.yaml"}});
    r.push_back({"SimulateSceneOfAnotherTimeStep",
                 [scene](const std::string& dir) {
                   WriteFile(dir + "/slow.yaml", Replace(scene, "[0, 0.1, 0.2]", "[0, 0.2, 0.4]"));
                   return Args{"simulate", dir + "/slow.yaml", "--predictor", "none", "--out",
                               dir + "/e.json"};
                 },
                 {"time step of 0.2", "0.1"}, {"e.json"}});
    r.push_back({"SimulateSceneWithoutFuture",
                 [scene](const std::string& dir) {
                   WriteFile(dir + "/end.yaml", Replace(scene, "current_index: 1", "current_index: 2"));
                   return Args{"simulate", dir + "/end.yaml", "--predictor", "none", "--out",
                               dir + "/e.json"};
                 },
                 {"no logged future"}, {"e.json"}});

    // --- WOMD TFRecord --------------------------------------------------------------------
    r.push_back({"WomdEmptyFile", ConvertOf("empty.tfrecord", ""),
                 {"empty.tfrecord", "holds 0 records"}, {"out.yaml"}});
    r.push_back({"WomdBinaryFile", ConvertOf("binary.tfrecord", kBinary),
                 {"binary.tfrecord", "byte 0"}, {"out.yaml"}});
    r.push_back({"WomdTruncatedFile",
                 [](const std::string& dir) {
                   WriteFile(dir + "/cut.tfrecord", Half(EncodeTfRecord(WomdScenario())));
                   return Args{"scene", "convert", dir + "/cut.tfrecord", "--out",
                               dir + "/out.tfrecord"};
                 },
                 {"cut.tfrecord", "truncated"}, {"out.tfrecord"}});
    r.push_back({"WomdRecordNotAScenario",
                 [](const std::string& dir) {
                   return Args{"scene", "render", WomdFile(dir, "junk.tfrecord", {kBinary}),
                               "--out", dir + "/s.svg"};
                 },
                 {"junk.tfrecord record 0", "not a valid WOMD Scenario"}, {"s.svg"}});
    r.push_back({"WomdTimeNotIncreasing", WomdInfo(DoubleField(1, 0.5)),
                 {"s.tfrecord record 0", "time is not strictly increasing at step 91"}, {}});
    r.push_back({"WomdTrackOfWrongLength", WomdInfo(TrackField(9, 1, 40)),
                 {"s.tfrecord record 0", "id 9", "has 40 states, expected 91"}, {}});
    r.push_back({"WomdDuplicateTrackId", WomdInfo(TrackField(5, 1, 91)),
                 {"s.tfrecord record 0", "duplicate track id 5"}, {}});
    r.push_back({"WomdUnknownObjectType", WomdInfo(TrackField(9, 17, 91)),
                 {"s.tfrecord record 0", "id 9", "object_type 17"}, {}});
    r.push_back({"WomdNanPosition",
                 WomdInfo(TrackField(9, 1, 91, std::numeric_limits<double>::quiet_NaN())),
                 {"s.tfrecord record 0", "id 9", "x is nan"}, {}});
    r.push_back({"WomdNegativeLength", WomdInfo(TrackField(9, 1, 91, 20.0, -4.5f)),
                 {"s.tfrecord record 0", "id 9", "length is -4.5"}, {}});
    r.push_back({"WomdSdcIndexOutOfRange", WomdInfo(VarintField(6, 7)),
                 {"s.tfrecord record 0", "sdc_index 7"}, {}});
    r.push_back({"WomdCurrentIndexOutOfRange", WomdInfo(VarintField(10, 500)),
                 {"s.tfrecord record 0", "current_index 500"}, {}});
    r.push_back({"WomdRecordIndexOutOfRange",
                 [](const std::string& dir) {
                   return Args{"scene", "convert", WomdFile(dir, "one.tfrecord", {WomdScenario()}),
                               "--record", "3", "--out", dir + "/out.yaml"};
                 },
                 {"one.tfrecord", "record index 3 is out of range"}, {"out.yaml"}});
    r.push_back({"WomdGlobMatchesNothing",
                 Cli({"scene", "convert", "@/shards/*.tfrecord", "--all-records", "--out",
                      "@/all.tfrecord"}),
                 {"shards/*.tfrecord", "matches no file"}, {"all.tfrecord"}});
    r.push_back({"WomdAllRecordsDamagedSecondRecord",
                 [](const std::string& dir) {
                   const std::string good = EncodeTfRecord(WomdScenario());
                   WriteFile(dir + "/two.tfrecord", good + Half(good));
                   return Args{"scene", "convert", dir + "/two.tfrecord", "--all-records",
                               "--out", dir + "/all.tfrecord"};
                 },
                 {"two.tfrecord", "truncated"}, {"all.tfrecord"}});
    r.push_back({"WomdTrainOnDamagedShard",
                 [](const std::string& dir) {
                   WriteFile(dir + "/cut.tfrecord", Half(EncodeTfRecord(WomdScenario())));
                   return Args{"train", "--config", Config("matchinformer-small"), "--womd",
                               dir + "/cut.tfrecord", "--out", dir + "/run"};
                 },
                 {"cut.tfrecord", "truncated"}, {"run"}});
    r.push_back({"WomdEvaluateOnBadScenario",
                 [](const std::string& dir) {
                   return Args{"evaluate", "--model", MatchInformerCheckpoint(dir), "--womd",
                               WomdFile(dir, "s.tfrecord", {WomdScenario() + VarintField(6, 7)}),
                               "--samples", "2", "--out", dir + "/ev"};
                 },
                 {"s.tfrecord record 0", "sdc_index 7"}, {"ev"}});

    // --- CommonRoad XML -------------------------------------------------------------------
    r.push_back({"CommonRoadEmptyFile", ConvertOf("empty.xml", ""), {"empty.xml"}, {"out.yaml"}});
    r.push_back({"CommonRoadBinaryFile", ConvertOf("binary.xml", kBinary),
                 {"binary.xml", "not well-formed XML"}, {"out.yaml"}});
    r.push_back({"CommonRoadTruncatedFile", ConvertOf("cut.xml", Half(cr)),
                 {"cut.xml", "not well-formed XML"}, {"out.yaml"}});
    r.push_back({"CommonRoadVersion2018b",
                 ConvertOf("old.xml", Replace(cr, "\"2020a\"", "\"2018b\"")),
                 {"old.xml", "2018b"}, {"out.yaml"}});
    r.push_back({"CommonRoadUnknownObstacleType",
                 ConvertOf("type.xml", Replace(cr, "<type>car</type>", "<type>spaceship</type>")),
                 {"type.xml", "dynamicObstacle 5", "spaceship"}, {"out.yaml"}});
    r.push_back({"CommonRoadDuplicateId",
                 ConvertOf("dup.xml", Replace(cr, "planningProblem id=\"9\"", "planningProblem id=\"5\"")),
                 {"dup.xml", "id 5 is already used"}, {"out.yaml"}});
    r.push_back({"CommonRoadNanCoordinate",
                 ConvertOf("nan.xml", Replace(cr, "<x>10.5</x>", "<x>nan</x>")),
                 {"nan.xml", "dynamicObstacle 5", "'nan' is not a finite number"}, {"out.yaml"}});
    r.push_back({"CommonRoadNegativeLength",
                 ConvertOf("neg.xml", Replace(cr, "<length>4.5</length>", "<length>-4.5</length>")),
                 {"neg.xml", "dynamicObstacle 5", "length"}, {"out.yaml"}});
    r.push_back({"CommonRoadTimeStepTwice",
                 ConvertOf("time.xml", Replace(cr, "<time><exact>2</exact></time>",
                                               "<time><exact>1</exact></time>")),
                 {"time.xml", "dynamicObstacle 5", "time step 1"}, {"out.yaml"}});
    r.push_back({"CommonRoadNoPlanningProblem",
                 ConvertOf("noproblem.xml",
                           cr.substr(0, cr.find("  <planningProblem")) + "</commonRoad>\n"),
                 {"noproblem.xml", "<planningProblem>"}, {"out.yaml"}});
    r.push_back({"CommonRoadZeroTimeStepSize",
                 ConvertOf("step.xml", Replace(cr, "timeStepSize=\"0.1\"", "timeStepSize=\"0\"")),
                 {"step.xml", "timeStepSize"}, {"out.yaml"}});

    // --- checkpoints ----------------------------------------------------------------------
    r.push_back({"CheckpointEmptyFile", PredictWithModel([](const std::string& dir) {
                   WriteFile(dir + "/empty.pt", "");
                   return dir + "/empty.pt";
                 }), {"empty.pt", "not a readable checkpoint"}, {"p.json"}});
    r.push_back({"CheckpointBinaryFile", PredictWithModel([](const std::string& dir) {
                   WriteFile(dir + "/binary.pt", kBinary);
                   return dir + "/binary.pt";
                 }), {"binary.pt", "not a readable checkpoint"}, {"p.json"}});
    r.push_back({"CheckpointTruncated", PredictWithModel([](const std::string& dir) {
                   const std::string bytes = ReadFile(MatchInformerCheckpoint(dir));
                   WriteFile(dir + "/cut.pt", Half(bytes));
                   return dir + "/cut.pt";
                 }), {"cut.pt", "not a readable checkpoint"}, {"p.json"}});
    r.push_back({"CheckpointOfPlainTensor", PredictWithModel([](const std::string& dir) {
                   torch::save(torch::ones({2}), dir + "/tensor.pt");
                   return dir + "/tensor.pt";
                 }), {"tensor.pt", "not an occplan checkpoint"}, {"p.json"}});
    r.push_back({"CheckpointOfOtherPresetPlan",
                 [](const std::string& dir) {
                   return Args{"plan", "generated:straight:3", "--predictor", "matchinformer",
                               "--model", SceneInformerCheckpoint(dir), "--out", dir + "/plan.json"};
                 },
                 {"sceneinformer.pt", "holds a sceneinformer model"}, {"plan.json"}});
    r.push_back({"CheckpointOfOtherPresetSimulate",
                 [](const std::string& dir) {
                   return Args{"simulate", "generated:straight:3", "--predictor", "sceneinformer",
                               "--model", MatchInformerCheckpoint(dir), "--out", dir + "/e.json"};
                 },
                 {"matchinformer.pt", "holds a matchinformer model"}, {"e.json"}});
    r.push_back({"CheckpointOfOtherPresetRun",
                 [](const std::string& dir) {
                   fs::create_directories(dir + "/models");
                   Checkpoint("sceneinformer-small", dir + "/models/matchinformer-small.pt");
                   return Args{"run", "--layout", "straight", "--predictors", "matchinformer",
                               "--models", dir + "/models", "--duration", "0.2", "--out",
                               dir + "/out"};
                 },
                 {"matchinformer-small.pt", "holds a sceneinformer model"}, {"out"}});
    r.push_back({"CheckpointOfOtherPresetResume",
                 [](const std::string& dir) {
                   fs::create_directories(dir + "/run");
                   Checkpoint("sceneinformer-small", dir + "/run/checkpoint.pt");
                   return Args{"train", "--config", Config("matchinformer-small"), "--out",
                               dir + "/run", "--resume"};
                 },
                 {"run/checkpoint.pt", "configuration"}, {"run/config.yaml", "run/train_log.csv"}});
    r.push_back({"CheckpointEmptyEvaluate",
                 [](const std::string& dir) {
                   WriteFile(dir + "/empty.pt", "");
                   return Args{"evaluate", "--model", dir + "/empty.pt", "--samples", "2",
                               "--out", dir + "/ev"};
                 },
                 {"empty.pt", "not a readable checkpoint"}, {"ev"}});
    r.push_back({"CheckpointEmptyModelInfo",
                 [](const std::string& dir) {
                   WriteFile(dir + "/empty.pt", "");
                   return Args{"model", "info", dir + "/empty.pt"};
                 },
                 {"empty.pt", "not a readable checkpoint"}, {}});
    r.push_back({"CheckpointMissingResume",
                 Cli({"train", "--config", Config("matchinformer-small"), "--out", "@/run",
                      "--resume"}),
                 {"run/checkpoint.pt", "does not exist"}, {"run"}});

    // --- YAML configurations --------------------------------------------------------------
    r.push_back({"PlannerConfigBinary", PlanWithConfig(kBinary), {"c.yaml"}, {"plan.json"}});
    r.push_back({"PlannerConfigTruncated",
                 PlanWithConfig(planner.substr(0, planner.find("refiner: \"ipopt\"") + 13)),
                 {"c.yaml:"}, {"plan.json"}});
    r.push_back({"PlannerConfigUnknownKey",
                 PlanWithConfig(Replace(planner, "deadline_ms: 50", "deadlin_ms: 50")),
                 {"c.yaml", "deadlin_ms", "unknown key"}, {"plan.json"}});
    r.push_back({"PlannerConfigNanDeadline",
                 PlanWithConfig(Replace(planner, "deadline_ms: 50", "deadline_ms: .nan")),
                 {"c.yaml", "deadline_ms"}, {"plan.json"}});
    r.push_back({"PlannerConfigNegativeHorizon",
                 PlanWithConfig(Replace(planner, "horizon_s: 4", "horizon_s: -4")),
                 {"c.yaml", "horizon_s"}, {"plan.json"}});
    r.push_back({"PlannerConfigTextForNumber",
                 [planner](const std::string& dir) {
                   WriteFile(dir + "/c.yaml",
                             Replace(planner, "max_speed_mps: 15", "max_speed_mps: fast"));
                   return Args{"simulate", "generated:straight:3", "--predictor", "none",
                               "--config", dir + "/c.yaml", "--out", dir + "/e.json"};
                 },
                 {"c.yaml", "max_speed_mps", "fast"}, {"e.json"}});
    r.push_back({"PlannerConfigMissingCompare",
                 Cli({"compare", "--generated", "1", "--predictors", "none", "--config",
                      "@/none.yaml", "--out", "@/cmp"}),
                 {"none.yaml"}, {"cmp"}});
    r.push_back({"ModelConfigUnknownVariant",
                 TrainWithConfig(Replace(model, "variant: matchinformer", "variant: transformer")),
                 {"m.yaml", "transformer"}, {"run"}});
    r.push_back({"ModelConfigNegativeWidth",
                 TrainWithConfig(Replace(model, "d_model: 64", "d_model: -64")),
                 {"m.yaml", "d_model"}, {"run"}});
    r.push_back({"ModelConfigNanLearningRate",
                 TrainWithConfig(Replace(model, "lr_peak: 5.0e-4", "lr_peak: .nan")),
                 {"m.yaml", "lr_peak"}, {"run"}});
    r.push_back({"ModelConfigHeadsNotDividingWidth",
                 TrainWithConfig(Replace(model, "heads: 4", "heads: 3")), {"m.yaml", "heads"},
                 {"run"}});
    r.push_back({"ModelConfigEmptyFile", TrainWithConfig(""), {"m.yaml"}, {"run"}});
    r.push_back({"ModelConfigTruncatedModelInfo",
                 [model](const std::string& dir) {
                   const std::string cut = "agent_mlp_hidden: [128";
                   WriteFile(dir + "/cut.yaml", model.substr(0, model.find(cut) + cut.size()));
                   return Args{"model", "info", dir + "/cut.yaml"};
                 },
                 {"cut.yaml:"}, {}});

    // --- partial evaluations read by `occplan merge` --------------------------------------
    r.push_back({"PartialEmptyFile", MergeOf(""), {"partial.json", "not JSON"}, {"merged"}});
    r.push_back({"PartialBinaryFile", MergeOf(kBinary), {"partial.json", "not JSON"}, {"merged"}});
    r.push_back({"PartialTruncated", MergeOf(Half(partial)), {"partial.json", "not JSON"},
                 {"merged"}});
    r.push_back({"PartialNegativeCount",
                 MergeOf(Replace(partial, "\"confusion\": [[1, 0, 0, 3]]",
                                 "\"confusion\": [[1, -4, 0, 3]]")),
                 {"partial.json", ".batches[0].confusion[0]", "negative"}, {"merged"}});
    r.push_back({"PartialNegativeHiddenAgents",
                 MergeOf(Replace(partial, "\"hidden_agents\": 1", "\"hidden_agents\": -1")),
                 {"partial.json", ".batches[0].hidden_agents", "-1"}, {"merged"}});
    r.push_back({"PartialLevelOutOfRange",
                 MergeOf(Replace(partial, "\"levels\": [0.5]", "\"levels\": [1.5]")),
                 {"partial.json", ".levels", "1.5"}, {"merged"}});
    r.push_back({"PartialThresholdOutOfRange",
                 MergeOf(Replace(partial, "\"threshold\": 0.5", "\"threshold\": 2")),
                 {"partial.json", ".threshold", "2"}, {"merged"}});
    r.push_back({"PartialBatchOfUnknownModel",
                 MergeOf(Replace(partial, "\"model\": 0", "\"model\": 3")),
                 {"batch outside its part", "model 3"}, {"merged"}});
    r.push_back({"PartialShardIndexOutOfRange",
                 MergeOf(Replace(partial, "\"index\": 0", "\"index\": 1")),
                 {"partial.json", ".shard"}, {"merged"}});
    r.push_back({"PartialWrongType",
                 MergeOf(Replace(partial, "\"samples\": 2", "\"samples\": \"two\"")),
                 {"partial.json", ".samples", "wrong type"}, {"merged"}});
    r.push_back({"PartialGivenTwice",
                 [partial](const std::string& dir) {
                   fs::create_directories(dir + "/p");
                   WriteFile(dir + "/p/partial.json", partial);
                   return Args{"merge", dir + "/p", dir + "/p/partial.json", "--out",
                               dir + "/merged"};
                 },
                 {"given twice"}, {"merged"}});
    r.push_back({"PartialNotAPartial", MergeOf("{\"rows\": []}"),
                 {"partial.json", "not a partial result of occplan evaluate or compare"}, {"merged"}});

    // --- numeric flags out of range -------------------------------------------------------
    const auto info = [](Args flags) {
      Args a = {"scene", "info", "generated:straight:1"};
      a.insert(a.end(), flags.begin(), flags.end());
      return Cli(a);
    };
    r.push_back({"FlagInfoOcclusionLevelNan", info({"--occlusion-level", "nan"}),
                 {"occlusion_level", "nan"}, {}});
    r.push_back({"FlagRenderRangeInfinite",
                 Cli({"scene", "render", "generated:straight:1", "--range", "inf", "--out",
                      "@/s.png"}),
                 {"sensor_range_m", "inf"}, {"s.png"}});
    r.push_back({"FlagInfoSeedNegative", info({"--seed", "-1"}), {"--seed", "-1"}, {}});
    r.push_back({"FlagInfoSeedNotANumber", info({"--seed", "abc"}), {"--seed", "abc"}, {}});
    r.push_back({"FlagConvertRecordNegative",
                 [](const std::string& dir) {
                   return Args{"scene", "convert", WomdFile(dir, "one.tfrecord", {WomdScenario()}),
                               "--record", "-1", "--out", dir + "/out.yaml"};
                 },
                 {"--record", "-1"}, {"out.yaml"}});
    r.push_back({"FlagGenerateSeedNegative",
                 Cli({"scene", "generate", "--seed", "-3", "--out", "@/g.yaml"}),
                 {"--seed", "-3"}, {"g.yaml"}});
    r.push_back({"FlagRunSceneSeedNegative",
                 Cli({"run", "--scene-seed", "-1", "--predictors", "none", "--out", "@/out"}),
                 {"--scene-seed", "-1"}, {"out"}});
    r.push_back({"FlagRunSeedNegative",
                 Cli({"run", "--seed", "-2", "--predictors", "none", "--out", "@/out"}),
                 {"--seed", "-2"}, {"out"}});
    r.push_back({"FlagRunDurationNan",
                 Cli({"run", "--duration", "nan", "--predictors", "none", "--out", "@/out"}),
                 {"--duration", "nan"}, {"out"}});
    r.push_back({"FlagRunAgentsUnknown",
                 Cli({"run", "--agents", "bumper-cars", "--predictors", "none", "--out", "@/out"}),
                 {"--agents", "bumper-cars"}, {"out"}});
    r.push_back({"FlagRunOcclusionLevelNegative",
                 Cli({"run", "--occlusion-level", "-0.5", "--predictors", "none", "--out", "@/out"}),
                 {"occlusion_level", "-0.5"}, {"out"}});
    r.push_back({"FlagRunRangeZero",
                 Cli({"run", "--range", "0", "--predictors", "none", "--out", "@/out"}),
                 {"sensor_range_m", "0"}, {"out"}});
    r.push_back({"FlagPredictThresholdAboveOne",
                 [](const std::string& dir) {
                   return Args{"predict", "generated:straight:3", "--model",
                               MatchInformerCheckpoint(dir), "--threshold", "1.5", "--out",
                               dir + "/p.json"};
                 },
                 {"--threshold", "1.5"}, {"p.json"}});
    r.push_back({"FlagPredictThreadsZero",
                 [](const std::string& dir) {
                   return Args{"predict", "generated:straight:3", "--model",
                               MatchInformerCheckpoint(dir), "--threads", "0", "--out",
                               dir + "/p.json"};
                 },
                 {"--threads", "0"}, {"p.json"}});
    r.push_back({"FlagPlanDeadlineInfinite",
                 Cli({"plan", "generated:straight:3", "--predictor", "none", "--deadline-ms",
                      "inf", "--out", "@/plan.json"}),
                 {"--deadline-ms", "inf"}, {"plan.json"}});
    r.push_back({"FlagPlanRangeNegative",
                 Cli({"plan", "generated:straight:3", "--predictor", "none", "--range", "-5",
                      "--out", "@/plan.json"}),
                 {"sensor_range_m", "-5"}, {"plan.json"}});
    r.push_back({"FlagSimulateReplanEveryInfinite",
                 Cli({"simulate", "generated:straight:3", "--predictor", "none", "--replan-every",
                      "inf", "--out", "@/e.json"}),
                 {"--replan-every", "inf"}, {"e.json"}});
    r.push_back({"FlagSimulateDurationInfinite",
                 Cli({"simulate", "generated:straight:3", "--predictor", "none", "--duration",
                      "inf", "--out", "@/e.json"}),
                 {"--duration", "inf"}, {"e.json"}});
    r.push_back({"FlagSimulateAgentsUnknown",
                 Cli({"simulate", "generated:straight:3", "--predictor", "none", "--agents",
                      "bumper-cars", "--out", "@/e.json"}),
                 {"--agents", "bumper-cars"}, {"e.json"}});
    r.push_back({"FlagSimulateSeedNegative",
                 Cli({"simulate", "generated:straight:3", "--predictor", "none", "--seed", "-1",
                      "--out", "@/e.json"}),
                 {"--seed", "-1"}, {"e.json"}});
    const auto evaluate = [](Args flags) {
      return std::function<Args(const std::string&)>([flags](const std::string& dir) {
        Args a = {"evaluate", "--model", MatchInformerCheckpoint(dir), "--out", dir + "/ev"};
        a.insert(a.end(), flags.begin(), flags.end());
        return a;
      });
    };
    r.push_back({"FlagEvaluateSamplesNegative", evaluate({"--samples", "-3"}),
                 {"--samples", "-3"}, {"ev"}});
    r.push_back({"FlagEvaluateThresholdNegative", evaluate({"--samples", "2", "--threshold", "-0.1"}),
                 {"threshold", "-0.1"}, {"ev"}});
    r.push_back({"FlagEvaluateThreadsZero", evaluate({"--samples", "2", "--threads", "0"}),
                 {"--threads", "0"}, {"ev"}});
    r.push_back({"FlagEvaluateLevelNan", evaluate({"--samples", "2", "--levels", "0.5,nan"}),
                 {"occlusion level", "nan"}, {"ev"}});
    r.push_back({"FlagEvaluateShardBeyondCount", evaluate({"--samples", "2", "--shard", "2/2"}),
                 {"--shard", "2/2"}, {"ev"}});
    r.push_back({"FlagEvaluateSplitUnknown", evaluate({"--samples", "2", "--split", "train"}),
                 {"--split", "train"}, {"ev"}});
    const auto compare = [](Args flags) {
      Args a = {"compare", "--predictors", "none", "--out", "@/cmp"};
      a.insert(a.end(), flags.begin(), flags.end());
      return Cli(a);
    };
    r.push_back({"FlagCompareGeneratedNegative", compare({"--generated", "-2"}),
                 {"--generated", "-2"}, {"cmp"}});
    r.push_back({"FlagCompareSeedNegative", compare({"--generated", "1", "--seed", "-1"}),
                 {"--seed", "-1"}, {"cmp"}});
    r.push_back({"FlagCompareDurationNan", compare({"--generated", "1", "--duration", "nan"}),
                 {"--duration", "nan"}, {"cmp"}});
    r.push_back({"FlagCompareThreadsOverflow",
                 compare({"--generated", "1", "--threads", "99999999999"}),
                 {"--threads", "99999999999"}, {"cmp"}});
    r.push_back({"FlagCompareOcclusionLevelNan",
                 compare({"--generated", "1", "--occlusion-level", "nan"}),
                 {"--occlusion-level", "nan"}, {"cmp"}});
    r.push_back({"FlagCompareLayoutUnknown", compare({"--generated", "1", "--layout", "maze"}),
                 {"--layout", "maze"}, {"cmp"}});
    const auto train = [](Args flags) {
      Args a = {"train", "--config", Config("matchinformer-small"), "--out", "@/run"};
      a.insert(a.end(), flags.begin(), flags.end());
      return Cli(a);
    };
    r.push_back({"FlagTrainStepsZero", train({"--steps", "0"}), {"--steps", "0"}, {"run"}});
    r.push_back({"FlagTrainStopAtNegative", train({"--stop-at", "-1"}), {"--stop-at", "-1"},
                 {"run"}});
    r.push_back({"FlagTrainThreadsZero", train({"--threads", "0"}), {"--threads", "0"}, {"run"}});
    r.push_back({"FlagTrainSeedNegative", train({"--seed", "-7"}), {"--seed", "-7"}, {"run"}});
    r.push_back({"FlagTrainValidationSamplesNegative", train({"--validation-samples", "-1"}),
                 {"--validation-samples", "-1"}, {"run"}});
    r.push_back({"FlagTrainDistTimeoutZero", train({"--dist-timeout", "0"}),
                 {"--dist-timeout", "0"}, {"run"}});
    r.push_back({"FlagTrainWorldSizeZero", train({"--world-size", "0"}), {"--world-size 0"},
                 {"run"}});
    r.push_back({"FlagTrainMasterPortOutOfRange", train({"--master", "127.0.0.1:70000"}),
                 {"--master", "70000"}, {"run"}});

    // --- contradictory flags --------------------------------------------------------------
    r.push_back({"ContradictionRankNotBelowWorldSize", train({"--world-size", "2", "--rank", "2"}),
                 {"--rank 2", "--world-size 2"}, {"run"}});
    r.push_back({"ContradictionUnknownDevice", train({"--device", "tpu"}), {"--device tpu"},
                 {"run"}});
    r.push_back({"ContradictionRecordOfYamlInput",
                 [spec](const std::string& dir) {
                   WriteFile(dir + "/s.yaml", spec);
                   return Args{"scene", "convert", dir + "/s.yaml", "--record", "2", "--out",
                               dir + "/out.yaml"};
                 },
                 {"--record", "s.yaml"}, {"out.yaml"}});
    r.push_back({"ContradictionGlobalFrameOfGeneratedInput",
                 Cli({"scene", "render", "generated:straight:1", "--global-frame", "--out",
                      "@/s.png"}),
                 {"--global-frame", "generated:straight:1"}, {"s.png"}});
    r.push_back({"ContradictionAllRecordsOfYamlInput",
                 [spec](const std::string& dir) {
                   WriteFile(dir + "/s.yaml", spec);
                   return Args{"scene", "convert", dir + "/s.yaml", "--all-records", "--out",
                               dir + "/out.tfrecord"};
                 },
                 {"--all-records"}, {"out.tfrecord"}});
    r.push_back({"MissingPlanOut",
                 Cli({"plan", "generated:straight:3", "--predictor", "none", "--picture",
                      "@/plan.png"}),
                 {"--out"}, {"plan.png"}});
    // An output file in a directory that does not exist: refused before the episode runs.
    r.push_back({"OutputDirectoryMissingSimulate",
                 Cli({"simulate", "generated:straight:3", "--predictor", "none", "--duration",
                      "1", "--out", "@/no-such-dir/episode.json"}),
                 {"no-such-dir", "does not exist"}, {"no-such-dir"}});
    r.push_back({"OutputDirectoryMissingPlanPicture",
                 Cli({"plan", "generated:straight:3", "--predictor", "none", "--out",
                      "@/plan.json", "--picture", "@/no-such-dir/plan.png"}),
                 {"no-such-dir/plan.png", "does not exist"}, {"plan.json", "no-such-dir"}});
    return r;
  }();
  return rows;
}

class BadInputCatalogueTest : public ::testing::TestWithParam<Row> {};

/// Paths under `dir` whose file name holds ".tmp" (a temporary file left behind).
std::vector<std::string> TemporaryFiles(const std::string& dir) {
  std::vector<std::string> found;
  for (const auto& entry : fs::recursive_directory_iterator(dir))
    if (entry.path().filename().string().find(".tmp") != std::string::npos)
      found.push_back(entry.path().string());
  return found;
}

TEST_P(BadInputCatalogueTest, OneLineErrorNoSignalNoOutput) {
  const Row& row = GetParam();
  const std::string dir = testing::TempDir();
  const std::vector<std::string> args = row.command(dir);
  const testing::CliResult run = RunCli(args);
  std::string line = run.err;
  if (!line.empty() && line.back() == '\n') line.pop_back();
  RecordProperty("error", line);
  EXPECT_NE(run.exit_code, 0) << "accepted: " << run.out;
  EXPECT_LT(run.exit_code, 128) << "killed by signal " << run.exit_code - 128;
  EXPECT_FALSE(line.empty()) << "no message";
  EXPECT_EQ(line.find('\n'), std::string::npos) << "more than one line:\n" << run.err;
  for (const std::string& text : row.expected)
    EXPECT_THAT(line, ::testing::HasSubstr(text)) << "the message does not name '" << text << "'";
  for (const std::string& output : row.outputs)
    EXPECT_FALSE(fs::exists(dir + "/" + output)) << output << " was left behind";
  EXPECT_THAT(TemporaryFiles(dir), ::testing::IsEmpty());
}

INSTANTIATE_TEST_SUITE_P(Catalogue, BadInputCatalogueTest, ::testing::ValuesIn(Rows()),
                         [](const ::testing::TestParamInfo<Row>& row) { return row.param.name; });

// The valid inputs the rows start from are accepted, so that each row fails for its own defect.
TEST(BadInputCatalogueBaseTest, TheUnbrokenInputsAreAccepted) {
  const std::string dir = testing::TempDir();
  WriteFile(dir + "/spec.yaml", kSpec);
  WriteFile(dir + "/scene.yaml", kExplicitScene);
  WriteFile(dir + "/scene.xml", kCommonRoad);
  WomdFile(dir, "scene.tfrecord", {WomdScenario()});
  for (const char* file : {"spec.yaml", "scene.yaml", "scene.xml", "scene.tfrecord"}) {
    const testing::CliResult r =
        RunCli({"scene", "convert", dir + "/" + file, "--out", dir + "/" + file + ".out.yaml"});
    EXPECT_EQ(r.exit_code, 0) << file << ": " << r.err;
  }
  testing::CliResult r = RunCli({"simulate", dir + "/scene.yaml", "--predictor", "none", "--out",
                                 dir + "/e.json"});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  fs::create_directories(dir + "/p");
  WriteFile(dir + "/p/partial.json", kPartial);
  r = RunCli({"merge", dir + "/p", "--out", dir + "/merged"});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  WriteFile(dir + "/c.yaml", ReadFile(Config("planner")));
  r = RunCli({"plan", "generated:straight:3", "--predictor", "none", "--config", dir + "/c.yaml",
              "--out", dir + "/plan.json"});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  r = RunCli({"predict", "generated:straight:3", "--model", MatchInformerCheckpoint(dir), "--out",
              dir + "/p.json"});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  r = RunCli({"plan", "generated:straight:3", "--predictor", "sceneinformer", "--model",
              SceneInformerCheckpoint(dir), "--refiner", "none", "--out", dir + "/plan2.json"});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_GE(Rows().size(), 60u);
}

}  // namespace
}  // namespace occplan

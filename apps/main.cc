// occplan: the command-line tool. Every command prints --help; every error is one line on
// stderr and a non-zero exit.
#include <fmt/format.h>
#include <CLI/CLI.hpp>

#include <unistd.h>

#include <atomic>
#include <csignal>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "occplan/perception/observation.h"
#include "occplan/render/picture.h"
#include "occplan/scenario/generator.h"
#include "occplan/scenario/io.h"
#include "occplan/scenario/layout.h"
#include "occplan/scene/atomic_file.h"
#include "occplan/womd/convert.h"
#include "occplan/womd/tfrecord.h"
#include "cli_common.h"
#include "evaluate_command.h"
#include "merge_command.h"
#include "plan_command.h"
#include "plan_picture.h"
#include "run_closed_loop.h"
#include "simulate_command.h"
#include "compare_command.h"
#include "predict_command.h"
#include "scene_input.h"
#include "train_command.h"

namespace occplan::cli {
namespace {

nlohmann::json SceneInfoJson(const Scene& scene, const Observation& obs,
                             const ObserveFlags& flags) {
  std::map<std::string, int> tracks_by_type, features_by_type;
  for (const char* name : {"vehicle", "pedestrian", "cyclist", "other"}) tracks_by_type[name] = 0;
  for (const Track& t : scene.tracks()) ++tracks_by_type[AgentTypeName(t.type)];
  for (const MapFeature& f : scene.map_features()) ++features_by_type[MapFeatureTypeName(f.type)];
  nlohmann::json j;
  j["scenario_id"] = scene.scenario_id();
  j["num_tracks"] = scene.tracks().size();
  j["tracks_by_type"] = tracks_by_type;
  j["map_features_by_type"] = features_by_type;
  j["sdc_index"] = scene.sdc_index();
  j["current_index"] = scene.current_index();
  j["num_steps"] = scene.num_steps();
  j["num_observed"] = obs.observed_agents.size();
  j["num_hidden"] = obs.hidden_agents.size();
  j["num_anchors"] = obs.anchors.size();
  j["num_grid_anchors"] = obs.num_grid_anchors;
  j["focal_occluder"] = obs.focal_occluder;
  j["num_occluding_agents"] = obs.occluding_tracks.size();
  j["occlusion_level"] = flags.occlusion_level;
  j["seed"] = flags.seed;
  j["sensor_range_m"] = flags.sensor_range_m;
  nlohmann::json hidden = nlohmann::json::array();
  for (const HiddenAgent& h : obs.hidden_agents) {
    const Track& t = scene.track(h.track_index);
    hidden.push_back({{"track_index", h.track_index},
                      {"id", t.id},
                      {"type", AgentTypeName(t.type)},
                      {"label_anchor", h.label_anchor}});
  }
  j["hidden_agents"] = hidden;
  return j;
}

void PrintInfoText(const nlohmann::json& j) {
  std::printf("scenario      %s\n", j["scenario_id"].get<std::string>().c_str());
  std::printf("tracks        %d (", j["num_tracks"].get<int>());
  bool first = true;
  for (const auto& [type, n] : j["tracks_by_type"].items()) {
    std::printf("%s%s %d", first ? "" : ", ", type.c_str(), n.get<int>());
    first = false;
  }
  std::printf(")\nmap features  ");
  first = true;
  for (const auto& [type, n] : j["map_features_by_type"].items()) {
    std::printf("%s%s %d", first ? "" : ", ", type.c_str(), n.get<int>());
    first = false;
  }
  std::printf("\nsteps         %d, current index %d, ego track %d\n", j["num_steps"].get<int>(),
              j["current_index"].get<int>(), j["sdc_index"].get<int>());
  std::printf("at level %.2f: %d observed, %d hidden, %d anchors (%d grid)\n",
              j["occlusion_level"].get<double>(), j["num_observed"].get<int>(),
              j["num_hidden"].get<int>(), j["num_anchors"].get<int>(),
              j["num_grid_anchors"].get<int>());
}

void RenderScene(const Scene& scene, const Observation& obs, const std::string& path) {
  RenderOptions options;
  options.title = fmt::format("{}  —  {} observed, {} hidden", scene.scenario_id(),
                              obs.observed_agents.size(), obs.hidden_agents.size());
  MakeScenePicture(scene, &obs, options).Save(path);
}

int Main(int argc, char** argv) {
  CLI::App app{
      "occplan: occlusion-aware motion planning with non-redundant hidden-agent prediction"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "occplan 0.1.0");
  // Usage errors are one line too, like every other error.
  app.failure_message([](const CLI::App*, const CLI::Error& e) {
    std::string message = e.what();
    for (char& c : message)
      if (c == '\n') c = ' ';
    return "occplan: error: " + message + " (run with --help for more information)\n";
  });

  // occplan run: the main job on the built-in default.
  CLI::App* run = app.add_subcommand(
      "run",
      "The main job: generate a scene, ray-cast it from the ego, draw it, and drive it closed "
      "loop with each predictor (planner load side by side, pictures)");
  std::string run_layout = "random", run_out = "out", run_predictors = "matchinformer,sceneinformer";
  RunClosedLoopFlags run_loop;
  std::uint64_t run_scene_seed = 1;
  ObserveFlags run_flags;
  run->add_option("--layout", run_layout,
                  "straight, t-junction, intersection, parking-lot or random")
      ->capture_default_str();
  run->add_option("--scene-seed", run_scene_seed, "Seed of the generated scene")
      ->capture_default_str()
      ->check(kNonNegative);
  run_flags.AddTo(run);
  run->add_option("--out", run_out, "Output directory")->capture_default_str();
  run->add_option("--predictors", run_predictors,
                  "Closed-loop predictors, comma-separated (the first one's re-plans are drawn); "
                  "'' for none")
      ->capture_default_str();
  run->add_option("--models", run_loop.models_dir,
                  "Directory of the learned predictors' NAME-small.pt checkpoints")
      ->capture_default_str();
  run->add_option("--duration", run_loop.duration_s,
                  "Seconds to simulate (0: the whole logged future)")
      ->capture_default_str();
  run->add_option("--agents", run_loop.agents, kAgentsHelp)->capture_default_str();

  CLI::App* scene_cmd = app.add_subcommand("scene", "Generate, inspect and draw scenes");
  scene_cmd->require_subcommand(1);

  CLI::App* generate =
      scene_cmd->add_subcommand("generate", "Write a generated scene as a scenario file");
  std::string gen_layout = "random", gen_out;
  std::uint64_t gen_seed = 0;
  generate
      ->add_option("--layout", gen_layout,
                   "straight, t-junction, intersection, parking-lot or random")
      ->capture_default_str();
  generate->add_option("--seed", gen_seed, "Generator seed (same seed, same scene)")
      ->capture_default_str()
      ->check(kNonNegative);
  generate->add_option("--out", gen_out, "Output scenario file (.yaml)")->required();

  CLI::App* info =
      scene_cmd->add_subcommand("info", "Summarise a scene and what the ego sees of it");
  std::string info_input;
  bool info_json = false;
  ObserveFlags info_flags;
  InputFlags info_input_flags;
  info->add_option("INPUT", info_input, kInputHelp)->required();
  info_input_flags.AddTo(info);
  info_flags.AddTo(info);
  info->add_flag("--json", info_json, "Print one JSON object");

  CLI::App* render = scene_cmd->add_subcommand("render", "Draw a scene, its occlusion and anchors");
  std::string render_input, render_out;
  ObserveFlags render_flags;
  InputFlags render_input_flags;
  render->add_option("INPUT", render_input, kInputHelp)->required();
  render_input_flags.AddTo(render);
  render_flags.AddTo(render);
  render->add_option("--out", render_out, "Output picture (.png or .svg)")->required();

  CLI::App* convert = scene_cmd->add_subcommand(
      "convert", "Convert a scene between formats: explicit scenario YAML or a WOMD TFRecord");
  std::string convert_input, convert_out;
  InputFlags convert_input_flags;
  convert->add_option("INPUT", convert_input, kInputHelp)->required();
  convert_input_flags.AddTo(convert);
  convert->add_option("--out", convert_out, "Output file (.yaml or .tfrecord)")->required();
  bool convert_all = false;
  convert->add_flag("--all-records", convert_all,
                    "WOMD input to .tfrecord output: convert every record (streamed), not one");

  std::function<int()> train_handler, predict_handler, plan_handler, simulate_handler,
      compare_handler;
  AddTrainCommand(app, &train_handler);
  AddPredictCommand(app, &predict_handler);
  AddModelCommand(app, &predict_handler);
  AddEvaluateCommand(app, &predict_handler);
  AddMergeCommand(app, &predict_handler);
  AddPlanCommand(app, &plan_handler);
  AddSimulateCommand(app, &simulate_handler);
  AddCompareCommand(app, &compare_handler);

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }

  if (train_handler) return train_handler();
  if (predict_handler) return predict_handler();
  if (plan_handler) return plan_handler();
  if (simulate_handler) return simulate_handler();
  if (compare_handler) return compare_handler();
  if (*run) {
    const ObservationOptions options = run_flags.ToOptions();
    run_loop.predictors = SplitComma(run_predictors);
    run_loop.occlusion_level = run_flags.occlusion_level;
    run_loop.seed = run_flags.seed;
    run_loop.sensor_range_m = run_flags.sensor_range_m;
    CheckRunClosedLoopFlags(run_loop);
    GeneratorOptions gen;
    if (run_layout != "random") gen.layout = ParseLayoutKind(run_layout);
    const ScenarioSpec spec = GenerateScenarioSpec(gen, run_scene_seed);
    const Scene scene = CompileScenario(spec);
    const Observation obs = Observe(scene, options, run_flags.seed);
    std::filesystem::create_directories(run_out);
    SaveScenarioSpecYaml(spec, run_out + "/scene.yaml");
    RenderScene(scene, obs, run_out + "/scene.png");
    const nlohmann::json j = SceneInfoJson(scene, obs, run_flags);
    WriteFileAtomically(run_out + "/info.json", j.dump(2) + "\n");
    PrintInfoText(j);
    std::printf("wrote %s/scene.yaml, %s/scene.png, %s/info.json\n", run_out.c_str(),
                run_out.c_str(), run_out.c_str());
    const std::vector<std::string> written = RunClosedLoop(scene, run_loop, run_out);
    if (!written.empty()) std::printf("wrote %s\n", JoinNames(written).c_str());
    return 0;
  }
  if (*generate) {
    CheckOutputFile(gen_out, {".yaml", ".yml"});
    GeneratorOptions gen;
    if (gen_layout != "random") gen.layout = ParseLayoutKind(gen_layout);
    const ScenarioSpec spec = GenerateScenarioSpec(gen, gen_seed);
    CompileScenario(spec);  // a spec that does not compile is never written
    SaveScenarioSpecYaml(spec, gen_out);
    std::printf("wrote %s (%s, %zu agents)\n", gen_out.c_str(), spec.name.c_str(),
                spec.agents.size() + 1);
    return 0;
  }
  if (*info) {
    const ObservationOptions options = info_flags.ToOptions();
    const Scene scene = LoadSceneInput(info_input, info_input_flags.options);
    const Observation obs = Observe(scene, options, info_flags.seed);
    const nlohmann::json j = SceneInfoJson(scene, obs, info_flags);
    if (info_json)
      std::printf("%s\n", j.dump(2).c_str());
    else
      PrintInfoText(j);
    return 0;
  }
  if (*render) {
    CheckOutputFile(render_out, {".png", ".svg"});
    const ObservationOptions options = render_flags.ToOptions();
    const Scene scene = LoadSceneInput(render_input, render_input_flags.options);
    const Observation obs = Observe(scene, options, render_flags.seed);
    RenderScene(scene, obs, render_out);
    std::printf("wrote %s\n", render_out.c_str());
    return 0;
  }
  if (*convert) {
    CheckOutputFile(convert_out, {".yaml", ".yml", ".tfrecord"});
    if (convert_all) {
      if (!IsWomdInput(convert_input) || LowerExtension(convert_out) != ".tfrecord")
        throw std::runtime_error("--all-records needs a WOMD input and a .tfrecord output");
      TfRecordWriter writer(convert_out);
      WomdConvertOptions womd;
      womd.frame = convert_input_flags.options.global_frame
                       ? WomdConvertOptions::Frame::kGlobal
                       : WomdConvertOptions::Frame::kEgoCentred;
      std::int64_t index = 0;
      ForEachWomdScene(convert_input, convert_input_flags.options, [&](const std::string& record) {
        const Scene scene =
            ScenarioToScene(record, womd, convert_input + " record " + std::to_string(index++));
        writer.Write(SceneToScenario(scene));
      });
      writer.Close();
      std::printf("wrote %s (%lld scenes)\n", convert_out.c_str(),
                  static_cast<long long>(writer.records_written()));
      return 0;
    }
    const Scene scene = LoadSceneInput(convert_input, convert_input_flags.options);
    if (LowerExtension(convert_out) == ".tfrecord")
      SaveWomdScenes({scene}, convert_out);
    else
      SaveSceneYaml(scene, convert_out);
    std::printf("wrote %s (%s, %zu tracks)\n", convert_out.c_str(), scene.scenario_id().c_str(),
                scene.tracks().size());
    return 0;
  }
  return 0;
}

}  // namespace
}  // namespace occplan::cli

namespace {

/// Set when Main has returned or thrown: an exit() before that came from inside a library.
std::atomic<bool> main_finished{false};

/// A library that ends the process with exit() while a command runs (MUMPS's sequential
/// MPI_ABORT calls Fortran STOP, whose status is 0) would report success with the command's
/// outputs missing: such an exit becomes a one-line error and status 70.
void RefuseEarlyExit() {
  if (main_finished.load()) return;
  static const char message[] =
      "occplan: error: a library ended the process before the command finished (its outputs "
      "are missing or stale)\n";
  (void)!::write(2, message, sizeof message - 1);
  ::_exit(70);
}

}  // namespace

int main(int argc, char** argv) {
  std::atexit(RefuseEarlyExit);
  // A write to a closed socket or pipe fails with EPIPE instead of killing the process: a
  // training peer that dies mid-collective becomes the one-line error of docs/distributed.md
  // (c10d and Gloo write to their sockets without MSG_NOSIGNAL in places; Python, their usual
  // host, ignores SIGPIPE too), and `occplan compare ... | head` still writes its results.
  std::signal(SIGPIPE, SIG_IGN);
  struct Finished {
    ~Finished() { main_finished.store(true); }
  } finished;
  try {
    return occplan::cli::Main(argc, argv);
  } catch (const std::exception& e) {
    std::string message = e.what();
    for (char& c : message)
      if (c == '\n') c = ' ';
    std::fprintf(stderr, "occplan: error: %s\n", message.c_str());
    return 1;
  } catch (...) {
    std::fprintf(stderr, "occplan: error: unknown failure\n");
    return 1;
  }
}

// The occplan command line: each command works end to end, and every bad input gives one line
// on stderr, a non-zero exit, no signal and no output file.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <sys/wait.h>

#include <csignal>
#include <cstdlib>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "test_utils.h"

namespace occplan {
namespace {
namespace fs = std::filesystem;
using ::testing::HasSubstr;
using testing::RunCli;

void ExpectOneLineError(const testing::CliResult& r, const std::string& fragment) {
  EXPECT_NE(r.exit_code, 0);
  EXPECT_LT(r.exit_code, 128) << "killed by a signal";
  EXPECT_THAT(r.err, HasSubstr(fragment));
  // One line: a single trailing newline.
  ASSERT_FALSE(r.err.empty());
  EXPECT_EQ(r.err.find('\n'), r.err.size() - 1) << r.err;
}

TEST(CliTest, HelpOnEveryCommand) {
  for (const auto& args : std::vector<std::vector<std::string>>{
           {"--help"}, {"run", "--help"}, {"scene", "--help"}, {"scene", "generate", "--help"},
           {"scene", "info", "--help"}, {"scene", "render", "--help"}, {"scene", "convert", "--help"}}) {
    const auto r = RunCli(args);
    EXPECT_EQ(r.exit_code, 0) << args.back();
    EXPECT_THAT(r.out, HasSubstr("Usage")) << args.front();
  }
}

TEST(CliTest, GenerateInfoRenderRoundTrip) {
  const std::string dir = testing::TempDir();
  const std::string yaml = dir + "/scene.yaml";
  auto r = RunCli({"scene", "generate", "--layout", "t-junction", "--seed", "11", "--out", yaml});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  ASSERT_TRUE(fs::exists(yaml));

  r = RunCli({"scene", "info", yaml, "--occlusion-level", "0.5", "--seed", "3", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  for (const char* key : {"scenario_id", "num_tracks", "tracks_by_type", "map_features_by_type",
                          "sdc_index", "current_index", "num_steps", "num_observed", "num_hidden",
                          "num_anchors"})
    EXPECT_TRUE(j.contains(key)) << key;
  EXPECT_EQ(j["num_steps"], 91);
  EXPECT_EQ(j["current_index"], 10);
  EXPECT_EQ(j["scenario_id"], "gen-t-junction-11");
  int by_type = 0;
  for (const auto& [type, n] : j["tracks_by_type"].items()) by_type += n.get<int>();
  EXPECT_EQ(by_type, j["num_tracks"].get<int>());
  EXPECT_LE(j["num_observed"].get<int>() + j["num_hidden"].get<int>(),
            j["num_tracks"].get<int>() - 1);
  EXPECT_GE(j["num_anchors"].get<int>(), j["num_observed"].get<int>());

  // The file and the generator give the same scene, hence the same info.
  const auto direct =
      RunCli({"scene", "info", "generated:t-junction:11", "--occlusion-level", "0.5", "--seed",
              "3", "--json"});
  ASSERT_EQ(direct.exit_code, 0) << direct.err;
  EXPECT_EQ(nlohmann::json::parse(direct.out), j);

  for (const char* ext : {".png", ".svg"}) {
    const std::string picture = dir + "/scene" + ext;
    r = RunCli({"scene", "render", yaml, "--out", picture});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_GT(fs::file_size(picture), 1000u);
  }
  EXPECT_EQ(testing::ReadFile(dir + "/scene.png").substr(1, 3), "PNG");
}

TEST(CliTest, SeedFixesTheOcclusionDraw) {
  const auto a = RunCli({"scene", "info", "generated:straight:5", "--occlusion-level", "0.5",
                         "--seed", "9", "--json"});
  const auto b = RunCli({"scene", "info", "generated:straight:5", "--occlusion-level", "0.5",
                         "--seed", "9", "--json"});
  ASSERT_EQ(a.exit_code, 0) << a.err;
  EXPECT_EQ(a.out, b.out);
}

TEST(CliTest, RunWritesPictureSceneAndInfo) {
  const std::string dir = testing::TempDir() + "/out";
  const auto r = RunCli({"run", "--layout", "straight", "--scene-seed", "4", "--out", dir,
                         "--predictors", "none,oracle", "--duration", "1"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  for (const char* f : {"scene.yaml", "scene.png", "info.json", "episode-none.json",
                        "episode-none.png", "episode-oracle.json", "episode-oracle.png",
                        "frames-none/index.html", "frames-none/frame_000.png", "load.md"})
    EXPECT_TRUE(fs::exists(dir + "/" + f)) << f;
  EXPECT_FALSE(fs::exists(dir + "/frames-oracle")) << "only the first predictor's frames";
  EXPECT_NO_THROW(nlohmann::json::parse(testing::ReadFile(dir + "/info.json")));
  const nlohmann::json episode = nlohmann::json::parse(testing::ReadFile(dir + "/episode-oracle.json"));
  EXPECT_EQ(episode["predictor"], "oracle");
  EXPECT_EQ(episode["agents"], "replay");
  EXPECT_NEAR(episode["duration_s"].get<double>(), 1.0, 1e-9);
  EXPECT_NE(testing::ReadFile(dir + "/load.md").find("True agents: replay."), std::string::npos);
  // The printed load table has one row per predictor, in order.
  const std::size_t none_row = r.out.find("| none |"), oracle_row = r.out.find("| oracle |");
  ASSERT_NE(none_row, std::string::npos) << r.out;
  ASSERT_NE(oracle_row, std::string::npos) << r.out;
  EXPECT_LT(none_row, oracle_row);
}

TEST(CliTest, RunChecksItsClosedLoopFlagsBeforeWritingAnything) {
  const std::string dir = testing::TempDir() + "/run-bad";
  ExpectOneLineError(RunCli({"run", "--out", dir, "--predictors", "psychic"}),
                     "--predictors: 'psychic' is unknown");
  ExpectOneLineError(
      RunCli({"run", "--out", dir, "--predictors", "matchinformer", "--models", dir + "/none"}),
      "needs " + dir + "/none/matchinformer-small.pt");
  ExpectOneLineError(RunCli({"run", "--out", dir, "--predictors", "none", "--duration", "-1"}),
                     "--duration -1 must be >= 0");
  ExpectOneLineError(RunCli({"run", "--out", dir, "--predictors", "none", "--agents", "psychic"}),
                     "--agents: agent behaviour 'psychic' is unknown");
  EXPECT_FALSE(fs::exists(dir));
}

TEST(CliTest, CompareGeneratesScenesOfOneLayout) {
  const std::string dir = testing::TempDir() + "/cmp-layout";
  const auto r = RunCli({"compare", "--generated", "2", "--seed", "5", "--layout", "parking-lot",
                         "--predictors", "none", "--duration", "0.4", "--out", dir});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(testing::ReadFile(dir + "/compare.json"));
  ASSERT_EQ(j["episodes"].size(), 2u);
  EXPECT_EQ(j["episodes"][0]["scenario"], "gen-parking-lot-5");
  EXPECT_EQ(j["episodes"][1]["scenario"], "gen-parking-lot-6");
  // The episode is the one `simulate` drives on generated:parking-lot:6 (generated:random:6 is a
  // straight street, so the same figures say the layout was forced).
  const auto sim = RunCli({"simulate", "generated:parking-lot:6", "--predictor", "none",
                           "--duration", "0.4", "--out", dir + "/episode.json"});
  ASSERT_EQ(sim.exit_code, 0) << sim.err;
  const auto episode = nlohmann::json::parse(testing::ReadFile(dir + "/episode.json"));
  EXPECT_EQ(episode["scenario_id"], "gen-parking-lot-6");
  EXPECT_DOUBLE_EQ(j["episodes"][1]["progress_m"].get<double>(),
                   episode["progress_m"].get<double>());
  EXPECT_DOUBLE_EQ(j["episodes"][1]["min_distance_m"].get<double>(),
                   episode["min_distance_m"].get<double>());
  ExpectOneLineError(RunCli({"compare", "--generated", "1", "--layout", "roundabout",
                             "--predictors", "none", "--out", dir + "-bad"}),
                     "--layout: unknown layout kind 'roundabout'");
  EXPECT_FALSE(fs::exists(dir + "-bad"));
}

TEST(CliTest, AClosedOutputPipeDoesNotKillTheProcess) {
  // The reader closes its end at once; occplan, still starting, then writes its help into a pipe
  // nobody reads. With SIGPIPE at its default the shell would see 128 + 13.
  const std::string cmd = "bash -c '" + std::string(OCCPLAN_CLI) +
                          " --help | { exec 0<&-; sleep 1; }; exit ${PIPESTATUS[0]}'";
  const int status = std::system(cmd.c_str());
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_NE(WEXITSTATUS(status), 128 + SIGPIPE);
  EXPECT_EQ(WEXITSTATUS(status), 0);
}

TEST(CliTest, BadInputsGiveOneLineErrors) {
  const std::string dir = testing::TempDir();
  ExpectOneLineError(RunCli({"scene", "info", dir + "/missing.yaml"}), "missing.yaml: no such file");
  ExpectOneLineError(RunCli({"scene", "info", dir}), "unknown input format");
  ExpectOneLineError(RunCli({"scene", "info", dir + "/x.csv"}), "unknown input format '.csv'");
  ExpectOneLineError(RunCli({"scene", "info", "generated:roundabout:1"}), "roundabout");
  ExpectOneLineError(RunCli({"scene", "info", "generated:straight:-1"}), "seed '-1'");
  ExpectOneLineError(RunCli({"scene", "info", "generated:straight:1", "--occlusion-level", "1.5"}),
                     "occlusion_level");
  ExpectOneLineError(RunCli({"scene", "info", "generated:straight:1", "--range", "-5"}),
                     "sensor_range_m");
  ExpectOneLineError(RunCli({"scene", "render", "generated:straight:1", "--out", dir + "/a.jpg"}),
                     "unsupported output extension '.jpg'");
  EXPECT_FALSE(fs::exists(dir + "/a.jpg"));
  ExpectOneLineError(RunCli({"scene", "generate", "--layout", "maze", "--out", dir + "/g.yaml"}),
                     "maze");
  EXPECT_FALSE(fs::exists(dir + "/g.yaml"));
  ExpectOneLineError(RunCli({"scene", "render", "generated:straight:1", "--out",
                             dir + "/no/such/dir/a.png"}),
                     "a.png");
  testing::WriteFile(dir + "/garbage.yaml", std::string("\x01\x02\xff\xfe: [", 7));
  ExpectOneLineError(RunCli({"scene", "info", dir + "/garbage.yaml"}), "garbage.yaml");
  testing::WriteFile(dir + "/empty.yaml", "");
  ExpectOneLineError(RunCli({"scene", "info", dir + "/empty.yaml"}), "empty.yaml");
  // Usage errors come from the argument parser and exit non-zero too.
  const auto r = RunCli({"scene", "info"});
  EXPECT_NE(r.exit_code, 0);
  EXPECT_LT(r.exit_code, 128);
  const auto unknown = RunCli({"fly"});
  EXPECT_NE(unknown.exit_code, 0);
}

TEST(CliTest, ReadsWomdAndCommonRoadByExtension) {
  OCCPLAN_REQUIRE_SHARED();
  const std::string data = testing::SharedDir() + "/data";
  auto r = RunCli({"scene", "info", data + "/womd/motion_data_one_scenario.tfrecord", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["scenario_id"], "637f20cafde22ff8");
  EXPECT_EQ(j["num_tracks"], 83);
  EXPECT_EQ(j["sdc_index"], 82);
  EXPECT_EQ(j["tracks_by_type"]["pedestrian"], 10);
  EXPECT_EQ(j["map_features_by_type"]["lane"], 199);

  r = RunCli({"scene", "info", data + "/commonroad/USA_US101-4_1_T-1.xml", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["num_tracks"], 23);  // 22 cars plus the ego made from the planning problem
  EXPECT_EQ(j["tracks_by_type"]["vehicle"], 23);

  // Every real sample renders (PNG and SVG).
  const std::string dir = testing::TempDir();
  for (const char* file :
       {"womd/motion_data_one_scenario.tfrecord", "womd/womd_scenario_input.tfrecord",
        "commonroad/FRA_Anglet-1_1_T-1.xml", "commonroad/USA_Peach-4_8_T-1.xml",
        "commonroad/USA_US101-4_1_T-1.xml"}) {
    for (const char* ext : {".png", ".svg"}) {
      const std::string out = dir + "/" + fs::path(file).stem().string() + ext;
      r = RunCli({"scene", "render", data + "/" + file, "--out", out});
      ASSERT_EQ(r.exit_code, 0) << file << ": " << r.err;
      EXPECT_GT(fs::file_size(out), 1000u) << out;
    }
  }

  ExpectOneLineError(
      RunCli({"scene", "info", data + "/womd/womd_scenario_input.tfrecord", "--record", "1"}),
      "record index 1 is out of range");
}

TEST(CliTest, ConvertRoundTripsThroughExplicitYamlAndTfRecord) {
  const std::string dir = testing::TempDir();
  const std::string input = "generated:intersection:21";
  auto r = RunCli({"scene", "convert", input, "--out", dir + "/scene.yaml"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto original = RunCli({"scene", "info", input, "--json"});
  const auto reloaded = RunCli({"scene", "info", dir + "/scene.yaml", "--json"});
  ASSERT_EQ(reloaded.exit_code, 0) << reloaded.err;
  EXPECT_EQ(nlohmann::json::parse(reloaded.out), nlohmann::json::parse(original.out))
      << "the explicit YAML form is exact";

  r = RunCli({"scene", "convert", dir + "/scene.yaml", "--out", dir + "/scene.tfrecord"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto womd = RunCli({"scene", "info", dir + "/scene.tfrecord", "--global-frame", "--json"});
  ASSERT_EQ(womd.exit_code, 0) << womd.err;
  const auto j = nlohmann::json::parse(womd.out);
  EXPECT_EQ(j["num_tracks"], nlohmann::json::parse(original.out)["num_tracks"]);
  EXPECT_EQ(j["scenario_id"], "gen-intersection-21");

  ExpectOneLineError(RunCli({"scene", "convert", input, "--out", dir + "/scene.json"}),
                     "unsupported output extension '.json'");
  EXPECT_FALSE(fs::exists(dir + "/scene.json"));
}

TEST(CliTest, SkipBadStepsOverDamagedShardsAndReportsTheCount) {
  const std::string dir = testing::TempDir();
  std::string records[3];
  for (int i = 0; i < 3; ++i) {
    const std::string path = dir + "/one" + std::to_string(i) + ".tfrecord";
    const auto r = RunCli({"scene", "convert", "generated:straight:" + std::to_string(30 + i),
                           "--out", path});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    records[i] = testing::ReadFile(path);
  }
  fs::create_directories(dir + "/shards");
  // a: two intact records; b: one intact record, then one cut in half; c: one intact record.
  testing::WriteFile(dir + "/shards/a.tfrecord", records[0] + records[1]);
  testing::WriteFile(dir + "/shards/b.tfrecord",
                     records[2] + records[0].substr(0, records[0].size() / 2));
  testing::WriteFile(dir + "/shards/c.tfrecord", records[1]);
  const std::string glob = dir + "/shards/*.tfrecord";

  auto r = RunCli({"scene", "info", glob, "--record", "3", "--json"});
  ExpectOneLineError(r, "b.tfrecord");
  r = RunCli({"scene", "info", glob, "--record", "3", "--skip-bad", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(nlohmann::json::parse(r.out)["scenario_id"], "gen-straight-31");  // c's record
  EXPECT_THAT(r.err, HasSubstr("skipped 1 damaged record"));

  r = RunCli({"scene", "convert", glob, "--skip-bad", "--all-records", "--out",
              dir + "/all.tfrecord"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("(4 scenes)"));
  r = RunCli({"scene", "info", dir + "/all.tfrecord", "--record", "2", "--json"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(nlohmann::json::parse(r.out)["scenario_id"], "gen-straight-32");
}

}  // namespace
}  // namespace occplan

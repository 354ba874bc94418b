// The evaluator: same samples for every model, thread-count invariance, clear errors.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "occplan/eval/evaluator.h"
#include "occplan/model/config.h"
#include "occplan/model/informer.h"
#include "occplan/render/picture.h"
#include "occplan/train/checkpoint.h"
#include "test_utils.h"

namespace occplan::eval {
namespace {

using ::testing::HasSubstr;

std::string FreshCheckpoint(const std::string& preset, const std::string& dir) {
  return testing::SaveFreshCheckpoint(preset, dir + "/" + preset + ".pt", 11);
}

EvaluationOptions Small() {
  EvaluationOptions o;
  o.levels = {0.5, 1.0};
  o.samples = 10;
  o.batch_size = 4;
  return o;
}

void ExpectSame(const LevelResult& a, const LevelResult& b) {
  ASSERT_EQ(a.confusion.size(), b.confusion.size());
  for (std::size_t k = 0; k < a.confusion.size(); ++k) {
    EXPECT_EQ(a.confusion[k].tp, b.confusion[k].tp);
    EXPECT_EQ(a.confusion[k].fp, b.confusion[k].fp);
    EXPECT_EQ(a.confusion[k].fn, b.confusion[k].fn);
    EXPECT_EQ(a.confusion[k].tn, b.confusion[k].tn);
  }
  EXPECT_EQ(a.positives, b.positives);
  EXPECT_EQ(a.duplicates, b.duplicates);
  EXPECT_EQ(a.ade_occluded_sum, b.ade_occluded_sum);  // bit for bit
  EXPECT_EQ(a.fde_observed_sum, b.fde_observed_sum);
  EXPECT_EQ(a.ade_observed_count, b.ade_observed_count);
}

TEST(EvaluatorTest, ResultsDoNotDependOnTheThreadCountAndModelsSeeTheSameSamples) {
  const std::string dir = testing::TempDir();
  const std::vector<std::string> models = {FreshCheckpoint("matchinformer-small", dir),
                                           FreshCheckpoint("sceneinformer-small", dir)};
  EvaluationOptions options = Small();
  const EvaluationResult one = Evaluate(models, options);
  options.threads = 3;
  std::int64_t last_done = 0;
  options.progress = [&](std::int64_t done, std::int64_t total) {
    EXPECT_GT(done, last_done);
    EXPECT_EQ(total, 2 * 2 * 10);
    last_done = done;
  };
  const EvaluationResult three = Evaluate(models, options);
  EXPECT_EQ(last_done, 40);
  ASSERT_EQ(one.rows.size(), 4u);
  ASSERT_EQ(three.rows.size(), 4u);
  for (std::size_t r = 0; r < one.rows.size(); ++r) ExpectSame(one.rows[r], three.rows[r]);

  EXPECT_EQ(one.models[0].name, "matchinformer-small");
  EXPECT_EQ(one.models[1].variant, "sceneinformer");
  EXPECT_GT(one.models[0].parameters, 0);
  // The same samples: the same number of hidden agents for both models at each level.
  for (int level = 0; level < 2; ++level) {
    const LevelResult& m = one.rows[level];
    const LevelResult& s = one.rows[2 + level];
    EXPECT_EQ(m.level, s.level);
    EXPECT_EQ(m.hidden_agents, s.hidden_agents);
    EXPECT_EQ(m.confusion_2m.tp + m.confusion_2m.fn, m.hidden_agents);
    EXPECT_GT(m.hidden_agents, 0);
    EXPECT_GT(m.ade_observed_count + m.ade_occluded_count, 0);
    EXPECT_TRUE(std::isfinite(m.MinAdeObserved()));
  }
}

void ExpectAllSame(const LevelResult& a, const LevelResult& b) {
  ExpectSame(a, b);
  EXPECT_EQ(a.model, b.model);
  EXPECT_EQ(a.level, b.level);
  EXPECT_EQ(a.samples, b.samples);
  EXPECT_EQ(a.hidden_agents, b.hidden_agents);
  EXPECT_EQ(a.confusion_2m.tp, b.confusion_2m.tp);
  EXPECT_EQ(a.confusion_2m.fp, b.confusion_2m.fp);
  EXPECT_EQ(a.ade_observed_sum, b.ade_observed_sum);
  EXPECT_EQ(a.fde_occluded_sum, b.fde_occluded_sum);
  EXPECT_EQ(a.ade_occluded_count, b.ade_occluded_count);
  EXPECT_EQ(a.fde_occluded_count, b.fde_occluded_count);
  EXPECT_EQ(a.fde_observed_count, b.fde_observed_count);
}

TEST(EvaluatorTest, ShardsMergeIntoExactlyTheWholeRun) {
  const std::string dir = testing::TempDir();
  const std::vector<std::string> models = {FreshCheckpoint("matchinformer-small", dir),
                                           FreshCheckpoint("sceneinformer-small", dir)};
  EvaluationOptions options = Small();  // 10 samples in batches of 4: batches 0, 1, 2
  const EvaluationResult whole = Evaluate(models, options);
  std::vector<PartialEvaluation> parts;
  for (int i : {2, 0, 1}) {  // in any order, through JSON
    options.shard = {i, 3};
    options.threads = i + 1;
    const PartialEvaluation part = EvaluatePartial(models, options);
    EXPECT_EQ(part.batches.size(), 2u * 2u * 1u);  // models × levels × its one batch
    parts.push_back(PartialEvaluationFromJson(PartialEvaluationToJson(part), "part.json"));
  }
  const EvaluationResult merged = MergeEvaluations(parts);
  ASSERT_EQ(merged.rows.size(), whole.rows.size());
  for (std::size_t r = 0; r < whole.rows.size(); ++r) ExpectAllSame(merged.rows[r], whole.rows[r]);
  EXPECT_EQ(merged.models[1].parameters, whole.models[1].parameters);

  // Two shards of another split: 10 samples, batches {0, 2} and {1}.
  options.shard = {0, 2};
  const PartialEvaluation even = EvaluatePartial(models, options);
  options.shard = {1, 2};
  const PartialEvaluation odd = EvaluatePartial(models, options);
  const EvaluationResult two = MergeEvaluations({odd, even});
  for (std::size_t r = 0; r < whole.rows.size(); ++r) ExpectAllSame(two.rows[r], whole.rows[r]);

  // What merge refuses, naming it.
  auto refused = [](const std::vector<PartialEvaluation>& p, const std::string& fragment) {
    try {
      MergeEvaluations(p);
      ADD_FAILURE() << "merged: " << fragment;
    } catch (const std::invalid_argument& e) {
      EXPECT_THAT(e.what(), HasSubstr(fragment));
    }
  };
  refused({even}, "shard 1/2 is missing");
  refused({even, even, odd}, "given twice");
  PartialEvaluation other = odd;
  other.samples = 12;
  refused({even, other}, "12 samples per level");
  other = odd;
  other.split = "validation";
  refused({even, other}, "validation split");
  other = odd;
  other.batches.pop_back();
  refused({even, other}, "is missing");
  other = odd;
  other.batches.push_back(other.batches.front());
  refused({even, other}, "duplicated");
  refused({parts[0], parts[1], parts[2], even}, "is not one of 3 shards");
  EXPECT_THROW(Evaluate(models, options), std::invalid_argument);  // a shard count of 2
  options.shard = {2, 2};
  EXPECT_THROW(EvaluatePartial(models, options), std::invalid_argument);
  // Malformed partial files name the file and the field.
  try {
    PartialEvaluationFromJson(R"({"kind": "occplan partial evaluation", "models": []})", "p.json");
    ADD_FAILURE();
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), HasSubstr("p.json: .models"));
  }
  EXPECT_THROW(PartialEvaluationFromJson("{}", "p.json"), std::invalid_argument);
  EXPECT_THROW(PartialEvaluationFromJson("not json", "p.json"), std::invalid_argument);
}

TEST(EvaluatorTest, BadOptionsAreClearErrors) {
  const std::string dir = testing::TempDir();
  EvaluationOptions options = Small();
  options.levels = {0.5, 1.5};
  try {
    Evaluate({dir + "/any.pt"}, options);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), HasSubstr("1.5"));
  }
  options = Small();
  options.samples = 0;
  EXPECT_THROW(Evaluate({dir + "/any.pt"}, options), std::invalid_argument);
  EXPECT_THROW(Evaluate({}, Small()), std::invalid_argument);
  try {
    Evaluate({dir + "/missing.pt"}, Small());
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_THAT(e.what(), HasSubstr("missing.pt"));
  }
}

TEST(EvaluateCliTest, ShardsAndMergeWriteTheWholeRunsRows) {
  const std::string dir = testing::TempDir() + "/shards";
  const std::string model = FreshCheckpoint("matchinformer-small", testing::TempDir());
  const std::vector<std::string> common = {"evaluate", "--model", model, "--levels", "0.5,1",
                                           "--samples", "20"};
  auto with = [&](std::vector<std::string> extra) {
    std::vector<std::string> args = common;
    args.insert(args.end(), extra.begin(), extra.end());
    return testing::RunCli(args);
  };
  auto r = with({"--out", dir + "/whole"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  for (const char* shard : {"0/2", "1/2"}) {
    r = with({"--shard", shard, "--out", dir + "/s" + std::string(1, shard[0])});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_FALSE(std::filesystem::exists(dir + "/s" + std::string(1, shard[0]) + "/results.json"));
  }
  r = testing::RunCli({"merge", dir + "/s1", dir + "/s0/partial.json", "--out", dir + "/merged"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto whole = nlohmann::json::parse(testing::ReadFile(dir + "/whole/results.json"));
  const auto merged = nlohmann::json::parse(testing::ReadFile(dir + "/merged/results.json"));
  EXPECT_EQ(merged["rows"], whole["rows"]);
  EXPECT_EQ(merged["models"], whole["models"]);
  EXPECT_EQ(merged["split"], whole["split"]);

  // One shard alone, a bad --shard, a file that is no partial: one-line errors, no results.
  r = testing::RunCli({"merge", dir + "/s0", "--out", dir + "/half"});
  EXPECT_NE(r.exit_code, 0);
  EXPECT_THAT(r.err, HasSubstr("shard 1/2 is missing"));
  EXPECT_EQ(r.err.find('\n'), r.err.size() - 1) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir + "/half/results.json"));
  for (const char* bad : {"2/2", "1", "a/b", "1/0", "0/2x"}) {
    r = with({"--shard", bad, "--out", dir + "/bad"});
    EXPECT_NE(r.exit_code, 0) << bad;
    EXPECT_THAT(r.err, HasSubstr("--shard")) << bad;
  }
  EXPECT_FALSE(std::filesystem::exists(dir + "/bad"));
  r = testing::RunCli({"merge", dir + "/whole/results.json", "--out", dir + "/m2"});
  EXPECT_NE(r.exit_code, 0);
  EXPECT_THAT(r.err, HasSubstr("not a partial result of occplan evaluate or compare"));
}

TEST(EvaluateCliTest, WritesTheDocumentedFilesAndRefusesBadLevels) {
  const std::string dir = testing::TempDir();
  const std::string model = FreshCheckpoint("matchinformer-small", dir);
  auto r = testing::RunCli(
      {"evaluate", "--model", model, "--levels", "0.5,1", "--samples", "4", "--out", dir + "/ev"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(testing::ReadFile(dir + "/ev/results.json"));
  ASSERT_EQ(j["models"].size(), 1u);
  EXPECT_EQ(j["models"][0]["name"], "matchinformer-small");
  EXPECT_GT(j["models"][0]["parameters"].get<std::int64_t>(), 0);
  ASSERT_EQ(j["rows"].size(), 2u);
  for (const char* key :
       {"model", "level", "samples", "mcc", "positives_per_hidden", "duplicates_per_hidden",
        "precision_2m", "sensitivity_2m", "specificity_2m", "f1_2m", "minade_occluded",
        "minade_observed", "minfde_occluded", "minfde_observed"})
    EXPECT_TRUE(j["rows"][0].contains(key)) << key;
  for (const char* d : {"0", "1", "2", "3", "4"}) EXPECT_TRUE(j["rows"][0]["mcc"].contains(d)) << d;
  EXPECT_NE(testing::ReadFile(dir + "/ev/results.md").find("MCC@2 m"), std::string::npos);
  EXPECT_NE(testing::ReadFile(dir + "/ev/results.csv").find("mcc_2m"), std::string::npos);
  for (const char* plot :
       {"mcc_2m_by_level.png", "mcc_by_distance.png", "positives_per_hidden.png"}) {
    const RasterImage image = DecodePng(testing::ReadFile(dir + "/ev/" + plot));
    EXPECT_EQ(image.width, 900) << plot;
    EXPECT_EQ(image.height, 520) << plot;
  }

  r = testing::RunCli({"evaluate", "--model", model, "--levels", "0.5,1.2", "--out", dir + "/bad"});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_THAT(r.err, HasSubstr("1.2"));
  EXPECT_EQ(r.err.find('\n'), r.err.size() - 1) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir + "/bad/results.json"));

  // The validation split is other scenes than the test split.
  r = testing::RunCli({"evaluate", "--model", model, "--levels", "0.5", "--samples", "4", "--split",
                       "validation", "--out", dir + "/val"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto v = nlohmann::json::parse(testing::ReadFile(dir + "/val/results.json"));
  EXPECT_EQ(v["split"], "validation");
  EXPECT_EQ(j["split"], "test");
  EXPECT_NE(v["rows"][0]["hidden_agents"], j["rows"][0]["hidden_agents"]);

  r = testing::RunCli({"evaluate", "--model", model, "--samples", "0", "--out", dir + "/zero"});
  EXPECT_NE(r.exit_code, 0);
  EXPECT_THAT(r.err, HasSubstr("--samples"));
  EXPECT_FALSE(std::filesystem::exists(dir + "/zero/results.json"));
  r = testing::RunCli({"evaluate", "--model", dir + "/nope.pt", "--out", dir + "/none"});
  EXPECT_NE(r.exit_code, 0);
  EXPECT_THAT(r.err, HasSubstr("nope.pt"));
}

}  // namespace
}  // namespace occplan::eval

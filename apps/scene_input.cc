#include "scene_input.h"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <stdexcept>

#include "occplan/commonroad/commonroad.h"
#include "occplan/scenario/generator.h"
#include "occplan/scenario/io.h"
#include "occplan/womd/convert.h"
#include "occplan/womd/tfrecord.h"

namespace occplan::cli {
namespace {

std::uint64_t ParseSeed(const std::string& text, const std::string& input) {
  if (text.empty() || text.find_first_not_of("0123456789") != std::string::npos || text.size() > 19)
    throw std::runtime_error(input + ": seed '" + text + "' is not a non-negative integer");
  return std::stoull(text);
}

/// Throws naming the flag when a WOMD-only option is set for an input that is not WOMD (it would
/// be ignored without a word).
void CheckNoWomdOptions(const std::string& input, const SceneInputOptions& options) {
  const char* flag = options.record != 0   ? "--record"
                     : options.global_frame ? "--global-frame"
                     : options.skip_bad     ? "--skip-bad"
                                            : nullptr;
  if (flag != nullptr)
    throw std::runtime_error(input + ": " + flag +
                             " applies to WOMD inputs (.tfrecord files and globs) only");
}

}  // namespace

std::string LowerExtension(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext;
}

bool IsWomdInput(const std::string& input) {
  return LowerExtension(input) == ".tfrecord" || (input.find_first_of("*?[") != std::string::npos &&
                                                  input.find(".tfrecord") != std::string::npos);
}

namespace {

WomdConvertOptions WomdOptions(const SceneInputOptions& options) {
  WomdConvertOptions womd;
  womd.frame = options.global_frame ? WomdConvertOptions::Frame::kGlobal
                                    : WomdConvertOptions::Frame::kEgoCentred;
  return womd;
}

void ReportSkipped(const TfRecordMultiReader& reader) {
  if (reader.records_skipped() == 0) return;
  std::fprintf(stderr, "occplan: skipped %lld damaged record(s); first: %s\n",
               static_cast<long long>(reader.records_skipped()),
               reader.damage().front().message.c_str());
}

}  // namespace

std::int64_t ForEachWomdScene(const std::string& input, const SceneInputOptions& options,
                              const std::function<void(const std::string& record)>& sink) {
  TfRecordMultiReader reader({input}, options.skip_bad);
  std::string record;
  std::int64_t count = 0;
  while (reader.Next(&record)) {
    sink(record);
    ++count;
  }
  ReportSkipped(reader);
  return count;
}

Scene LoadSceneInput(const std::string& input, const SceneInputOptions& options) {
  const std::string kGenerated = "generated:";
  if (input.rfind(kGenerated, 0) == 0) {
    const std::string rest = input.substr(kGenerated.size());
    const auto colon = rest.find(':');
    if (colon == std::string::npos)
      throw std::runtime_error(input + ": expected generated:LAYOUT:SEED");
    CheckNoWomdOptions(input, options);
    GeneratorOptions generator;
    const std::string layout = rest.substr(0, colon);
    if (layout != "random") generator.layout = ParseLayoutKind(layout);
    return GenerateScene(generator, ParseSeed(rest.substr(colon + 1), input));
  }
  namespace fs = std::filesystem;
  const bool is_glob = input.find_first_of("*?[") != std::string::npos;
  if (IsWomdInput(input) && (options.skip_bad || is_glob)) {
    // Shards, or damage to step over: stream the records up to the requested one.
    TfRecordMultiReader reader({input}, options.skip_bad);
    std::string record;
    for (std::int64_t index = 0; reader.Next(&record); ++index) {
      if (index < options.record) continue;
      ReportSkipped(reader);
      return ScenarioToScene(
          record, WomdOptions(options),
          reader.current_file() + " record " + std::to_string(reader.current_record_index()));
    }
    ReportSkipped(reader);
    throw std::runtime_error(input + ": record index " + std::to_string(options.record) +
                             " is out of range: " + std::to_string(reader.records_read()) +
                             " intact record(s) read");
  }
  const std::string ext = LowerExtension(input);
  const bool known = ext == ".yaml" || ext == ".yml" || ext == ".tfrecord" || ext == ".xml";
  if (!known)
    throw std::runtime_error(input + ": unknown input format '" + ext +
                             "' (known: .yaml, .yml, .tfrecord, .xml, generated:LAYOUT:SEED)");
  if (ext != ".tfrecord") CheckNoWomdOptions(input, options);
  std::error_code ec;
  if (!fs::exists(input, ec)) throw std::runtime_error(input + ": no such file");
  if (fs::is_directory(input, ec)) throw std::runtime_error(input + ": is a directory, not a file");
  if (ext == ".tfrecord") return LoadWomdScene(input, options.record, WomdOptions(options));
  if (ext == ".xml") return LoadCommonRoadScene(input, CommonRoadOptions{});
  return LoadSceneFile(input);
}

}  // namespace occplan::cli

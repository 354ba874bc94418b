#include "scene_input.h"

#include <algorithm>
#include <filesystem>
#include <stdexcept>

#include "occplan/commonroad/commonroad.h"
#include "occplan/scenario/generator.h"
#include "occplan/scenario/io.h"
#include "occplan/womd/convert.h"

namespace occplan::cli {
namespace {

std::uint64_t ParseSeed(const std::string& text, const std::string& input) {
  if (text.empty() || text.find_first_not_of("0123456789") != std::string::npos ||
      text.size() > 19)
    throw std::runtime_error(input + ": seed '" + text + "' is not a non-negative integer");
  return std::stoull(text);
}

}  // namespace

std::string LowerExtension(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext;
}

Scene LoadSceneInput(const std::string& input, const SceneInputOptions& options) {
  const std::string kGenerated = "generated:";
  if (input.rfind(kGenerated, 0) == 0) {
    const std::string rest = input.substr(kGenerated.size());
    const auto colon = rest.find(':');
    if (colon == std::string::npos)
      throw std::runtime_error(input + ": expected generated:LAYOUT:SEED");
    GeneratorOptions generator;
    const std::string layout = rest.substr(0, colon);
    if (layout != "random") generator.layout = ParseLayoutKind(layout);
    return GenerateScene(generator, ParseSeed(rest.substr(colon + 1), input));
  }
  namespace fs = std::filesystem;
  const std::string ext = LowerExtension(input);
  const bool known = ext == ".yaml" || ext == ".yml" || ext == ".tfrecord" || ext == ".xml";
  if (!known)
    throw std::runtime_error(input + ": unknown input format '" + ext +
                             "' (known: .yaml, .yml, .tfrecord, .xml, generated:LAYOUT:SEED)");
  std::error_code ec;
  if (!fs::exists(input, ec)) throw std::runtime_error(input + ": no such file");
  if (fs::is_directory(input, ec)) throw std::runtime_error(input + ": is a directory, not a file");
  if (ext == ".tfrecord") {
    WomdConvertOptions womd;
    womd.frame = options.global_frame ? WomdConvertOptions::Frame::kGlobal
                                      : WomdConvertOptions::Frame::kEgoCentred;
    return LoadWomdScene(input, options.record, womd);
  }
  if (ext == ".xml") return LoadCommonRoadScene(input, CommonRoadOptions{});
  return LoadSceneFile(input);
}

}  // namespace occplan::cli

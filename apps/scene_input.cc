#include "scene_input.h"

#include <algorithm>
#include <filesystem>
#include <stdexcept>

#include "occplan/scenario/generator.h"
#include "occplan/scenario/io.h"

namespace occplan::cli {
namespace {

std::string Lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}

std::uint64_t ParseSeed(const std::string& text, const std::string& input) {
  if (text.empty() || text.find_first_not_of("0123456789") != std::string::npos ||
      text.size() > 19)
    throw std::runtime_error(input + ": seed '" + text + "' is not a non-negative integer");
  return std::stoull(text);
}

}  // namespace

Scene LoadSceneInput(const std::string& input) {
  const std::string kGenerated = "generated:";
  if (input.rfind(kGenerated, 0) == 0) {
    const std::string rest = input.substr(kGenerated.size());
    const auto colon = rest.find(':');
    if (colon == std::string::npos)
      throw std::runtime_error(input + ": expected generated:LAYOUT:SEED");
    GeneratorOptions options;
    const std::string layout = rest.substr(0, colon);
    if (layout != "random") options.layout = ParseLayoutKind(layout);
    return GenerateScene(options, ParseSeed(rest.substr(colon + 1), input));
  }
  namespace fs = std::filesystem;
  const std::string ext = Lower(fs::path(input).extension().string());
  if (ext == ".yaml" || ext == ".yml") {
    std::error_code ec;
    if (!fs::exists(input, ec)) throw std::runtime_error(input + ": no such file");
    if (fs::is_directory(input, ec)) throw std::runtime_error(input + ": is a directory, not a file");
    return LoadSceneFile(input);
  }
  throw std::runtime_error(input + ": unknown input format '" + ext +
                           "' (known: .yaml, .yml, generated:LAYOUT:SEED)");
}

}  // namespace occplan::cli

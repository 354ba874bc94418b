#include "merge_command.h"

#include <nlohmann/json.hpp>

#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "compare_command.h"
#include "evaluate_command.h"

namespace occplan::cli {

CLI::App* AddMergeCommand(CLI::App& app, std::function<int()>* handler) {
  auto inputs = std::make_shared<std::vector<std::string>>();
  auto out_dir = std::make_shared<std::string>();
  CLI::App* cmd = app.add_subcommand(
      "merge", "Combine the shards of an evaluation or a comparison (occplan evaluate|compare "
               "--shard I/N) into exactly the results one run gives");
  cmd->add_option("PARTS", *inputs, "Shard output directories (holding partial.json) or files")
      ->required();
  cmd->add_option("--out", *out_dir, "Output directory")->required();
  cmd->callback([inputs, out_dir, handler] {
    *handler = [inputs, out_dir] {
      std::vector<std::string> paths, texts;
      std::string command = "occplan merge", kind;
      for (const std::string& input : *inputs) {
        command += " " + input;
        const std::string path =
            std::filesystem::is_directory(input) ? input + "/partial.json" : input;
        std::ifstream file(path, std::ios::binary);
        if (!file) throw std::runtime_error(path + ": cannot be read");
        std::stringstream text;
        text << file.rdbuf();
        // The kind decides the reader; each reader then checks the whole file.
        nlohmann::json j;
        try {
          j = nlohmann::json::parse(text.str());
        } catch (const nlohmann::json::parse_error& e) {
          throw std::runtime_error(path + ": not JSON (" + e.what() + ")");
        }
        const std::string this_kind =
            j.is_object() && j.contains("kind") && j["kind"].is_string() ? j["kind"].get<std::string>()
                                                                         : "";
        if (this_kind != "occplan partial evaluation" && this_kind != "occplan partial comparison")
          throw std::runtime_error(path + ": not a partial result of occplan evaluate or compare "
                                          "--shard (kind is missing or other)");
        if (!kind.empty() && this_kind != kind)
          throw std::runtime_error(path + ": is a " + this_kind.substr(8) + ", the first part a " +
                                   kind.substr(8));
        kind = this_kind;
        paths.push_back(path);
        texts.push_back(text.str());
      }
      command += " --out " + *out_dir;
      return kind == "occplan partial comparison"
                 ? WriteMergedComparison(paths, texts, *out_dir, command)
                 : WriteMergedEvaluation(paths, texts, *out_dir, command);
    };
  });
  return cmd;
}

}  // namespace occplan::cli

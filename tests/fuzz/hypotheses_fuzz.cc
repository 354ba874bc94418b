// Fuzz target for the hypothesis-set reader: the input bytes are read as a JSON hypothesis set
// (HypothesisSetFromJson, the reader behind `occplan plan --hypotheses FILE`). A set that reads
// is valid (ValidateHypothesisSet), and is written back (HypothesisSetToJson) and re-read, which
// must give the same text again (the writer's doubles read back exactly). The library documents
// std::invalid_argument for every bad document; it is caught here. Anything else (a crash, a
// sanitizer report, any other exception escaping) is a bug.
//
// Seeds: tests/fuzz/corpus/hypotheses/ (small sets written by HypothesisSetToJson, and a few
// invalid documents).
// Built with -DOCCPLAN_FUZZ_STANDALONE_MAIN the file has its own main() that runs the target
// once per file named on the command line (to replay a corpus without libFuzzer).
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <stdexcept>
#include <string>

#include "occplan/predict/hypotheses.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  occplan::HypothesisSet set;
  try {
    set = occplan::HypothesisSetFromJson(text, "fuzz.json");
  } catch (const std::invalid_argument&) {
    return 0;  // Documented: not JSON, breaks the schema, or breaks a rule of the set.
  }
  occplan::ValidateHypothesisSet(set, "fuzz.json");  // Throws (and so fails) for a bad set.
  const std::string written = occplan::HypothesisSetToJson(set);
  const occplan::HypothesisSet back = occplan::HypothesisSetFromJson(written, "fuzz-written.json");
  if (occplan::HypothesisSetToJson(back) != written) std::abort();
  if (back.hypotheses.size() != set.hypotheses.size() || back.predictor != set.predictor ||
      back.scenario_id != set.scenario_id || back.current_step != set.current_step)
    std::abort();
  return 0;
}

#include "standalone_main.h"

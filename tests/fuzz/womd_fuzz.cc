// Fuzz target for the WOMD scene source: the input bytes are read as a TFRecord stream (from
// memory, no files), and every intact record is converted to a Scene in both frames; a Scene
// that converts is exported back and re-read. The library documents exactly two exception
// types for bad input, TfRecordError and WomdError; they are caught here. Anything else (a
// crash, a sanitizer report, any other exception escaping) is a bug.
//
// Seeds: tests/fuzz/corpus/womd/ (small TFRecord files written by TfRecordWriter).
// Built with -DOCCPLAN_FUZZ_STANDALONE_MAIN the file has its own main() that runs the target
// once per file named on the command line (to replay a corpus without libFuzzer).
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <sstream>
#include <string>

#include "occplan/womd/convert.h"
#include "occplan/womd/tfrecord.h"

namespace {

// Records per input: enough to reach the multi-record paths, few enough to stay fast.
constexpr int kMaxRecordsPerInput = 16;

void ConvertRecord(const std::string& record) {
  for (const auto frame : {occplan::WomdConvertOptions::Frame::kGlobal,
                           occplan::WomdConvertOptions::Frame::kEgoCentred}) {
    occplan::WomdConvertOptions options;
    options.frame = frame;
    try {
      const occplan::Scene scene = occplan::ScenarioToScene(record, options, "fuzz record");
      const std::string exported = occplan::SceneToScenario(scene);
      occplan::WomdConvertOptions global;
      global.frame = occplan::WomdConvertOptions::Frame::kGlobal;
      const occplan::Scene back = occplan::ScenarioToScene(exported, global, "fuzz export");
      // Export keeps every track and every map feature of a Scene read from WOMD.
      if (back.tracks().size() != scene.tracks().size() ||
          back.map_features().size() != scene.map_features().size())
        std::abort();
    } catch (const occplan::WomdError&) {
      // Documented: not a Scenario, or a Scenario that breaks the Scene model.
    }
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::istringstream in(std::string(reinterpret_cast<const char*>(data), size));
  try {
    occplan::TfRecordReader reader(in, "fuzz input");
    std::string record;
    for (int i = 0; i < kMaxRecordsPerInput && reader.Next(&record); ++i) ConvertRecord(record);
  } catch (const occplan::TfRecordError&) {
    // Documented: damaged framing.
  }
  // The raw bytes as one Scenario too, so the protobuf path is reached without valid framing.
  if (size < (1u << 16)) ConvertRecord(std::string(reinterpret_cast<const char*>(data), size));
  return 0;
}

#include "standalone_main.h"

// Tests of the checks a checkpoint's archive passes before LibTorch reads it
// (src/train/archive_framing.h): checkpoints occplan writes pass, and each kind of damage the
// fuzzer found LibTorch 1.13 unsafe on (tests/fuzz/checkpoint_fuzz.cc, docs/reliability.md) is
// refused with a one-line reason naming the file, instead of a crash, a leak or an allocation of
// gigabytes. Damage is made by editing a record of a fresh checkpoint and fixing its CRC-32, so
// that only the check under test fails.
#include <gtest/gtest.h>
#include <torch/torch.h>

#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "../src/train/archive_framing.h"
#include "occplan/model/config.h"
#include "occplan/model/informer.h"
#include "occplan/train/checkpoint.h"
#include "test_utils.h"

namespace occplan::train {
namespace {

std::uint64_t Le(const std::string& bytes, std::size_t at, int width) {
  std::uint64_t value = 0;
  for (int i = width - 1; i >= 0; --i)
    value = (value << 8) | static_cast<unsigned char>(bytes[at + static_cast<std::size_t>(i)]);
  return value;
}

/// A zip entry of an archive LibTorch wrote: its central directory header, data and size.
struct Entry {
  std::string name;
  std::size_t header = 0;
  std::size_t data = 0;
  std::size_t size = 0;
  bool stored = true;
};

/// The entries of `bytes`, found through the end-of-central-directory record.
std::vector<Entry> Entries(const std::string& bytes) {
  std::vector<Entry> entries;
  const std::size_t end = bytes.size() - 22;
  std::size_t at = Le(bytes, end + 16, 4);
  for (std::uint64_t i = 0, n = Le(bytes, end + 10, 2); i < n; ++i) {
    Entry e;
    e.header = at;
    e.name = bytes.substr(at + 46, Le(bytes, at + 28, 2));
    e.stored = Le(bytes, at + 10, 2) == 0;
    e.size = Le(bytes, at + 24, 4);
    const std::size_t local = Le(bytes, at + 42, 4);
    e.data = local + 30 + Le(bytes, local + 26, 2) + Le(bytes, local + 28, 2);
    entries.push_back(e);
    at += 46 + Le(bytes, at + 28, 2) + Le(bytes, at + 30, 2) + Le(bytes, at + 32, 2);
  }
  return entries;
}

/// A checkpoint of the tiny training network, after one AdamW step (so that it holds an
/// optimiser state), as bytes.
std::string FreshCheckpoint() {
  torch::manual_seed(3);
  const model::ModelConfig config = testing::TinyTrainingConfig();
  model::Informer network(config);
  torch::optim::AdamW optimizer(network->parameters(), torch::optim::AdamWOptions(1e-3));
  for (auto& p : network->parameters()) p.mutable_grad() = torch::ones_like(p);
  optimizer.step();
  const std::string path = testing::TempDir() + "/fresh.pt";
  SaveCheckpoint(path, config, network, &optimizer, {1, 2});
  return testing::ReadFile(path);
}

/// `bytes` with the first `from` in the stored record `record` replaced by `to` (same length)
/// and the record's CRC-32 in the central directory fixed. Fails the test when there is no such
/// record or text.
std::string Edited(std::string bytes, const std::string& record, const std::string& from,
                   const std::string& to) {
  EXPECT_EQ(from.size(), to.size());
  for (const Entry& e : Entries(bytes)) {
    if (e.name != record) continue;
    EXPECT_TRUE(e.stored) << record << " is not stored";
    const std::size_t found = bytes.substr(e.data, e.size).find(from);
    if (found == std::string::npos) {
      ADD_FAILURE() << "the text to edit is not in " << record;
      return bytes;
    }
    bytes.replace(e.data + found, to.size(), to);
    const std::uint32_t crc = Crc32(bytes.data() + e.data, e.size);
    for (int k = 0; k < 4; ++k)
      bytes[e.header + 16 + k] = static_cast<char>((crc >> (8 * k)) & 0xFF);
    return bytes;
  }
  ADD_FAILURE() << "no record " << record;
  return bytes;
}

/// The first stored code record of the archive that holds `line`.
std::string CodeRecordWith(const std::string& bytes, const std::string& line) {
  for (const Entry& e : Entries(bytes)) {
    if (e.stored && e.name.size() > 3 && e.name.substr(e.name.size() - 3) == ".py" &&
        bytes.substr(e.data, e.size).find(line) != std::string::npos)
      return e.name;
  }
  return "";
}

/// The message ReadCheckpointConfigFromBytes refuses `bytes` with ("" when it reads them).
std::string Refusal(const std::string& bytes) {
  try {
    ReadCheckpointConfigFromBytes(bytes, "damaged.pt");
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "";
}

void ExpectRefused(const std::string& bytes, const std::string& reason) {
  const std::string message = Refusal(bytes);
  EXPECT_EQ(message.rfind("checkpoint damaged.pt: not a readable checkpoint archive", 0), 0u)
      << message;
  EXPECT_NE(message.find(reason), std::string::npos) << message;
  EXPECT_EQ(message.find('\n'), std::string::npos) << message;
}

TEST(CheckpointArchiveTest, CheckpointsOccplanWritesPass) {
  const std::string bytes = FreshCheckpoint();
  EXPECT_NO_THROW(CheckArchiveFraming(bytes));
  EXPECT_EQ(Refusal(bytes), "");
  for (const char* shipped : {"matchinformer-small", "sceneinformer-small"}) {
    const std::string model =
        testing::ReadFile(testing::SourceDir() + "/models/" + shipped + ".pt");
    ASSERT_FALSE(model.empty()) << shipped;
    EXPECT_NO_THROW(CheckArchiveFraming(model)) << shipped;
  }
}

TEST(CheckpointArchiveTest, DamagedZipFramingIsRefused) {
  const std::string bytes = FreshCheckpoint();
  const std::vector<Entry> entries = Entries(bytes);
  ASSERT_GT(entries.size(), 2u);
  // Truncated: LibTorch 1.13 leaked its zip reader's state on such a file.
  ExpectRefused(bytes.substr(0, 12000), "no zip end-of-central-directory record");
  ExpectRefused(bytes.substr(0, bytes.size() - 1), "no zip end-of-central-directory record");
  ExpectRefused("garbage", "too short for a zip archive");
  // A flipped byte in a tensor: LibTorch 1.13 checks no CRC-32 and would load the damage.
  std::string flipped = bytes;
  ASSERT_GT(entries[0].size, 100u);
  flipped[entries[0].data + 50] = static_cast<char>(flipped[entries[0].data + 50] ^ 0x40);
  ExpectRefused(flipped, "CRC-32 mismatch");
  // A record claiming 2 GiB: LibTorch allocates what a record claims.
  std::string huge = bytes;
  for (std::size_t k : {20, 21, 22, 23, 24, 25, 26, 27}) huge[entries[0].header + k] = '\x7f';
  ExpectRefused(huge, "runs into the central directory");
}

TEST(CheckpointArchiveTest, DamagedPicklesAreRefused) {
  const std::string bytes = FreshCheckpoint();
  // A memo index of 2^31 - 1: LibTorch grew its memo to it (32 GiB).
  ExpectRefused(Edited(bytes, "archive/data.pkl", "format_versionq\x01K\x01X",
                       "format_versionr\xff\xff\xff\x7f"),
                "memo index 2147483647 skips past");
  // The generator state's storage claims one item more than its record holds.
  ExpectRefused(Edited(bytes, "archive/data.pkl", "cpuq\x0bM\xc0\x13t", "cpuq\x0bM\xc1\x13t"),
                "larger than its record");
  // A stride of 2 over the generator state's 5056 bytes: the view reaches past its storage.
  ExpectRefused(Edited(bytes, "archive/data.pkl", "(M\xc0\x13t(K\x01t", "(M\xc0\x13t(K\x02t"),
                "reaches past its storage");
  // TUPLE2 with one value on the stack (the first opcodes after PROTO become BININT1 0, TUPLE2).
  ExpectRefused(Edited(bytes, "archive/data.pkl", std::string("c__torch__\nModule\nq\x00", 20),
                       std::string("K\x00\x86.", 4) + std::string(16, 'N')),
                "opcode needs 2 values");
  // A global LibTorch would resolve to code occplan's checkpoints never hold.
  ExpectRefused(
      Edited(bytes, "archive/data.pkl", "collections\nOrderedDict\n", "torch._tensor\n_rebuild_\n"),
      "is not one occplan's checkpoints use");
}

TEST(CheckpointArchiveTest, EditedClassRecordsAreRefused) {
  const std::string bytes = FreshCheckpoint();
  const std::string record = CodeRecordWith(bytes, "  __buffers__ = []");
  ASSERT_FALSE(record.empty()) << "no stored code record";
  // A class constant without a type: LibTorch 1.13's TorchScript compiler crashed on it.
  ExpectRefused(Edited(bytes, record, "  __buffers__ = []", "  __buffebs__ = []"),
                "is not an attribute declaration");
  ExpectRefused(Edited(bytes, record, "class Module(Module):", "class Module(Object):"),
                "is not an attribute declaration");
}

}  // namespace
}  // namespace occplan::train

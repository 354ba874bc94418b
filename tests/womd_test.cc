// Tests of the WOMD scene source: TFRecord framing (CRC-32C, damage, skip-bad, globs, the
// atomic writer), the Scenario conversion on the real samples in ../shared/data/womd/, both
// frames, and the Scene -> TFRecord -> Scene round trip.
//
// Expected values for the real samples were read independently of occplan's code: the record
// bytes were cut out of each file with dd (skip=12, count=<the uint64 length of the header>)
// and decoded with `protoc --decode_raw`, which knows no schema and prints each fixed64/fixed32
// field as its raw bit pattern. Those bit patterns are what the tests compare against.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <streambuf>

#include "protobuf_wire.h"
#include "occplan/scenario/generator.h"
#include "occplan/scene/geometry.h"
#include "occplan/womd/convert.h"
#include "occplan/womd/tfrecord.h"
#include "test_utils.h"

namespace occplan {
namespace {
namespace fs = std::filesystem;
using ::testing::HasSubstr;

double DoubleFromBits(std::uint64_t bits) {
  double v;
  std::memcpy(&v, &bits, sizeof v);
  return v;
}
double FloatFromBits(std::uint32_t bits) {
  float v;
  std::memcpy(&v, &bits, sizeof v);
  return v;
}

std::string SamplePath(const std::string& name) {
  return testing::SharedDir() + "/data/womd/" + name;
}
const char kOneScenario[] = "motion_data_one_scenario.tfrecord";
const char kQuirkyScenario[] = "womd_scenario_input.tfrecord";

WomdConvertOptions Global() {
  WomdConvertOptions o;
  o.frame = WomdConvertOptions::Frame::kGlobal;
  return o;
}

std::string ReadSingleRecord(const std::string& path) {
  TfRecordReader reader(path);
  std::string record;
  EXPECT_TRUE(reader.Next(&record));
  std::string extra;
  EXPECT_FALSE(reader.Next(&extra));
  return record;
}

// A bit-by-bit CRC-32C, a different algorithm from the library's slice-by-8 tables.
std::uint32_t BitwiseCrc32c(const std::string& s) {
  std::uint32_t crc = 0xFFFFFFFFu;
  for (unsigned char c : s) {
    crc ^= c;
    for (int k = 0; k < 8; ++k) crc = (crc >> 1) ^ (0x82F63B78u & (0u - (crc & 1u)));
  }
  return ~crc;
}

/// The message of the TfRecordError that `f` throws ("" when none).
template <typename F>
TfRecordError CatchTfRecordError(F&& f) {
  try {
    f();
  } catch (const TfRecordError& e) {
    return e;
  }
  ADD_FAILURE() << "no TfRecordError thrown";
  return TfRecordError("none", "", -2);
}

/// A stream buffer over a string that refuses to seek (like a pipe), so the reader cannot
/// know the stream size.
class NonSeekableBuffer : public std::streambuf {
 public:
  explicit NonSeekableBuffer(std::string data) : data_(std::move(data)) {
    setg(&data_[0], &data_[0], &data_[0] + data_.size());
  }

 private:
  std::string data_;
};

using testing::BytesField;
using testing::Key;
using testing::Varint;
using testing::DoubleField;
using testing::FloatField;
using testing::VarintField;

// A tiny scenario: 3 timestamps, current index 1, two tracks, one lane, one stop sign.
// `packed` writes timestamps and objects_of_interest packed; `reversed` writes every message's
// fields in reverse order (the elements of a repeated field keep theirs, as in real files).
// Unknown fields are always added (Scenario 3 empty, 12 varint, 99 fixed32).
std::string HandMadeScenario(bool packed, bool reversed, const std::string& id = "hand-made",
                             double last_timestamp = 0.2) {
  const auto join = [reversed](std::vector<std::string> parts) {
    if (reversed) std::reverse(parts.begin(), parts.end());
    std::string out;
    for (const auto& p : parts) out += p;
    return out;
  };
  const auto state = [&](double x, double y, float heading, bool valid) {
    if (!valid) return join({DoubleField(4, 1.5), VarintField(11, 0)});  // only z + valid
    return join({DoubleField(2, x), DoubleField(3, y), DoubleField(4, 0.25), FloatField(5, 4.5f),
                 FloatField(6, 2.0f), FloatField(7, 1.5f), FloatField(8, heading),
                 FloatField(9, 3.0f), FloatField(10, -0.5f), VarintField(11, 1)});
  };
  const std::string ego = join({VarintField(1, 7), VarintField(2, 1),
                                BytesField(3, state(10.0, 20.0, 0.5f, true)) +
                                    BytesField(3, state(11.0, 20.5, 0.5f, true)) +
                                    BytesField(3, state(12.0, 21.0, 0.5f, true))});
  // Track without object_type (TYPE_UNSET).
  const std::string other =
      join({VarintField(1, 9), BytesField(3, state(0, 0, 0, false)) +
                                   BytesField(3, state(30.0, 25.0, -1.0f, true)) +
                                   BytesField(3, state(31.0, 25.0, -1.0f, true))});
  const auto point = [&](double x, double y) {
    return join({DoubleField(1, x), DoubleField(2, y), DoubleField(3, -2.0)});
  };
  const std::string lane = join({DoubleField(1, 25.0), VarintField(2, 2),
                                 BytesField(8, point(0.0, 0.0)) + BytesField(8, point(50.0, 0.0)),
                                 BytesField(9, Varint(5) + Varint(6))});  // packed entry lanes
  const std::string stop_sign =
      join({VarintField(1, 3) + VarintField(1, 4), BytesField(2, point(48.0, -3.0))});
  std::vector<double> times = {0.0, 0.1, last_timestamp};
  std::vector<std::string> parts;
  if (packed) {
    std::string t;
    for (double v : times) t += DoubleField(1, v).substr(1);
    parts.push_back(BytesField(1, t));
    parts.push_back(BytesField(4, Varint(9) + Varint(7)));
  } else {
    std::string t;
    for (double v : times) t += DoubleField(1, v);
    parts.push_back(t);
    parts.push_back(VarintField(4, 9) + VarintField(4, 7));
  }
  parts.push_back(BytesField(2, ego) + BytesField(2, other));
  parts.push_back(BytesField(3, ""));  // unknown field seen in real files
  parts.push_back(BytesField(5, id));
  parts.push_back(VarintField(6, 0));
  parts.push_back(BytesField(7, BytesField(1, join({VarintField(1, 100), VarintField(2, 6)}))));
  parts.push_back(BytesField(8, join({VarintField(1, 100), BytesField(3, lane)})) +
                  BytesField(8, join({VarintField(1, 101), BytesField(7, stop_sign)})));
  parts.push_back(VarintField(10, 1));
  parts.push_back(BytesField(11, join({VarintField(1, 1), VarintField(2, 1)})));
  parts.push_back(VarintField(12, 5));
  parts.push_back(Key(99, 5) + std::string(4, '\x01'));
  return join(parts);
}

// =============================================================================================
// CRC-32C and framing.

TEST(WomdCrcTest, CheckValueAndAgreementWithBitwiseReference) {
  const std::string check = "123456789";
  EXPECT_EQ(Crc32c(check.data(), check.size()), 0xE3069283u);
  EXPECT_EQ(Crc32c("", 0), 0u);
  // Every length 0..40 and every split point: slice-by-8 equals the bitwise algorithm, and a
  // running CRC continued over two parts equals the one-shot CRC.
  std::string s;
  for (int i = 0; i < 40; ++i) s.push_back(static_cast<char>(i * 37 + 11));
  for (std::size_t n = 0; n <= s.size(); ++n) {
    const std::string part = s.substr(0, n);
    const std::uint32_t full = Crc32c(part.data(), part.size());
    EXPECT_EQ(full, BitwiseCrc32c(part)) << "length " << n;
    for (std::size_t cut = 0; cut <= n; ++cut)
      EXPECT_EQ(Crc32c(part.data() + cut, n - cut, Crc32c(part.data(), cut)), full);
  }
}

TEST(WomdCrcTest, MaskIsTheDocumentedRotationPlusDelta) {
  EXPECT_EQ(MaskCrc32c(0u), 0xa282ead8u);
  // 0x00008000 >> 15 = 1, << 17 = 0 (shifted out): mask = 1 + delta.
  EXPECT_EQ(MaskCrc32c(0x00008000u), 0xa282ead9u);
  // 1 << 17 = 0x20000.
  EXPECT_EQ(MaskCrc32c(1u), 0xa282ead8u + 0x20000u);
  for (std::uint32_t v : {0u, 1u, 0xE3069283u, 0xFFFFFFFFu, 0x12345678u})
    EXPECT_EQ(UnmaskCrc32c(MaskCrc32c(v)), v);
}

TEST(WomdFramingTest, EncoderReproducesARealFileByteForByte) {
  OCCPLAN_REQUIRE_SHARED();
  // The sample was framed by TensorFlow: equal bytes prove the header, both CRCs and the mask.
  const std::string file = testing::ReadFile(SamplePath(kOneScenario));
  ASSERT_EQ(file.size(), 952963u);
  const std::string record = ReadSingleRecord(SamplePath(kOneScenario));
  EXPECT_EQ(record.size(), 952947u);
  EXPECT_EQ(EncodeTfRecord(record), file);
}

TEST(WomdFramingTest, WriterRoundTripsRecordsAtomically) {
  const std::string dir = testing::TempDir();
  const std::string path = dir + "/out.tfrecord";
  const std::vector<std::string> records = {"first", "", std::string(3 << 20, 'x'),
                                            std::string("\0\1\2\xff", 4)};
  {
    TfRecordWriter writer(path);
    for (const auto& r : records) writer.Write(r);
    EXPECT_EQ(writer.records_written(), 4);
    EXPECT_FALSE(fs::exists(path)) << "the final file appears only on Close()";
    writer.Close();
    EXPECT_THROW(writer.Write("late"), TfRecordError);
  }
  TfRecordReader reader(path);
  std::string record;
  for (const auto& expected : records) {
    ASSERT_TRUE(reader.Next(&record));
    EXPECT_EQ(record, expected);
  }
  EXPECT_FALSE(reader.Next(&record));
  EXPECT_EQ(reader.records_read(), 4);
  EXPECT_EQ(reader.offset(), static_cast<std::int64_t>(fs::file_size(path)));
  // Exactly one file in the directory: no temporary left behind.
  EXPECT_EQ(std::distance(fs::directory_iterator(dir), fs::directory_iterator()), 1);
}

TEST(WomdFramingTest, AbandonedWriterLeavesTheOldFileUntouched) {
  const std::string dir = testing::TempDir();
  const std::string path = dir + "/keep.tfrecord";
  testing::WriteFile(path, EncodeTfRecord("old"));
  {
    TfRecordWriter writer(path);
    writer.Write("new");
  }  // destroyed without Close()
  EXPECT_EQ(testing::ReadFile(path), EncodeTfRecord("old"));
  EXPECT_EQ(std::distance(fs::directory_iterator(dir), fs::directory_iterator()), 1);
  EXPECT_THROW(TfRecordWriter(dir + "/no/such/dir/x.tfrecord"), TfRecordError);
}

// Three records of 10, 20 and 30 bytes: record 1 starts at 26, its data at 38, its footer at 58.
struct ThreeRecords {
  std::string bytes = EncodeTfRecord(std::string(10, 'a')) + EncodeTfRecord(std::string(20, 'b')) +
                      EncodeTfRecord(std::string(30, 'c'));
  static constexpr std::int64_t kRecord1 = 26;
  static constexpr std::int64_t kData1 = 38;
  static constexpr std::int64_t kFooter1 = 58;
};

/// Writes `bytes`, reads records until the error, checks record 0 came first, returns the error.
TfRecordError ReadDamaged(const std::string& bytes, const std::string& path) {
  testing::WriteFile(path, bytes);
  TfRecordReader reader(path);
  std::string record;
  EXPECT_TRUE(reader.Next(&record));
  EXPECT_EQ(record, std::string(10, 'a')) << "the record before the damage is returned first";
  TfRecordError error = CatchTfRecordError([&] { reader.Next(&record); });
  // The reader stays failed.
  EXPECT_THROW(reader.Next(&record), TfRecordError);
  return error;
}

TEST(WomdFramingTest, CorruptLengthCrcNamesFileAndOffset) {
  const std::string path = testing::TempDir() + "/bad-length-crc.tfrecord";
  for (int byte : {8, 11, 0, 3}) {  // in the CRC, then in the length itself
    std::string bytes = ThreeRecords().bytes;
    bytes[ThreeRecords::kRecord1 + byte] ^= 0x40;
    const TfRecordError e = ReadDamaged(bytes, path);
    EXPECT_THAT(e.what(), HasSubstr(path));
    EXPECT_THAT(e.what(), HasSubstr("bad length CRC"));
    EXPECT_THAT(e.what(), HasSubstr("at byte 26"));
    EXPECT_EQ(e.file(), path);
    EXPECT_EQ(e.offset(), ThreeRecords::kRecord1);
  }
}

TEST(WomdFramingTest, CorruptDataCrcNamesFileAndOffset) {
  const std::string path = testing::TempDir() + "/bad-data-crc.tfrecord";
  for (std::int64_t at : {ThreeRecords::kData1, ThreeRecords::kData1 + 19, ThreeRecords::kFooter1,
                          ThreeRecords::kFooter1 + 3}) {
    std::string bytes = ThreeRecords().bytes;
    bytes[at] ^= 0x01;
    const TfRecordError e = ReadDamaged(bytes, path);
    EXPECT_THAT(e.what(), HasSubstr(path));
    EXPECT_THAT(e.what(), HasSubstr("bad data CRC"));
    EXPECT_THAT(e.what(), HasSubstr("at byte 38"));
    EXPECT_EQ(e.offset(), ThreeRecords::kData1);
  }
}

TEST(WomdFramingTest, TruncationInsideHeaderDataOrFooterNamesFileAndOffset) {
  const std::string path = testing::TempDir() + "/cut.tfrecord";
  struct Cut {
    std::int64_t size;
    const char* what;
    std::int64_t offset;
  };
  const Cut cuts[] = {
      {ThreeRecords::kRecord1 + 1, "truncated record header", ThreeRecords::kRecord1},
      {ThreeRecords::kRecord1 + 11, "truncated record header", ThreeRecords::kRecord1},
      {ThreeRecords::kData1, "truncated data", ThreeRecords::kData1},
      {ThreeRecords::kData1 + 7, "truncated data", ThreeRecords::kData1},
      {ThreeRecords::kFooter1, "truncated record footer", ThreeRecords::kFooter1},
      {ThreeRecords::kFooter1 + 3, "truncated record footer", ThreeRecords::kFooter1},
  };
  for (const Cut& cut : cuts) {
    const std::string bytes = ThreeRecords().bytes.substr(0, static_cast<std::size_t>(cut.size));
    const TfRecordError e = ReadDamaged(bytes, path);
    EXPECT_THAT(e.what(), HasSubstr(path)) << "cut at " << cut.size;
    EXPECT_THAT(e.what(), HasSubstr(cut.what)) << "cut at " << cut.size;
    EXPECT_THAT(e.what(), HasSubstr("at byte " + std::to_string(cut.offset)));
    EXPECT_EQ(e.offset(), cut.offset) << "cut at " << cut.size;
  }
  // A cut exactly between records is a clean end.
  testing::WriteFile(path, ThreeRecords().bytes.substr(0, ThreeRecords::kRecord1));
  TfRecordReader reader(path);
  std::string record;
  EXPECT_TRUE(reader.Next(&record));
  EXPECT_FALSE(reader.Next(&record));
}

TEST(WomdFramingTest, TruncationOfANonSeekableStreamIsDetectedToo) {
  for (std::int64_t cut :
       {ThreeRecords::kRecord1 + 5, ThreeRecords::kData1 + 7, ThreeRecords::kFooter1 + 2}) {
    NonSeekableBuffer buffer(ThreeRecords().bytes.substr(0, static_cast<std::size_t>(cut)));
    std::istream in(&buffer);
    TfRecordReader reader(in, "<pipe>");
    std::string record;
    EXPECT_TRUE(reader.Next(&record));
    const TfRecordError e = CatchTfRecordError([&] { reader.Next(&record); });
    EXPECT_THAT(e.what(), HasSubstr("<pipe>"));
    EXPECT_THAT(e.what(), HasSubstr("truncated"));
    EXPECT_GE(e.offset(), ThreeRecords::kRecord1);
  }
}

TEST(WomdFramingTest, LengthLargerThanTheRestOfTheFile) {
  // A well-formed header (its CRC matches) that announces a terabyte.
  std::string header(12, '\0');
  const std::uint64_t length = 1ull << 40;
  for (int i = 0; i < 8; ++i) header[i] = static_cast<char>((length >> (8 * i)) & 0xFF);
  const std::uint32_t masked = MaskCrc32c(Crc32c(header.data(), 8));
  for (int i = 0; i < 4; ++i) header[8 + i] = static_cast<char>((masked >> (8 * i)) & 0xFF);
  const std::string bytes = EncodeTfRecord(std::string(10, 'a')) + header + "some data";
  const std::string path = testing::TempDir() + "/huge.tfrecord";
  const TfRecordError e = ReadDamaged(bytes, path);
  EXPECT_THAT(e.what(), HasSubstr(path));
  EXPECT_THAT(e.what(), HasSubstr("larger than the rest of the file"));
  EXPECT_THAT(e.what(), HasSubstr(std::to_string(length)));
  EXPECT_EQ(e.offset(), ThreeRecords::kData1);
  // The same from a stream of unknown size: read in bounded chunks, reported as truncated.
  NonSeekableBuffer buffer(bytes);
  std::istream in(&buffer);
  TfRecordReader reader(in, "<pipe>");
  std::string record;
  EXPECT_TRUE(reader.Next(&record));
  const TfRecordError pipe_error = CatchTfRecordError([&] { reader.Next(&record); });
  EXPECT_THAT(pipe_error.what(), HasSubstr("truncated data"));
}

TEST(WomdFramingTest, StreamReaderReadsFromAnOffsetWithinAStream) {
  std::istringstream in("junk" + ThreeRecords().bytes);
  in.seekg(4);
  TfRecordReader reader(in, "<string>");
  std::string record;
  int n = 0;
  while (reader.Next(&record)) ++n;
  EXPECT_EQ(n, 3);
  EXPECT_EQ(record, std::string(30, 'c'));
}

TEST(WomdFramingTest, MissingFileIsAnError) {
  const TfRecordError e =
      CatchTfRecordError([] { TfRecordReader reader("/nonexistent/x.tfrecord"); });
  EXPECT_THAT(e.what(), HasSubstr("/nonexistent/x.tfrecord"));
  EXPECT_EQ(e.offset(), -1);
  const std::string dir = testing::TempDir();
  const TfRecordError dir_error = CatchTfRecordError([&] { TfRecordReader reader(dir); });
  EXPECT_THAT(dir_error.what(), HasSubstr("is a directory"));
}

TEST(WomdMultiReaderTest, SkipBadKeepsRecordsBeforeTheDamageAndCountsTheSkipped) {
  const std::string dir = testing::TempDir();
  testing::WriteFile(dir + "/a.tfrecord", EncodeTfRecord("a0") + EncodeTfRecord("a1"));
  std::string damaged = EncodeTfRecord("b0") + EncodeTfRecord("b1") + EncodeTfRecord("b2");
  damaged[18 + 12] ^= 0x20;  // first data byte of b1
  testing::WriteFile(dir + "/b.tfrecord", damaged);
  testing::WriteFile(dir + "/c.tfrecord", EncodeTfRecord("c0"));
  const std::vector<std::string> files = {dir + "/a.tfrecord", dir + "/b.tfrecord",
                                          dir + "/c.tfrecord"};

  TfRecordMultiReader skipping(files, /*skip_bad=*/true);
  std::vector<std::string> got;
  std::vector<std::int64_t> indices;
  std::string record;
  while (skipping.Next(&record)) {
    got.push_back(record);
    indices.push_back(skipping.current_record_index());
  }
  EXPECT_EQ(got, (std::vector<std::string>{"a0", "a1", "b0", "c0"}));
  EXPECT_EQ(indices, (std::vector<std::int64_t>{0, 1, 0, 0}));
  EXPECT_EQ(skipping.records_read(), 4);
  EXPECT_EQ(skipping.records_skipped(), 1);
  ASSERT_EQ(skipping.damage().size(), 1u);
  EXPECT_EQ(skipping.damage()[0].file, dir + "/b.tfrecord");
  EXPECT_EQ(skipping.damage()[0].records_kept, 1);
  EXPECT_EQ(skipping.damage()[0].offset, 18 + 12);
  EXPECT_THAT(skipping.damage()[0].message, HasSubstr("bad data CRC"));

  TfRecordMultiReader strict(files, /*skip_bad=*/false);
  got.clear();
  const TfRecordError e = CatchTfRecordError([&] {
    while (strict.Next(&record)) got.push_back(record);
  });
  EXPECT_EQ(got, (std::vector<std::string>{"a0", "a1", "b0"}));
  EXPECT_EQ(e.file(), dir + "/b.tfrecord");

  // A missing file is an error even when skipping damage.
  TfRecordMultiReader missing({dir + "/a.tfrecord", dir + "/zzz.tfrecord"}, true);
  EXPECT_TRUE(missing.Next(&record));
  EXPECT_TRUE(missing.Next(&record));
  EXPECT_THROW(missing.Next(&record), TfRecordError);
}

TEST(WomdMultiReaderTest, GlobExpandsInSortedOrder) {
  const std::string dir = testing::TempDir();
  for (const char* shard : {"2", "0", "1"})
    testing::WriteFile(dir + "/shard-0000" + shard + ".tfrecord",
                       EncodeTfRecord(std::string("s") + shard));
  testing::WriteFile(dir + "/other.tfrecord", EncodeTfRecord("other"));
  EXPECT_EQ(ExpandTfRecordPaths({dir + "/shard-*.tfrecord"}),
            (std::vector<std::string>{dir + "/shard-00000.tfrecord", dir + "/shard-00001.tfrecord",
                                      dir + "/shard-00002.tfrecord"}));
  // Entries keep their order; each glob is sorted within itself.
  TfRecordMultiReader reader({dir + "/other.tfrecord", dir + "/shard-0000[12].tfrecord"}, false);
  std::vector<std::string> got;
  std::string record;
  while (reader.Next(&record)) got.push_back(record);
  EXPECT_EQ(got, (std::vector<std::string>{"other", "s1", "s2"}));
  const TfRecordError e =
      CatchTfRecordError([&] { ExpandTfRecordPaths({dir + "/nothing-*.tfrecord"}); });
  EXPECT_THAT(e.what(), HasSubstr("nothing-*.tfrecord"));
  EXPECT_THAT(e.what(), HasSubstr("matches no file"));
}

// =============================================================================================
// Conversion of the real samples.

TEST(WomdSampleTest, OneScenarioHasEveryDocumentedFact) {
  OCCPLAN_REQUIRE_SHARED();
  const std::string path = SamplePath(kOneScenario);
  WomdConvertStats stats;
  const Scene scene = ScenarioToScene(ReadSingleRecord(path), Global(), path, &stats);

  EXPECT_EQ(scene.scenario_id(), "637f20cafde22ff8");
  ASSERT_EQ(scene.tracks().size(), 83u);
  int vehicles = 0, pedestrians = 0, cyclists = 0;
  for (const Track& t : scene.tracks()) {
    EXPECT_EQ(t.states.size(), 91u);
    vehicles += t.type == AgentType::kVehicle;
    pedestrians += t.type == AgentType::kPedestrian;
    cyclists += t.type == AgentType::kCyclist;
  }
  EXPECT_EQ(vehicles, 70);
  EXPECT_EQ(pedestrians, 10);
  EXPECT_EQ(cyclists, 3);
  EXPECT_EQ(scene.num_steps(), 91);
  EXPECT_EQ(scene.current_index(), 10);
  EXPECT_EQ(scene.sdc_index(), 82);
  EXPECT_EQ(scene.data().tracks_to_predict, (std::vector<int>{72, 43, 42}));
  EXPECT_TRUE(scene.data().objects_of_interest.empty());

  EXPECT_EQ(stats.map_features_read, 301);
  EXPECT_EQ(stats.lanes_read, 199);
  EXPECT_EQ(stats.road_lines_read, 59);
  EXPECT_EQ(stats.road_edges_read, 28);
  EXPECT_EQ(stats.stop_signs_read, 8);
  EXPECT_EQ(stats.crosswalks_read, 4);
  EXPECT_EQ(stats.speed_bumps_read, 3);
  EXPECT_EQ(stats.driveways_read, 0);
  // Road line 131 and lane 529 have a single polyline point (decode_raw): dropped, counted.
  EXPECT_EQ(stats.map_features_dropped, 0);
  EXPECT_TRUE(stats.dropped_map_feature_ids.empty());
  ASSERT_EQ(scene.map_features().size(), 301u);
  std::map<MapFeatureType, int> by_type;
  for (const MapFeature& f : scene.map_features()) ++by_type[f.type];
  EXPECT_EQ(by_type[MapFeatureType::kLaneCenter], 199);
  EXPECT_EQ(by_type[MapFeatureType::kRoadLine], 59);
  EXPECT_EQ(by_type[MapFeatureType::kRoadEdge], 28);
  EXPECT_EQ(by_type[MapFeatureType::kStopSign], 8);
  EXPECT_EQ(by_type[MapFeatureType::kCrosswalk], 4);
  EXPECT_EQ(by_type[MapFeatureType::kSpeedBump], 3);
  EXPECT_EQ(stats.dynamic_map_states_dropped, 91);
  EXPECT_EQ(stats.traffic_signal_states_dropped, 91 * 12);

  // Timestamps (bit patterns from decode_raw).
  EXPECT_EQ(scene.timestamps_s()[0], 0.0);
  EXPECT_EQ(scene.timestamps_s()[1], DoubleFromBits(0x3fb99ae924f227d0));
  EXPECT_EQ(scene.timestamps_s()[10], DoubleFromBits(0x3ff0000a7c5ac472));
  EXPECT_EQ(scene.timestamps_s()[90], DoubleFromBits(0x402200053e2d6239));

  // The SDC (track 82, id 2406) at the current step.
  const Track& sdc = scene.ego();
  EXPECT_EQ(sdc.id, 2406);
  EXPECT_EQ(sdc.type, AgentType::kVehicle);
  const AgentState& now = sdc.states[10];
  EXPECT_TRUE(now.valid);
  EXPECT_EQ(now.x, DoubleFromBits(0xc0be69ea9eee0cd8));
  EXPECT_EQ(now.y, DoubleFromBits(0xc0ba1b67e6f2113b));
  EXPECT_EQ(now.length, FloatFromBits(0x40a926e9));
  EXPECT_EQ(now.width, FloatFromBits(0x40153f7d));
  EXPECT_EQ(now.heading, FloatFromBits(0xbfc5db83));
  EXPECT_EQ(now.vx, FloatFromBits(0x3a0b8a74));
  EXPECT_EQ(now.vy, FloatFromBits(0xb8a0f09c));
  EXPECT_NEAR(now.x, -7785.9, 0.1);  // in the range womd-format.md describes

  // Track 0 (id 1580, vehicle), step 0.
  const AgentState& first = scene.track(0).states[0];
  EXPECT_EQ(scene.track(0).id, 1580);
  EXPECT_EQ(first.x, DoubleFromBits(0xc0be7000e0000000));
  EXPECT_EQ(first.y, DoubleFromBits(0xc0ba1d2c00000000));
  EXPECT_EQ(first.length, FloatFromBits(0x4098da8e));
  EXPECT_EQ(first.width, FloatFromBits(0x400475ab));
  EXPECT_EQ(first.heading, FloatFromBits(0xbfc5cbce));
  EXPECT_EQ(first.vx, 0.0);
  EXPECT_EQ(first.vy, 0.0);

  // Track 6 (id 1603), step 17 is invalid: only center_z and valid=false on the wire.
  const AgentState& invalid = scene.track(6).states[17];
  EXPECT_EQ(scene.track(6).id, 1603);
  EXPECT_FALSE(invalid.valid);
  EXPECT_EQ(invalid.x, 0.0);
  EXPECT_EQ(invalid.length, 0.0);
  EXPECT_EQ(invalid.width, 0.0);

  // Map: lane 154 (the first map feature), 15 mph, 6 points; stop sign 594; crosswalk 587.
  const auto find = [&](std::int64_t id) -> const MapFeature& {
    for (const MapFeature& f : scene.map_features())
      if (f.id == id) return f;
    throw std::runtime_error("no map feature " + std::to_string(id));
  };
  const MapFeature& lane = find(154);
  EXPECT_EQ(lane.type, MapFeatureType::kLaneCenter);
  EXPECT_EQ(lane.speed_limit_mps, DoubleFromBits(0x402e000000000000) * 0.44704);
  EXPECT_NEAR(lane.speed_limit_mps, 6.7056, 1e-12);
  ASSERT_EQ(lane.points.size(), 6u);
  EXPECT_EQ(lane.points[0].x, DoubleFromBits(0xc0becdedca90d527));
  EXPECT_EQ(lane.points[0].y, DoubleFromBits(0xc0b9dc2ce0b43d39));
  const MapFeature& stop = find(594);
  EXPECT_EQ(stop.type, MapFeatureType::kStopSign);
  ASSERT_EQ(stop.points.size(), 1u);
  EXPECT_EQ(stop.points[0].x, DoubleFromBits(0xc0becc1cc87a3d82));
  EXPECT_EQ(stop.points[0].y, DoubleFromBits(0xc0ba537ef2295cba));
  EXPECT_EQ(find(587).type, MapFeatureType::kCrosswalk);
  EXPECT_EQ(find(587).points.size(), 4u);
}

TEST(WomdSampleTest, QuirkySampleLoadsPackedUnpackedUnknownFieldsAndAnyFieldOrder) {
  OCCPLAN_REQUIRE_SHARED();
  const std::string path = SamplePath(kQuirkyScenario);
  WomdConvertStats stats;
  const Scene scene = ScenarioToScene(ReadSingleRecord(path), Global(), path, &stats);
  // Facts from decode_raw: the file carries an empty field 3, writes fields in reverse order,
  // objects_of_interest and timestamps unpacked, lane entry/exit lanes packed.
  EXPECT_EQ(scene.scenario_id(), "ee519cf571686d19");
  ASSERT_EQ(scene.tracks().size(), 257u);
  int vehicles = 0, pedestrians = 0;
  for (const Track& t : scene.tracks()) {
    EXPECT_EQ(t.states.size(), 91u);
    vehicles += t.type == AgentType::kVehicle;
    pedestrians += t.type == AgentType::kPedestrian;
  }
  EXPECT_EQ(vehicles, 189);
  EXPECT_EQ(pedestrians, 68);
  EXPECT_EQ(scene.sdc_index(), 256);
  EXPECT_EQ(scene.current_index(), 10);
  EXPECT_EQ(scene.data().objects_of_interest, (std::vector<std::int64_t>{625, 2694}));
  EXPECT_EQ(scene.data().tracks_to_predict, (std::vector<int>{18, 234, 229, 26}));
  EXPECT_EQ(scene.timestamps_s()[10], DoubleFromBits(0x3ff00a86d71f3626));
  EXPECT_EQ(stats.map_features_read, 215);
  EXPECT_EQ(stats.lanes_read, 114);
  EXPECT_EQ(stats.road_edges_read, 75);
  EXPECT_EQ(stats.road_lines_read, 12);
  EXPECT_EQ(stats.speed_bumps_read, 6);
  EXPECT_EQ(stats.crosswalks_read, 4);
  EXPECT_EQ(stats.stop_signs_read, 4);
  EXPECT_EQ(stats.map_features_dropped, 0);
  EXPECT_EQ(scene.map_features().size(), 215u);
  EXPECT_EQ(stats.dynamic_map_states_dropped, 91);
  EXPECT_EQ(stats.traffic_signal_states_dropped, 0);

  // Track 0: id 2639, pedestrian; step 0 written with its fields in reverse order.
  const Track& t0 = scene.track(0);
  EXPECT_EQ(t0.id, 2639);
  EXPECT_EQ(t0.type, AgentType::kPedestrian);
  EXPECT_EQ(t0.states[0].x, DoubleFromBits(0x40b8fb9300000000));
  EXPECT_EQ(t0.states[0].y, DoubleFromBits(0x408794b3a0000000));
  EXPECT_EQ(t0.states[0].length, FloatFromBits(0x3f6fb809));
  EXPECT_EQ(t0.states[0].width, FloatFromBits(0x3f4fbe9a));
  EXPECT_EQ(t0.states[0].heading, FloatFromBits(0xbfb6cb09));
  EXPECT_EQ(t0.states[0].vx, FloatFromBits(0x3d700000));
  EXPECT_EQ(t0.states[0].vy, FloatFromBits(0xbf91a000));
  // The SDC (id 2893) now.
  EXPECT_EQ(scene.ego().id, 2893);
  EXPECT_EQ(scene.ego().states[10].x, DoubleFromBits(0x40b8feb353346077));
  EXPECT_EQ(scene.ego().states[10].heading, FloatFromBits(0x3fa837d1));
  EXPECT_EQ(scene.ego().states[10].vy, FloatFromBits(0x4039572f));
}

TEST(WomdSampleTest, EgoCentredFramePutsTheSdcAtTheOriginHeadingZero) {
  OCCPLAN_REQUIRE_SHARED();
  for (const char* name : {kOneScenario, kQuirkyScenario}) {
    const std::string path = SamplePath(name);
    const Scene global = LoadWomdScene(path, 0, Global());
    const Scene ego = LoadWomdScene(path, 0, WomdConvertOptions{});  // default: ego-centred
    const AgentState& now = ego.ego().states[ego.current_index()];
    EXPECT_EQ(now.x, 0.0) << name;
    EXPECT_EQ(now.y, 0.0) << name;
    EXPECT_EQ(now.heading, 0.0) << name;
    // Forward speed along +x equals the global speed projected on the SDC heading.
    const AgentState& g_now = global.ego().states[global.current_index()];
    const double c = std::cos(g_now.heading), s = std::sin(g_now.heading);
    EXPECT_NEAR(now.vx, c * g_now.vx + s * g_now.vy, 1e-12);
    EXPECT_NEAR(now.vy, -s * g_now.vx + c * g_now.vy, 1e-12);

    // The documented transform on every valid state and map point; invalid states as read.
    ASSERT_EQ(ego.tracks().size(), global.tracks().size());
    for (std::size_t t = 0; t < ego.tracks().size(); ++t) {
      for (std::size_t k = 0; k < ego.track(t).states.size(); ++k) {
        const AgentState& e = ego.track(t).states[k];
        const AgentState& g = global.track(t).states[k];
        ASSERT_EQ(e.valid, g.valid);
        if (!g.valid) {
          EXPECT_EQ(e, g);
          continue;
        }
        const double dx = g.x - g_now.x, dy = g.y - g_now.y;
        EXPECT_NEAR(e.x, c * dx + s * dy, 1e-9);
        EXPECT_NEAR(e.y, -s * dx + c * dy, 1e-9);
        EXPECT_NEAR(std::remainder(e.heading - (g.heading - g_now.heading), 2 * M_PI), 0.0, 1e-12);
        EXPECT_GT(e.heading, -M_PI);
        EXPECT_LE(e.heading, M_PI);
        EXPECT_NEAR(std::hypot(e.vx, e.vy), std::hypot(g.vx, g.vy), 1e-9);
        EXPECT_EQ(e.length, g.length);
        EXPECT_EQ(e.width, g.width);
      }
    }
    ASSERT_EQ(ego.map_features().size(), global.map_features().size());
    for (std::size_t f = 0; f < ego.map_features().size(); ++f) {
      const MapFeature& e = ego.map_features()[f];
      const MapFeature& g = global.map_features()[f];
      EXPECT_EQ(e.id, g.id);
      EXPECT_EQ(e.speed_limit_mps, g.speed_limit_mps);
      ASSERT_EQ(e.points.size(), g.points.size());
      for (std::size_t p = 0; p < e.points.size(); ++p) {
        const double dx = g.points[p].x - g_now.x, dy = g.points[p].y - g_now.y;
        EXPECT_NEAR(e.points[p].x, c * dx + s * dy, 1e-9);
        EXPECT_NEAR(e.points[p].y, -s * dx + c * dy, 1e-9);
      }
    }
  }
}

TEST(WomdSampleTest, LoadWomdScenesReportsWhatItReadAndDropped) {
  OCCPLAN_REQUIRE_SHARED();
  WomdLoadReport report;
  const std::vector<Scene> scenes =
      LoadWomdScenes({SamplePath("*.tfrecord")}, WomdConvertOptions{}, false, &report);
  ASSERT_EQ(scenes.size(), 2u);
  // Sorted: motion_data_one_scenario before womd_scenario_input.
  EXPECT_EQ(scenes[0].scenario_id(), "637f20cafde22ff8");
  EXPECT_EQ(scenes[1].scenario_id(), "ee519cf571686d19");
  EXPECT_EQ(report.files.size(), 2u);
  EXPECT_EQ(report.records_read, 2);
  EXPECT_EQ(report.scenes_loaded, 2);
  EXPECT_EQ(report.damaged_records_skipped, 0);
  EXPECT_EQ(report.scenarios_skipped, 0);
  EXPECT_EQ(report.map_features_dropped, 0);  // one-point polylines are kept
  EXPECT_EQ(report.dynamic_map_states_dropped, 182);
  EXPECT_EQ(report.traffic_signal_states_dropped, 1092);
}

TEST(WomdSampleTest, RecordIndexOutOfRangeNamesFileAndCount) {
  OCCPLAN_REQUIRE_SHARED();
  const std::string path = SamplePath(kOneScenario);
  for (int index : {1, -1, 7}) {
    try {
      LoadWomdScene(path, index, WomdConvertOptions{});
      FAIL() << "index " << index << " accepted";
    } catch (const WomdError& e) {
      EXPECT_THAT(e.what(), HasSubstr(path));
      EXPECT_THAT(e.what(), HasSubstr("record index " + std::to_string(index)));
      EXPECT_THAT(e.what(), HasSubstr("holds 1 records"));
    }
  }
}

// Regression: one-point polylines (road line 131, lane 529) were once dropped from this sample.
TEST(WomdSampleTest, OnePointPolylinesAreKeptEvenWhenDegenerateFeaturesAreRefused) {
  OCCPLAN_REQUIRE_SHARED();
  WomdConvertOptions options = Global();
  options.drop_degenerate_map_features = false;
  const std::string path = SamplePath(kOneScenario);
  const Scene scene = ScenarioToScene(ReadSingleRecord(path), options, path + " record 0");
  int one_point = 0;
  for (const MapFeature& f : scene.map_features()) {
    if (f.id != 131 && f.id != 529) continue;
    EXPECT_EQ(f.points.size(), 1u) << f.id;
    EXPECT_EQ(f.type, f.id == 131 ? MapFeatureType::kRoadLine : MapFeatureType::kLaneCenter);
    ++one_point;
  }
  EXPECT_EQ(one_point, 2);
}

// =============================================================================================
// Hand-made wire bytes: the quirks in isolation.

TEST(WomdWireTest, PackedUnpackedReorderedAndUnknownFieldsGiveTheSameScene) {
  const Scene reference = ScenarioToScene(HandMadeScenario(false, false), Global(), "hand");
  for (bool packed : {false, true})
    for (bool reversed : {false, true})
      EXPECT_EQ(ScenarioToScene(HandMadeScenario(packed, reversed), Global(), "hand"), reference)
          << "packed " << packed << " reversed " << reversed;

  EXPECT_EQ(reference.scenario_id(), "hand-made");
  EXPECT_EQ(reference.timestamps_s(), (std::vector<double>{0.0, 0.1, 0.2}));
  EXPECT_EQ(reference.current_index(), 1);
  EXPECT_EQ(reference.data().objects_of_interest, (std::vector<std::int64_t>{9, 7}));
  EXPECT_EQ(reference.data().tracks_to_predict, (std::vector<int>{1}));
  ASSERT_EQ(reference.tracks().size(), 2u);
  EXPECT_EQ(reference.track(0).type, AgentType::kVehicle);
  EXPECT_EQ(reference.track(1).type, AgentType::kOther) << "TYPE_UNSET maps to kOther";
  const AgentState& s = reference.track(0).states[2];
  EXPECT_EQ(s.x, 12.0);
  EXPECT_EQ(s.y, 21.0);
  EXPECT_EQ(s.heading, 0.5);
  EXPECT_EQ(s.length, 4.5);
  EXPECT_EQ(s.width, 2.0);
  EXPECT_EQ(s.vx, 3.0);
  EXPECT_EQ(s.vy, -0.5);
  const AgentState& invalid = reference.track(1).states[0];
  EXPECT_FALSE(invalid.valid);
  EXPECT_EQ(invalid, AgentState{});
  ASSERT_EQ(reference.map_features().size(), 2u);
  EXPECT_EQ(reference.map_features()[0].type, MapFeatureType::kLaneCenter);
  EXPECT_EQ(reference.map_features()[0].speed_limit_mps, 25.0 * 0.44704);
  EXPECT_EQ(reference.map_features()[0].points, (std::vector<Vec2>{{0, 0}, {50, 0}}));
  EXPECT_EQ(reference.map_features()[1].type, MapFeatureType::kStopSign);
  EXPECT_EQ(reference.map_features()[1].points, (std::vector<Vec2>{{48, -3}}));
}

TEST(WomdWireTest, GarbageIsAWomdErrorNamingTheSource) {
  for (const std::string& bytes : {std::string("\xff\xff\xff", 3), std::string("\x0a\x05", 2),
                                   HandMadeScenario(true, false).substr(0, 37)}) {
    try {
      ScenarioToScene(bytes, Global(), "shard.tfrecord record 3");
      FAIL() << "garbage accepted";
    } catch (const WomdError& e) {
      EXPECT_THAT(e.what(), HasSubstr("shard.tfrecord record 3"));
    }
  }
}

TEST(WomdWireTest, SceneRuleViolationsNameSourceRecordAndScenarioId) {
  try {
    ScenarioToScene(HandMadeScenario(false, false, "bad-time", 0.05), Global(),
                    "x.tfrecord record 4");
    FAIL() << "non-increasing time accepted";
  } catch (const WomdError& e) {
    EXPECT_THAT(e.what(), HasSubstr("x.tfrecord record 4"));
    EXPECT_THAT(e.what(), HasSubstr("bad-time"));
    EXPECT_THAT(e.what(), HasSubstr("not strictly increasing"));
  }

  // Through the loader: the file and record index are named; skip-bad skips only that record.
  const std::string path = testing::TempDir() + "/mixed.tfrecord";
  testing::WriteFile(path, EncodeTfRecord(HandMadeScenario(false, false, "good-0")) +
                               EncodeTfRecord(HandMadeScenario(false, false, "bad-1", 0.05)) +
                               EncodeTfRecord(HandMadeScenario(true, true, "good-2")));
  try {
    LoadWomdScenes({path}, Global(), false, nullptr);
    FAIL() << "bad scenario accepted";
  } catch (const WomdError& e) {
    EXPECT_THAT(e.what(), HasSubstr(path + " record 1"));
    EXPECT_THAT(e.what(), HasSubstr("bad-1"));
  }
  WomdLoadReport report;
  const std::vector<Scene> scenes = LoadWomdScenes({path}, Global(), true, &report);
  ASSERT_EQ(scenes.size(), 2u);
  EXPECT_EQ(scenes[0].scenario_id(), "good-0");
  EXPECT_EQ(scenes[1].scenario_id(), "good-2");
  EXPECT_EQ(report.records_read, 3);
  EXPECT_EQ(report.scenarios_skipped, 1);
  EXPECT_EQ(report.damaged_records_skipped, 0);
  ASSERT_EQ(report.errors.size(), 1u);
  EXPECT_THAT(report.errors[0], HasSubstr("bad-1"));
}

TEST(WomdWireTest, LoaderSkipBadCountsDamagedFramings) {
  const std::string dir = testing::TempDir();
  std::string damaged = EncodeTfRecord(HandMadeScenario(false, false, "kept")) +
                        EncodeTfRecord(HandMadeScenario(false, false, "lost"));
  damaged.resize(damaged.size() - 2);  // cut inside the last footer
  testing::WriteFile(dir + "/a.tfrecord", damaged);
  testing::WriteFile(dir + "/b.tfrecord", EncodeTfRecord(HandMadeScenario(true, false, "next")));
  WomdLoadReport report;
  const std::vector<Scene> scenes = LoadWomdScenes({dir + "/*.tfrecord"}, Global(), true, &report);
  ASSERT_EQ(scenes.size(), 2u);
  EXPECT_EQ(scenes[0].scenario_id(), "kept");
  EXPECT_EQ(scenes[1].scenario_id(), "next");
  EXPECT_EQ(report.damaged_records_skipped, 1);
  ASSERT_EQ(report.errors.size(), 1u);
  EXPECT_THAT(report.errors[0], HasSubstr(dir + "/a.tfrecord"));
  EXPECT_THAT(report.errors[0], HasSubstr("truncated record footer"));
  EXPECT_THROW(LoadWomdScenes({dir + "/*.tfrecord"}, Global(), false, nullptr), TfRecordError);
}

TEST(WomdWireTest, EgoCentredNeedsAValidSdcAtTheCurrentStep) {
  // Hand-made scenario with sdc_track_index 1 (the track that is invalid at step 0) and the
  // current index 0: appended fields override the earlier ones (last one wins).
  const std::string bytes = HandMadeScenario(false, false) + VarintField(6, 1) + VarintField(10, 0);
  try {
    ScenarioToScene(bytes, WomdConvertOptions{}, "src");
    FAIL() << "undefined ego frame accepted";
  } catch (const WomdError& e) {
    EXPECT_THAT(e.what(), HasSubstr("src"));
    EXPECT_THAT(e.what(), HasSubstr("not valid at the current step 0"));
  }
  EXPECT_THROW(ScenarioToScene(bytes, Global(), "src"), WomdError);  // Scene rule, too
}

// =============================================================================================
// Round trips.

TEST(WomdRoundTripTest, SampleSceneRoundTripsExactlyThroughATfRecord) {
  OCCPLAN_REQUIRE_SHARED();
  const std::vector<Scene> scenes = LoadWomdScenes({SamplePath("*.tfrecord")}, Global(), false);
  const std::string dir = testing::TempDir();
  const std::string path = dir + "/roundtrip.tfrecord";
  SaveWomdScenes(scenes, path);
  const std::vector<Scene> back = LoadWomdScenes({path}, Global(), false);
  ASSERT_EQ(back.size(), scenes.size());
  for (std::size_t i = 0; i < scenes.size(); ++i) EXPECT_TRUE(back[i] == scenes[i]) << i;
  // And the bytes are stable: saving the re-read scenes gives the same file.
  const std::string again = dir + "/again.tfrecord";
  SaveWomdScenes(back, again);
  EXPECT_EQ(testing::ReadFile(again), testing::ReadFile(path));
}

/// `back` equals `original` up to the float rounding of the schema's float fields.
void ExpectEqualUpToFloatRounding(const Scene& original, const Scene& back) {
  const auto f = [](double v) { return static_cast<double>(static_cast<float>(v)); };
  EXPECT_EQ(back.scenario_id(), original.scenario_id());
  EXPECT_EQ(back.timestamps_s(), original.timestamps_s());
  EXPECT_EQ(back.current_index(), original.current_index());
  EXPECT_EQ(back.sdc_index(), original.sdc_index());
  EXPECT_EQ(back.data().tracks_to_predict, original.data().tracks_to_predict);
  EXPECT_EQ(back.data().objects_of_interest, original.data().objects_of_interest);
  ASSERT_EQ(back.tracks().size(), original.tracks().size());
  for (std::size_t t = 0; t < back.tracks().size(); ++t) {
    const Track& a = original.track(t);
    const Track& b = back.track(t);
    EXPECT_EQ(b.id, a.id);
    EXPECT_EQ(b.type, a.type);
    ASSERT_EQ(b.states.size(), a.states.size());
    for (std::size_t k = 0; k < a.states.size(); ++k) {
      const AgentState& s = a.states[k];
      const AgentState& r = b.states[k];
      EXPECT_EQ(r.valid, s.valid);
      EXPECT_EQ(r.x, s.x);  // double on the wire
      EXPECT_EQ(r.y, s.y);
      EXPECT_EQ(r.heading, f(s.heading));  // float on the wire
      EXPECT_EQ(r.vx, f(s.vx));
      EXPECT_EQ(r.vy, f(s.vy));
      EXPECT_EQ(r.length, f(s.length));
      EXPECT_EQ(r.width, f(s.width));
    }
  }
}

TEST(WomdRoundTripTest, EgoCentredSceneRoundTripsUpToFloatRounding) {
  OCCPLAN_REQUIRE_SHARED();
  const Scene ego = LoadWomdScene(SamplePath(kOneScenario), 0, WomdConvertOptions{});
  const Scene back = ScenarioToScene(SceneToScenario(ego), Global(), "round trip");
  ExpectEqualUpToFloatRounding(ego, back);
  EXPECT_EQ(back.map_features(), ego.map_features());
}

TEST(WomdRoundTripTest, GeneratedSceneExportsWithoutTheMapTypesWomdLacks) {
  for (std::uint64_t seed : {1u, 2u, 3u, 4u}) {
    const Scene generated = GenerateScene(GeneratorOptions{}, seed);
    int unsupported = 0;
    std::vector<MapFeature> expected_map;
    for (const MapFeature& m : generated.map_features()) {
      if (m.type == MapFeatureType::kStaticObstacle || m.type == MapFeatureType::kSidewalk ||
          m.type == MapFeatureType::kParkingSpace)
        ++unsupported;
      else
        expected_map.push_back(m);
    }
    WomdExportStats stats;
    const std::string bytes = SceneToScenario(generated, WomdExportOptions{}, &stats);
    EXPECT_EQ(stats.map_features_dropped, unsupported) << "seed " << seed;
    EXPECT_EQ(stats.goal_dropped, generated.goal().has_value());

    const std::string path = testing::TempDir() + "/generated.tfrecord";
    {
      TfRecordWriter writer(path);
      writer.Write(bytes);
      writer.Close();
    }
    const Scene back = LoadWomdScene(path, 0, Global());
    ExpectEqualUpToFloatRounding(generated, back);
    ASSERT_EQ(back.map_features().size(), expected_map.size());
    for (std::size_t i = 0; i < expected_map.size(); ++i) {
      EXPECT_EQ(back.map_features()[i].id, expected_map[i].id);
      EXPECT_EQ(back.map_features()[i].type, expected_map[i].type);
      EXPECT_EQ(back.map_features()[i].points, expected_map[i].points);
      EXPECT_DOUBLE_EQ(back.map_features()[i].speed_limit_mps, expected_map[i].speed_limit_mps);
    }
    EXPECT_FALSE(back.goal().has_value());

    if (unsupported > 0) {
      WomdExportOptions strict;
      strict.drop_unsupported_map_features = false;
      try {
        SceneToScenario(generated, strict);
        FAIL() << "unsupported map type accepted";
      } catch (const WomdError& e) {
        EXPECT_THAT(e.what(), HasSubstr(generated.scenario_id()));
        EXPECT_THAT(e.what(), HasSubstr("WOMD has no map feature of type"));
      }
    }
  }
}

TEST(WomdRoundTripTest, ExportRefusesWhatWomdCannotHold) {
  SceneData data = testing::MakeSceneData({testing::MakeStaticTrack(
      std::int64_t{1} << 40, AgentType::kPedestrian, testing::MakeState(3, 4, 0, 0.5, 0.5))});
  data.scenario_id = "big-id";
  try {
    SceneToScenario(Scene(data));
    FAIL() << "64-bit track id accepted";
  } catch (const WomdError& e) {
    EXPECT_THAT(e.what(), HasSubstr("big-id"));
    EXPECT_THAT(e.what(), HasSubstr(std::to_string(std::int64_t{1} << 40)));
  }
  // SaveWomdScenes names the path and leaves no file behind.
  const std::string dir = testing::TempDir();
  EXPECT_THROW(SaveWomdScenes({Scene(data)}, dir + "/x.tfrecord"), WomdError);
  EXPECT_EQ(std::distance(fs::directory_iterator(dir), fs::directory_iterator()), 0);
}

}  // namespace
}  // namespace occplan

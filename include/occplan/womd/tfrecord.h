// TFRecord container: the framing that WOMD (and TensorFlow) shards use.
//
// A file is a sequence of records; each record is, integers little-endian,
//
//     uint64 length
//     uint32 masked CRC-32C of the 8 length bytes
//     byte   data[length]
//     uint32 masked CRC-32C of data
//
// TfRecordReader reads one record at a time: its memory is the largest record, never the
// whole file, and it never reads past the record it returns. Every damage is a TfRecordError
// naming the file and the byte offset. TfRecordMultiReader chains files and glob patterns and
// optionally skips damaged files (see its doc comment for the rule). TfRecordWriter writes a
// file atomically (temporary file, renamed on Close()).
#pragma once

#include <cstddef>
#include <cstdint>
#include <iosfwd>
#include <memory>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace occplan {

/// CRC-32C (Castagnoli; reflected polynomial 0x82F63B78, init and xorout 0xFFFFFFFF) of
/// `size` bytes. Continue a running CRC by passing the previous result as `crc`.
std::uint32_t Crc32c(const void* data, std::size_t size, std::uint32_t crc = 0);
/// TFRecord's masking of a CRC: ((crc >> 15) | (crc << 17)) + 0xa282ead8.
std::uint32_t MaskCrc32c(std::uint32_t crc);
/// The inverse of MaskCrc32c.
std::uint32_t UnmaskCrc32c(std::uint32_t masked);

/// Damaged or unreadable TFRecord input. The message names the file and the byte offset.
class TfRecordError : public std::runtime_error {
 public:
  /// `offset` is the byte offset the message refers to, -1 when the file could not be used.
  TfRecordError(const std::string& message, std::string file, std::int64_t offset)
      : std::runtime_error(message), file_(std::move(file)), offset_(offset) {}
  /// The file (or stream name) the error is about.
  const std::string& file() const { return file_; }
  /// Byte offset in the file of the damaged part, -1 when none applies (file cannot be opened).
  std::int64_t offset() const { return offset_; }

 private:
  std::string file_;
  std::int64_t offset_;
};

/// Frames `data` as one TFRecord record (header, data, footer).
std::string EncodeTfRecord(const std::string& data);

/// Streaming reader of one TFRecord file or stream.
class TfRecordReader {
 public:
  /// Opens `path`; throws TfRecordError naming it when it cannot be opened.
  explicit TfRecordReader(const std::string& path);
  /// Reads from `in`, which must outlive the reader. `name` stands for the stream in errors.
  /// When the stream is seekable its size is used to reject oversized lengths up front;
  /// otherwise data is read in bounded chunks, so a corrupt length never allocates more than
  /// the stream holds (plus one chunk).
  TfRecordReader(std::istream& in, std::string name);
  ~TfRecordReader();
  TfRecordReader(const TfRecordReader&) = delete;
  TfRecordReader& operator=(const TfRecordReader&) = delete;

  /// Reads the next record's data into `*record`. Returns false at a clean end of input (the
  /// end falls exactly between records). Throws TfRecordError for a truncated header, data or
  /// footer, a bad length or data CRC, or a length larger than the rest of the file; the
  /// reader is then unusable (every later call throws the same error again).
  bool Next(std::string* record);

  /// The file or stream name used in errors.
  const std::string& name() const { return name_; }
  /// Byte offset of the next record's header (the file size after the last record).
  std::int64_t offset() const { return offset_; }
  /// Records returned so far.
  std::int64_t records_read() const { return records_read_; }

 private:
  [[noreturn]] void Fail(const std::string& what, std::int64_t at);
  std::size_t ReadUpTo(char* out, std::size_t size);

  std::unique_ptr<std::istream> owned_;
  std::istream* in_ = nullptr;
  std::string name_;
  std::int64_t offset_ = 0;
  std::int64_t size_ = -1;  // Total stream size when known, else -1.
  std::int64_t records_read_ = 0;
  std::unique_ptr<TfRecordError> error_;  // Sticky error after a failure.
};

/// Expands `files_or_globs`: an entry with any of `*?[` is a glob(3) pattern, expanded in
/// sorted order, and must match at least one file; any other entry is taken as a path as is.
/// Entries keep their given order. Throws TfRecordError for a pattern that matches nothing.
std::vector<std::string> ExpandTfRecordPaths(const std::vector<std::string>& files_or_globs);

/// One damaged file met by a TfRecordMultiReader in skip-bad mode.
struct TfRecordDamage {
  std::string file;               ///< The damaged file.
  std::int64_t offset = 0;        ///< Byte offset of the damage.
  std::int64_t records_kept = 0;  ///< Records of that file returned before the damage.
  std::string message;            ///< The TfRecordError message.
};

/// Reads several TFRecord files in turn (see ExpandTfRecordPaths for the order).
///
/// Skip-bad rule: TFRecord has no sync markers, so once a record's framing is damaged (bad
/// CRC, truncation, impossible length) nothing after it in that file can be located reliably.
/// In skip-bad mode the damaged record counts as skipped, the rest of that file is abandoned,
/// the records read from it before the damage are kept (they were already returned), and
/// reading goes on with the next file. Files that cannot be opened are errors in both modes:
/// a mistyped path is not damage. Without skip-bad, the first damage throws TfRecordError.
class TfRecordMultiReader {
 public:
  /// Expands `files_or_globs` (throws TfRecordError for a glob that matches nothing).
  TfRecordMultiReader(const std::vector<std::string>& files_or_globs, bool skip_bad);
  ~TfRecordMultiReader();

  /// Next record from the current or a following file; false after the last file.
  bool Next(std::string* record);

  /// Every file, in reading order.
  const std::vector<std::string>& files() const { return files_; }
  /// The file the last returned record came from ("" before the first).
  const std::string& current_file() const { return current_file_; }
  /// Index of the last returned record within its file (0-based), -1 before the first.
  std::int64_t current_record_index() const { return current_record_index_; }
  /// Records returned so far, over all files.
  std::int64_t records_read() const { return records_read_; }
  /// Damaged records skipped (one per damaged file) in skip-bad mode.
  std::int64_t records_skipped() const { return static_cast<std::int64_t>(damage_.size()); }
  /// The damage met in skip-bad mode, in order.
  const std::vector<TfRecordDamage>& damage() const { return damage_; }

 private:
  std::vector<std::string> files_;
  bool skip_bad_ = false;
  std::size_t next_file_ = 0;
  std::unique_ptr<TfRecordReader> reader_;
  std::string current_file_;
  std::int64_t current_record_index_ = -1;
  std::int64_t records_read_ = 0;
  std::vector<TfRecordDamage> damage_;
};

/// Writes a TFRecord file atomically: records go to a temporary file beside `path`, which
/// Close() flushes and renames over `path`. Destroying the writer without Close() removes the
/// temporary file and leaves any existing `path` untouched.
class TfRecordWriter {
 public:
  /// Creates the temporary file; throws TfRecordError naming `path` on failure.
  explicit TfRecordWriter(const std::string& path);
  ~TfRecordWriter();
  TfRecordWriter(const TfRecordWriter&) = delete;
  TfRecordWriter& operator=(const TfRecordWriter&) = delete;

  /// Appends one record. Throws TfRecordError on a write failure or after Close().
  void Write(const std::string& record);
  /// Flushes, syncs and renames the temporary file to the final path. Throws TfRecordError
  /// naming the path on failure (the temporary file is then removed).
  void Close();

  /// Records written so far.
  std::int64_t records_written() const { return records_written_; }

 private:
  void Abandon();

  std::string path_;
  std::string temp_path_;
  int fd_ = -1;
  std::int64_t records_written_ = 0;
  std::int64_t bytes_written_ = 0;
};

}  // namespace occplan

#include "occplan/womd/tfrecord.h"

#include <fcntl.h>
#include <glob.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <istream>
#include <limits>

namespace occplan {
namespace {

constexpr std::uint32_t kCrc32cPolynomial = 0x82F63B78u;  // Reflected Castagnoli polynomial.
constexpr std::uint32_t kCrcMaskDelta = 0xa282ead8u;
constexpr std::size_t kHeaderBytes = 12;  // uint64 length + uint32 masked CRC of it.
constexpr std::size_t kFooterBytes = 4;   // uint32 masked CRC of the data.
// Data of a stream of unknown size is read in chunks of this many bytes, so a corrupt length
// cannot make the reader allocate far more than the stream holds.
constexpr std::size_t kUnknownSizeChunkBytes = 1 << 20;

// Slice-by-8 tables: kTables[0] is the classic byte-at-a-time table; kTables[k][b] is the CRC
// of byte b followed by k zero bytes, so eight table look-ups consume eight input bytes.
struct Crc32cTables {
  std::array<std::array<std::uint32_t, 256>, 8> t{};
  Crc32cTables() {
    for (std::uint32_t b = 0; b < 256; ++b) {
      std::uint32_t crc = b;
      for (int bit = 0; bit < 8; ++bit) crc = (crc >> 1) ^ ((crc & 1u) ? kCrc32cPolynomial : 0u);
      t[0][b] = crc;
    }
    for (std::uint32_t b = 0; b < 256; ++b)
      for (int k = 1; k < 8; ++k) t[k][b] = (t[k - 1][b] >> 8) ^ t[0][t[k - 1][b] & 0xFFu];
  }
};

const Crc32cTables& Tables() {
  static const Crc32cTables tables;
  return tables;
}

std::uint32_t LoadLe32(const unsigned char* p) {
  return static_cast<std::uint32_t>(p[0]) | (static_cast<std::uint32_t>(p[1]) << 8) |
         (static_cast<std::uint32_t>(p[2]) << 16) | (static_cast<std::uint32_t>(p[3]) << 24);
}

std::uint64_t LoadLe64(const unsigned char* p) {
  return static_cast<std::uint64_t>(LoadLe32(p)) |
         (static_cast<std::uint64_t>(LoadLe32(p + 4)) << 32);
}

void StoreLe32(std::uint32_t v, char* p) {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<char>((v >> (8 * i)) & 0xFFu);
}

void StoreLe64(std::uint64_t v, char* p) {
  StoreLe32(static_cast<std::uint32_t>(v), p);
  StoreLe32(static_cast<std::uint32_t>(v >> 32), p + 4);
}

std::string Hex(std::uint32_t v) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "0x%08x", v);
  return buf;
}

std::string SystemError() {
  return std::strerror(errno);
}

}  // namespace

std::uint32_t Crc32c(const void* data, std::size_t size, std::uint32_t crc) {
  const auto& t = Tables().t;
  const auto* p = static_cast<const unsigned char*>(data);
  crc = ~crc;
  while (size >= 8) {
    const std::uint32_t lo = LoadLe32(p) ^ crc;
    const std::uint32_t hi = LoadLe32(p + 4);
    crc = t[7][lo & 0xFFu] ^ t[6][(lo >> 8) & 0xFFu] ^ t[5][(lo >> 16) & 0xFFu] ^ t[4][lo >> 24] ^
          t[3][hi & 0xFFu] ^ t[2][(hi >> 8) & 0xFFu] ^ t[1][(hi >> 16) & 0xFFu] ^ t[0][hi >> 24];
    p += 8;
    size -= 8;
  }
  while (size-- > 0) crc = (crc >> 8) ^ t[0][(crc ^ *p++) & 0xFFu];
  return ~crc;
}

std::uint32_t MaskCrc32c(std::uint32_t crc) {
  return ((crc >> 15) | (crc << 17)) + kCrcMaskDelta;
}

std::uint32_t UnmaskCrc32c(std::uint32_t masked) {
  const std::uint32_t rotated = masked - kCrcMaskDelta;
  return (rotated >> 17) | (rotated << 15);
}

std::string EncodeTfRecord(const std::string& data) {
  std::string out(kHeaderBytes + data.size() + kFooterBytes, '\0');
  StoreLe64(data.size(), &out[0]);
  StoreLe32(MaskCrc32c(Crc32c(out.data(), 8)), &out[8]);
  std::copy(data.begin(), data.end(), out.begin() + kHeaderBytes);
  StoreLe32(MaskCrc32c(Crc32c(data.data(), data.size())), &out[kHeaderBytes + data.size()]);
  return out;
}

// ---------------------------------------------------------------------------------------------
// TfRecordReader

TfRecordReader::TfRecordReader(const std::string& path) : name_(path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0)
    throw TfRecordError(path + ": cannot open TFRecord file: " + SystemError(), path, -1);
  // A directory opens as a stream that reads nothing, which would pass for an empty file.
  if (S_ISDIR(st.st_mode))
    throw TfRecordError(path + ": cannot open TFRecord file: it is a directory", path, -1);
  auto file = std::make_unique<std::ifstream>(path, std::ios::binary);
  if (!file->is_open())
    throw TfRecordError(path + ": cannot open TFRecord file: " + SystemError(), path, -1);
  if (S_ISREG(st.st_mode)) size_ = st.st_size;
  in_ = file.get();
  owned_ = std::move(file);
}

TfRecordReader::TfRecordReader(std::istream& in, std::string name)
    : in_(&in), name_(std::move(name)) {
  const std::istream::pos_type start = in.tellg();
  if (start != std::istream::pos_type(-1) && in.seekg(0, std::ios::end)) {
    const std::istream::pos_type end = in.tellg();
    if (end != std::istream::pos_type(-1)) size_ = static_cast<std::int64_t>(end - start);
    in.seekg(start);
  }
  in.clear();
}

TfRecordReader::~TfRecordReader() = default;

void TfRecordReader::Fail(const std::string& what, std::int64_t at) {
  error_ =
      std::make_unique<TfRecordError>(name_ + ": record " + std::to_string(records_read_) +
                                          " (at byte " + std::to_string(offset_) + "): " + what,
                                      name_, at);
  throw *error_;
}

std::size_t TfRecordReader::ReadUpTo(char* out, std::size_t size) {
  std::size_t got = 0;
  std::streambuf* buf = in_->rdbuf();
  if (buf == nullptr) return 0;
  while (got < size) {
    const std::size_t want = std::min<std::size_t>(size - got, 1u << 30);
    const std::streamsize n = buf->sgetn(out + got, static_cast<std::streamsize>(want));
    if (n <= 0) break;
    got += static_cast<std::size_t>(n);
  }
  return got;
}

bool TfRecordReader::Next(std::string* record) {
  if (error_) throw *error_;
  unsigned char header[kHeaderBytes];
  const std::size_t got_header = ReadUpTo(reinterpret_cast<char*>(header), kHeaderBytes);
  if (got_header == 0) return false;
  if (got_header < kHeaderBytes)
    Fail("truncated record header at byte " + std::to_string(offset_) + ": " +
             std::to_string(got_header) + " of " + std::to_string(kHeaderBytes) +
             " bytes before the end of the file",
         offset_);
  const std::uint64_t length = LoadLe64(header);
  const std::uint32_t stored_length_crc = UnmaskCrc32c(LoadLe32(header + 8));
  const std::uint32_t length_crc = Crc32c(header, 8);
  if (stored_length_crc != length_crc)
    Fail("bad length CRC in the record header at byte " + std::to_string(offset_) + " (stored " +
             Hex(stored_length_crc) + ", computed " + Hex(length_crc) + ")",
         offset_);

  const std::int64_t data_offset = offset_ + static_cast<std::int64_t>(kHeaderBytes);
  if (size_ >= 0) {
    const std::uint64_t remaining =
        static_cast<std::uint64_t>(std::max<std::int64_t>(size_ - data_offset, 0));
    if (length > remaining)
      Fail("truncated data at byte " + std::to_string(data_offset) + ": the record length " +
               std::to_string(length) + " is larger than the rest of the file (" +
               std::to_string(remaining) + " bytes)",
           data_offset);
  }
  if (length > std::numeric_limits<std::size_t>::max() - kFooterBytes ||
      length > static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max() / 2))
    Fail("record length " + std::to_string(length) + " at byte " + std::to_string(offset_) +
             " is impossibly large",
         offset_);

  const std::size_t size = static_cast<std::size_t>(length);
  record->clear();
  std::size_t got = 0;
  if (size_ >= 0) {
    record->resize(size);
    got = ReadUpTo(&(*record)[0], size);
  } else {
    while (got < size) {
      const std::size_t chunk = std::min(kUnknownSizeChunkBytes, size - got);
      record->resize(got + chunk);
      const std::size_t n = ReadUpTo(&(*record)[got], chunk);
      got += n;
      if (n < chunk) break;
    }
  }
  if (got < size)
    Fail("truncated data at byte " + std::to_string(data_offset) + ": " + std::to_string(got) +
             " of " + std::to_string(size) + " bytes before the end of the file",
         data_offset + static_cast<std::int64_t>(got));

  const std::int64_t footer_offset = data_offset + static_cast<std::int64_t>(size);
  unsigned char footer[kFooterBytes];
  const std::size_t got_footer = ReadUpTo(reinterpret_cast<char*>(footer), kFooterBytes);
  if (got_footer < kFooterBytes)
    Fail("truncated record footer at byte " + std::to_string(footer_offset) + ": " +
             std::to_string(got_footer) + " of " + std::to_string(kFooterBytes) +
             " bytes before the end of the file",
         footer_offset);
  const std::uint32_t stored_data_crc = UnmaskCrc32c(LoadLe32(footer));
  const std::uint32_t data_crc = Crc32c(record->data(), record->size());
  if (stored_data_crc != data_crc)
    Fail("bad data CRC for the " + std::to_string(size) + " data bytes at byte " +
             std::to_string(data_offset) + " (footer at byte " + std::to_string(footer_offset) +
             ": stored " + Hex(stored_data_crc) + ", computed " + Hex(data_crc) + ")",
         data_offset);

  offset_ = footer_offset + static_cast<std::int64_t>(kFooterBytes);
  ++records_read_;
  return true;
}

// ---------------------------------------------------------------------------------------------
// Several files

std::vector<std::string> ExpandTfRecordPaths(const std::vector<std::string>& files_or_globs) {
  std::vector<std::string> files;
  for (const std::string& entry : files_or_globs) {
    if (entry.find_first_of("*?[") == std::string::npos) {
      files.push_back(entry);
      continue;
    }
    glob_t matches{};
    const int rc = ::glob(entry.c_str(), 0, nullptr, &matches);
    std::vector<std::string> found;
    if (rc == 0)
      for (std::size_t i = 0; i < matches.gl_pathc; ++i) found.emplace_back(matches.gl_pathv[i]);
    ::globfree(&matches);
    if (rc == GLOB_NOMATCH || (rc == 0 && found.empty()))
      throw TfRecordError(entry + ": the glob pattern matches no file", entry, -1);
    if (rc != 0)
      throw TfRecordError(
          entry + ": the glob pattern cannot be expanded (glob error " + std::to_string(rc) + ")",
          entry, -1);
    // glob(3) sorts by the locale's collation; byte order is the same on every machine.
    std::sort(found.begin(), found.end());
    files.insert(files.end(), found.begin(), found.end());
  }
  return files;
}

TfRecordMultiReader::TfRecordMultiReader(const std::vector<std::string>& files_or_globs,
                                         bool skip_bad)
    : files_(ExpandTfRecordPaths(files_or_globs)), skip_bad_(skip_bad) {}

TfRecordMultiReader::~TfRecordMultiReader() = default;

bool TfRecordMultiReader::Next(std::string* record) {
  for (;;) {
    if (!reader_) {
      if (next_file_ >= files_.size()) return false;
      reader_ = std::make_unique<TfRecordReader>(files_[next_file_++]);
    }
    try {
      if (reader_->Next(record)) {
        current_file_ = reader_->name();
        current_record_index_ = reader_->records_read() - 1;
        ++records_read_;
        return true;
      }
    } catch (const TfRecordError& e) {
      if (!skip_bad_) throw;
      damage_.push_back({e.file(), e.offset(), reader_->records_read(), e.what()});
    }
    reader_.reset();
  }
}

// ---------------------------------------------------------------------------------------------
// TfRecordWriter

TfRecordWriter::TfRecordWriter(const std::string& path) : path_(path) {
  std::string pattern = path + ".tmp-XXXXXX";
  fd_ = ::mkstemp(&pattern[0]);
  if (fd_ < 0)
    throw TfRecordError(path + ": cannot create a temporary file beside it: " + SystemError(), path,
                        -1);
  temp_path_ = pattern;
  ::fchmod(fd_, 0644);
}

TfRecordWriter::~TfRecordWriter() {
  Abandon();
}

void TfRecordWriter::Abandon() {
  if (fd_ >= 0) {
    ::close(fd_);
    fd_ = -1;
    ::unlink(temp_path_.c_str());
  }
}

void TfRecordWriter::Write(const std::string& record) {
  if (fd_ < 0) throw TfRecordError(path_ + ": write after Close()", path_, bytes_written_);
  const std::string framed = EncodeTfRecord(record);
  std::size_t done = 0;
  while (done < framed.size()) {
    const ssize_t n = ::write(fd_, framed.data() + done, framed.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      const std::string reason = SystemError();
      Abandon();
      throw TfRecordError(path_ + ": cannot write record " + std::to_string(records_written_) +
                              " at byte " + std::to_string(bytes_written_) + ": " + reason,
                          path_, bytes_written_);
    }
    done += static_cast<std::size_t>(n);
  }
  bytes_written_ += static_cast<std::int64_t>(framed.size());
  ++records_written_;
}

void TfRecordWriter::Close() {
  if (fd_ < 0) throw TfRecordError(path_ + ": Close() called twice", path_, -1);
  const bool synced = ::fsync(fd_) == 0;
  std::string reason = synced ? "" : SystemError();
  const bool closed = ::close(fd_) == 0;
  if (!closed && synced) reason = SystemError();
  fd_ = -1;
  if (!synced || !closed) {
    ::unlink(temp_path_.c_str());
    throw TfRecordError(path_ + ": cannot flush the temporary file: " + reason, path_, -1);
  }
  if (::rename(temp_path_.c_str(), path_.c_str()) != 0) {
    const std::string rename_reason = SystemError();
    ::unlink(temp_path_.c_str());
    throw TfRecordError(path_ + ": cannot rename the temporary file into place: " + rename_reason,
                        path_, -1);
  }
}

}  // namespace occplan

#include "archive_framing.h"

#include <caffe2/serialize/versions.h>
#include <zlib.h>

#include <algorithm>
#include <cctype>
#include <cstring>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace occplan::train {
namespace {

// Zip record signatures and sizes (PKWARE APPNOTE 6.3, sections 4.3.7-4.3.16).
constexpr std::uint32_t kLocalHeaderSignature = 0x04034b50;
constexpr std::uint32_t kCentralHeaderSignature = 0x02014b50;
constexpr std::uint32_t kEndSignature = 0x06054b50;
constexpr std::uint32_t kZip64EndSignature = 0x06064b50;
constexpr std::uint32_t kZip64LocatorSignature = 0x07064b50;
constexpr std::size_t kLocalHeaderSize = 30;
constexpr std::size_t kCentralHeaderSize = 46;
constexpr std::size_t kEndSize = 22;
constexpr std::size_t kZip64EndSize = 56;
constexpr std::size_t kZip64LocatorSize = 20;
// General-purpose flags LibTorch's reader cannot handle: encrypted, compressed patch data,
// strong encryption, masked local headers.
constexpr std::uint64_t kUnsupportedFlags = 0x0001 | 0x0020 | 0x0040 | 0x2000;
// The MS-DOS directory attribute in an entry's external attributes.
constexpr std::uint64_t kDosDirectoryAttribute = 0x10;
// Deflate, the one compression method besides storing that LibTorch's reader reads (its writer
// compresses the TorchScript code records).
constexpr std::uint64_t kDeflated = 8;
// A compressed record is inflated in full to check it; the code records of occplan's largest
// model are a few kilobytes.
constexpr std::uint64_t kMaxInflatedSize = 16u << 20;
constexpr std::uint64_t k16BitsSaturated = 0xFFFF;
constexpr std::uint64_t k32BitsSaturated = 0xFFFFFFFF;

[[noreturn]] void Broken(const std::string& what) {
  throw std::runtime_error(what);
}

/// The little-endian number of `width` bytes at `at`; the caller has checked the bounds.
std::uint64_t Le(const std::string& bytes, std::size_t at, int width) {
  std::uint64_t value = 0;
  for (int i = width - 1; i >= 0; --i)
    value = (value << 8) | static_cast<unsigned char>(bytes[at + static_cast<std::size_t>(i)]);
  return value;
}

std::string Lower(std::string text) {
  for (char& c : text) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return text;
}

/// The central directory's place, from the records that close the file.
struct Directory {
  std::uint64_t entries = 0;
  std::uint64_t size = 0;
  std::uint64_t offset = 0;
  std::uint64_t end = 0;  ///< Where the records after the directory start.
};

Directory ReadDirectoryRecords(const std::string& bytes) {
  const std::size_t n = bytes.size();
  if (n < kEndSize) Broken("too short for a zip archive (" + std::to_string(n) + " bytes)");
  const std::size_t eocd = n - kEndSize;
  if (Le(bytes, eocd, 4) != kEndSignature)
    Broken("no zip end-of-central-directory record at the end of the file (truncated?)");
  if (Le(bytes, eocd + 20, 2) != 0) Broken("the zip archive has a comment");
  if (Le(bytes, eocd + 4, 2) != 0 || Le(bytes, eocd + 6, 2) != 0)
    Broken("the zip archive spans several disks");
  Directory d;
  d.entries = Le(bytes, eocd + 10, 2);
  d.size = Le(bytes, eocd + 12, 4);
  d.offset = Le(bytes, eocd + 16, 4);
  d.end = eocd;
  if (Le(bytes, eocd + 8, 2) != d.entries) Broken("the zip archive spans several disks");
  const bool has_locator = eocd >= kZip64LocatorSize + kZip64EndSize &&
                           Le(bytes, eocd - kZip64LocatorSize, 4) == kZip64LocatorSignature;
  if (!has_locator) {
    if (d.entries == k16BitsSaturated || d.size == k32BitsSaturated || d.offset == k32BitsSaturated)
      Broken("the zip end-of-central-directory record needs a zip64 record, and there is none");
    return d;
  }
  const std::size_t locator = eocd - kZip64LocatorSize;
  const std::uint64_t record = Le(bytes, locator + 8, 8);
  if (Le(bytes, locator + 4, 4) != 0 || Le(bytes, locator + 16, 4) != 1)
    Broken("the zip archive spans several disks");
  if (record > locator - kZip64EndSize)
    Broken("the zip64 end-of-central-directory locator points outside the file");
  if (Le(bytes, record, 4) != kZip64EndSignature)
    Broken("no zip64 end-of-central-directory record where its locator points");
  if (Le(bytes, record + 4, 8) < kZip64EndSize - 12)
    Broken("the zip64 end-of-central-directory record is too short");
  if (Le(bytes, record + 16, 4) != 0 || Le(bytes, record + 20, 4) != 0)
    Broken("the zip archive spans several disks");
  const std::uint64_t entries = Le(bytes, record + 32, 8);
  const std::uint64_t size = Le(bytes, record + 40, 8);
  const std::uint64_t offset = Le(bytes, record + 48, 8);
  if (Le(bytes, record + 24, 8) != entries) Broken("the zip archive spans several disks");
  if ((d.entries != entries && d.entries != k16BitsSaturated) ||
      (d.size != size && d.size != k32BitsSaturated) ||
      (d.offset != offset && d.offset != k32BitsSaturated))
    Broken("the zip end-of-central-directory records disagree");
  d.entries = entries;
  d.size = size;
  d.offset = offset;
  d.end = record;
  return d;
}

/// Whether the `compressed` bytes at `data` begin with one raw deflate stream that inflates to
/// `size` bytes with CRC-32 `crc`, as LibTorch's reader needs (it ignores bytes after the
/// stream's end). Inflates in pieces; appends the inflated bytes to `out` when it is not null.
bool InflatesTo(const char* data, std::uint64_t compressed, std::uint64_t size, std::uint64_t crc,
                std::string* out = nullptr) {
  z_stream z{};
  if (inflateInit2(&z, -MAX_WBITS) != Z_OK) throw std::runtime_error("zlib cannot start inflating");
  z.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(data));
  z.avail_in = static_cast<uInt>(compressed);
  unsigned char piece[16384];
  std::uint64_t produced = 0;
  uLong running = crc32(0L, Z_NULL, 0);
  int status = Z_OK;
  while (status == Z_OK && produced <= size) {
    z.next_out = piece;
    z.avail_out = sizeof piece;
    status = inflate(&z, Z_NO_FLUSH);  // Z_BUF_ERROR when the input ends mid-stream
    const auto got = static_cast<uInt>(sizeof piece - z.avail_out);
    produced += got;
    running = crc32(running, piece, got);
    if (out != nullptr && produced <= size) out->append(reinterpret_cast<char*>(piece), got);
  }
  inflateEnd(&z);
  return status == Z_STREAM_END && produced == size && running == crc;
}

// ------------------------------------------------------------------ pickles

/// A record of the archive, by its name in lower case (LibTorch looks names up ignoring case).
struct Record {
  std::string name;
  std::uint64_t data = 0;        ///< Offset of its (stored or deflated) data.
  std::uint64_t size = 0;        ///< Its size, inflated.
  std::uint64_t compressed = 0;  ///< Its size in the file.
  std::uint64_t crc = 0;
  bool stored = true;
};
using Records = std::map<std::string, Record>;

// The pickle opcodes LibTorch's unpickler reads (protocol 2; torch/csrc/jit/serialization).
enum Op : unsigned char {
  kProto = 0x80,
  kStop = '.',
  kEmptyList = ']',
  kEmptyTuple = ')',
  kEmptyDict = '}',
  kBinPut = 'q',
  kLongBinPut = 'r',
  kMark = '(',
  kNewTrue = 0x88,
  kNewFalse = 0x89,
  kNone = 'N',
  kBinInt1 = 'K',
  kBinInt2 = 'M',
  kBinInt = 'J',
  kLong1 = 0x8a,
  kBinUnicode = 'X',
  kBinFloat = 'G',
  kTuple = 't',
  kTuple1 = 0x85,
  kTuple2 = 0x86,
  kTuple3 = 0x87,
  kAppends = 'e',
  kList = 'l',
  kDict = 'd',
  kSetItems = 'u',
  kSetItem = 's',
  kBinGet = 'h',
  kLongBinGet = 'j',
  kGlobal = 'c',
  kNewObj = 0x81,
  kBuild = 'b',
  kReduce = 'R',
  kBinPersId = 'Q',
};

// Containers nested deeper than this are refused: LibTorch frees nested values recursively,
// and a pickle of a few hundred kilobytes can nest tuples deeply enough to overflow the stack.
constexpr int kMaxNesting = 256;
// Tensors of more dimensions than this are refused (LibTorch's own limit is 64).
constexpr std::size_t kMaxDimensions = 64;

/// What the checker knows of a value on the unpickler's stack.
struct Value {
  enum Kind { kOther, kInt, kString, kTuple, kList, kDict, kStorageType, kStorage };
  Kind kind = kOther;
  std::int64_t number = 0;  ///< kInt: the value; kStorageType: the item size; kStorage: items.
  std::string text;         ///< kString.
  std::vector<std::shared_ptr<const Value>> items;  ///< kTuple.
  int nesting = 1;  ///< Containers from here down, this one included.
};
using ValuePtr = std::shared_ptr<const Value>;

ValuePtr Make(Value::Kind kind, std::int64_t number = 0, int nesting = 1) {
  auto v = std::make_shared<Value>();
  v->kind = kind;
  v->number = number;
  v->nesting = nesting;
  return v;
}

/// Item size of the storage class `torch.<name>` LibTorch writes for occplan's tensors, or 0.
std::int64_t StorageItemSize(const std::string& name) {
  static const std::map<std::string, std::int64_t> sizes = {
      {"ByteStorage", 1}, {"CharStorage", 1},     {"BoolStorage", 1}, {"ShortStorage", 2},
      {"HalfStorage", 2}, {"BFloat16Storage", 2}, {"IntStorage", 4},  {"FloatStorage", 4},
      {"LongStorage", 8}, {"DoubleStorage", 8}};
  const auto it = sizes.find(name);
  return it == sizes.end() ? 0 : it->second;
}

/// The functions a GLOBAL may name (LibTorch keeps them in a table that REDUCE and BUILD index).
enum class Function { kClass, kOrderedDict, kRebuildTensor, kIntList };

/// Checks one pickle record the way LibTorch's unpickler will read it. `tensor_dir` is where
/// its tensors' storages are ("<archive>/data/" for data.pkl), empty when it may hold none.
class PickleChecker {
 public:
  PickleChecker(const std::string& bytes, const Record& record, std::string tensor_dir,
                const Records& records)
      : p_(bytes.data() + record.data),
        n_(static_cast<std::size_t>(record.size)),
        name_(record.name),
        tensor_dir_(std::move(tensor_dir)),
        records_(records) {}

  void Check() {
    if (n_ < 2 || static_cast<unsigned char>(p_[0]) != kProto || p_[1] != 2)
      Fail("does not start with pickle protocol 2");
    at_ = 2;
    while (true) {
      if (at_ >= n_) Fail("ends before its STOP opcode");
      const std::size_t op_at = at_;
      const auto op = static_cast<unsigned char>(p_[at_++]);
      if (op == kStop) return;
      Step(op, op_at);
    }
  }

 private:
  [[noreturn]] void Fail(const std::string& what) const {
    Broken("pickle '" + name_.substr(0, 64) + "' " + what);
  }
  [[noreturn]] void FailAt(std::size_t at, const std::string& what) const {
    Fail("at byte " + std::to_string(at) + ": " + what);
  }

  std::uint64_t Read(int width, std::size_t op_at) {
    if (n_ - at_ < static_cast<std::size_t>(width)) FailAt(op_at, "argument runs past the end");
    std::uint64_t value = 0;
    for (int i = width - 1; i >= 0; --i)
      value = (value << 8) | static_cast<unsigned char>(p_[at_ + static_cast<std::size_t>(i)]);
    at_ += static_cast<std::size_t>(width);
    return value;
  }
  std::string ReadLine(std::size_t op_at) {
    const void* newline = std::memchr(p_ + at_, '\n', n_ - at_);
    if (newline == nullptr) FailAt(op_at, "GLOBAL name runs past the end");
    const std::size_t end = static_cast<std::size_t>(static_cast<const char*>(newline) - p_);
    std::string line(p_ + at_, end - at_);
    at_ = end + 1;
    return line;
  }

  void Need(std::size_t count, std::size_t op_at) const {
    if (stack_.size() < count)
      FailAt(op_at, "opcode needs " + std::to_string(count) + " values, the stack holds " +
                        std::to_string(stack_.size()));
  }
  std::size_t TakeMark(std::size_t op_at, bool needs_container) {
    if (marks_.empty()) FailAt(op_at, "opcode needs a MARK");
    const std::size_t mark = marks_.back();
    marks_.pop_back();
    if (needs_container && mark == 0) FailAt(op_at, "no container below the MARK");
    return mark;
  }
  void Push(ValuePtr v, std::size_t op_at) {
    if (v->nesting > kMaxNesting)
      FailAt(op_at, "values nest more than " + std::to_string(kMaxNesting) + " deep");
    stack_.push_back(std::move(v));
  }
  ValuePtr Pop() {
    ValuePtr v = std::move(stack_.back());
    stack_.pop_back();
    return v;
  }
  /// Pops down to `depth`, checking that no MARK is left above the stack.
  void PopTo(std::size_t depth, std::size_t op_at) {
    stack_.resize(depth);
    if (!marks_.empty() && marks_.back() > stack_.size())
      FailAt(op_at, "opcode takes values from below a MARK");
  }
  static int Nesting(const std::vector<ValuePtr>& values, std::size_t from) {
    int nesting = 0;
    for (std::size_t i = from; i < values.size(); ++i)
      nesting = std::max(nesting, values[i]->nesting);
    return nesting;
  }
  ValuePtr TupleOf(std::size_t from) const {
    auto v = std::make_shared<Value>();
    v->kind = Value::kTuple;
    v->items.assign(stack_.begin() + static_cast<std::ptrdiff_t>(from), stack_.end());
    v->nesting = Nesting(stack_, from) + 1;
    return v;
  }
  /// Adds the values above `from` to the container at `from - 1` (APPENDS, SETITEMS, SETITEM).
  void Fill(std::size_t from, std::size_t op_at) {
    const ValuePtr& container = stack_[from - 1];
    // LibTorch fills lists and dicts only; anything else becomes a value the checker does not
    // know (and LibTorch refuses).
    const bool fillable = container->kind == Value::kList || container->kind == Value::kDict;
    ValuePtr filled = Make(fillable ? container->kind : Value::kOther, 0,
                           std::max(container->nesting, Nesting(stack_, from) + 1));
    PopTo(from, op_at);
    const int nesting = filled->nesting;
    stack_.back() = std::move(filled);
    if (nesting > kMaxNesting)
      FailAt(op_at, "values nest more than " + std::to_string(kMaxNesting) + " deep");
  }

  void Step(unsigned char op, std::size_t op_at) {
    switch (op) {
      case kEmptyList:
        return Push(Make(Value::kList), op_at);
      case kEmptyTuple:
        return Push(Make(Value::kTuple), op_at);
      case kEmptyDict:
        return Push(Make(Value::kDict), op_at);
      case kNewTrue:
      case kNewFalse:
      case kNone:
        return Push(Make(Value::kOther), op_at);
      case kBinInt1:
        return Push(Make(Value::kInt, static_cast<std::int64_t>(Read(1, op_at))), op_at);
      case kBinInt2:
        return Push(Make(Value::kInt, static_cast<std::int64_t>(Read(2, op_at))), op_at);
      case kBinInt:
        return Push(Make(Value::kInt,
                         static_cast<std::int32_t>(static_cast<std::uint32_t>(Read(4, op_at)))),
                    op_at);
      case kLong1: {
        if (Read(1, op_at) != 8) FailAt(op_at, "LONG1 of other than 8 bytes");
        return Push(Make(Value::kInt, static_cast<std::int64_t>(Read(8, op_at))), op_at);
      }
      case kBinFloat:
        Read(8, op_at);
        return Push(Make(Value::kOther), op_at);
      case kBinUnicode: {
        const std::uint64_t length = Read(4, op_at);
        if (length > n_ - at_)
          FailAt(op_at, "string of " + std::to_string(length) + " bytes runs past the end");
        auto v = std::make_shared<Value>();
        v->kind = Value::kString;
        v->text.assign(p_ + at_, static_cast<std::size_t>(length));
        at_ += static_cast<std::size_t>(length);
        return Push(std::move(v), op_at);
      }
      case kBinPut:
      case kLongBinPut: {
        const std::uint64_t id = Read(op == kBinPut ? 1 : 4, op_at);
        Need(1, op_at);
        // LibTorch grows its memo to the index given: indices must come in order.
        if (id > memo_.size())
          FailAt(op_at, "memo index " + std::to_string(id) + " skips past the memo's " +
                            std::to_string(memo_.size()) + " entries");
        if (id == memo_.size()) {
          memo_.push_back(stack_.back());
        } else {
          memo_[static_cast<std::size_t>(id)] = stack_.back();
        }
        return;
      }
      case kBinGet:
      case kLongBinGet: {
        const std::uint64_t id = Read(op == kBinGet ? 1 : 4, op_at);
        if (id >= memo_.size()) FailAt(op_at, "memo index " + std::to_string(id) + " is unset");
        const ValuePtr& v = memo_[static_cast<std::size_t>(id)];
        // A second reference to a list or dict could make it contain itself (LibTorch would
        // leak the cycle); LibTorch's writer never refers to one twice.
        if (v->kind == Value::kList || v->kind == Value::kDict)
          FailAt(op_at, "memo reference to a list or dict");
        return Push(v, op_at);
      }
      case kMark:
        marks_.push_back(stack_.size());
        return;
      case kTuple: {
        const std::size_t mark = TakeMark(op_at, false);
        ValuePtr t = TupleOf(mark);
        PopTo(mark, op_at);
        return Push(std::move(t), op_at);
      }
      case kTuple1:
      case kTuple2:
      case kTuple3: {
        const std::size_t count = op == kTuple1 ? 1 : op == kTuple2 ? 2 : 3;
        Need(count, op_at);
        const std::size_t from = stack_.size() - count;
        ValuePtr t = TupleOf(from);
        PopTo(from, op_at);
        return Push(std::move(t), op_at);
      }
      case kList:
      case kDict: {
        const std::size_t mark = TakeMark(op_at, false);
        if (op == kDict && (stack_.size() - mark) % 2 != 0) FailAt(op_at, "DICT of an odd count");
        const int nesting = Nesting(stack_, mark) + 1;
        PopTo(mark, op_at);
        return Push(Make(op == kList ? Value::kList : Value::kDict, 0, nesting), op_at);
      }
      case kAppends:
      case kSetItems: {
        const std::size_t mark = TakeMark(op_at, true);
        if (op == kSetItems && (stack_.size() - mark) % 2 != 0)
          FailAt(op_at, "SETITEMS of an odd count");
        return Fill(mark, op_at);
      }
      case kSetItem:
        Need(3, op_at);
        return Fill(stack_.size() - 2, op_at);
      case kGlobal: {
        const std::string module = ReadLine(op_at);
        const std::string name = ReadLine(op_at);
        if (module == "torch") {
          const std::int64_t item_size = StorageItemSize(name);
          if (item_size == 0) FailAt(op_at, "GLOBAL torch." + name.substr(0, 64) + " is not read");
          return Push(Make(Value::kStorageType, item_size), op_at);
        }
        Function f;
        if (module == "__torch__" || module.rfind("__torch__.", 0) == 0) {
          f = Function::kClass;
        } else if (module == "collections" && name == "OrderedDict") {
          f = Function::kOrderedDict;
        } else if (module == "torch._utils" && name == "_rebuild_tensor_v2") {
          f = Function::kRebuildTensor;
        } else if (module == "torch.jit._pickle" && name == "build_intlist") {
          f = Function::kIntList;  // the debug pickles' source ranges
        } else {
          FailAt(op_at, "GLOBAL " + module.substr(0, 64) + "." + name.substr(0, 64) +
                            " is not one occplan's checkpoints use");
        }
        functions_.push_back(f);
        return Push(Make(Value::kInt, static_cast<std::int64_t>(functions_.size() - 1)), op_at);
      }
      case kNewObj:
        Need(1, op_at);
        return PopTo(stack_.size() - 1, op_at);
      case kBuild:
      case kReduce: {
        Need(2, op_at);
        const ValuePtr argument = stack_.back();
        const ValuePtr& function = stack_[stack_.size() - 2];
        if (function->kind != Value::kInt || function->number < 0 ||
            static_cast<std::uint64_t>(function->number) >= functions_.size())
          FailAt(op_at, "REDUCE or BUILD of something that is not a GLOBAL");
        if (functions_[static_cast<std::size_t>(function->number)] == Function::kRebuildTensor)
          CheckRebuildTensor(*argument, op_at);
        const int nesting = argument->nesting + 1;
        PopTo(stack_.size() - 2, op_at);
        return Push(Make(Value::kOther, 0, nesting), op_at);
      }
      case kBinPersId: {
        Need(1, op_at);
        const ValuePtr storage = CheckPersistentId(*stack_.back(), op_at);
        stack_.back() = storage;
        return;
      }
      default:
        FailAt(op_at, "opcode " + std::to_string(op) + " is not one LibTorch reads");
    }
  }

  /// A storage reference: ("storage", torch.<T>Storage, key, location, items), whose record
  /// "<tensor_dir><key>" holds at least items * item size bytes.
  ValuePtr CheckPersistentId(const Value& id, std::size_t op_at) const {
    const auto& v = id.items;
    if (id.kind != Value::kTuple || v.size() != 5 || v[0]->kind != Value::kString ||
        v[0]->text != "storage" || v[1]->kind != Value::kStorageType ||
        v[2]->kind != Value::kString || v[3]->kind != Value::kString || v[4]->kind != Value::kInt)
      FailAt(op_at, "persistent id is not a storage reference");
    if (tensor_dir_.empty()) FailAt(op_at, "storage reference in a pickle without tensors");
    const std::string& location = v[3]->text;
    if (location.empty() || location.size() > 32 ||
        location.find_first_not_of("abcdefghijklmnopqrstuvwxyz0123456789:") != std::string::npos)
      FailAt(op_at, "storage location '" + location.substr(0, 32) + "' is not a device name");
    const std::int64_t items = v[4]->number;
    const std::int64_t item_size = v[1]->number;
    if (items < 0) FailAt(op_at, "storage of " + std::to_string(items) + " items");
    if (items > 0) {
      const auto it = records_.find(Lower(tensor_dir_ + v[2]->text));
      if (it == records_.end())
        FailAt(op_at, "storage '" + v[2]->text.substr(0, 64) + "' has no record");
      if (static_cast<std::uint64_t>(items) >
          it->second.size / static_cast<std::uint64_t>(item_size))
        FailAt(op_at, "storage '" + v[2]->text.substr(0, 64) + "' of " + std::to_string(items) +
                          " items is larger than its record (" + std::to_string(it->second.size) +
                          " bytes)");
    }
    return Make(Value::kStorage, items);
  }

  /// The argument of torch._utils._rebuild_tensor_v2: (storage, offset, sizes, strides, ...),
  /// a view that stays inside its storage.
  void CheckRebuildTensor(const Value& argument, std::size_t op_at) const {
    const auto& v = argument.items;
    const auto ints = [](const Value& t) {
      if (t.kind != Value::kTuple) return false;
      for (const ValuePtr& i : t.items)
        if (i->kind != Value::kInt) return false;
      return true;
    };
    if (argument.kind != Value::kTuple || v.size() < 4 || v[0]->kind != Value::kStorage ||
        v[1]->kind != Value::kInt || !ints(*v[2]) || !ints(*v[3]))
      FailAt(op_at, "tensor is not (storage, offset, sizes, strides, ...)");
    const auto& sizes = v[2]->items;
    const auto& strides = v[3]->items;
    if (sizes.size() != strides.size() || sizes.size() > kMaxDimensions)
      FailAt(op_at, "tensor of " + std::to_string(sizes.size()) + " sizes and " +
                        std::to_string(strides.size()) + " strides");
    const auto storage_items = static_cast<std::uint64_t>(v[0]->number);
    const std::int64_t offset = v[1]->number;
    if (offset < 0 || static_cast<std::uint64_t>(offset) > storage_items)
      FailAt(op_at, "tensor offset " + std::to_string(offset) + " outside its storage of " +
                        std::to_string(storage_items) + " items");
    // Element count and the last element's index, both capped at one past the storage (so
    // that nothing overflows): the view must lie inside the storage.
    const std::uint64_t cap = storage_items + 1;
    const auto mul = [cap](std::uint64_t a, std::uint64_t b) {
      return b != 0 && a > cap / b ? cap : std::min(a * b, cap);
    };
    const auto add = [cap](std::uint64_t a, std::uint64_t b) { return std::min(a + b, cap); };
    bool empty = false;
    std::uint64_t count = 1, last = static_cast<std::uint64_t>(offset);
    for (std::size_t d = 0; d < sizes.size(); ++d) {
      const std::int64_t size = sizes[d]->number, stride = strides[d]->number;
      if (size < 0 || stride < 0) FailAt(op_at, "tensor with a negative size or stride");
      if (size == 0) {
        empty = true;
        continue;
      }
      count = mul(count, static_cast<std::uint64_t>(size));
      last =
          add(last, mul(static_cast<std::uint64_t>(size - 1), static_cast<std::uint64_t>(stride)));
    }
    if (!empty && (count > storage_items || last >= storage_items))
      FailAt(op_at,
             "tensor reaches past its storage of " + std::to_string(storage_items) + " items");
  }

  const char* p_;
  std::size_t n_;
  std::size_t at_ = 0;
  const std::string& name_;
  std::string tensor_dir_;
  const Records& records_;
  std::vector<ValuePtr> stack_;
  std::vector<std::size_t> marks_;
  std::vector<ValuePtr> memo_;
  std::vector<Function> functions_;
};

// ------------------------------------------------------------------ TorchScript code

/// Checks a TorchScript class record ("<archive>/code/....py") against the form LibTorch's
/// writer gives the modules of an OutputArchive, which is all occplan's checkpoints hold: one
/// class of attributes, no methods. LibTorch compiles these records when it opens the archive,
/// and its compiler crashes on some small edits of them (a class constant without a type,
/// e.g. `__buffers_ = []`), so nothing else is handed to it.
class CodeChecker {
 public:
  CodeChecker(const std::string& text, const std::string& name) : text_(text), name_(name) {}

  void Check() {
    std::size_t line_number = 0;
    for (std::size_t at = 0; at < text_.size();) {
      const std::size_t end = std::min(text_.find('\n', at), text_.size());
      line_ = text_.substr(at, end - at);
      ++line_number;
      pos_ = 0;
      if (!Line(line_number == 1))
        Broken("code '" + name_.substr(0, 64) + "' line " + std::to_string(line_number) +
               " is not an attribute declaration of the form LibTorch writes: '" +
               line_.substr(0, 64) + "'");
      at = end + 1;
    }
    if (line_number == 0) Broken("code '" + name_.substr(0, 64) + "' is empty");
  }

 private:
  bool Line(bool first) {
    if (first) return Literal("class Module(Module):") && End();
    if (line_.empty()) return true;
    if (!Literal("  ")) return false;
    if (Literal("__parameters__ = [") || Literal("__buffers__ = [")) {
      while (!Literal("]")) {
        if (!Quoted() || !Literal(", ")) return false;
      }
      return End();
    }
    if (Literal("__annotations__ = []")) return End();
    if (Literal("__annotations__[")) return Quoted() && Literal("] = ") && Type(0) && End();
    return Identifier() && Literal(" : ") && Type(0) && End();
  }

  bool End() const { return pos_ == line_.size(); }
  bool Literal(const char* text) {
    const std::size_t n = std::strlen(text);
    if (line_.compare(pos_, n, text) != 0) return false;
    pos_ += n;
    return true;
  }
  static bool IdentifierStart(char c) {
    return c == '_' || (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z');
  }
  bool Identifier() {
    if (pos_ >= line_.size() || !IdentifierStart(line_[pos_])) return false;
    while (pos_ < line_.size() &&
           (IdentifierStart(line_[pos_]) || (line_[pos_] >= '0' && line_[pos_] <= '9')))
      ++pos_;
    return true;
  }
  /// A double-quoted name of printable characters other than quotes and backslashes.
  bool Quoted() {
    if (!Literal("\"")) return false;
    const std::size_t start = pos_;
    while (pos_ < line_.size() && line_[pos_] != '"') {
      const auto c = static_cast<unsigned char>(line_[pos_]);
      if (c < 0x20 || c >= 0x7f || c == '\\') return false;
      ++pos_;
    }
    return pos_ - start <= 256 && Literal("\"");
  }
  /// int, float, bool, str, Tensor, __torch__.<names> or Tuple / List / Optional / Dict of
  /// types, nested at most 8 deep.
  bool Type(int depth) {
    if (depth > 8) return false;
    for (const char* simple : {"int", "float", "bool", "str", "Tensor"}) {
      const std::size_t before = pos_;
      if (Literal(simple) && !Continues()) return true;
      pos_ = before;
    }
    if (Literal("__torch__")) {
      while (Literal("."))
        if (!Identifier()) return false;
      return true;
    }
    for (const char* generic : {"Tuple[", "List[", "Optional[", "Dict["}) {
      if (!Literal(generic)) continue;
      if (!Type(depth + 1)) return false;
      while (Literal(", "))
        if (!Type(depth + 1)) return false;
      return Literal("]");
    }
    return false;
  }
  /// Whether an identifier continues at the current position ("int" in "integer").
  bool Continues() const {
    return pos_ < line_.size() &&
           (IdentifierStart(line_[pos_]) || (line_[pos_] >= '0' && line_[pos_] <= '9'));
  }

  const std::string& text_;
  const std::string& name_;
  std::string line_;
  std::size_t pos_ = 0;
};

/// The record "<archive>/version": a decimal number in the range this LibTorch reads.
void CheckVersionRecord(const std::string& bytes, const Records& records,
                        const std::string& prefix) {
  const auto version = records.find(Lower(prefix + "version"));
  if (version == records.end()) Broken("the archive has no version record");
  if (!version->second.stored)
    Broken("the archive's version record is compressed (LibTorch stores it)");
  std::string text = bytes.substr(static_cast<std::size_t>(version->second.data),
                                  static_cast<std::size_t>(version->second.size));
  if (!text.empty() && text.back() == '\n') text.pop_back();
  const bool digits = !text.empty() && text.size() <= 18 &&
                      text.find_first_not_of("0123456789") == std::string::npos;
  const std::uint64_t number = digits ? std::stoull(text) : 0;
  if (!digits || number < caffe2::serialize::kMinSupportedFileFormatVersion ||
      number > caffe2::serialize::kMaxSupportedFileFormatVersion)
    Broken("the archive's file format version '" + text.substr(0, 20) +
           "' is not one this LibTorch reads (" +
           std::to_string(caffe2::serialize::kMinSupportedFileFormatVersion) + " to " +
           std::to_string(caffe2::serialize::kMaxSupportedFileFormatVersion) + ")");
}

}  // namespace

std::uint32_t Crc32(const char* data, std::size_t size) {
  uLong crc = crc32(0L, Z_NULL, 0);
  for (std::size_t done = 0; done < size;) {
    const auto piece = static_cast<uInt>(std::min<std::size_t>(size - done, 1u << 30));
    crc = crc32(crc, reinterpret_cast<const Bytef*>(data + done), piece);
    done += piece;
  }
  return static_cast<std::uint32_t>(crc);
}

void CheckArchiveFraming(const std::string& bytes) {
  const Directory d = ReadDirectoryRecords(bytes);
  if (d.entries == 0) Broken("the zip archive is empty");
  if (d.offset > d.end || d.size > d.end - d.offset)
    Broken("the zip central directory lies outside the file");
  if (d.entries > d.size / kCentralHeaderSize)
    Broken("the zip central directory is too small for its " + std::to_string(d.entries) +
           " entries");
  std::string prefix;
  Records records;
  std::size_t at = static_cast<std::size_t>(d.offset);
  const std::size_t directory_end = static_cast<std::size_t>(d.offset + d.size);
  for (std::uint64_t i = 0; i < d.entries; ++i) {
    const std::string entry = "zip entry " + std::to_string(i);
    if (directory_end - at < kCentralHeaderSize || Le(bytes, at, 4) != kCentralHeaderSignature)
      Broken(entry + ": no central directory header where one should be");
    const std::uint64_t flags = Le(bytes, at + 8, 2);
    const std::uint64_t method = Le(bytes, at + 10, 2);
    const std::uint64_t crc = Le(bytes, at + 16, 4);
    const std::uint64_t compressed = Le(bytes, at + 20, 4);
    const std::uint64_t size = Le(bytes, at + 24, 4);
    const std::size_t name_length = static_cast<std::size_t>(Le(bytes, at + 28, 2));
    const std::size_t header_length = kCentralHeaderSize + name_length +
                                      static_cast<std::size_t>(Le(bytes, at + 30, 2)) +
                                      static_cast<std::size_t>(Le(bytes, at + 32, 2));
    const std::uint64_t disk = Le(bytes, at + 34, 2);
    const std::uint64_t attributes = Le(bytes, at + 38, 4);
    const std::uint64_t local = Le(bytes, at + 42, 4);
    if (header_length > directory_end - at)
      Broken(entry + ": its header runs past the central directory");
    const std::string name = bytes.substr(at + kCentralHeaderSize, name_length);
    const std::string named = entry + " ('" + name.substr(0, 64) + "')";
    if (disk != 0) Broken(named + " is on another disk");
    if (flags & kUnsupportedFlags) Broken(named + " is encrypted or a patch");
    if (method != 0 && method != kDeflated)
      Broken(named + " is compressed with method " + std::to_string(method) +
             " (LibTorch reads stored and deflated records)");
    if (method == 0 && compressed != size) Broken(named + " is stored with two different sizes");
    if (method == kDeflated && size > kMaxInflatedSize)
      Broken(named + " inflates to " + std::to_string(size) + " bytes (more than " +
             std::to_string(kMaxInflatedSize) + ")");
    if (compressed == k32BitsSaturated || size == k32BitsSaturated || local == k32BitsSaturated)
      Broken(named + " needs zip64 sizes (over 4 GiB)");
    if (name.empty() || name.back() == '/' || (attributes & kDosDirectoryAttribute))
      Broken(named + " is a directory");
    if (local > d.offset || d.offset - local < kLocalHeaderSize ||
        Le(bytes, static_cast<std::size_t>(local), 4) != kLocalHeaderSignature)
      Broken(named + ": no local header where its directory entry points");
    const std::uint64_t data =
        local + kLocalHeaderSize + Le(bytes, local + 26, 2) + Le(bytes, local + 28, 2);
    if (data > d.offset || compressed > d.offset - data)
      Broken(named + ": its data runs into the central directory");
    if (method == kDeflated) {
      if (!InflatesTo(bytes.data() + data, compressed, size, crc))
        Broken(named + ": its deflated data is damaged (it does not inflate to " +
               std::to_string(size) + " bytes with its CRC-32)");
    } else if (Crc32(bytes.data() + data, static_cast<std::size_t>(size)) != crc) {
      Broken(named + ": CRC-32 mismatch (the data is damaged)");
    }
    if (i == 0) {
      const std::size_t slash = name.find('/');
      if (slash == std::string::npos) Broken(named + " is not inside an archive folder");
      prefix = name.substr(0, slash + 1);
    }
    // LibTorch looks records up by name ignoring case: a second record of the same name could
    // be the one it reads.
    if (!records.emplace(Lower(name), Record{name, data, size, compressed, crc, method == 0})
             .second)
      Broken(named + ": a second record of that name");
    at += header_length;
  }

  CheckVersionRecord(bytes, records, prefix);

  // Every pickle LibTorch may unpickle: "<archive>/<name>.pkl" (its tensors' storages under
  // "<archive>/<name>/") and the debug pickles beside the code ("*.debug_pkl", no tensors).
  const std::string lower_prefix = Lower(prefix);
  for (const auto& [lower, record] : records) {
    const bool pkl = lower.size() > 4 && lower.compare(lower.size() - 4, 4, ".pkl") == 0;
    const bool debug = lower.size() > 10 && lower.compare(lower.size() - 10, 10, ".debug_pkl") == 0;
    if (!pkl && !debug) continue;
    if (!record.stored) Broken("pickle '" + record.name.substr(0, 64) + "' is compressed");
    std::string tensor_dir;
    if (pkl && lower.rfind(lower_prefix, 0) == 0 &&
        lower.find('/', lower_prefix.size()) == std::string::npos)
      tensor_dir = lower.substr(0, lower.size() - 4) + "/";
    PickleChecker(bytes, record, tensor_dir, records).Check();
  }

  // Every TorchScript class LibTorch compiles: "<archive>/code/....py".
  for (const auto& [lower, record] : records) {
    if (lower.rfind(lower_prefix + "code/", 0) != 0 || lower.size() < 3 ||
        lower.compare(lower.size() - 3, 3, ".py") != 0)
      continue;
    std::string text;
    if (record.stored) {
      text = bytes.substr(static_cast<std::size_t>(record.data),
                          static_cast<std::size_t>(record.size));
    } else {
      InflatesTo(bytes.data() + record.data, record.compressed, record.size, record.crc, &text);
    }
    CodeChecker(text, record.name).Check();
  }
}

}  // namespace occplan::train

// A minimal protobuf wire encoder for hand-made WOMD Scenario bytes (test fixtures only).
#pragma once

#include <cstdint>
#include <cstring>
#include <string>

namespace occplan::testing {

inline std::string Varint(std::uint64_t v) {
  std::string out;
  while (v >= 0x80) {
    out.push_back(static_cast<char>((v & 0x7F) | 0x80));
    v >>= 7;
  }
  out.push_back(static_cast<char>(v));
  return out;
}
inline std::string Key(int field, int wire_type) {
  return Varint(static_cast<std::uint64_t>(field) << 3 | static_cast<std::uint64_t>(wire_type));
}
inline std::string VarintField(int field, std::uint64_t v) { return Key(field, 0) + Varint(v); }
inline std::string DoubleField(int field, double v) {
  char b[8];
  std::memcpy(b, &v, 8);
  return Key(field, 1) + std::string(b, 8);
}
inline std::string FloatField(int field, float v) {
  char b[4];
  std::memcpy(b, &v, 4);
  return Key(field, 5) + std::string(b, 4);
}
inline std::string BytesField(int field, const std::string& bytes) {
  return Key(field, 2) + Varint(bytes.size()) + bytes;
}

}  // namespace occplan::testing

// MCAP's little-endian record encoding (mcap.dev/spec#serialization), shared by the writer and
// the reader: Out appends fields, In reads them with every length checked against what is there.
#pragma once

#include <cstdint>
#include <cstring>
#include <string>
#include <string_view>

#include "fb/mcap.hpp"

namespace fb::mcap::detail {

inline constexpr char kMagic[8] = {'\x89', 'M', 'C', 'A', 'P', '0', '\r', '\n'};
enum Op : std::uint8_t {
  kHeader = 0x01,
  kFooter,
  kSchema,
  kChannel,
  kMessage,
  kChunk,
  kMessageIndex,
  kChunkIndex,
  kAttachment,
  kAttachmentIndex,
  kStatistics,
  kMetadata,
  kMetadataIndex,
  kSummaryOffset,
  kDataEnd,
};
inline constexpr std::size_t kRecordPrefix = 9; // opcode + u64 length
inline constexpr std::size_t kFooterBytes = kRecordPrefix + 8 + 8 + 4;

struct Out {
  std::string b;
  template <class T> void put(T v) {
    char raw[sizeof(T)];
    std::memcpy(raw, &v, sizeof(T)); // x86-64 and ARM Linux: little-endian, as MCAP
    b.append(raw, sizeof(T));
  }
  void u8(std::uint8_t v) { put(v); }
  void u16(std::uint16_t v) { put(v); }
  void u32(std::uint32_t v) { put(v); }
  void u64(std::uint64_t v) { put(v); }
  void str(std::string_view s) {
    u32(std::uint32_t(s.size()));
    b.append(s);
  }
  void bytes32(std::string_view s) { str(s); }
  void map(const StringMap &m) {
    Out inner;
    for (auto &[k, v] : m)
      inner.str(k), inner.str(v);
    bytes32(inner.b);
  }
  // Appends a whole record: opcode, length, content.
  void record(std::uint8_t op, std::string_view content) {
    u8(op);
    u64(content.size());
    b.append(content);
  }
};

struct In {
  const char *p;
  std::size_t n, at = 0;
  bool ok = true;
  In(std::string_view s) : p(s.data()), n(s.size()) {}
  bool has(std::size_t k) const { return ok && n - at >= k; }
  template <class T> T get() {
    T v{};
    if (!has(sizeof(T))) {
      ok = false;
      return v;
    }
    std::memcpy(&v, p + at, sizeof(T));
    at += sizeof(T);
    return v;
  }
  std::uint8_t u8() { return get<std::uint8_t>(); }
  std::uint16_t u16() { return get<std::uint16_t>(); }
  std::uint32_t u32() { return get<std::uint32_t>(); }
  std::uint64_t u64() { return get<std::uint64_t>(); }
  std::string_view take(std::uint64_t k) {
    if (!has(0) || k > n - at) {
      ok = false;
      return {};
    }
    std::string_view s(p + at, std::size_t(k));
    at += std::size_t(k);
    return s;
  }
  std::string str() { return std::string(take(u32())); }
  StringMap map() {
    In inner(take(u32()));
    StringMap m;
    while (ok && inner.ok && inner.at < inner.n) {
      std::string k = inner.str();
      m[k] = inner.str();
    }
    ok = ok && inner.ok;
    return m;
  }
  std::string_view rest() { return take(n - at); }
};

} // namespace fb::mcap::detail

// The MCAP reader: the data section in file order, every length checked against the bytes there
// and every chunk's CRC and size checked after decompression; the first bad or missing byte ends
// the scan with what was read before it (a recording cut short by kill -9 ends at a whole chunk).
#include <algorithm>
#include <array>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fcntl.h>
#include <lz4frame.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zlib.h>
#include <zstd.h>

#include "codec.hpp"
#include "fb/types.hpp"

namespace fb::mcap {

using detail::In;

std::uint32_t crc32(const void *data, std::size_t n, std::uint32_t crc) {
  // zlib's (braided, several bytes a step): a byte-wise table made the uncompressed writer
  // CRC-bound at 71 MB/s (fb-bench --only record).
  return std::uint32_t(crc32_z(crc, static_cast<const Bytef *>(data), n));
}

namespace {

// A chunk claiming more than this uncompressed is refused, not allocated (a hostile file).
constexpr std::uint64_t kMaxChunkBytes = 1ull << 30;

std::string at(std::uint64_t off) {
  return "at byte " + std::to_string(off);
}

// The chunk's records, or "" with why set.
std::string inflate(const std::string &comp, std::string_view body, std::uint64_t size,
                    std::string &why) {
  if (size > kMaxChunkBytes) {
    why = "claims " + std::to_string(size) + " bytes uncompressed (at most 1 GiB)";
    return {};
  }
  if (comp.empty()) {
    if (body.size() != size)
      why = "holds " + std::to_string(body.size()) + " bytes, claims " + std::to_string(size);
    return std::string(body);
  }
  std::string out(std::size_t(size), '\0'); // only what a decompressor fills
  if (comp == "zstd") {
    std::size_t n = ZSTD_decompress(out.data(), out.size(), body.data(), body.size());
    if (ZSTD_isError(n) || n != size)
      why = std::string("zstd: ") + (ZSTD_isError(n) ? ZSTD_getErrorName(n) : "size differs");
    return out;
  }
  if (comp == "lz4") {
    LZ4F_dctx *ctx = nullptr;
    if (std::size_t e = LZ4F_createDecompressionContext(&ctx, LZ4F_VERSION); LZ4F_isError(e)) {
      why = std::string("lz4: ") + LZ4F_getErrorName(e);
      return {};
    }
    std::size_t dst = out.size(), src = body.size();
    std::size_t r = LZ4F_decompress(ctx, out.data(), &dst, body.data(), &src, nullptr);
    LZ4F_freeDecompressionContext(ctx);
    if (LZ4F_isError(r) || r != 0 || dst != size)
      why = std::string("lz4: ") + (LZ4F_isError(r) ? LZ4F_getErrorName(r) : "size differs");
    return out;
  }
  why = "unknown compression '" + printable(comp) + "'";
  return {};
}

// One record (not a chunk) to the visitor; false if its fields do not fit its length.
bool visit_record(std::uint8_t op, std::string_view body, const Visitor &v) {
  In r(body);
  switch (op) {
  case detail::kHeader: {
    std::string profile = r.str(), lib = r.str();
    if (r.ok && v.header)
      v.header(profile, lib);
    break;
  }
  case detail::kSchema: {
    Schema s;
    s.id = r.u16(), s.name = r.str(), s.encoding = r.str(), s.data = r.str();
    if (r.ok && v.schema)
      v.schema(s);
    break;
  }
  case detail::kChannel: {
    Channel c;
    c.id = r.u16(), c.schema_id = r.u16(), c.topic = r.str(), c.message_encoding = r.str();
    c.metadata = r.map();
    if (r.ok && v.channel)
      v.channel(c);
    break;
  }
  case detail::kMessage: {
    Message m;
    m.channel_id = r.u16(), m.sequence = r.u32(), m.log_time = r.u64(), m.publish_time = r.u64();
    m.data = r.rest();
    if (r.ok && v.message)
      v.message(m);
    break;
  }
  case detail::kMetadata: {
    std::string name = r.str();
    StringMap kv = r.map();
    if (r.ok && v.metadata)
      v.metadata(name, kv);
    break;
  }
  default:
    break; // indexes, statistics, attachments, records of later versions: not needed here
  }
  return r.ok;
}

// A chunk: decompressed, checked, its records visited. "" or what was wrong.
std::string visit_chunk(std::string_view body, const Visitor &v) {
  In r(body);
  r.u64(), r.u64();
  std::uint64_t size = r.u64();
  std::uint32_t crc = r.u32();
  std::string comp = r.str();
  std::string_view packed = r.take(r.u64());
  if (!r.ok)
    return "its fields do not fit its length";
  std::string why;
  std::string raw = inflate(comp, packed, size, why);
  if (!why.empty())
    return why;
  if (crc != 0 && crc32(raw.data(), raw.size()) != crc)
    return "CRC mismatch";
  In in(raw);
  while (in.at < in.n) {
    std::uint8_t op = in.u8();
    std::string_view rec = in.take(in.u64());
    if (!in.ok)
      return "a record inside runs past the chunk's end";
    if (!visit_record(op, rec, v))
      return "a record inside (opcode " + std::to_string(op) + ") does not fit its length";
  }
  if (v.chunk)
    v.chunk(comp, packed.size(), size);
  return {};
}

bool footer_ok(std::string_view file, std::uint64_t summary_from) {
  if (file.size() < detail::kFooterBytes + 8 ||
      file.substr(file.size() - 8) != std::string_view(detail::kMagic, 8))
    return false;
  In f(file.substr(file.size() - 8 - detail::kFooterBytes, detail::kFooterBytes));
  if (f.u8() != detail::kFooter || f.u64() != 20)
    return false;
  std::uint64_t start = f.u64();
  return start >= summary_from && start <= file.size();
}

} // namespace

// The chunk start offsets the summary's chunk indexes give, sorted (empty without an intact
// footer): where to pick up again after a record whose own length cannot be trusted.
std::vector<std::uint64_t> indexed_chunks(std::string_view file, std::uint64_t from) {
  std::vector<std::uint64_t> out;
  if (!footer_ok(file, from))
    return out;
  In f(file.substr(file.size() - 8 - detail::kFooterBytes, detail::kFooterBytes));
  f.u8(), f.u64();
  In in(file.substr(0, file.size() - 8 - detail::kFooterBytes));
  in.at = std::size_t(f.u64());
  while (in.at < in.n) {
    std::uint8_t op = in.u8();
    In rec(in.take(in.u64()));
    if (!in.ok)
      break;
    if (op != detail::kChunkIndex)
      continue;
    rec.u64(), rec.u64(); // message start and end time
    std::uint64_t start = rec.u64();
    if (rec.ok && start >= from && start < file.size())
      out.push_back(start);
  }
  std::sort(out.begin(), out.end());
  return out;
}

Result<ScanEnd> scan_bytes(std::string_view file, const Visitor &v) {
  ScanEnd end;
  end.size = file.size();
  if (file.size() < 8 || file.substr(0, 8) != std::string_view(detail::kMagic, 8))
    return {Errc::invalid_argument, "not an MCAP file (no MCAP magic at its start)"};
  In in(file);
  in.at = end.valid = 8;
  std::vector<std::uint64_t> chunks = indexed_chunks(file, 8);
  std::uint64_t more = 0; // a file of garbage must not make a list as long as itself
  auto note = [&](std::string what) {
    if (end.damaged.size() < 100)
      end.damaged.push_back(std::move(what));
    else
      end.damaged.back() = "... and " + std::to_string(++more) + " more damaged records";
  };
  // Past a record that is damaged inside but whose length is sound, the next record follows it;
  // past one whose length is not (it runs past the file, or a chunk whose length the index
  // contradicts), the next indexed chunk is the next place known to be a record.
  auto resync = [&](std::uint64_t rec_at, const std::string &why) {
    auto next = std::upper_bound(chunks.begin(), chunks.end(), rec_at);
    std::uint64_t to = next == chunks.end() ? file.size() : *next;
    note("bytes " + std::to_string(rec_at) + ".." + std::to_string(to) + " skipped: " + why);
    in.at = std::size_t(to), in.ok = true;
    return next != chunks.end();
  };
  while (true) {
    if (in.at == in.n) {
      end.stopped = "the file ends " + at(in.at) + " without a data end (not finished)";
      break;
    }
    std::uint64_t rec_at = in.at;
    std::uint8_t op = in.u8();
    std::string_view body = in.take(in.u64());
    bool indexed = std::binary_search(chunks.begin(), chunks.end(), rec_at);
    if (!in.ok || (!chunks.empty() && (op == detail::kChunk) != indexed)) {
      std::string why = !in.ok ? "the record " + at(rec_at) + " runs past the end of the file"
                               : "the record " + at(rec_at) + " disagrees with the chunk index";
      if (!chunks.empty() && resync(rec_at, why))
        continue;
      end.stopped = why + (in.ok ? "" : " (cut short)");
      break;
    }
    if (op == detail::kDataEnd) {
      end.valid = in.at;
      end.complete = footer_ok(file, in.at);
      if (!end.complete)
        end.stopped = "no summary and footer after the data end";
      break;
    }
    std::string why = op == detail::kChunk        ? visit_chunk(body, v)
                      : visit_record(op, body, v) ? ""
                                                  : "its fields do not fit its length";
    if (!why.empty()) // its length held: what follows it is read as usual
      note("the record " + at(rec_at) + " (opcode " + std::to_string(op) + ", " +
           std::to_string(body.size()) + " bytes) skipped: " + why);
    end.valid = in.at;
  }
  return end;
}

Result<ScanEnd> scan(const std::string &path, const Visitor &v) {
  int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0)
    return {Errc::not_found, path + ": cannot open: " + std::strerror(errno)};
  struct stat st {};
  fstat(fd, &st);
  const auto size = std::size_t(st.st_size);
  if (size < 8) {
    ::close(fd);
    return {Errc::invalid_argument, path + ": not an MCAP file (shorter than its magic)"};
  }
  void *map = mmap(nullptr, size, PROT_READ, MAP_PRIVATE, fd, 0);
  ::close(fd);
  if (map == MAP_FAILED)
    return {Errc::system, path + ": cannot map: " + std::strerror(errno)};
  auto end = scan_bytes(std::string_view(static_cast<const char *>(map), size), v);
  munmap(map, size);
  if (!end)
    return {end.code(), path + ": " + end.message()};
  return end;
}

Result<ScanEnd> recover(const std::string &in, const std::string &out, const WriterOptions &o) {
  const std::string tmp = out + ".recovering";
  auto w = Writer::create(tmp, o);
  if (!w)
    return w.error();
  Status st; // the first failure to write the new file
  Visitor v;
  v.schema = [&](const Schema &s) {
    if (st)
      st = w->add_schema(s);
  };
  v.channel = [&](const Channel &c) {
    if (st)
      st = w->add_channel(c);
  };
  v.message = [&](const Message &m) {
    Status put = w->write(m.channel_id, m.sequence, m.log_time, m.publish_time, m.data);
    if (st && put.code() != Errc::not_found) // a message of no channel read is left out
      st = put;
  };
  v.metadata = [&](const std::string &name, const StringMap &kv) {
    if (st)
      st = w->add_metadata(name, kv);
  };
  auto end = scan(in, v);
  if (st)
    st = w->close();
  if (!end || !st) {
    ::unlink(tmp.c_str());
    return end ? Result<ScanEnd>(st.error()) : end;
  }
  if (::rename(tmp.c_str(), out.c_str()) != 0) {
    ::unlink(tmp.c_str());
    return {Errc::system, out + ": cannot write: " + std::strerror(errno)};
  }
  return end;
}

} // namespace fb::mcap

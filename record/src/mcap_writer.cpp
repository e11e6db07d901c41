// The MCAP writer: records go into a chunk buffer; a full chunk is compressed and written with its
// message indexes in one writev(2), so the file on disk always ends at a whole chunk.
#include <algorithm>
#include <cerrno>
#include <cstring>
#include <fcntl.h>
#include <functional>
#include <lz4frame.h>
#include <sys/uio.h>
#include <tuple>
#include <unistd.h>
#include <vector>
#include <zstd.h>

#include "codec.hpp"

namespace fb::mcap {

using detail::Out;

const char *compression_name(Compression c) {
  switch (c) {
  case Compression::zstd:
    return "zstd";
  case Compression::lz4:
    return "lz4";
  default:
    return "";
  }
}

Result<Compression> parse_compression(std::string_view s) {
  if (s == "zstd")
    return Compression::zstd;
  if (s == "lz4")
    return Compression::lz4;
  if (s == "none")
    return Compression::none;
  return {Errc::invalid_argument,
          "compression '" + std::string(s) + "': expected zstd, lz4 or none"};
}

namespace {

// zstd's fast levels keep a 30 Hz camera and hundreds of variables well under a core.
constexpr int kZstdLevel = 1;

std::string compress(Compression c, const std::string &in) {
  std::string out;
  if (c == Compression::zstd) {
    out.resize(ZSTD_compressBound(in.size()));
    std::size_t n = ZSTD_compress(out.data(), out.size(), in.data(), in.size(), kZstdLevel);
    out.resize(ZSTD_isError(n) ? 0 : n);
  } else if (c == Compression::lz4) {
    out.resize(LZ4F_compressFrameBound(in.size(), nullptr));
    std::size_t n = LZ4F_compressFrame(out.data(), out.size(), in.data(), in.size(), nullptr);
    out.resize(LZ4F_isError(n) ? 0 : n);
  }
  return out;
}

// A schema's and a channel's record: in the chunk where they first appear, again in the summary.
std::string schema_record(const Schema &s) {
  Out c, r;
  c.u16(s.id), c.str(s.name), c.str(s.encoding), c.bytes32(s.data);
  r.record(detail::kSchema, c.b);
  return r.b;
}
std::string channel_record(const Channel &ch) {
  Out c, r;
  c.u16(ch.id), c.u16(ch.schema_id), c.str(ch.topic), c.str(ch.message_encoding);
  c.map(ch.metadata);
  r.record(detail::kChannel, c.b);
  return r.b;
}

struct ChunkIndex {
  std::uint64_t start = 0, end = 0, offset = 0, length = 0, index_length = 0;
  std::map<std::uint16_t, std::uint64_t> index_offsets;
  std::uint64_t compressed = 0, uncompressed = 0;
  Compression compression = Compression::none;
};
struct MetadataIndex {
  std::uint64_t offset = 0, length = 0;
  std::string name;
};

} // namespace

struct Writer::Impl {
  int fd = -1;
  std::string path;
  WriterOptions opt;
  std::uint64_t pos = 0;
  std::uint32_t data_crc = 0;
  Out chunk;
  std::uint64_t chunk_start = 0, chunk_end = 0;
  std::map<std::uint16_t, std::vector<std::pair<std::uint64_t, std::uint64_t>>> index;
  std::map<std::uint16_t, Schema> schemas;
  std::map<std::uint16_t, Channel> channels;
  std::vector<ChunkIndex> chunk_indexes;
  std::vector<MetadataIndex> metadata_indexes;
  Stats stats;
  bool closed = false;

  Status put(const std::string &bytes, bool data_section = true) {
    return put({std::string_view(bytes)}, data_section);
  }
  // The parts in order, with as few writev(2) calls as the kernel allows.
  Status put(std::initializer_list<std::string_view> parts, bool data_section = true) {
    std::vector<iovec> iov;
    std::size_t total = 0;
    for (auto p : parts) {
      if (data_section)
        data_crc = crc32(p.data(), p.size(), data_crc);
      iov.push_back({const_cast<char *>(p.data()), p.size()});
      total += p.size();
    }
    for (std::size_t done = 0, i = 0; done < total;) {
      ssize_t n = ::writev(fd, iov.data() + i, int(iov.size() - i));
      if (n < 0 && errno == EINTR)
        continue;
      if (n <= 0)
        return {Errc::system, path + ": write failed: " + std::strerror(errno)};
      done += std::size_t(n);
      for (auto k = std::size_t(n); k > 0;) { // past what was written
        std::size_t step = std::min(k, iov[i].iov_len);
        iov[i].iov_base = static_cast<char *>(iov[i].iov_base) + step;
        iov[i].iov_len -= step, k -= step;
        if (iov[i].iov_len == 0)
          ++i;
      }
    }
    pos += total;
    stats.file_bytes = pos;
    return {};
  }
  Status end_chunk();
  Status write_summary();
};

Result<Writer> Writer::create(const std::string &path, const WriterOptions &o) {
  auto p = std::make_unique<Impl>();
  p->path = path;
  p->opt = o;
  p->fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (p->fd < 0)
    return {Errc::invalid_argument, path + ": cannot create: " + std::strerror(errno)};
  Out h, content;
  h.b.append(detail::kMagic, sizeof detail::kMagic);
  content.str(o.profile);
  content.str(o.library);
  h.record(detail::kHeader, content.b);
  if (auto st = p->put(h.b); !st)
    return st.error();
  return Writer(std::move(p));
}

Writer::Writer(std::unique_ptr<Impl> p) : p_(std::move(p)) {}
Writer::Writer(Writer &&) noexcept = default;
Writer &Writer::operator=(Writer &&) noexcept = default;
Writer::~Writer() {
  if (p_ && !p_->closed)
    (void)close(); // a destructor cannot report: close() first to know
}

const Stats &Writer::stats() const {
  return p_->stats;
}

Status Writer::add_schema(const Schema &s) {
  if (s.id == 0)
    return {Errc::invalid_argument, "MCAP schema '" + s.name + "': id 0 means no schema"};
  p_->chunk.b += schema_record(s);
  p_->schemas[s.id] = s;
  return {};
}

Status Writer::add_channel(const Channel &ch) {
  if (ch.schema_id && !p_->schemas.count(ch.schema_id))
    return {Errc::not_found, "MCAP channel '" + ch.topic + "': schema " +
                                 std::to_string(ch.schema_id) + " was not added"};
  p_->chunk.b += channel_record(ch);
  p_->channels[ch.id] = ch;
  return {};
}

Status Writer::write(std::uint16_t channel, std::uint32_t sequence, std::uint64_t log_time,
                     std::uint64_t publish_time, std::string_view data) {
  Impl &p = *p_;
  if (!p.channels.count(channel))
    return {Errc::not_found,
            "MCAP message on channel " + std::to_string(channel) + ", which was not added"};
  if (p.index.empty())
    p.chunk_start = p.chunk_end = log_time;
  p.chunk_start = std::min(p.chunk_start, log_time);
  p.chunk_end = std::max(p.chunk_end, log_time);
  p.index[channel].emplace_back(log_time, p.chunk.b.size());
  Out c;
  c.u16(channel), c.u32(sequence), c.u64(log_time), c.u64(publish_time);
  c.b.append(data);
  p.chunk.record(detail::kMessage, c.b);
  Stats &s = p.stats;
  s.start_time = s.messages ? std::min(s.start_time, log_time) : log_time;
  s.end_time = s.messages ? std::max(s.end_time, log_time) : log_time;
  ++s.messages;
  ++s.per_channel[channel];
  return p.chunk.b.size() >= p.opt.chunk_bytes ? p.end_chunk() : Status{};
}

Status Writer::Impl::end_chunk() {
  if (chunk.b.empty())
    return {};
  const std::string &raw = chunk.b;
  std::string packed = compress(opt.compression, raw);
  Compression used = opt.compression;
  if (used != Compression::none && packed.empty())
    used = Compression::none; // the compressor failed: keep the chunk, uncompressed
  const std::string &body = used == Compression::none ? raw : packed;
  // The chunk record's head, its body (never copied: a megabyte) and the message indexes go out
  // in one writev(2).
  const std::uint64_t start = index.empty() ? 0 : chunk_start, end = index.empty() ? 0 : chunk_end;
  Out c;
  c.u64(start), c.u64(end);
  c.u64(raw.size()), c.u32(crc32(raw.data(), raw.size()));
  c.str(compression_name(used));
  c.u64(body.size());
  Out head;
  head.u8(detail::kChunk);
  head.u64(c.b.size() + body.size());
  head.b += c.b;
  ChunkIndex ci;
  ci.start = start, ci.end = end;
  ci.offset = pos;
  ci.length = head.b.size() + body.size();
  Out out; // the message indexes
  ci.compressed = body.size(), ci.uncompressed = raw.size();
  ci.compression = used;
  for (auto &[ch, entries] : index) {
    ci.index_offsets[ch] = pos + ci.length + out.b.size();
    Out m, list;
    for (auto &[t, off] : entries)
      list.u64(t), list.u64(off);
    m.u16(ch);
    m.bytes32(list.b);
    out.record(detail::kMessageIndex, m.b);
  }
  ci.index_length = out.b.size();
  if (auto st = put({head.b, body, out.b}); !st)
    return st;
  chunk_indexes.push_back(ci);
  ++stats.chunks;
  stats.uncompressed_bytes += raw.size();
  stats.compressed_bytes += body.size();
  chunk.b.clear();
  index.clear();
  return {};
}

Status Writer::flush() {
  return p_->end_chunk();
}

Status Writer::add_metadata(const std::string &name, const StringMap &kv) {
  if (auto st = p_->end_chunk(); !st) // records outside chunks keep the file's order
    return st;
  Out c, out;
  c.str(name), c.map(kv);
  out.record(detail::kMetadata, c.b);
  p_->metadata_indexes.push_back({p_->pos, out.b.size(), name});
  return p_->put(out.b);
}

Status Writer::close() {
  Impl &p = *p_;
  if (p.closed)
    return {};
  p.closed = true;
  Status st = p.end_chunk();
  if (st)
    st = p.write_summary();
  if (::close(p.fd) != 0 && st)
    st = {Errc::system, p.path + ": close failed: " + std::strerror(errno)};
  return st;
}

Status Writer::Impl::write_summary() {
  Out end, c;
  c.u32(data_crc);
  end.record(detail::kDataEnd, c.b);
  if (auto st = put(end.b, false); !st)
    return st;
  const std::uint64_t summary_start = pos;
  Out s;
  std::vector<std::tuple<std::uint8_t, std::uint64_t, std::uint64_t>> groups;
  auto group = [&](std::uint8_t op, const std::function<void()> &fill) {
    std::uint64_t at = s.b.size();
    fill();
    if (s.b.size() > at)
      groups.emplace_back(op, summary_start + at, s.b.size() - at);
  };
  group(detail::kSchema, [&] {
    for (auto &[id, sc] : schemas)
      s.b += schema_record(sc);
  });
  group(detail::kChannel, [&] {
    for (auto &[id, ch] : channels)
      s.b += channel_record(ch);
  });
  group(detail::kStatistics, [&] {
    Out r, counts;
    r.u64(stats.messages), r.u16(std::uint16_t(schemas.size()));
    r.u32(std::uint32_t(channels.size())), r.u32(0);
    r.u32(std::uint32_t(metadata_indexes.size())), r.u32(std::uint32_t(stats.chunks));
    r.u64(stats.start_time), r.u64(stats.end_time);
    for (auto &[ch, n] : stats.per_channel)
      counts.u16(ch), counts.u64(n);
    r.bytes32(counts.b);
    s.record(detail::kStatistics, r.b);
  });
  group(detail::kMetadataIndex, [&] {
    for (auto &m : metadata_indexes) {
      Out r;
      r.u64(m.offset), r.u64(m.length), r.str(m.name);
      s.record(detail::kMetadataIndex, r.b);
    }
  });
  group(detail::kChunkIndex, [&] {
    for (auto &ci : chunk_indexes) {
      Out r, offs;
      r.u64(ci.start), r.u64(ci.end), r.u64(ci.offset), r.u64(ci.length);
      for (auto &[ch, off] : ci.index_offsets)
        offs.u16(ch), offs.u64(off);
      r.bytes32(offs.b);
      r.u64(ci.index_length), r.str(compression_name(ci.compression));
      r.u64(ci.compressed), r.u64(ci.uncompressed);
      s.record(detail::kChunkIndex, r.b);
    }
  });
  const std::uint64_t offsets_start = summary_start + s.b.size();
  for (auto &[op, start, len] : groups) {
    Out r;
    r.u8(op), r.u64(start), r.u64(len);
    s.record(detail::kSummaryOffset, r.b);
  }
  Out f;
  f.u64(summary_start), f.u64(offsets_start);
  s.record(detail::kFooter, f.b + std::string(4, '\0'));
  std::size_t crc_at = s.b.size() - 4;
  std::uint32_t crc = crc32(s.b.data(), crc_at);
  std::memcpy(s.b.data() + crc_at, &crc, 4);
  s.b.append(detail::kMagic, sizeof detail::kMagic);
  return put(s.b, false);
}

} // namespace fb::mcap

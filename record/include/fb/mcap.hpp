// MCAP (mcap.dev/spec), the log format of ros2 bag, Foxglove and the mcap CLI: our own writer and
// reader, on Debian's libzstd and liblz4. The writer puts schemas, channels and messages in
// chunks (zstd, lz4 or none, each with its CRC) followed by their message indexes, and a summary
// (schemas, channels, statistics, chunk and metadata indexes, summary offsets) and footer on
// close(). Every chunk is written whole with one write(2) before the next begins, so a writer
// killed at any instant leaves a file whose complete chunks a reader can still use (scan(),
// recover()).
//
//   auto w = fb::mcap::Writer::create("run.mcap", {}).value();
//   w.add_schema({1, "fb.Float64", "jsonschema", R"({"type":"object"})"});
//   w.add_channel({1, 1, "HeadYaw/position", "json", {}});
//   w.write(1, seq, t_ns, t_ns, R"({"value":0.5})");
//   w.close();
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "fb/result.hpp"

namespace fb::mcap {

enum class Compression : std::uint8_t { none, zstd, lz4 };
// The name a chunk record carries: "", "zstd", "lz4".
const char *compression_name(Compression c);
// "none", "zstd" or "lz4" (as a command line gives it).
Result<Compression> parse_compression(std::string_view s);

using StringMap = std::map<std::string, std::string>;

struct Schema {
  std::uint16_t id = 0; // > 0
  std::string name, encoding, data;
};
struct Channel {
  std::uint16_t id = 0;
  std::uint16_t schema_id = 0;
  std::string topic, message_encoding;
  StringMap metadata;
};
struct Message {
  std::uint16_t channel_id = 0;
  std::uint32_t sequence = 0;
  std::uint64_t log_time = 0, publish_time = 0;
  std::string_view data; // valid during the visitor's call: copy what you keep
};

struct WriterOptions {
  Compression compression = Compression::zstd;
  std::size_t chunk_bytes = 1u << 20; // a chunk closes once its records reach this size
  std::string profile;                // the header's profile ("" = none; "ros2" for ros2 bags)
  std::string library = "followball fb-record";
};

struct Stats {
  std::uint64_t messages = 0, chunks = 0;
  std::uint64_t start_time = 0, end_time = 0; // log times, ns
  std::uint64_t file_bytes = 0, uncompressed_bytes = 0, compressed_bytes = 0;
  std::map<std::uint16_t, std::uint64_t> per_channel;
};

class Writer {
public:
  // Creates (truncates) path and writes the magic and the header.
  static Result<Writer> create(const std::string &path, const WriterOptions &o);
  Writer(Writer &&) noexcept;
  Writer &operator=(Writer &&) noexcept;
  ~Writer(); // close()s if still open; a failure then is lost, so call close() yourself

  Status add_schema(const Schema &s);
  Status add_channel(const Channel &c); // its schema must have been added (or be 0: none)
  Status write(std::uint16_t channel, std::uint32_t sequence, std::uint64_t log_time,
               std::uint64_t publish_time, std::string_view data);
  // A metadata record (name -> key/value pairs), indexed in the summary.
  Status add_metadata(const std::string &name, const StringMap &kv);
  // Ends the current chunk now: everything written so far is then on disk, complete.
  Status flush();
  // The data end, the summary and the footer; the file is complete.
  Status close();
  const Stats &stats() const;

private:
  struct Impl;
  explicit Writer(std::unique_ptr<Impl> p);
  std::unique_ptr<Impl> p_;
};

// What scan() found: the records of the data section, in file order, then how it ended.
struct Visitor {
  std::function<void(const std::string &profile, const std::string &library)> header;
  std::function<void(const Schema &)> schema;
  std::function<void(const Channel &)> channel;
  std::function<void(const Message &)> message;
  std::function<void(const std::string &name, const StringMap &)> metadata;
  // A chunk, once all its records were visited: its compression and sizes.
  std::function<void(const std::string &compression, std::uint64_t compressed,
                     std::uint64_t uncompressed)>
      chunk;
};
struct ScanEnd {
  bool complete = false;   // DataEnd, a summary and the footer with its magic were there
  std::uint64_t valid = 0; // bytes of the file up to the end of the last whole record
  std::uint64_t size = 0;  // bytes of the file
  std::string stopped;     // why the scan stopped before the data end ("" if it did not)
  // Records that were skipped and the scan went on past (a chunk whose CRC fails, a record whose
  // length the chunk index contradicts): what was lost, each with its bytes and why.
  std::vector<std::string> damaged;
};
// Reads path's data section, checking the magic, every record's length and every chunk's CRC and
// size. A damaged record is skipped by its length, or (its length wrong) up to the next chunk the
// summary's chunk index names, and listed in ScanEnd::damaged; every intact chunk is visited. A
// truncated tail ends the scan there (ScanEnd::stopped). Error: not an MCAP file, or unreadable.
Result<ScanEnd> scan(const std::string &path, const Visitor &v);
// The same on a file's bytes in memory (what the fuzzer drives).
Result<ScanEnd> scan_bytes(std::string_view file, const Visitor &v);
// Writes to out a complete file of every schema, channel, metadata and message scan() can read in
// in (a recording whose writer was killed, or one damaged on disk): out is written beside and
// renamed into place only when complete. Returns what the scan found (what was dropped in it).
Result<ScanEnd> recover(const std::string &in, const std::string &out, const WriterOptions &o);

// CRC-32 (ISO-HDLC, as zlib and MCAP), continued from crc (0 to start).
std::uint32_t crc32(const void *data, std::size_t n, std::uint32_t crc = 0);

} // namespace fb::mcap

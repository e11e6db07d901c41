// Recording: our MCAP writer and reader on crafted files (every compression, cut and corrupt
// tails, recovery), then fb-record on a live fb-sim session read back by the reference reader,
// @mcap/core (tests/helpers/mcap_check.mjs, installed into the build folder by the npm fixture),
// killed with -9 and recovered, and fed bad input.
#include <fcntl.h>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <sstream>
#include <sys/resource.h>

#include "fb/activation.hpp"
#include "fb/mcap.hpp"
#include "fb/record.hpp"
#include "fb/record/messages.hpp"
#include "launch_util.hpp"

using namespace fbtest;
using namespace fb;
using nlohmann::json;

namespace {

std::string tmp_file(const char *tag, const char *ext = ".mcap") {
  return "/tmp/" + unique_name(tag) + ext;
}

// Writes `chunks` chunks of `per_chunk` messages on three channels; returns the messages' data.
std::vector<std::string> write_file(const std::string &path, mcap::Compression c, int chunks,
                                    int per_chunk) {
  mcap::WriterOptions o;
  o.compression = c;
  o.chunk_bytes = 1u << 30; // chunks end where flush() says
  auto w = mcap::Writer::create(path, o);
  EXPECT_TRUE(w.ok()) << w.message();
  EXPECT_TRUE(w->add_schema({1, "fb.Float64", "jsonschema", "{}"}));
  std::vector<std::string> sent;
  for (std::uint16_t ch = 1; ch <= 3; ++ch)
    EXPECT_TRUE(w->add_channel({ch, 1, "v/" + std::to_string(ch), "json", {{"k", "v"}}}));
  for (int k = 0; k < chunks; ++k) {
    for (int i = 0; i < per_chunk; ++i) {
      int n = k * per_chunk + i;
      sent.push_back("{\"value\":" + std::to_string(n) + std::string(n % 50, ' ') + "}");
      EXPECT_TRUE(
          w->write(std::uint16_t(1 + n % 3), std::uint32_t(n), 1000 * n, 1000 * n, sent.back()));
    }
    EXPECT_TRUE(w->flush());
  }
  EXPECT_TRUE(w->add_metadata("fb-record", {{"dropped", "0"}}));
  EXPECT_TRUE(w->close());
  return sent;
}

struct Scanned {
  std::vector<std::string> data;
  std::map<std::string, int> per_topic;
  int chunks = 0;
  mcap::StringMap meta;
  mcap::ScanEnd end;
};
Scanned scan_file(const std::string &path) {
  Scanned s;
  std::map<std::uint16_t, std::string> topics;
  mcap::Visitor v;
  v.channel = [&](const mcap::Channel &c) { topics[c.id] = c.topic; };
  v.message = [&](const mcap::Message &m) {
    s.data.emplace_back(m.data);
    ++s.per_topic[topics[m.channel_id]];
  };
  v.chunk = [&](const std::string &, std::uint64_t, std::uint64_t) { ++s.chunks; };
  v.metadata = [&](const std::string &, const mcap::StringMap &kv) { s.meta = kv; };
  auto r = mcap::scan(path, v);
  EXPECT_TRUE(r.ok()) << r.message();
  if (r)
    s.end = *r;
  return s;
}

void truncate_to(const std::string &path, std::uint64_t n) {
  ASSERT_EQ(::truncate(path.c_str(), off_t(n)), 0);
}

} // namespace

TEST(Mcap, EachCompressionRoundTripsThroughOurReader) {
  for (auto c : {mcap::Compression::none, mcap::Compression::zstd, mcap::Compression::lz4}) {
    std::string f = tmp_file("rt");
    auto sent = write_file(f, c, 4, 250);
    Scanned s = scan_file(f);
    EXPECT_TRUE(s.end.complete) << s.end.stopped;
    EXPECT_EQ(s.end.valid + 8 < s.end.size, true) << "the summary and footer follow the data";
    EXPECT_EQ(s.data, sent) << mcap::compression_name(c);
    EXPECT_EQ(s.chunks, 4);
    EXPECT_EQ(s.per_topic["v/1"], 334);
    EXPECT_EQ(s.meta["dropped"], "0");
    unlink(f.c_str());
  }
}

TEST(Mcap, ACutFileIsReadUpToItsLastWholeChunkAndRecovered) {
  std::string f = tmp_file("cut"), whole = tmp_file("whole");
  auto sent = write_file(f, mcap::Compression::zstd, 5, 100);
  Scanned full = scan_file(f);
  // Cut one byte before the data end: the metadata record is cut, the five chunks are whole.
  std::uint64_t cut = full.end.valid - 1;
  truncate_to(f, cut);
  Scanned s = scan_file(f);
  EXPECT_FALSE(s.end.complete);
  EXPECT_EQ(s.chunks, 5) << "the metadata record after the chunks was cut, not a chunk";
  truncate_to(f, cut / 2);
  s = scan_file(f);
  EXPECT_FALSE(s.end.complete);
  EXPECT_NE(s.end.stopped.find("cut short"), std::string::npos) << s.end.stopped;
  ASSERT_GE(s.chunks, 1);
  ASSERT_LT(s.chunks, 5);
  EXPECT_EQ(s.data, std::vector<std::string>(sent.begin(), sent.begin() + 100 * s.chunks));
  auto r = mcap::recover(f, whole, {});
  ASSERT_TRUE(r.ok()) << r.message();
  Scanned rec = scan_file(whole);
  EXPECT_TRUE(rec.end.complete) << rec.end.stopped;
  EXPECT_EQ(rec.data, s.data);
  unlink(f.c_str());
  unlink(whole.c_str());
}

// A damaged chunk is skipped by its length and the scan reads on: every intact chunk is read.
TEST(Mcap, ACorruptChunkOrAHostileSizeIsSkippedAndTheRestRead) {
  std::string f = tmp_file("bad");
  auto sent = write_file(f, mcap::Compression::none, 3, 50);
  std::string bytes = slurp_file(f);
  // Flip a byte inside the second chunk's records: its CRC no longer matches.
  std::size_t second = bytes.find(sent[75]);
  ASSERT_NE(second, std::string::npos);
  bytes[second + 2] ^= 0x20;
  std::ofstream(f, std::ios::binary | std::ios::trunc) << bytes;
  Scanned s = scan_file(f);
  EXPECT_TRUE(s.end.complete) << "the file is finished, one chunk of it is damaged";
  ASSERT_EQ(s.end.damaged.size(), 1u);
  EXPECT_NE(s.end.damaged[0].find("CRC mismatch"), std::string::npos) << s.end.damaged[0];
  EXPECT_EQ(s.chunks, 2);
  std::vector<std::string> want(sent.begin(), sent.begin() + 50);
  want.insert(want.end(), sent.begin() + 100, sent.end());
  EXPECT_EQ(s.data, want) << "chunks 1 and 3, whole";
  // A chunk that claims 2^40 bytes uncompressed is refused, not allocated, and skipped too.
  const std::size_t chunk = 8 + 9 + 4 + 4 + std::string("followball fb-record").size();
  ASSERT_EQ(bytes[chunk], '\x06') << "the first chunk follows the magic and the header";
  std::uint64_t huge = 1ull << 40;
  std::memcpy(&bytes[chunk + 9 + 16], &huge, 8);
  std::ofstream(f, std::ios::binary | std::ios::trunc) << bytes;
  s = scan_file(f);
  ASSERT_EQ(s.end.damaged.size(), 2u);
  EXPECT_NE(s.end.damaged[0].find("at most 1 GiB"), std::string::npos) << s.end.damaged[0];
  EXPECT_EQ(s.data, std::vector<std::string>(sent.begin() + 100, sent.end()));
  // A chunk whose own length is wrong: the summary's chunk index says where the next one is.
  bytes = slurp_file(f);
  std::uint64_t wrong = 17;
  std::memcpy(&bytes[chunk + 1], &wrong, 8);
  std::ofstream(f, std::ios::binary | std::ios::trunc) << bytes;
  s = scan_file(f);
  EXPECT_TRUE(s.end.complete) << s.end.stopped;
  EXPECT_EQ(s.data, std::vector<std::string>(sent.begin() + 100, sent.end()));
  std::ofstream(f, std::ios::trunc) << "not an mcap file at all";
  auto r = mcap::scan(f, {});
  EXPECT_EQ(r.code(), Errc::invalid_argument);
  EXPECT_NE(r.message().find("not an MCAP file"), std::string::npos) << r.message();
  unlink(f.c_str());
}

namespace {

// @mcap/core's verdict on a file (tests/helpers/mcap_check.mjs), or null with the error in err.
json reference_read(const std::string &file, const std::string &image_out, std::string &err) {
  // The npm fixture put the script beside the packages it imports.
  std::string local = std::string(FB_NPM_DIR) + "/mcap_check.mjs";
  auto r = run_capture({"/usr/bin/node", local, file, "Camera/image", image_out},
                       std::chrono::milliseconds(60000));
  err = r.err;
  if (r.rc != 0)
    return nullptr;
  return json::parse(r.out, nullptr, false);
}

// fb-record's per-channel counts as `fb-record info` prints them.
std::map<std::string, int> info_counts(const std::string &file, std::string *text = nullptr) {
  auto r = run_capture({bin("fb-record"), "info", file});
  EXPECT_EQ(r.rc, 0) << r.err;
  if (text)
    *text = r.out;
  std::map<std::string, int> out;
  std::istringstream in(r.out);
  for (std::string line; std::getline(in, line);) {
    std::istringstream l(line);
    std::string topic, msgs;
    int n = 0;
    if (line.rfind("  ", 0) == 0 && (l >> topic >> n >> msgs) && msgs == "msgs")
      out[topic] = n;
  }
  return out;
}

std::uint64_t reported_messages(const std::string &err) {
  auto at = err.find(": wrote ");
  if (at == std::string::npos)
    return 0;
  auto colon = err.find(": ", at + 8);
  return std::strtoull(err.c_str() + colon + 2, nullptr, 10);
}

int records_of(const std::string &bb) {
  auto b = fb::Blackboard::attach(bb, "probe");
  int n = 0;
  if (b)
    for (auto &p : b->processes())
      n += p.name == "fb-record" && p.state == "alive";
  return n;
}

} // namespace

TEST(FbRecord, ALiveSimSessionReadsInTheReferenceReader) {
  Fbd fbd({"--clock", "external"});
  ASSERT_TRUE(fbd.ready());
  std::string out = tmp_file("live"), err_file = tmp_file("live", ".err");
  int efd = ::open(err_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  Child rec({bin("fb-record"), "-b", fbd.name(), "-o", out}, efd);
  ASSERT_TRUE(eventually([&] { return records_of(fbd.name()) == 1; }));
  auto sim =
      run_capture({bin("fb-sim"), "-b", fbd.name(), "--lockstep", "--realtime", "--duration", "3"},
                  std::chrono::milliseconds(60000));
  ASSERT_EQ(sim.rc, 0) << sim.err;
  EXPECT_EQ(exit_code(rec.stop(SIGINT)), 0) << "SIGINT finishes the file";
  ::close(efd);
  std::string err = slurp_file(err_file);
  auto bb = fbd.attach();
  std::string image = tmp_file("frame", ".jpg"), why;
  json ref = reference_read(out, image, why);
  ASSERT_TRUE(ref.is_object()) << why;
  auto ours = info_counts(out);
  const json &stream = ref["stream"], &indexed = ref["indexed"];
  EXPECT_TRUE(stream["dataEnd"].get<bool>() && stream["footer"].get<bool>());
  EXPECT_EQ(stream["header"]["library"], "followball fb-record");
  EXPECT_GE(stream["chunks"].get<int>(), 2) << "a chunk a second at least";
  EXPECT_EQ(indexed["chunkIndexes"], stream["chunks"]);
  std::uint64_t total = 0;
  for (auto &[topic, n] : indexed["statistics"]["perTopic"].items()) {
    EXPECT_EQ(n, stream["counts"][topic]) << topic;
    EXPECT_EQ(n, indexed["counts"][topic]) << topic;
    EXPECT_EQ(n.get<int>(), ours[topic]) << topic;
    total += n.get<std::uint64_t>();
  }
  EXPECT_EQ(total, indexed["statistics"]["messageCount"].get<std::uint64_t>());
  EXPECT_EQ(total, reported_messages(err)) << err;
  // 3 s of a 30 fps camera: frames the recorder could not take before the next one replaced them
  // are counted as dropped (EveryWriteIsRecordedOrCountedAsDropped); under ASan at -O0 on a busy
  // machine that is most of them, so this asks only for a frame every 300 ms.
  EXPECT_GE(ours["Camera/image"], 10) << "3 s of camera";
  EXPECT_EQ(ours.count("sys/clock_ns"), 0u) << "sys/ is not recorded by default";
  const json &schemas = indexed["schemas"];
  EXPECT_EQ(schemas["Camera/image"]["schema"], "foxglove.CompressedImage");
  EXPECT_EQ(schemas["Camera/image"]["schemaEncoding"], "jsonschema");
  // The blackboard's log as foxglove.Log: fbd's line for fb-sim's attachment, on the epoch clock.
  EXPECT_EQ(schemas["fb/log"]["schema"], "foxglove.Log");
  bool attached = false;
  for (auto &l : indexed["logs"])
    attached |= l["name"] == "fbd" && l["level"] == 2 &&
                l["message"].get<std::string>().find("attached: fb-sim") != std::string::npos &&
                l["timestamp"]["sec"].get<std::int64_t>() > 1'600'000'000;
  EXPECT_TRUE(attached) << indexed["logs"];
  EXPECT_EQ(schemas["Camera/image"]["messageEncoding"], "json");
  EXPECT_EQ(schemas["sim/time_s"]["schema"], "fb.Float64");
  EXPECT_EQ(schemas["Walk/target"]["schema"], "fb.Vector");
  EXPECT_EQ(schemas["fb/registry"]["schema"], "fb.Registry");
  EXPECT_EQ(schemas["sim/robot/pose"]["schema"], "foxglove.PoseInFrame") << "Foxglove's 3D panel";
  EXPECT_EQ(ours["sim/robot/pose"], ours["sim/robot"]);
  EXPECT_EQ(ours["sim/ball/pose"], ours["sim/ball"]);
  EXPECT_EQ(indexed["image"]["format"], "jpeg");
  cv::Mat frame = cv::imread(image);
  std::string res = std::get<std::string>(bb.get("Camera/resolution")->value);
  EXPECT_EQ(std::to_string(frame.cols) + "x" + std::to_string(frame.rows), res);
  for (auto *f : {&out, &err_file, &image})
    unlink(f->c_str());
}

// The issue's case: one flipped bit in chunk 2 of a complete 13-chunk file. info says damaged
// (not unfinished), recover writes every intact chunk to FILE.recovered.mcap, names what it
// dropped, and leaves the original as it was.
TEST(FbRecord, RecoverOfADamagedFileKeepsEveryIntactChunkInANewFile) {
  std::string f = tmp_file("flipped"), out = f.substr(0, f.size() - 5) + ".recovered.mcap";
  auto sent = write_file(f, mcap::Compression::zstd, 13, 100);
  std::string bytes = slurp_file(f);
  Scanned before = scan_file(f);
  ASSERT_EQ(before.chunks, 13);
  // The second chunk record: after the first (magic, header, schema, channels are outside).
  std::size_t at = 8, chunks = 0;
  while (chunks < 2) {
    std::uint64_t len;
    std::memcpy(&len, &bytes[at + 1], 8);
    if (bytes[at] == '\x06' && ++chunks == 2)
      break;
    at += 9 + len;
  }
  bytes[at + 9 + 40] ^= 0x04; // inside its compressed records
  std::ofstream(f, std::ios::binary | std::ios::trunc) << bytes;
  std::string text;
  info_counts(f, &text);
  EXPECT_NE(text.find("damaged: 1 record(s) unreadable"), std::string::npos) << text;
  EXPECT_EQ(text.find("not finished"), std::string::npos) << text;
  auto r = run_capture({bin("fb-record"), "recover", f});
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_NE(r.err.find("fb-record: dropped the record at byte " + std::to_string(at)),
            std::string::npos)
      << r.err;
  EXPECT_NE(r.err.find("into " + out), std::string::npos) << r.err;
  Scanned got = scan_file(out);
  EXPECT_TRUE(got.end.complete && got.end.damaged.empty());
  std::vector<std::string> want(sent.begin(), sent.begin() + 100);
  want.insert(want.end(), sent.begin() + 200, sent.end());
  EXPECT_EQ(got.data, want) << "12 of 13 chunks, every message of them";
  EXPECT_EQ(slurp_file(f), bytes) << "the original is untouched";
  r = run_capture({bin("fb-record"), "recover", f});
  EXPECT_EQ(r.rc, 1) << "the output exists: " << r.err;
  EXPECT_NE(r.err.find("exists (-f overwrites it"), std::string::npos) << r.err;
  unlink(f.c_str());
  unlink(out.c_str());
}

TEST(FbRecord, KilledWithSigkillItsFileIsReadableUpToItsLastChunkAndRecovers) {
  Fbd fbd({"--clock", "external"});
  ASSERT_TRUE(fbd.ready());
  std::string out = tmp_file("killed"), whole = tmp_file("whole");
  Child sim({bin("fb-sim"), "-b", fbd.name(), "--lockstep", "--realtime", "--duration", "60"});
  Child rec({bin("fb-record"), "-b", fbd.name(), "-o", out});
  // A chunk a second: wait for two whole chunks on disk, then kill it mid-recording.
  ASSERT_TRUE(eventually([&] { return mcap::scan(out, {}).ok() && scan_file(out).chunks >= 2; },
                         std::chrono::milliseconds(30000)));
  ASSERT_TRUE(WIFSIGNALED(rec.stop(SIGKILL)));
  sim.stop();
  Scanned cut = scan_file(out);
  EXPECT_FALSE(cut.end.complete);
  ASSERT_GE(cut.chunks, 2);
  EXPECT_GT(cut.data.size(), 100u);
  std::string text;
  auto counts = info_counts(out, &text);
  EXPECT_NE(text.find("not finished"), std::string::npos) << text;
  EXPECT_GT(counts["Camera/image"], 0) << text;
  auto r = run_capture({bin("fb-record"), "recover", out, "-o", whole});
  ASSERT_EQ(r.rc, 0) << r.err;
  std::string why;
  json ref = reference_read(whole, "", why);
  ASSERT_TRUE(ref.is_object()) << why;
  EXPECT_EQ(ref["indexed"]["statistics"]["messageCount"].get<std::size_t>(), cut.data.size());
  EXPECT_EQ(scan_file(whole).data, cut.data) << "every message of the whole chunks, nothing else";
  for (auto *f : {&out, &whole})
    unlink(f->c_str());
}

// fbd dies under a recording: fb-record finishes its file and exits 4, as every client does.
TEST(FbRecord, FbdsDeathEndsTheRecordingCompleteWithExitFour) {
  for (bool lockstep : {false, true}) {
    Fbd fbd(lockstep ? std::vector<std::string>{"--clock", "external"}
                     : std::vector<std::string>{});
    ASSERT_TRUE(fbd.ready());
    auto bb = fbd.attach("writer");
    ASSERT_TRUE(bb.set("Rec/x", Value{1.0}));
    std::string out = tmp_file("orphan");
    std::vector<std::string> argv{bin("fb-record"), "-b", fbd.name(), "-o", out};
    if (lockstep)
      argv.insert(argv.end(), {"--lockstep", "100"});
    Child rec(argv);
    ASSERT_TRUE(eventually([&] {
      for (auto &p : bb.processes())
        if (p.name == "fb-record")
          return true;
      return false;
    }));
    fbd.stop(SIGKILL);
    EXPECT_EQ(exit_code(rec.wait(std::chrono::milliseconds(10000))), 4)
        << (lockstep ? "lockstep" : "wall clock");
    remove_segment(fbd.name());
    EXPECT_TRUE(scan_file(out).end.complete) << "the file is finished";
    unlink(out.c_str());
  }
}

// Every write of a variable is either in the file or counted as dropped, even when a writer
// outpaces the recorder: the messages and the drops add up to the writes since the first one
// recorded, and the last write is always there.
TEST(FbRecord, EveryWriteIsRecordedOrCountedAsDropped) {
  Fbd fbd;
  ASSERT_TRUE(fbd.ready());
  auto bb = fbd.attach("writer");
  auto h = bb.declare("Burst/n", Type::int64);
  ASSERT_TRUE(h.ok());
  ASSERT_TRUE(bb.write(*h, std::int64_t{0}));
  std::string out = tmp_file("burst"), err_file = tmp_file("burst", ".err");
  int efd = ::open(err_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  Child rec({bin("fb-record"), "-b", fbd.name(), "-o", out, "--include", "Burst/*"}, efd);
  ASSERT_TRUE(eventually([&] { return records_of(fbd.name()) == 1; }));
  const std::int64_t n = 200000;
  for (std::int64_t i = 1; i <= n; ++i)
    ASSERT_TRUE(bb.write(*h, i));
  EXPECT_EQ(exit_code(rec.stop(SIGTERM)), 0);
  ::close(efd);
  std::vector<std::uint64_t> seqs;
  std::map<std::uint16_t, std::string> topics;
  mcap::Visitor v;
  v.message = [&](const mcap::Message &m) {
    auto j = json::parse(m.data);
    if (j.contains("seq") && j["value"].is_number())
      seqs.push_back(j["seq"].get<std::uint64_t>());
  };
  ASSERT_TRUE(mcap::scan(out, v).ok());
  ASSERT_FALSE(seqs.empty());
  EXPECT_EQ(seqs.back(), std::uint64_t(n + 1)) << "the last write (seq n + 1) is recorded";
  EXPECT_TRUE(std::is_sorted(seqs.begin(), seqs.end()));
  auto i = record::info(out);
  ASSERT_TRUE(i.ok()) << i.message();
  std::uint64_t dropped = 0;
  for (auto &c : i->channels)
    if (c.topic == "Burst/n")
      dropped = c.dropped;
  EXPECT_EQ(seqs.size() + dropped, seqs.back() - seqs.front() + 1);
  std::string err = slurp_file(err_file);
  if (dropped) {
    EXPECT_NE(err.find("Burst/n: dropped " + std::to_string(dropped)), std::string::npos) << err;
  }
  std::printf("Burst/n: %zu writes recorded, %llu dropped\n", seqs.size(),
              (unsigned long long)dropped);
  for (auto *f : {&out, &err_file})
    unlink(f->c_str());
}

// [daily-use] 3: log times are epoch nanoseconds (Foxglove shows the date) and the file spans
// the recording: a value written long before the start is logged at the start, its own stamp
// kept; info tells the true duration and the blackboard's times through the recorded offset.
TEST(FbRecord, LogTimesAreEpochAndTheFileSpansTheRecording) {
  Fbd fbd;
  ASSERT_TRUE(fbd.ready());
  auto bb = fbd.attach("writer");
  ASSERT_TRUE(bb.set("Old/x", Value{1.0}));
  const std::uint64_t old_stamp = bb.get("Old/x")->stamp_ns;
  ASSERT_TRUE(eventually([&] { return bb.now_ns() > old_stamp + 300'000'000; }));
  auto epoch = [] {
    timespec t{};
    clock_gettime(CLOCK_REALTIME, &t);
    return std::uint64_t(t.tv_sec) * 1'000'000'000u + std::uint64_t(t.tv_nsec);
  };
  const std::uint64_t before = epoch();
  std::string out = tmp_file("epoch"), err_file = tmp_file("epoch", ".err");
  int efd = ::open(err_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  Child rec(
      {bin("fb-record"), "-b", fbd.name(), "-o", out, "--include", "Old/*", "--include", "New/*"},
      efd);
  ::close(efd);
  ASSERT_TRUE(eventually( // its clock offset taken: it says so once started
      [&] { return slurp_file(err_file).find("recording blackboard") != std::string::npos; }));
  ASSERT_TRUE(bb.set("New/x", Value{2.0}));
  ASSERT_TRUE(eventually([&] { return bb.now_ns() > bb.get("New/x")->stamp_ns + 200'000'000; }));
  EXPECT_EQ(exit_code(rec.stop(SIGINT)), 0);
  const std::uint64_t after = epoch();
  std::map<std::uint16_t, std::string> topics;
  std::map<std::string, std::pair<std::uint64_t, std::uint64_t>> seen; // log time, stamp
  std::uint64_t off = 0;
  mcap::Visitor v;
  v.channel = [&](const mcap::Channel &c) {
    topics[c.id] = c.topic, off = record::msg::clock_offset(c.metadata);
  };
  v.message = [&](const mcap::Message &m) {
    EXPECT_GE(m.log_time, before) << topics[m.channel_id] << ": not before the recording";
    EXPECT_LE(m.log_time, after) << topics[m.channel_id];
    auto j = json::parse(m.data); // fb/registry's messages have no stamp of their own
    seen[topics[m.channel_id]] = {m.log_time,
                                  j.contains("stamp_ns") ? j["stamp_ns"].get<std::uint64_t>() : 0};
  };
  ASSERT_TRUE(mcap::scan(out, v).ok());
  ASSERT_TRUE(seen.count("Old/x") && seen.count("New/x"));
  EXPECT_EQ(seen["Old/x"].second, old_stamp) << "its own stamp kept in the message";
  EXPECT_EQ(seen["New/x"].first - off, seen["New/x"].second) << "offset maps back exactly";
  auto i = record::info(out);
  ASSERT_TRUE(i.ok()) << i.message();
  EXPECT_LE(i->end_ns - i->start_ns, after - before) << "the file spans the recording only";
  auto r = run_capture({bin("fb-record"), "info", out});
  EXPECT_NE(r.out.find(" UTC, from "), std::string::npos) << r.out;
  unlink(out.c_str()), unlink(err_file.c_str());
}

// [daily-use] 3: a wall-clock recording under CPU load keeps every write: three variables
// written at 100 Hz each (fb-sim's rate) for 4 s while two busy processes hold both cores; no
// write is dropped. (Before the recorder read the blackboard's second buffer, a reader woken one
// write late lost that write: 1 of 3 runs here at 200 Hz dropped one per variable.)
TEST(FbRecord, AWallClockRecordingUnderLoadKeepsEveryWrite) {
  Fbd fbd;
  ASSERT_TRUE(fbd.ready());
  auto bb = fbd.attach("writer");
  std::vector<Handle> hs;
  for (const char *n : {"Load/a", "Load/b", "Load/c"}) {
    hs.push_back(*bb.declare(n, Type::int64));
    ASSERT_TRUE(bb.write(hs.back(), std::int64_t{0}));
  }
  std::vector<pid_t> busy;
  for (int i = 0; i < 2; ++i)
    busy.push_back(spawn({"/bin/sh", "-c", "while :; do :; done"}));
  std::string out = tmp_file("load"), err_file = tmp_file("load", ".err");
  int efd = ::open(err_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  Child rec({bin("fb-record"), "-b", fbd.name(), "-o", out, "--include", "Load/*"}, efd);
  ASSERT_TRUE(eventually([&] { return records_of(fbd.name()) == 1; }));
  const std::int64_t n = 400;
  timespec next{};
  clock_gettime(CLOCK_MONOTONIC, &next);
  for (std::int64_t i = 1; i <= n; ++i) {
    next.tv_nsec += 10'000'000;
    if (next.tv_nsec >= 1'000'000'000)
      next.tv_nsec -= 1'000'000'000, ++next.tv_sec;
    clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &next, nullptr); // the writers' pace
    for (Handle h : hs)
      ASSERT_TRUE(bb.write(h, i));
  }
  EXPECT_EQ(exit_code(rec.stop(SIGINT)), 0);
  ::close(efd);
  for (pid_t p : busy)
    kill(p, SIGKILL), waitpid(p, nullptr, 0);
  auto i = record::info(out);
  ASSERT_TRUE(i.ok()) << i.message();
  // Each channel's seqs: from the first the recorder read (its readers attach a moment after it
  // starts, later under a sanitizer) to the last write, every one.
  std::map<std::uint16_t, std::string> topic;
  std::map<std::string, std::vector<std::uint64_t>> seqs;
  mcap::Visitor v;
  v.channel = [&](const mcap::Channel &c) { topic[c.id] = c.topic; };
  v.message = [&](const mcap::Message &m) {
    if (topic[m.channel_id].rfind("Load/", 0) == 0)
      seqs[topic[m.channel_id]].push_back(json::parse(m.data)["seq"].get<std::uint64_t>());
  };
  ASSERT_TRUE(mcap::scan(out, v).ok());
  int channels = 0;
  for (auto &c : i->channels)
    if (c.topic.rfind("Load/", 0) == 0) {
      ++channels;
      EXPECT_EQ(c.dropped, 0u) << c.topic << "\n" << slurp_file(err_file);
      auto &q = seqs[c.topic];
      ASSERT_FALSE(q.empty()) << c.topic;
      EXPECT_EQ(q.back(), std::uint64_t(n + 1)) << c.topic << ": the last write";
      EXPECT_EQ(q.size(), q.back() - q.front() + 1) << c.topic << ": every write in between";
      EXPECT_LE(q.front(), std::uint64_t(n / 4)) << c.topic << ": recording from early on";
    }
  EXPECT_EQ(channels, 3);
  for (auto *f : {&out, &err_file})
    unlink(f->c_str());
}

TEST(FbRecord, BadInputIsOneLineAnExitCodeAndNothingLeftBehind) {
  Fbd fbd;
  ASSERT_TRUE(fbd.ready());
  std::string text = tmp_file("text", ".txt"), exists = tmp_file("exists");
  std::ofstream(text) << "hello\n";
  std::ofstream(exists) << "precious\n";
  struct Case {
    std::vector<std::string> args;
    int rc;
    std::string says;
  } cases[] = {
      {{"info", "/nonexistent/x.mcap"}, 2, "cannot open"},
      {{"info", text}, 1, "not an MCAP file"},
      {{"recover", text}, 1, "not an MCAP file"},
      {{"-b", fbd.name(), "-o", exists}, 1, "exists (-f overwrites it)"},
      {{"-b", fbd.name()}, 1, "-o FILE.mcap is required"},
      {{"-b", fbd.name(), "-o", "/nonexistent/dir/x.mcap"}, 1, "cannot create"},
      {{"-b", fbd.name(), "-o", tmp_file("c"), "--compression", "bzip9"}, 1, "--compression"},
      {{"-b", "no_such_blackboard_here", "-o", tmp_file("nobb")}, 4, "no_such_blackboard_here"},
  };
  for (auto &c : cases) {
    std::vector<std::string> argv{bin("fb-record")};
    argv.insert(argv.end(), c.args.begin(), c.args.end());
    auto r = run_capture(argv);
    std::string all = c.args[0] + " " + c.args[1];
    EXPECT_EQ(r.rc, c.rc) << all << ": " << r.err;
    EXPECT_NE(r.err.find(c.says), std::string::npos) << all << ": " << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << all << ": " << r.err;
  }
  EXPECT_EQ(slurp_file(exists), "precious\n");
  EXPECT_EQ(slurp_file(text), "hello\n") << "recover of a bad file changes nothing";
  EXPECT_NE(::access((text + ".recovering").c_str(), F_OK), 0);
  for (auto *f : {&text, &exists})
    unlink(f->c_str());
}

namespace {

// fb-record --lockstep on fbd, started: its "recording" line is out (its subscription exists).
Child lockstep_recorder(const Fbd &fbd, const std::string &out, const std::string &err_file) {
  int efd = ::open(err_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  Child c({bin("fb-record"), "-b", fbd.name(), "-o", out, "--image", "raw", "--lockstep", "100"},
          efd);
  ::close(efd);
  EXPECT_TRUE(eventually(
      [&] { return slurp_file(err_file).find("recording blackboard") != std::string::npos; }));
  return c;
}

// Every message of the topics: [log time on the blackboard clock, stamp, value] each.
std::map<std::string, std::vector<json>> messages_of(const std::string &file,
                                                     const std::vector<std::string> &topics) {
  std::map<std::uint16_t, std::string> names;
  std::map<std::string, std::vector<json>> out;
  mcap::Visitor v;
  std::map<std::uint16_t, std::uint64_t> off;
  v.channel = [&](const mcap::Channel &c) {
    names[c.id] = c.topic, off[c.id] = record::msg::clock_offset(c.metadata);
  };
  v.message = [&](const mcap::Message &m) {
    const std::string &t = names[m.channel_id];
    if (std::find(topics.begin(), topics.end(), t) == topics.end())
      return;
    auto j = json::parse(m.data);
    out[t].push_back({m.log_time - off[m.channel_id], j["stamp_ns"], j["value"]});
  };
  EXPECT_TRUE(mcap::scan(file, v).ok());
  return out;
}

} // namespace

// The issue's replay test: a lockstep session recorded, then only its camera, neck and odometry
// written into a fresh blackboard where BallPerception, Head and FollowBall (and the walk
// controllers FollowBall commands) run: their outputs are the recorded ones, value and stamp.
TEST(FbReplay, ALockstepReplayReproducesTheComponentsRecordedOutputs) {
  std::string orig = tmp_file("orig"), again = tmp_file("again"), e1 = tmp_file("e1", ".err"),
              e2 = tmp_file("e2", ".err"), scen = tmp_file("scen", ".toml");
  // The ball off to the right: SEARCH finds it, FollowBall walks to it with GoStraight alone. A
  // handover between Turn and GoStraight writes Walk/target twice in one tick (the leaver's zero,
  // the newcomer's first command), which a recorder that never blocks a writer counts as a drop;
  // since SEARCH's scans start to the right, the ball off to the left (0.7 m) began with such a
  // handover.
  std::ofstream(scen) << "ball = { x = 1.5, y = -0.9 }\nrobot = { theta = 0.0 }\ncamera = "
                         "\"v3\"\nseed = 3\n";
  const std::vector<std::string> outputs{"BallPerception/ball", "HeadYaw/velocity",
                                         "HeadPitch/velocity", "FollowBall/state", "Walk/target"};
  {
    Fbd fbd({"--clock", "external"});
    ASSERT_TRUE(fbd.ready());
    Child comps = launch_followball(fbd);
    Child rec = lockstep_recorder(fbd, orig, e1);
    auto sim = run_capture(
        {bin("fb-sim"), "-b", fbd.name(), "--lockstep", "--scenario", scen, "--duration", "5"},
        std::chrono::milliseconds(120000));
    ASSERT_EQ(sim.rc, 0) << sim.err;
    ASSERT_EQ(exit_code(rec.stop(SIGINT)), 0) << slurp_file(e1);
  }
  {
    Fbd fbd({"--clock", "external"});
    ASSERT_TRUE(fbd.ready());
    Child comps = launch_followball(fbd);
    Child rec = lockstep_recorder(fbd, again, e2);
    auto rp = run_capture({bin("fb-replay"), orig, "-b", fbd.name(), "--lockstep", "--include",
                           "Camera/*", "--include", "HeadYaw/position", "--include",
                           "HeadPitch/position", "--include", "Walk/odometry"},
                          std::chrono::milliseconds(120000));
    ASSERT_EQ(rp.rc, 0) << rp.err;
    ASSERT_EQ(exit_code(rec.stop(SIGINT)), 0) << slurp_file(e2);
  }
  for (auto *e : {&e1, &e2})
    EXPECT_NE(slurp_file(*e).find("dropped 0 "), std::string::npos) << slurp_file(*e);
  auto a = messages_of(orig, outputs), b = messages_of(again, outputs);
  for (auto &t : outputs) {
    EXPECT_GT(a[t].size(), t == "FollowBall/state" ? 1u : 10u) << t; // the state: on change
    ASSERT_EQ(a[t].size(), b[t].size()) << t;
    for (std::size_t i = 0; i < a[t].size(); ++i)
      ASSERT_EQ(a[t][i], b[t][i]) << t << " message " << i;
  }
  EXPECT_NE(a["FollowBall/state"].back()[2], "SEARCH") << "the robot found the ball";
  for (auto *f : {&orig, &again, &e1, &e2, &scen})
    unlink(f->c_str());
}

namespace {

// A recording as fb-record makes one: Tick/n (an int) every 100 ms for 2 s, n = 0..20.
std::string tick_recording() {
  std::string f = tmp_file("ticks");
  auto w = mcap::Writer::create(f, {});
  EXPECT_TRUE(w.ok());
  for (auto &s : {mcap::Schema{3, "fb.Int64", "jsonschema", "{}"}})
    EXPECT_TRUE(w->add_schema(s));
  EXPECT_TRUE(
      w->add_channel({1, 3, "Tick/n", "json", {{"fb.type", "int"}, {"fb.log_time", "write"}}}));
  for (int n = 0; n <= 20; ++n) {
    std::uint64_t t = 5'000'000'000ull + std::uint64_t(n) * 100'000'000ull;
    EXPECT_TRUE(w->write(1, std::uint32_t(n + 1), t, t,
                         "{\"value\":" + std::to_string(n) + ",\"seq\":" + std::to_string(n + 1) +
                             ",\"stamp_ns\":" + std::to_string(t) + ",\"writer\":\"x\"}"));
  }
  EXPECT_TRUE(w->close());
  return f;
}

} // namespace

// --rate 2 plays 2 s of recording in 1 s: never sooner (each write waits for its time), and well
// before the recorded 2 s.
TEST(FbReplay, AWallClockReplayAtRateTwoTakesHalfTheRecordedTime) {
  Fbd fbd;
  ASSERT_TRUE(fbd.ready());
  std::string f = tick_recording();
  auto r = run_capture({bin("fb-replay"), f, "-b", fbd.name(), "--rate", "2"});
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_NE(r.err.find("wrote 21 messages (0 refused)"), std::string::npos) << r.err;
  auto bb = fbd.attach();
  auto last = bb.get("Tick/n");
  ASSERT_TRUE(last.ok());
  EXPECT_EQ(std::get<std::int64_t>(last->value), 20);
  EXPECT_EQ(last->seq, 21u) << "every message written, once";
  double took = 0;
  ASSERT_EQ(std::sscanf(r.err.c_str() + r.err.find(" in ") + 4, "%lf", &took), 1) << r.err;
  EXPECT_GE(took, 1.0);
  EXPECT_LT(took, 1.6) << "half of the recorded 2 s, with room for a loaded machine";
  unlink(f.c_str());
}

TEST(FbReplay, StartEndAndIncludeSelectWhatIsWritten) {
  Fbd fbd;
  ASSERT_TRUE(fbd.ready());
  std::string f = tick_recording();
  auto r = run_capture(
      {bin("fb-replay"), f, "-b", fbd.name(), "--rate", "50", "--start", "0.95", "--end", "1.55"});
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_NE(r.err.find("wrote 6 messages"), std::string::npos) << "n = 10..15: " << r.err;
  auto bb = fbd.attach();
  EXPECT_EQ(std::get<std::int64_t>(bb.get("Tick/n")->value), 15);
  r = run_capture({bin("fb-replay"), f, "-b", fbd.name(), "--rate", "50", "--exclude", "Tick/*"});
  EXPECT_EQ(r.rc, 0) << r.err;
  EXPECT_NE(r.err.find("wrote 0 messages"), std::string::npos) << r.err;
  unlink(f.c_str());
}

TEST(FbReplay, BadInputIsOneLineAndAnExitCode) {
  Fbd fbd;
  ASSERT_TRUE(fbd.ready());
  std::string f = tick_recording(), text = tmp_file("text", ".txt");
  std::ofstream(text) << "hello\n";
  {
    auto bb = fbd.attach();
    ASSERT_TRUE(bb.set("Tick/n", std::string("a string already")));
  }
  // A damaged image message: a width that is a string, bytes that are not base64.
  std::string hostile = tmp_file("hostile");
  {
    auto w = mcap::Writer::create(hostile, {});
    ASSERT_TRUE(w.ok());
    ASSERT_TRUE(w->add_schema({8, "foxglove.RawImage", "jsonschema", "{}"}));
    ASSERT_TRUE(w->add_channel({1, 8, "Cam/image", "json", {{"fb.type", "blob"}}}));
    ASSERT_TRUE(w->write(1, 1, 10, 10, R"({"width":"x","height":2,"data":"AAAA"})"));
    ASSERT_TRUE(w->write(1, 2, 20, 20, R"({"width":2,"height":2,"data":"@@@@"})"));
    ASSERT_TRUE(w->write(1, 3, 30, 30, R"([1,2,3])"));
    ASSERT_TRUE(w->close());
  }
  struct Case {
    std::vector<std::string> args;
    int rc;
    std::string says;
  } cases[] = {
      {{hostile, "-b", fbd.name(), "--rate", "100"}, 3, "Cam/image: refused: a malformed message"},
      {{"/nonexistent.mcap", "-b", fbd.name()}, 2, "cannot open"},
      {{text, "-b", fbd.name()}, 1, "not an MCAP file"},
      {{f, "-b", fbd.name(), "--lockstep"}, 1, "runs on the wall clock"},
      {{f, "-b", "no_such_bb_for_replay"}, 4, "no_such_bb_for_replay"},
      {{f, "-b", fbd.name(), "--rate", "0"}, 1, "--rate"},
      {{f, "-b", fbd.name(), "--rate", "100"}, 3, "Tick/n: refused"},
  };
  for (auto &c : cases) {
    std::vector<std::string> argv{bin("fb-replay")};
    argv.insert(argv.end(), c.args.begin(), c.args.end());
    auto r = run_capture(argv);
    EXPECT_EQ(r.rc, c.rc) << c.args[0] << ": " << r.err;
    EXPECT_NE(r.err.find(c.says), std::string::npos) << c.args[0] << ": " << r.err;
  }
  auto bb = fbd.attach();
  EXPECT_EQ(std::get<std::string>(bb.get("Tick/n")->value), "a string already");
  EXPECT_EQ(bb.get("Cam/image")->seq, 0u) << "nothing of the damaged file was published";
  for (auto *p : {&f, &text, &hostile})
    unlink(p->c_str());
}

// A PNG of a few hundred bytes that declares 30000 x 30000 pixels (2.7 GB decoded) is refused from
// its header, before any decoder allocates: fb-replay stays small and says what it refused.
TEST(FbReplay, AnImageBombIsRefusedFromItsHeaderBeforeDecoding) {
  Fbd fbd;
  ASSERT_TRUE(fbd.ready());
  std::string png = {'\x89', 'P', 'N', 'G', '\r', '\n', '\x1a', '\n',
                     0,      0,   0,   13,  'I',  'H',  'D',    'R'};
  for (std::uint32_t v : {30000u, 30000u})
    for (int i = 3; i >= 0; --i)
      png += char((v >> (8 * i)) & 0xff);
  png += std::string("\x08\x02\x00\x00\x00", 5) + std::string(4, '\0'); // RGB 8-bit, a CRC
  static const char idat[] = "\0\0\0\x0c"
                             "IDAT"
                             "\x78\x9c\xed\xc1\x01\x0d\0\0\0\xc2\xa0\xf7\x4f";
  png += std::string(idat, sizeof idat - 1); // a deflate stream's start: no decoder gets this far
  png += std::string(400, '\0');
  std::string f = tmp_file("bomb");
  {
    auto w = mcap::Writer::create(f, {});
    ASSERT_TRUE(w.ok());
    ASSERT_TRUE(w->add_schema({8, "foxglove.CompressedImage", "jsonschema", "{}"}));
    ASSERT_TRUE(w->add_channel({1, 8, "Cam/image", "json", {{"fb.type", "blob"}}}));
    std::string data =
        record::msg::base64(reinterpret_cast<const unsigned char *>(png.data()), png.size());
    ASSERT_TRUE(w->write(1, 1, 10, 10, R"({"format":"png","data":")" + data + R"("})"));
    ASSERT_TRUE(w->close());
  }
  EXPECT_LT(slurp_file(f).size(), 2000u);
  auto r = run_capture({bin("fb-replay"), f, "-b", fbd.name(), "--rate", "100"});
  EXPECT_EQ(r.rc, 3) << r.err;
  EXPECT_NE(r.err.find("its png is 30000x30000"), std::string::npos) << r.err;
  rusage ru{};
  getrusage(RUSAGE_CHILDREN, &ru);
  EXPECT_LT(ru.ru_maxrss, 300 * 1024) << "kB: nothing was decoded";
  EXPECT_EQ(fbd.attach().get("Cam/image")->seq, 0u);
  unlink(f.c_str());
}

// ros2 bag's verbs under fbctl: fbctl -b BB record|replay ARGS runs fb-record|fb-replay on BB.
TEST(Fbctl, RecordAndReplayRunTheToolsOnItsBlackboard) {
  Fbd fbd;
  ASSERT_TRUE(fbd.ready());
  auto bb = fbd.attach();
  ASSERT_TRUE(bb.set("Front/x", 2.5));
  std::string f = tmp_file("front");
  auto r = run_capture({bin("fbctl"), "-b", fbd.name(), "record", "-o", f, "--duration", "0.3"});
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_NE(r.err.find("recording blackboard '" + fbd.name() + "'"), std::string::npos) << r.err;
  EXPECT_EQ(info_counts(f)["Front/x"], 1);
  ASSERT_TRUE(bb.set("Front/x", 0.0));
  r = run_capture({bin("fbctl"), "-b", fbd.name(), "replay", f, "--rate", "10"});
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_EQ(std::get<double>(bb.get("Front/x")->value), 2.5);
  r = run_capture({bin("fbctl"), "--remote", "record", "-o", f});
  EXPECT_EQ(r.rc, 1);
  EXPECT_NE(r.err.find("local blackboard only"), std::string::npos) << r.err;
  unlink(f.c_str());
}

// fb-record under the load — a 640x480 camera at 30 Hz and 200 numeric variables at
// 100 Hz, written by this process while fb-record records them — with each compression: the
// recorder's CPU, the bytes a second it writes, and what it dropped (the aim: none). Then the
// MCAP writer alone (messages a second, MB/s) beside a plain write(2) of the same bytes.
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fcntl.h>
#include <thread>
#include <unistd.h>

#include <fb/mcap.hpp>
#include <fb/record.hpp>

#include "bench.hpp"

namespace fbbench {

namespace {

using Clock = std::chrono::steady_clock;

// The camera and the variables, paced to their rates, until stop.
void load(const std::string &bb_name, const std::atomic<bool> &stop) {
  auto bb = fb::Blackboard::attach(bb_name, "bench-load").value();
  auto img = bb.declare("Camera/image", fb::Type::blob).value();
  std::vector<fb::Handle> vars;
  vars.reserve(200);
  for (int i = 0; i < 200; ++i)
    vars.push_back(bb.declare("Load/v" + std::to_string(i), fb::Type::float64).value());
  std::vector<unsigned char> frame(640 * 480 * 3);
  for (std::size_t i = 0; i < frame.size(); ++i) // a gradient with texture: JPEG has work to do
    frame[i] = static_cast<unsigned char>((i * 7 + (i / 1920) * 3) ^ (i >> 5));
  const auto t0 = Clock::now();
  std::uint64_t tick = 0; // 100 Hz; a frame every third or fourth tick (30 Hz)
  while (!stop) {
    std::this_thread::sleep_until(t0 + std::chrono::microseconds(10000 * tick));
    for (std::size_t i = 0; i < vars.size(); ++i)
      (void)bb.write(vars[i], std::sin(double(tick) * 0.01 + double(i)));
    if (tick * 30 / 100 != (tick + 1) * 30 / 100) {
      auto loan = bb.loan(img, frame.size());
      if (loan) {
        std::memcpy(loan->data().data(), frame.data(), frame.size());
        frame[tick % frame.size()] ^= 0xFF; // every frame differs
        auto &h = loan->header();
        h = {std::uint32_t(frame.size()), 640, 480,         1920,
             fb::PixelFormat::bgr8,       0,   bb.now_ns(), tick};
        (void)bb.publish(std::move(*loan));
      }
    }
    // A tick this process overslept is skipped, not caught up: two writes back to back would be
    // this generator's burst, not a 100 Hz writer, and the recorder would be blamed for it.
    tick = std::max(tick + 1, std::uint64_t((Clock::now() - t0) / std::chrono::milliseconds(10)));
  }
}

std::vector<Stats> record_under_load(const std::string &bin_dir, const std::string &comp,
                                     double seconds) {
  FbdProc fbd(bin_dir, {}, "_rec");
  std::atomic<bool> stop{false};
  std::thread gen([&] { load(fbd.name, stop); });
  std::string out = "/tmp/fb_bench_record_" + std::to_string(getpid()) + ".mcap";
  double cpu = 0;
  {
    Proc rec({bin_dir + "/fb-record", "-b", fbd.name, "-o", out, "-f", "--compression", comp});
    std::this_thread::sleep_for(std::chrono::duration<double>(seconds));
    cpu = rec.cpu_s();
  } // SIGTERM: the file is finished
  stop = true;
  gen.join();
  auto info = fb::record::info(out);
  std::remove(out.c_str());
  std::vector<Stats> rows;
  if (!info)
    return rows;
  double dur = double(info->end_ns - info->start_ns) / 1e9;
  std::uint64_t dropped = 0;
  std::string which;
  for (auto &c : info->channels) {
    dropped += c.dropped;
    if (c.dropped)
      which += " " + c.topic + " " + std::to_string(c.dropped);
  }
  if (dropped) // where the recorder fell behind
    std::fprintf(stderr, "fb-bench: fb-record %s dropped:%s\n", comp.c_str(),
                 which.substr(0, 300).c_str());
  std::string m = "fb-record --compression " + comp +
                  " (JPEG q80) of 640x480 bgr8 at 30 Hz + 200 float64 at 100 Hz for " +
                  std::to_string(int(seconds)) + " s";
  auto row = [&](const char *name, double v, const char *unit) {
    Stats s;
    s.case_name = name, s.system = "fb-record " + comp, s.unit = unit, s.method = m;
    s.p50 = s.p90 = s.p99 = s.max = s.mean = v;
    s.n = 1;
    rows.push_back(s);
  };
  row("record_cpu", 100 * cpu / seconds, "pct_core");
  row("record_bytes_per_s", dur > 0 ? double(info->file_bytes) / dur / 1e6 : NAN, "MB_per_s");
  row("record_dropped", double(dropped), "msgs");
  return rows;
}

// The writer alone: n messages of `bytes` each into a file, as messages a second and MB/s;
// beside it write(2) of the same payload bytes in 1 MiB blocks.
std::vector<Stats> writer_throughput(std::size_t bytes, int n) {
  std::string f = "/tmp/fb_bench_mcap_" + std::to_string(getpid()) + ".mcap";
  std::string payload(bytes, 'x');
  for (std::size_t i = 0; i < bytes; ++i)
    payload[i] = char('a' + (i * 31 + i / 7) % 26);
  std::vector<Stats> rows;
  auto row = [&](const std::string &system, double secs, double total) {
    for (auto [name, v, unit] :
         {std::tuple{"mcap_write_msgs_per_s", double(n) / secs, "msgs_per_s"},
          std::tuple{"mcap_write_mb_per_s", total / secs / 1e6, "MB_per_s"}}) {
      Stats s;
      s.case_name = std::string(name) + "_" + std::to_string(bytes) + "B";
      s.system = system, s.unit = unit, s.n = std::size_t(n);
      s.p50 = s.p90 = s.p99 = s.max = s.mean = v;
      s.method = std::to_string(n) + " messages of " + std::to_string(bytes) +
                 " B to a file in /tmp, close included";
      rows.push_back(s);
    }
  };
  for (auto c : {fb::mcap::Compression::none, fb::mcap::Compression::zstd}) {
    auto t0 = Clock::now();
    auto w = fb::mcap::Writer::create(f, {c}).value();
    (void)w.add_schema({1, "fb.Blob", "jsonschema", "{}"});
    (void)w.add_channel({1, 1, "Bench/x", "json", {}});
    for (int i = 0; i < n; ++i)
      (void)w.write(1, std::uint32_t(i), std::uint64_t(i) * 1000, std::uint64_t(i) * 1000, payload);
    (void)w.close();
    double secs = std::chrono::duration<double>(Clock::now() - t0).count();
    row(std::string("fb_mcap ") + (c == fb::mcap::Compression::none ? "none" : "zstd"), secs,
        double(bytes) * n);
  }
  auto t0 = Clock::now();
  int fd = ::open(f.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  std::string block;
  for (int i = 0; i < n; ++i) {
    block += payload;
    if (block.size() >= (1u << 20) || i == n - 1) {
      (void)!::write(fd, block.data(), block.size());
      block.clear();
    }
  }
  ::close(fd);
  row("write(2)", std::chrono::duration<double>(Clock::now() - t0).count(), double(bytes) * n);
  std::remove(f.c_str());
  return rows;
}

} // namespace

std::vector<Stats> record_cases(const std::string &bin_dir, bool quick) {
  std::vector<Stats> rows;
  for (const char *comp : {"zstd", "lz4", "none"})
    for (auto &s : record_under_load(bin_dir, comp, quick ? 1.5 : 10))
      rows.push_back(s);
  for (std::size_t bytes : {std::size_t(100), std::size_t(10000)})
    for (auto &s : writer_throughput(bytes, quick ? 2000 : (bytes < 1000 ? 1000000 : 50000)))
      rows.push_back(s);
  return rows;
}

} // namespace fbbench

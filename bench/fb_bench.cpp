// fb-bench: our figures beside the physical limits on the same machine, in one run.
//   fb-bench [--quick] [--json OUT] [--only CASE,...]
// Every figure states its method (clock, warm-up, samples). Benchmarks, never pass/fail tests.
// The cases: bench.hpp.
#include <CLI/CLI.hpp>

#include <cstdio>
#include <fstream>
#include <unistd.h>

#include "bench.hpp"

using namespace fbbench;

namespace {

void blackboard_cases(Bench &b) {
  FbdProc fbd(b.bin_dir,
              {"--pool", "4K:64", "--pool", "16K:72", "--pool", "1M:16", "--pool", "4M:4",
               "--capacity", "512"}); // 16K: each fan-out subscriber reports 8 kB of latencies
  if (b.want("fb-blocking") || b.want("pingpong"))
    b.add(fb_pingpong(fbd.name, fb::WaitMode::block));
  if (b.want("fb-spin") || b.want("pingpong"))
    b.add(fb_pingpong(fbd.name, fb::WaitMode::spin));
  if (b.want("fb-adaptive") || b.want("pingpong"))
    b.add(fb_pingpong(fbd.name, fb::WaitMode::adaptive));
  if (b.want("scalar"))
    for (bool c : {false, true})
      for (auto &s : fb_scalar(fbd.name, c))
        b.add(s);
  if (b.want("payload"))
    for (auto n : kPayloads) {
      b.add(fb_payload(fbd.name, n));
      b.add(memcpy_payload(n));
    }
  if (b.want("jitter"))
    for (bool loaded : {false, true})
      for (double hz : {10.0, 100.0, 1000.0})
        for (auto &s : step_jitter(fbd.name, hz, b.quick ? int(hz / 5) + 10 : int(hz * 3), loaded))
          b.add(s);
  if (b.want("activation"))
    b.add(activation_latency(b.bin_dir, fbd.name, b.quick ? 5 : 50));
  if (b.want("fanout"))
    for (int k : b.quick ? std::vector<int>{1, 4} : std::vector<int>{1, 4, 16, 64}) {
      for (auto &s : fb_fanout(fbd.name, k))
        b.add(s);
      for (auto &s : limit_fanout(k))
        b.add(s);
      if (k == 64)
        for (auto &s : fb_fanout(fbd.name, k, /*fifo=*/true))
          b.add(s);
    }
}

void system_cases(Bench &b) {
  const std::string &dir = b.bin_dir;
  if (b.want("ballperception"))
    for (auto &s : ballperception_frame(b.quick ? 20 : 300))
      b.add(s);
  if (b.want("walk"))
    for (auto &s : walk_cycle(b.quick ? 200 : 5000))
      b.add(s);
  if (b.want("sim") && exists(dir + "/fb-sim"))
    for (auto &s : sim_rtf(dir, b.quick ? 1.0 : 20.0))
      b.add(s);
  if (b.want("followball") && !b.quick && exists(dir + "/fb-eval"))
    b.add(followball_rtf(dir, 5));
  if (b.want("bridge") && exists(dir + "/fb-bridge"))
    for (auto &s : bridge_cases(dir, b.quick ? 200 : g_rounds / 5, b.quick))
      b.add(s);
  if (b.want("kernel"))
    for (auto &s : kernel_cases(dir, b.quick))
      b.add(s);
  if (b.want("record") && exists(dir + "/fb-record"))
    for (auto &s : record_cases(dir, b.quick))
      b.add(s);
  if (b.want("web") && exists(dir + "/fb-web"))
    for (auto &s : web_cases(dir, b.quick))
      b.add(s);
  if (b.want("latency") && exists(dir + "/fb-sim"))
    for (auto &s : latency_cases(dir, b.quick))
      b.add(s);
#ifdef FB_PYTHON
  if (b.want("python"))
    for (auto &s : python_cases(dir, b.quick))
      b.add(s);
#endif
  if (b.want("vars"))
    for (int n : b.quick ? std::vector<int>{100} : std::vector<int>{100, 1000, 10000})
      for (auto &s : fb_vars(dir, n))
        b.add(s);
}

void write_json(const Bench &b, const std::string &file) {
  std::ofstream o(file);
  o << "{\n  \"machine\": \"" << json_escape(machine())
    << "\",\n  \"quick\": " << (b.quick ? "true" : "false") << ",\n  \"rows\": [\n";
  for (std::size_t i = 0; i < b.rows.size(); ++i) {
    auto &r = b.rows[i];
    const char *u = r.unit.c_str(); // us, ns, or x (a ratio: sim_rtf)
    char buf[1024];
    std::snprintf(buf, sizeof buf,
                  "    {\"case\": \"%s\", \"system\": \"%s\", \"p50_%s\": %.4f, \"p90_%s\": %.4f, "
                  "\"p99_%s\": %.4f, \"max_%s\": %.4f, \"mean_%s\": %.4f, \"n\": %zu, "
                  "\"method\": \"%s\"}%s\n",
                  r.case_name.c_str(), r.system.c_str(), u, r.p50, u, r.p90, u, r.p99, u, r.max, u,
                  r.mean, r.n, json_escape(r.method).c_str(), i + 1 < b.rows.size() ? "," : "");
    o << buf;
  }
  o << "  ]\n}\n";
}

} // namespace

// NOLINTNEXTLINE(bugprone-exception-escape): only a bug throws here; terminate reports it.
int main(int argc, char **argv) {
  CLI::App app{"fb-bench: followball benchmarks beside the physical limits"};
  Bench b;
  std::string json_out;
  app.add_flag("--quick", b.quick, "few samples: only checks that every case runs");
  app.add_option("--json", json_out, "write the rows as JSON here");
  app.add_option("--only", b.only, "comma-separated systems or cases to run");
  CLI11_PARSE(app, argc, argv);
  if (b.quick) {
    g_rounds = 500;
    g_warmup = 100;
  }
  char buf[4096];
  ssize_t n = readlink("/proc/self/exe", buf, sizeof buf - 1);
  buf[n > 0 ? n : 0] = 0;
  b.bin_dir = std::string(buf).substr(0, std::string(buf).rfind('/'));
  std::printf("machine: %s\n", machine().c_str());
  if (b.want("limit-spin") || b.want("pingpong"))
    b.add(limit_pingpong(false));
  if (b.want("limit-futex") || b.want("pingpong"))
    b.add(limit_pingpong(true));
  blackboard_cases(b);
  system_cases(b);
  peer_cases(b);
  if (!json_out.empty())
    write_json(b, json_out);
  return 0;
}

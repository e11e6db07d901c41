// fb-web with one browser on the whole page (headless Chromium through puppeteer-core, the
// browser test's tests/helpers/web_check.mjs) during a lockstep FollowBall session paced in real
// time, as in scripts/demo: fb-web's CPU, and the latency from a blackboard write to the page's
// receipt (a probe variable written at 50 Hz with the wall time, read by the page).
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <thread>

#include "bench.hpp"
#include "fb/activation.hpp"

namespace fbbench {

namespace {

double wall_ms() {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return double(ts.tv_sec) * 1e3 + double(ts.tv_nsec) / 1e6;
}

int free_port() {
  int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  socklen_t n = sizeof a;
  int port = 0;
  if (bind(fd, reinterpret_cast<sockaddr *>(&a), sizeof a) == 0 &&
      getsockname(fd, reinterpret_cast<sockaddr *>(&a), &n) == 0)
    port = ntohs(a.sin_port);
  close(fd);
  return port;
}

// The reference clients (as the tests' npm fixture installs them); false if npm cannot.
bool npm_ready(const std::string &npm_dir) {
  if (std::ifstream(npm_dir + "/node_modules/puppeteer-core/package.json").good())
    return true;
  std::string src = std::string(FB_SOURCE_DIR) + "/tests/helpers";
  std::string cmd = "mkdir -p " + npm_dir + " && cp " + src + "/npm/package.json " + src +
                    "/npm/package-lock.json " + src + "/*.mjs " + npm_dir + "/ && cd " + npm_dir +
                    " && npm ci --no-audit --no-fund --ignore-scripts --loglevel=error >&2";
  return std::system(cmd.c_str()) == 0;
}

} // namespace

std::vector<Stats> web_cases(const std::string &bin_dir, bool quick) {
  std::vector<Stats> rows;
  std::string npm_dir = bin_dir + "/../npm";
  if (!exists("/usr/bin/chromium") || !npm_ready(npm_dir)) {
    std::fprintf(stderr, "fb-bench: web: skipped (needs /usr/bin/chromium and npm)\n");
    return rows;
  }
  FbdProc fbd(bin_dir, {"--clock", "external"}, "_web");
  std::string toml = followball_launch_file("web", true);
  Proc comps({bin_dir + "/fb-launch", toml, "--name", fbd.name, "--attach"});
  if (auto bb = fb::Blackboard::attach(fbd.name, "bench-wait")) // FollowBall active, then the sim
    for (int i = 0; i < 2000; ++i) {
      auto c = fb::component(*bb, "FollowBall");
      if (c && c->state == fb::ComponentState::active)
        break;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  Proc sim({bin_dir + "/fb-sim", "-b", fbd.name, "--lockstep", "--realtime", "--duration", "600"});
  int port = free_port();
  Proc web({bin_dir + "/fb-web", "-b", fbd.name, "--port", std::to_string(port)});
  std::atomic<bool> stop{false};
  std::thread probe([&] {
    auto bb = fb::Blackboard::attach(fbd.name, "bench-probe");
    if (!bb)
      return;
    auto h = bb->declare("web/probe", fb::Type::float64);
    while (!stop && h) {
      (void)bb->write(*h, wall_ms());
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  });
  const int seconds = quick ? 3 : 15;
  double cpu0 = 0, cpu1 = 0, t0 = 0, t1 = 0;
  std::thread sampler([&] { // fb-web's CPU while the page is up, loading excluded
    std::this_thread::sleep_for(std::chrono::seconds(quick ? 3 : 6));
    cpu0 = web.cpu_s(), t0 = wall_ms();
    std::this_thread::sleep_for(std::chrono::seconds(quick ? 2 : 10));
    cpu1 = web.cpu_s(), t1 = wall_ms();
  });
  std::string out =
      run_out("node " + npm_dir + "/web_check.mjs http://127.0.0.1:" + std::to_string(port) +
              "/ --probe web/probe --seconds " + std::to_string(seconds) + " 2>/dev/null");
  sampler.join();
  stop = true;
  probe.join();
  std::remove(toml.c_str());
  auto j = nlohmann::json::parse(out, nullptr, false);
  if (j.is_discarded() || !j.contains("latency")) {
    std::fprintf(stderr, "fb-bench: web: the browser run failed: %s\n", out.substr(0, 300).c_str());
    return rows;
  }
  auto &l = j["latency"];
  std::string m = "fb-web, one headless Chromium on the whole page (camera 10 Hz, plot, field), "
                  "lockstep FollowBall session in real time; probe written at 50 Hz";
  Stats lat;
  lat.case_name = "web_write_to_browser", lat.system = "fb-web", lat.unit = "ms", lat.method = m;
  lat.n = l["n"].get<std::size_t>();
  lat.p50 = lat.mean = l["p50_ms"].get<double>();
  lat.p90 = lat.p99 = l["p99_ms"].get<double>();
  lat.max = l["max_ms"].get<double>();
  rows.push_back(lat);
  // Where the time goes: the write to fb-web's read (its WaitSet), its read to its send (the
  // rate cap), its send to the page's receipt (socket and the browser's main thread).
  for (const char *k : {"to_read", "read_to_send", "send_to_page"}) {
    if (!l.contains(k) || !l[k]["p50_ms"].is_number())
      continue;
    Stats part = lat;
    part.case_name = std::string("web_") + k;
    part.p50 = part.mean = l[k]["p50_ms"].get<double>();
    part.p90 = part.p99 = part.max = l[k]["p99_ms"].get<double>();
    rows.push_back(part);
  }
  // The limit: fb-web sends a client at most --rate (30) updates a second, so a write waits for
  // the next one: 0..33 ms, 16.7 ms on average, before any socket or browser work.
  Stats cap = lat;
  cap.system = "limit-rate-cap", cap.n = 1;
  cap.p50 = cap.mean = 1000.0 / 30 / 2;
  cap.p90 = cap.p99 = cap.max = 1000.0 / 30;
  cap.method = "fb-web's --rate 30: the wait for the next update to a client, uniform in 0..33 ms";
  rows.push_back(cap);
  Stats cpu;
  cpu.case_name = "web_cpu", cpu.system = "fb-web", cpu.unit = "pct_core", cpu.method = m;
  cpu.n = 1;
  cpu.p50 = cpu.p90 = cpu.p99 = cpu.max = cpu.mean =
      t1 > t0 ? 100 * (cpu1 - cpu0) / ((t1 - t0) / 1e3) : NAN;
  rows.push_back(cpu);
  return rows;
}

} // namespace fbbench

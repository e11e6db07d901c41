// fb-eval: the FollowBall evaluation. Each scenario runs in lockstep with every component as its
// own process (fb-launch: fbd, the five components, fb-sim --until FollowBall/state=STOP).
//   fb-eval --random K --seed S [--json OUT] [--png OUT]
//   fb-eval --scenario FILE... [--json OUT] [--png OUT]
// A run succeeds when, within 60 s of sim time, the ball is <= 0.25 m from the robot, within
// ±10° of its heading, and FollowBall is in STOP. The oracle bound is the straight-line distance
// at the walk's top speed plus the initial turn at its top rate (for --scenario files too: they
// are read first, and a bad one is one line, exit 1, before anything runs).
#include <CLI/CLI.hpp>

#include "fb/usage.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fcntl.h>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <random>
#include <spawn.h>
#include <sys/wait.h>
#include <thread>
#include <unistd.h>

#include "fb/blackboard.hpp"
#include "scenario.hpp"

extern char **environ;
using namespace std::chrono_literals;

namespace {

struct Run {
  std::string name, scenario;
  double dist0 = 0, bearing0 = 0;
  bool rolling = false, noisy = false;
  bool success = false, stopped = false;
  double time = 0, distance = 0, bearing = 0, oracle = 0,
         wall = 0; // wall: start of fb-launch to the end
  std::int64_t overlap = 0, violations = 0;
  std::string error;
};

constexpr double kVmax = 0.15, kWmax = 0.8; // the sim's WalkLimits defaults

std::string bin_dir() {
  char buf[4096];
  ssize_t n = readlink("/proc/self/exe", buf, sizeof buf - 1);
  buf[n > 0 ? n : 0] = 0;
  return std::string(buf).substr(0, std::string(buf).rfind('/'));
}

// $FB_EVAL_LOG names a file the runs' logs (fbd, fb-launch, the components) are appended to;
// by default they are dropped.
pid_t spawn(const std::vector<std::string> &argv) {
  std::vector<char *> a;
  for (auto &s : argv)
    a.push_back(const_cast<char *>(s.c_str()));
  a.push_back(nullptr);
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  const char *log = std::getenv("FB_EVAL_LOG");
  posix_spawn_file_actions_addopen(&fa, 2, log && *log ? log : "/dev/null",
                                   O_WRONLY | O_CREAT | O_APPEND, 0644);
  pid_t pid = -1;
  if (posix_spawn(&pid, a[0], &fa, nullptr, a.data(), environ) != 0)
    pid = -1;
  posix_spawn_file_actions_destroy(&fa);
  return pid;
}

double num(fb::Blackboard &bb, const char *n) {
  auto s = bb.get(n);
  if (!s || !s->seq)
    return NAN;
  if (auto *d = std::get_if<double>(&s->value))
    return *d;
  if (auto *i = std::get_if<std::int64_t>(&s->value))
    return double(*i);
  return NAN;
}

void run_one(Run &r, const std::string &dir, int idx) {
  std::string name = "fbeval_" + std::to_string(getpid()) + "_" + std::to_string(idx);
  std::string launch = dir + "/" + name + ".toml";
  std::ofstream(launch)
      << "activate = [\"Judge\", \"FollowBall\"]\n[blackboard]\nclock = \"external\"\n"
      << "[[component]]\nname = \"Judge\"\nbinary = \"fb-judge\"\n"
      << "[[component]]\nname = \"BallPerception\"\nbinary = \"fb-ballperception\"\n"
      << "[[component]]\nname = \"Head\"\nbinary = \"fb-head\"\n"
      << "[[component]]\nname = \"Turn\"\nbinary = \"fb-turn\"\n"
      << "[[component]]\nname = \"GoStraight\"\nbinary = \"fb-gostraight\"\n"
      << "[[component]]\nname = \"FollowBall\"\nbinary = \"fb-followball\"\n"
      << "[[process]]\nname = \"sim\"\nbinary = \"fb-sim\"\nargs = [\"--scenario\", \""
      << r.scenario << "\", \"--duration\", \"60\", \"--until\", \"FollowBall/state=STOP\"]\n";
  auto wall0 = std::chrono::steady_clock::now();
  pid_t l = spawn({bin_dir() + "/fb-launch", launch, "--name", name});
  std::optional<fb::Blackboard> bb;
  auto end = std::chrono::steady_clock::now() + 300s;
  bool done = false;
  while (!done && std::chrono::steady_clock::now() < end) {
    if (!bb) {
      if (auto a = fb::Blackboard::attach(name, "fb-eval"))
        bb.emplace(std::move(*a));
      else {
        int st;
        if (waitpid(l, &st, WNOHANG) == l) {
          r.error = "fb-launch exited";
          l = -1;
          break;
        }
        std::this_thread::sleep_for(5ms);
        continue;
      }
    }
    auto d = bb->wait_for_change("sim/done", bb->get("sim/done") ? bb->get("sim/done")->seq : 0,
                                 fb::after(2s));
    auto v = bb->get("sim/done");
    done = v && v->seq && std::get<bool>(v->value);
  }
  if (bb && done) {
    r.wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
    r.time = num(*bb, "sim/time_s");
    r.distance = num(*bb, "sim/ball_distance");
    r.bearing = num(*bb, "sim/ball_bearing");
    r.overlap = std::int64_t(num(*bb, "Judge/overlap_cycles"));
    r.violations = std::int64_t(num(*bb, "Judge/head_limit_violations"));
    auto st = bb->get("FollowBall/state");
    r.stopped = st && st->seq && fb::to_string(st->value) == "STOP";
    r.success =
        r.stopped && r.time < 60 && r.distance <= 0.25 && std::abs(r.bearing) <= 10 * M_PI / 180;
  } else if (r.error.empty()) {
    r.error = "no result within 300 s of wall time";
  }
  bb.reset();
  if (l > 0) {
    kill(l, SIGTERM);
    waitpid(l, nullptr, 0);
  }
  unlink(launch.c_str());
}

double pct(std::vector<double> v, double p) {
  if (v.empty())
    return NAN;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, std::size_t(p * double(v.size())))];
}

std::string jnum(double d) {
  return std::isfinite(d) ? fb::to_string(fb::Value{d}) : "null";
}

// k random scenarios, written into dir: the ball 0.5-5 m away at any bearing (behind included),
// the robot at a random heading; a fifth of them rolling, a fifth with camera noise.
std::vector<Run> random_runs(int k, std::uint64_t seed, const std::string &dir) {
  std::vector<Run> runs;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> U(0, 1);
  for (int i = 0; i < k; ++i) {
    Run r;
    double d = 0.5 + 4.5 * U(rng), b = -M_PI + 2 * M_PI * U(rng), th = -M_PI + 2 * M_PI * U(rng);
    r.rolling = U(rng) < 0.2;
    r.noisy = U(rng) < 0.2;
    double bx = d * std::cos(th + b), by = d * std::sin(th + b);
    double vx = 0, vy = 0;
    if (r.rolling) {
      double a = -M_PI + 2 * M_PI * U(rng), v = 0.1 + 0.3 * U(rng);
      vx = v * std::cos(a);
      vy = v * std::sin(a);
    }
    r.name = "random_" + std::to_string(i);
    r.scenario = dir + "/" + r.name + ".scen.toml";
    std::ofstream(r.scenario) << "robot = { x = 0, y = 0, theta = " << th << " }\n"
                              << "ball = { x = " << bx << ", y = " << by << ", vx = " << vx
                              << ", vy = " << vy << " }\n"
                              << "noise = " << (r.noisy ? 6 : 0)
                              << "\nseed = " << (seed * 1000 + std::uint64_t(i)) << "\n";
    r.dist0 = d;
    r.bearing0 = b;
    runs.push_back(r);
  }
  return runs;
}

// A --scenario file, read here too for the oracle (where the ball starts); a bad one is one line
// naming file, line and key.
std::optional<Run> file_run(const std::string &f) {
  Run r{.name = f, .scenario = f};
  try {
    fb::sim::Scenario sc = fb::sim::load_scenario(f);
    const auto &w = sc.world;
    double dx = w.ball[0] - w.robot.x, dy = w.ball[1] - w.robot.y;
    r.dist0 = std::hypot(dx, dy);
    r.bearing0 = std::remainder(std::atan2(dy, dx) - w.robot.theta, 2 * M_PI);
    r.rolling = w.ball_velocity[0] != 0 || w.ball_velocity[1] != 0;
    r.noisy = sc.noise > 0;
  } catch (const fb::sim::BadScenario &e) {
    std::fprintf(stderr, "fb-eval: %s\n", e.msg.c_str());
    return std::nullopt;
  }
  return r;
}

struct Summary {
  int ok = 0;
  std::int64_t overlap = 0, violations = 0;
  std::vector<double> times, ratios, rtfs;
};

Summary summarise(const std::vector<Run> &runs) {
  Summary m;
  for (auto &r : runs) {
    m.ok += r.success;
    m.overlap += r.overlap;
    m.violations += r.violations;
    if (r.wall > 0)
      m.rtfs.push_back(r.time / r.wall);
    if (r.success) {
      m.times.push_back(r.time);
      if (r.oracle > 0)
        m.ratios.push_back(r.time / r.oracle);
    }
  }
  return m;
}

std::string results_json(const std::vector<Run> &runs, const Summary &m, std::uint64_t seed) {
  const auto &times = m.times;
  std::string js =
      "{\n  \"runs\": " + std::to_string(runs.size()) +
      ",\n  \"successes\": " + std::to_string(m.ok) +
      ",\n  \"success_rate\": " + jnum(runs.empty() ? 0 : double(m.ok) / double(runs.size())) +
      ",\n  \"time_to_ball_s\": {\"p50\": " + jnum(pct(times, 0.5)) +
      ", \"p90\": " + jnum(pct(times, 0.9)) +
      ", \"max\": " + jnum(times.empty() ? NAN : *std::max_element(times.begin(), times.end())) +
      "},\n  \"oracle_ratio_p50\": " + jnum(pct(m.ratios, 0.5)) +
      ",\n  \"rtf_p50\": " + jnum(pct(m.rtfs, 0.5)) +
      ",\n  \"turn_gostraight_overlap_cycles\": " + std::to_string(m.overlap) +
      ",\n  \"head_limit_violations\": " + std::to_string(m.violations) +
      ",\n  \"seed\": " + std::to_string(seed) + ",\n  \"per_run\": [\n";
  for (std::size_t i = 0; i < runs.size(); ++i) {
    auto &r = runs[i];
    js += "    {\"name\": \"" + r.name + "\", \"success\": " + (r.success ? "true" : "false") +
          ", \"stopped\": " + (r.stopped ? "true" : "false") + ", \"time_s\": " + jnum(r.time) +
          ", \"distance_m\": " + jnum(r.distance) +
          ", \"bearing_deg\": " + jnum(r.bearing * 180 / M_PI) +
          ", \"start_distance_m\": " + jnum(r.dist0) +
          ", \"start_bearing_deg\": " + jnum(r.bearing0 * 180 / M_PI) +
          ", \"oracle_s\": " + jnum(r.oracle) + ", \"wall_s\": " + jnum(r.wall) +
          ", \"rolling\": " + (r.rolling ? "true" : "false") +
          ", \"noise\": " + (r.noisy ? "true" : "false") +
          ", \"overlap_cycles\": " + std::to_string(r.overlap) + ", \"error\": \"" + r.error +
          "\"}" + (i + 1 < runs.size() ? ",\n" : "\n");
  }
  return js + "  ]\n}\n";
}

// Time-to-ball histogram, 2 s bins up to 60 s.
void write_histogram(const Summary &m, std::size_t runs, const std::string &file) {
  cv::Mat img(300, 640, CV_8UC3, cv::Scalar(255, 255, 255));
  std::vector<int> bins(30, 0);
  for (double t : m.times)
    bins[std::min<std::size_t>(29, std::size_t(t / 2))]++;
  int mx = std::max(1, *std::max_element(bins.begin(), bins.end()));
  for (int i = 0; i < 30; ++i) {
    int h = 240 * bins[std::size_t(i)] / mx;
    cv::rectangle(img, cv::Point(20 + i * 20, 270 - h), cv::Point(20 + i * 20 + 16, 270),
                  cv::Scalar(40, 120, 220), cv::FILLED);
  }
  cv::putText(img,
              "time to ball [s], 0..60, successes " + std::to_string(m.ok) + "/" +
                  std::to_string(runs),
              cv::Point(20, 292), cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 0), 1);
  cv::imwrite(file, img);
}

} // namespace

int main(int argc, char **argv) {
  CLI::App app{"fb-eval: FollowBall over many scenarios, each in lockstep with every component as "
               "a process"};
  int random = 0;
  std::uint64_t seed = 1;
  std::vector<std::string> files;
  std::string json_out, png_out;
  auto *ro = app.add_option("--random", random, "this many random scenarios")
                 ->check(CLI::Range(1, 100000));
  app.add_option("--seed", seed, "seed of the random scenarios");
  app.add_option("--scenario", files, "scenario files (TOML, as fb-sim reads them)")->excludes(ro);
  app.add_option("--json", json_out, "write the results here");
  app.add_option("--png", png_out, "write a time-to-ball histogram here");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError &e) {
    return fb::usage_error(app, e, "fb-eval");
  }
  if (!random && files.empty()) {
    std::fprintf(stderr, "fb-eval: give --random K or --scenario FILE...\n");
    return 1;
  }
  char tmpl[] = "/tmp/fb-eval-XXXXXX";
  std::string dir = mkdtemp(tmpl);
  std::vector<Run> runs = random_runs(random, seed, dir);
  for (auto &f : files) {
    auto r = file_run(f);
    if (!r) {
      rmdir(dir.c_str());
      return 1;
    }
    runs.push_back(*r);
  }
  for (std::size_t i = 0; i < runs.size(); ++i) {
    Run &r = runs[i];
    run_one(r, dir, int(i));
    if (r.dist0 > 0)
      r.oracle = r.dist0 / kVmax + std::abs(r.bearing0) / kWmax;
    std::fprintf(stderr, "fb-eval: %-12s %s t=%5.1fs d=%.3fm bearing=%+5.1fdeg%s\n", r.name.c_str(),
                 r.success ? "ok  " : "FAIL", r.time, r.distance, r.bearing * 180 / M_PI,
                 r.error.empty() ? "" : (" (" + r.error + ")").c_str());
  }
  Summary m = summarise(runs);
  std::string js = results_json(runs, m, seed);
  if (!json_out.empty())
    std::ofstream(json_out) << js;
  std::printf("%s  ...\n", js.substr(0, js.find("\"per_run\"")).c_str());
  if (!png_out.empty())
    write_histogram(m, runs.size(), png_out);
  for (auto &r : runs)
    if (r.name.rfind("random_", 0) == 0)
      unlink(r.scenario.c_str());
  rmdir(dir.c_str());
  return 0;
}

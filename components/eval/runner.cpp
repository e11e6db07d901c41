// One evaluation run: a launch file for fb-launch (fbd on an external clock, the five components,
// the referee fb-judge, fb-sim until FollowBall has been in STOP for the hold), then the verdict
// from the blackboard before fb-launch is stopped.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <fcntl.h>
#include <fstream>
#include <mutex>
#include <optional>
#include <signal.h>
#include <spawn.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <thread>
#include <unistd.h>

#include "eval.hpp"
#include "fb/blackboard.hpp"
#include "fb/os.hpp"
#include "fb/usage.hpp"
#include "launch_file.hpp"

extern char **environ;
using namespace std::chrono_literals;

namespace fb::eval {

namespace {

// $FB_EVAL_LOG names a file the runs' logs (fbd, fb-launch, the components) are appended to;
// by default they are dropped. A run dies with fb-eval (SIGTERM when it goes, however it goes:
// fb-launch then stops its processes), never left waiting for a clock nobody drives.
pid_t spawn(const std::vector<std::string> &argv) {
  const char *log = std::getenv("FB_EVAL_LOG");
  return fb::spawn(argv, {.death_signal = SIGTERM, .stderr_to = log && *log ? log : "/dev/null"});
}

double num(Blackboard &bb, const char *n) {
  auto s = bb.get(n);
  if (!s || !s->seq)
    return NAN;
  if (auto *d = std::get_if<double>(&s->value))
    return *d;
  if (auto *i = std::get_if<std::int64_t>(&s->value))
    return double(*i);
  return NAN;
}

// The trace's file name: a random run's name, or a scenario file's without directory and suffix.
std::string trace_stem(const Run &r) {
  std::string n = r.name.substr(r.name.rfind('/') + 1);
  return n.substr(0, n.find('.'));
}

// The run's launch file: the referee and the FollowBall tree in lockstep, and fb-sim on the
// scenario until FollowBall's STOP has held hold_s.
void write_launch(const Run &r, const std::string &file, const RunOptions &o) {
  launch::Config c;
  c.clock = "external";
  c.roots = {"Judge", "FollowBall"};
  launch::Spec judge;
  judge.name = "Judge", judge.binary = "fb-judge";
  c.procs.push_back(judge);
  for (auto &s : launch::followball_components()) {
    if (auto it = o.components.find(s.name); it != o.components.end())
      s.binary = it->second;
    c.procs.push_back(s);
  }
  const std::string model = o.model.empty() ? r.setup.model : o.model;
  if (model == "nao") { // the legs' walking engine: Walk/target to joints
    launch::Spec walk;
    walk.name = "Walk", walk.binary = "fb-walk";
    c.procs.push_back(walk);
    c.roots.push_back("Walk");
  }
  launch::Spec sim;
  sim.name = "sim", sim.binary = "fb-sim", sim.component = false;
  sim.args = {"--scenario", r.scenario,
              "--duration", std::to_string(r.limit_s + o.hold_s),
              "--until",    "FollowBall/state=STOP",
              "--hold",     std::to_string(o.hold_s)};
  if (!o.model.empty())
    sim.args.insert(sim.args.end(), {"--model", o.model});
  if (model == "nao" && o.lola) { // fb-sim serves LoLA, fb-lola is the body's backend
    std::string sock = file.substr(0, file.rfind('.')) + ".lola";
    sim.args.insert(sim.args.end(), {"--lola", sock});
    launch::Spec lola;
    lola.name = "lola", lola.binary = "fb-lola", lola.component = false;
    lola.args = {sock};
    c.procs.push_back(lola);
  }
  if (!o.trace_dir.empty()) {
    std::string stem = o.trace_dir + "/" + trace_stem(r);
    sim.args.insert(sim.args.end(), {"--csv", stem + ".csv", "--png", stem + ".png"});
    if (model == "nao")
      sim.args.insert(sim.args.end(), {"--joints-csv", stem + ".joints.csv"});
  }
  c.procs.push_back(sim);
  std::ofstream(file) << launch::write_launch(c);
}

} // namespace

std::string replace_component(RunOptions &o, const std::string &arg) {
  const std::string what = "fb-eval: --component " + arg + ": ";
  auto eq = arg.find('=');
  if (eq == std::string::npos || eq == 0 || eq + 1 == arg.size())
    return what + "expected NAME=BINARY (e.g. BallPerception=./my_perception.py)";
  std::string name = arg.substr(0, eq), binary = arg.substr(eq + 1);
  std::vector<std::string> names;
  for (auto &s : launch::followball_components())
    names.push_back(s.name);
  if (std::find(names.begin(), names.end(), name) == names.end())
    return what + "no component '" + name + "' in the FollowBall tree" +
           fb::did_you_mean(name, names);
  if (binary.find('/') != std::string::npos) {
    char *abs = realpath(binary.c_str(), nullptr);
    struct stat st {};
    bool ok = abs && stat(abs, &st) == 0 && S_ISREG(st.st_mode) && access(abs, X_OK) == 0;
    std::string path = abs ? abs : "";
    std::free(abs);
    if (!ok)
      return what + "expected an executable file";
    binary = path;
  }
  o.components[name] = binary;
  return "";
}

namespace {

// The verdict: the STOP began by the limit with the ball <= 0.25 m away and within ±10°, and it
// still held hold_s later (fb-sim ends then) with the ball still there.
void judge(Run &r, Blackboard &bb, const RunOptions &o) {
  r.time = num(bb, "sim/time_s");
  r.sim_s = r.time;
  r.distance = num(bb, "sim/ball_distance");
  r.bearing = num(bb, "sim/ball_bearing");
  r.overlap = std::int64_t(num(bb, "Judge/overlap_cycles"));
  r.violations = std::int64_t(num(bb, "Judge/head_limit_violations"));
  auto fell = bb.get("Motion/fallen");
  r.fell = fell && fell->seq && std::get_if<bool>(&fell->value) && std::get<bool>(fell->value);
  r.steps = std::max<std::int64_t>(0, std::int64_t(num(bb, "Walk/steps")));
  auto st = bb.get("FollowBall/state");
  r.stopped = st && st->seq && fb::to_string(st->value) == "STOP";
  auto at = bb.get("sim/until_at");
  const auto *v = at && at->seq ? std::get_if<std::vector<double>>(&at->value) : nullptr;
  if (!r.stopped || !v || v->size() < 3) {
    r.miss = r.fell ? "fell" : "no STOP by the end";
    return;
  }
  constexpr double kDist = 0.25, kBearing = 10 * M_PI / 180;
  auto there = [&](double d, double b) { return d <= kDist && std::abs(b) <= kBearing; };
  auto off = [](const char *when, double d, double b) {
    char m[96];
    std::snprintf(m, sizeof m, "%s %.3f m from the ball, %+.1f deg", when, d, b * 180 / M_PI);
    return std::string(m);
  };
  bool held = r.time - (*v)[0] + 1e-6 >= o.hold_s;
  r.miss = r.fell                          ? "fell"
           : !held                         ? "STOP did not hold"
           : (*v)[0] > r.limit_s + 1e-9    ? "STOP after the limit"
           : !there((*v)[1], (*v)[2])      ? off("STOP began", (*v)[1], (*v)[2])
           : !there(r.distance, r.bearing) ? off("STOP ended", r.distance, r.bearing)
                                           : "";
  r.success = r.miss.empty();
  if (r.success)
    r.time = (*v)[0];
}

} // namespace

bool writable_dir(const std::string &dir) {
  return (mkdir(dir.c_str(), 0755) == 0 || errno == EEXIST) && access(dir.c_str(), W_OK) == 0;
}

void run_one(Run &r, const std::string &dir, int idx, const RunOptions &o) {
  std::string name = "fbeval_" + std::to_string(getpid()) + "_" + std::to_string(idx);
  std::string launch = dir + "/" + name + ".toml";
  write_launch(r, launch, o);
  // A drawn scenario is kept beside its trace, so a miss can be run again with --scenario.
  if (!o.trace_dir.empty() && r.name.rfind("random_", 0) == 0) {
    std::ifstream in(r.scenario);
    std::ofstream(o.trace_dir + "/" + trace_stem(r) + ".scen.toml") << in.rdbuf();
  }
  auto wall0 = std::chrono::steady_clock::now();
  pid_t l = spawn({self_dir() + "/fb-launch", launch, "--name", name});
  std::optional<Blackboard> bb;
  auto end = wall0 + 300s;
  bool done = false;
  while (l > 0 && !done && std::chrono::steady_clock::now() < end) {
    // fb-launch ends a run whose process failed (a component that did not register, a sim that
    // could not start): said at once, not after 300 s of reads of a blackboard that is gone.
    if (int st; waitpid(l, &st, WNOHANG) == l) {
      r.error = "fb-launch ended (" +
                std::string(WIFEXITED(st) ? "exit " + std::to_string(WEXITSTATUS(st))
                                          : "signal " + std::to_string(WTERMSIG(st))) +
                ") before fb-sim was done; FB_EVAL_LOG=FILE keeps the runs' logs";
      l = -1;
      break;
    }
    if (!bb) {
      if (auto a = Blackboard::attach(name, "fb-eval")) {
        bb.emplace(std::move(*a));
      } else {
        std::this_thread::sleep_for(5ms); // fbd not up yet: nothing to wait on but time
        continue;
      }
    }
    auto cur = bb->get("sim/done");
    if (!cur) { // fb-sim has not declared it yet: a wait on it would return at once
      std::this_thread::sleep_for(5ms);
      continue;
    }
    (void)bb->wait_for_change("sim/done", cur->seq, after(2s)); // timeout: looks again
    auto v = bb->get("sim/done");
    done = v && v->seq && std::get<bool>(v->value);
  }
  if (bb && done) {
    r.wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
    judge(r, *bb, o);
  } else if (r.error.empty()) {
    r.error = l > 0 ? "no result within 300 s of wall time" : "fb-launch did not start";
  }
  bb.reset();
  if (l > 0) {
    kill(l, SIGTERM);
    waitpid(l, nullptr, 0);
  }
  unlink(launch.c_str());
}

void run_all(std::vector<Run> &runs, const std::string &dir, const RunOptions &o, int jobs) {
  std::atomic<std::size_t> next{0};
  std::mutex out;
  auto worker = [&] {
    for (std::size_t i; (i = next++) < runs.size();) {
      run_one(runs[i], dir, int(i), o);
      std::lock_guard<std::mutex> g(out);
      std::fprintf(stderr, "%s\n", progress_line(runs[i], i, runs.size()).c_str());
    }
  };
  std::vector<std::thread> pool;
  for (int j = 1; j < jobs; ++j)
    pool.emplace_back(worker);
  worker();
  for (auto &t : pool)
    t.join();
}

} // namespace fb::eval

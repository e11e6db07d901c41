#include "session.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <optional>
#include <thread>
#include <vector>

#include "fb/blackboard.hpp"
#include "fb/nao/actuators.hpp"
#include "fb/privileged.hpp"
#include "robot.hpp"
#include "scenario.hpp"
#include "trajectory.hpp"

namespace fb::sim {

namespace {

using namespace std::chrono_literals;
constexpr int kPictureEvery = 10;    // steps between points of the PNG's paths
constexpr auto kStepClockWait = 30s; // a lockstep tick that takes longer is an error

class Session {
public:
  Session(const SessionOptions &o, Blackboard &bb, const Scenario &sc,
          const std::vector<std::pair<std::string, Scenario>> &others)
      : o_(o), bb_(bb), duration_(sc.duration), traj_(o.csv, o.joints_csv) {
    if (!traj_.failed().empty()) {
      std::fprintf(stderr, "fb-sim: %s: cannot write there (expected a writable file path)\n",
                   traj_.failed().c_str());
      throw Failed{1};
    }
    RobotOptions ro{"", o.no_camera, o.command_timeout, o.lola};
    robots_.push_back(std::make_unique<Robot>(ro, bb, sc, &traj_));
    ro.lola.clear(); // one socket: the first robot's
    for (auto &[ns, osc] : others) {
      ro.ns = ns;
      robots_.push_back(std::make_unique<Robot>(ro, bb, osc, nullptr));
    }
    auto at = bb_.declare("sim/until_at", Type::vector);
    if (!at) {
      std::fprintf(stderr, "fb-sim: %s\n", at.message().c_str());
      throw Failed{1};
    }
    until_at_ = *at;
    for (auto &u : o.until) {
      auto eq = u.find('=');
      until_.push_back({u.substr(0, eq), u.substr(eq + 1), std::nullopt});
    }
  }

  int run(const std::atomic<bool> &stop);

private:
  bool until_holds();
  bool until_done(double t);
  void report(double wall) const;

  const SessionOptions &o_;
  Blackboard &bb_;
  double duration_;
  Trajectory traj_; // the first robot's
  std::vector<std::unique_ptr<Robot>> robots_;
  Handle until_at_;
  // Declared by other processes, maybe after we start: looked up by name until found, then read
  // by handle (a name lookup takes the segment lock; this runs every 10 ms).
  struct Until {
    std::string var, value;
    std::optional<Handle> h;
  };
  std::vector<Until> until_; // all of them at once
  double held_since_ = -1;   // sim time the --until condition began to hold; -1: it does not
  double lockstep_s_ = 0, publish_s_ = 0, last_t_ = 0;
};

bool Session::until_holds() {
  for (auto &u : until_) {
    if (!u.h)
      if (auto f = bb_.find(u.var))
        u.h = *f;
    auto v = u.h ? bb_.read(*u.h) : Result<Sample>(Error{Errc::not_found, ""});
    if (!v || !v->seq || to_string(v->value) != u.value)
      return false;
  }
  return !until_.empty();
}

// --until with --hold: the condition must hold without a break for that long. When it begins to
// hold, sim/until_at gets [time, ball distance, ball bearing] (a referee judges the start of the
// hold as well as its end).
bool Session::until_done(double t) {
  if (!until_holds()) {
    held_since_ = -1;
    return false;
  }
  if (held_since_ < 0) {
    held_since_ = t; // the ball as publish(t) just put it on the blackboard
    // A failed write: fbd is gone, which the loop's alive() check turns into exit 4.
    (void)bb_.write(
        until_at_, std::vector<double>{t, robots_[0]->ball_distance(), robots_[0]->ball_bearing()});
  }
  return t - held_since_ + 1e-9 >= o_.hold;
}

int Session::run(const std::atomic<bool> &stop) {
  auto wall0 = std::chrono::steady_clock::now();
  const double dt = robots_[0]->dt(); // one model for all: the same step
  const std::uint64_t clock0 = o_.lockstep ? bb_.now_ns() : 0;
  auto step_clock = [&](double t) {
    auto w0 = std::chrono::steady_clock::now();
    auto st = Privileged::step_clock_to(bb_, clock0 + std::uint64_t(std::llround(t * 1e9)),
                                        after(kStepClockWait));
    lockstep_s_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - w0).count();
    return st;
  };
  for (int k = 0;; ++k) {
    const double t = k * dt;
    last_t_ = t;
    auto q0 = std::chrono::steady_clock::now();
    for (auto &r : robots_)
      r->publish(t);
    publish_s_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - q0).count();
    if (k % kPictureEvery == 0) {
      auto r = robots_[0]->plant().robot();
      auto b = robots_[0]->plant().ball();
      traj_.sample(r.x, r.y, r.theta, b[0], b[1]);
    }
    if (until_done(t) || t + 1e-9 >= duration_)
      break;
    if (o_.lockstep && !robots_[0]->await_lola(k == 0)) {
      std::fprintf(stderr, "fb-sim: no LoLA client connected to %s within 30 s\n", o_.lola.c_str());
      return 1;
    }
    if (o_.lockstep) { // every component due at t steps on what we just published
      if (auto st = step_clock(t); !st) {
        std::fprintf(stderr, "fb-sim: %s\n", st.message().c_str());
        return st.code() == Errc::no_daemon ? 4 : 1;
      }
    }
    if (stop)
      break;
    if (o_.realtime)
      std::this_thread::sleep_until(wall0 +
                                    std::chrono::microseconds(std::int64_t((t + dt) * 1e6)));
    if (auto st = bb_.alive(); !st) { // fbd gone: nobody commands this robot any more
      std::fprintf(stderr, "fb-sim: %s\n", st.message().c_str());
      return 4;
    }
    for (auto &r : robots_) {
      r->take_commands();
      r->advance_to(t + dt);
    }
  }
  if (o_.lockstep)
    (void)step_clock(last_t_); // the last published instant gets its components' step too
  for (auto &r : robots_)
    r->finish();
  report(std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count());
  if (!o_.png.empty() && !traj_.write_png(o_.png, robots_[0]->field()))
    std::fprintf(stderr, "fb-sim: cannot write %s\n", o_.png.c_str());
  return 0;
}

void Session::report(double wall) const {
  double physics = 0, render = 0;
  std::uint64_t frames = 0, failed = 0;
  for (auto &r : robots_)
    physics += r->physics_s, render += r->render_s, frames += r->frames, failed += r->write_errors;
  if (failed)
    std::fprintf(stderr, "fb-sim: %llu writes failed (the blackboard went away)\n",
                 (unsigned long long)failed);
  std::fprintf(stderr,
               "fb-sim: %.2f s simulated in %.2f s (real-time factor %.1f), %llu frames, %ld "
               "steps%s\n",
               last_t_, wall, last_t_ / wall, (unsigned long long)frames,
               robots_[0]->plant().steps(), robots_.size() > 1 ? " (the first robot's)" : "");
  std::fprintf(stderr,
               "fb-sim: physics %.3f s, rendering %.3f s (%.2f ms/frame), publishing %.3f s (the "
               "rendering included), waiting for the components' steps %.3f s\n",
               physics, render, frames ? 1000 * render / double(frames) : 0.0, publish_s_,
               lockstep_s_);
}

} // namespace

namespace {

// --robot NS=SCENARIO: another robot, its variables under NS/, its world from SCENARIO (the
// session's model and duration). One line and nothing otherwise.
std::optional<std::pair<std::string, Scenario>> other_robot(const std::string &spec,
                                                            const Scenario &first) {
  auto eq = spec.find('=');
  std::string ns = spec.substr(0, eq == std::string::npos ? 0 : eq);
  if (eq == std::string::npos || !validate_name(ns) || ns == "sim") {
    std::fprintf(stderr,
                 "fb-sim: bad --robot '%s': expected NS=SCENARIO, NS a name for its variables "
                 "(nao2=second.toml)\n",
                 printable(spec).c_str());
    return std::nullopt;
  }
  auto loaded = load_scenario(spec.substr(eq + 1));
  if (!loaded) {
    std::fprintf(stderr, "fb-sim: --robot %s: %s\n", ns.c_str(), loaded.message().c_str());
    return std::nullopt;
  }
  loaded->world.model = first.world.model;
  loaded->duration = first.duration;
  return std::pair{ns, std::move(*loaded)};
}

Status declare_actuators(Blackboard &bb, const Scenario &sc,
                         const std::vector<std::pair<std::string, Scenario>> &others) {
  bool body = sc.world.model == Model::nao;
  if (auto st = nao::declare_actuators(bb, body); !st)
    return st;
  for (auto &o : others)
    if (auto st = nao::declare_actuators(bb, body, o.first); !st)
      return st;
  return {};
}

} // namespace

int run_session(const SessionOptions &opts, const std::atomic<bool> &stop) {
  SessionOptions o = opts;
  auto loaded = load_scenario(o.scenario);
  if (!loaded) {
    std::fprintf(stderr, "fb-sim: %s\n", loaded.message().c_str());
    return 1;
  }
  Scenario sc = std::move(*loaded);
  if (o.duration > 0)
    sc.duration = o.duration;
  if (!o.model.empty() && !parse_model(o.model, sc.world.model)) {
    std::fprintf(stderr,
                 "fb-sim: bad --model '%s': expected planar (the fast rigid body) or nao (the "
                 "articulated Nao)\n",
                 o.model.c_str());
    return 1;
  }
  for (auto &u : o.until) {
    auto eq = u.find('=');
    if (eq == std::string::npos || eq == 0) {
      std::fprintf(stderr, "fb-sim: bad --until '%s': expected VAR=VALUE\n", printable(u).c_str());
      return 1;
    }
  }
  std::vector<std::pair<std::string, Scenario>> others;
  for (auto &spec : o.robots) {
    auto r = other_robot(spec, sc);
    if (!r)
      return 1;
    others.push_back(std::move(*r));
  }
  auto bb = Blackboard::attach(o.bb_name, "fb-sim");
  if (!bb) {
    std::fprintf(stderr, "fb-sim: %s\n", bb.message().c_str());
    return 4;
  }
  if (o.lockstep && bb->clock_mode() != ClockMode::external) {
    std::fprintf(
        stderr,
        "fb-sim: --lockstep needs a blackboard on an external clock (fbd --clock external)\n");
    return 1;
  }
  if (bb->clock_mode() == ClockMode::external)
    o.lockstep = true;                                     // someone must drive it
  if (auto st = declare_actuators(*bb, sc, others); !st) { // guarded before any component runs
    std::fprintf(stderr, "fb-sim: %s\n", st.message().c_str());
    return st.code() == Errc::no_daemon ? 4 : 1;
  }
  try {
    Session s(o, *bb, sc, others);
    return s.run(stop);
  } catch (const Failed &f) {
    return f.code;
  }
}

} // namespace fb::sim

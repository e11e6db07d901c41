// The scenarios fb-eval runs: drawn from a profile, or read from files, each with its oracle.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <random>

#include "eval.hpp"
#include "fb/nao/io.hpp"
#include "scenario.hpp"

namespace fb::eval {

namespace {

// The ball's velocity (world frame) as seen from a robot facing th.
void set_velocity(RunSetup &s, double th, double vx, double vy) {
  s.vx = std::cos(th) * vx + std::sin(th) * vy;
  s.vy = -std::sin(th) * vx + std::cos(th) * vy;
}

struct Placed {
  double rx, ry, th, bx, by; // robot pose and ball, world frame
};

// hard: the ball anywhere on the field (a tenth in a corner, a tenth on a line), the robot d away
// on the field or its carpet, facing any way; a d that does not fit is drawn again.
Placed place_hard(std::mt19937_64 &rng, double len, double wid, double &d, double &b) {
  std::uniform_real_distribution<double> U(0, 1);
  for (;;) {
    double hx = len / 2, hy = wid / 2, u = U(rng), bx = (2 * U(rng) - 1) * hx,
           by = (2 * U(rng) - 1) * hy;
    if (u < 0.1) {
      bx = U(rng) < 0.5 ? -hx : hx, by = U(rng) < 0.5 ? -hy : hy;
    } else if (u < 0.2) { // on a line
      if (U(rng) < 0.5)
        bx = U(rng) < 0.5 ? -hx : hx;
      else
        by = U(rng) < 0.5 ? -hy : hy;
    }
    d = 0.1 + 7.9 * U(rng);
    for (int tries = 0; tries < 64; ++tries) {
      b = -M_PI + 2 * M_PI * U(rng);
      double th = -M_PI + 2 * M_PI * U(rng);
      double rx = bx - d * std::cos(th + b), ry = by - d * std::sin(th + b);
      if (std::abs(rx) <= hx + 0.5 && std::abs(ry) <= hy + 0.5)
        return {rx, ry, th, bx, by};
    }
  }
}

Run draw(Profile p, std::mt19937_64 &rng, std::uint64_t seed, int i, const std::string &dir) {
  std::uniform_real_distribution<double> U(0, 1);
  Run r;
  RunSetup &s = r.setup;
  double d = 0, b = 0, speed = 0, noise = 0, blur = 0, light = 1, yaw = 0, pitch = 0.3;
  Placed w{};
  bool rolling = false;
  if (p == Profile::paper) {
    d = 0.5 + 4.5 * U(rng), b = -M_PI + 2 * M_PI * U(rng);
    double th = -M_PI + 2 * M_PI * U(rng);
    w = {0, 0, th, d * std::cos(th + b), d * std::sin(th + b)};
    rolling = U(rng) < 0.2;
    s.noisy = U(rng) < 0.2;
    noise = s.noisy ? 6 : 0;
    if (rolling)
      speed = 0.1 + 0.3 * U(rng);
  } else {
    s.field = U(rng) < 0.5 ? "spl" : "2009";
    w = place_hard(rng, s.field == "spl" ? 9 : 6, s.field == "spl" ? 6 : 4, d, b);
    rolling = U(rng) < 0.3;
    if (rolling)
      speed = 0.1 + 1.4 * U(rng);
    s.camera = U(rng) < 0.5 ? "v3" : "v4";
    noise = 25 * U(rng), blur = 5 * U(rng), light = 0.15 + 1.45 * U(rng);
    yaw = nao::kHeadYawMin + (nao::kHeadYawMax - nao::kHeadYawMin) * U(rng);
    pitch = nao::kHeadPitchMin + (nao::kHeadPitchMax - nao::kHeadPitchMin) * U(rng);
    s.noisy = noise > 0;
  }
  s.noise = noise, s.lighting = light;
  double a = -M_PI + 2 * M_PI * U(rng); // the roll's direction, world frame
  double vx = rolling ? speed * std::cos(a) : 0, vy = rolling ? speed * std::sin(a) : 0;
  s.dist0 = d, s.bearing0 = b;
  set_velocity(s, w.th, vx, vy);
  r.name = "random_" + std::to_string(i);
  r.scenario = dir + "/" + r.name + ".scen.toml";
  std::ofstream f(r.scenario);
  f << "robot = { x = " << w.rx << ", y = " << w.ry << ", theta = " << w.th << " }\n"
    << "ball = { x = " << w.bx << ", y = " << w.by << ", vx = " << vx << ", vy = " << vy << " }\n"
    << "noise = " << noise << "\nseed = " << (seed * 1000 + std::uint64_t(i)) << "\n";
  if (p == Profile::hard)
    f << "head = { yaw = " << yaw << ", pitch = " << pitch << " }\ncamera = \"" << s.camera
      << "\"\nfield = \"" << s.field << "\"\nblur = " << blur << "\nlighting = " << light << "\n";
  r.oracle = oracle_s(s);
  return r;
}

} // namespace

std::optional<Profile> profile_named(const std::string &s) {
  if (s == "paper")
    return Profile::paper;
  if (s == "hard")
    return Profile::hard;
  return std::nullopt;
}

const char *profile_name(Profile p) {
  return p == Profile::paper ? "paper" : "hard";
}

std::vector<Run> random_runs(Profile p, int k, std::uint64_t seed, const std::string &dir) {
  std::vector<Run> runs;
  runs.reserve(std::size_t(std::max(0, k)));
  std::mt19937_64 rng(seed);
  for (int i = 0; i < k; ++i)
    runs.push_back(draw(p, rng, seed, i, dir));
  return runs;
}

std::optional<Run> file_run(const std::string &file) {
  Run r{.name = file, .scenario = file};
  auto loaded = fb::sim::load_scenario(file);
  if (!loaded) {
    std::fprintf(stderr, "fb-eval: %s\n", loaded.message().c_str());
    return std::nullopt;
  }
  {
    const fb::sim::Scenario &sc = *loaded;
    const auto &w = sc.world;
    double dx = w.ball[0] - w.robot.x, dy = w.ball[1] - w.robot.y, th = w.robot.theta;
    RunSetup &s = r.setup;
    s.dist0 = std::hypot(dx, dy);
    s.bearing0 = std::remainder(std::atan2(dy, dx) - th, 2 * M_PI);
    set_velocity(s, th, w.ball_velocity[0], w.ball_velocity[1]);
    s.noisy = sc.noise > 0;
    s.noise = sc.noise, s.lighting = sc.lighting;
    s.ball_decel = w.rolling.decel;
    r.limit_s = sc.duration; // the scenario's own limit
    s.camera = sc.camera, s.field = sc.field;
    s.model = fb::sim::model_name(w.model);
  }
  r.oracle = oracle_s(r.setup);
  return r;
}

double oracle_s(const RunSetup &s) {
  double px = s.dist0 * std::cos(s.bearing0), py = s.dist0 * std::sin(s.bearing0);
  double vx = s.vx, vy = s.vy;
  fb::sim::WorldConfig world; // fb-sim's walk limits and rolling resistance
  world.rolling.decel = s.ball_decel;
  auto need = [&] {
    return std::hypot(px, py) / world.walk.vx_max + std::abs(std::atan2(py, px)) / world.walk.w_max;
  };
  if (vx == 0 && vy == 0)
    return need();
  constexpr double dt = 0.01;
  double t = 0;
  for (; t < 120 && need() > t; t += dt) {
    double v = std::hypot(vx, vy);
    if (v > 1e-9) {
      double nv = std::max(0.0, v - world.rolling.slowdown(v) * dt);
      vx *= nv / v, vy *= nv / v;
    }
    px += vx * dt, py += vy * dt;
  }
  return need() > t ? need() : t;
}

} // namespace fb::eval

#include "scenario.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>
#include <sys/stat.h>
#include <toml++/toml.h>

#include "fb/nao/io.hpp"
#include "fb/usage.hpp"

namespace fb::sim {

namespace {

// Raised inside the parse (toml++ itself throws), caught at parse_scenario: nothing beyond it.
struct BadScenario {
  std::string msg; // FILE:LINE: key 'ball.x': expected a number
};

double num(const toml::table &t, const char *k, double def, const std::string &ctx,
           const std::string &file) {
  const toml::node *n = t.get(k);
  if (!n)
    return def;
  double v = n->is_number() ? n->value<double>().value_or(NAN) : NAN;
  if (!std::isfinite(v) || std::abs(v) > 1e9)
    throw BadScenario{file + ":" + std::to_string(n->source().begin.line) + ": key '" + ctx + k +
                      "': expected a number"};
  return v;
}

// Every key of table t (named ctx, "robot.") is one of keys: a misspelt one ('head.pich') is an
// error with its line and the nearest key, never a default silently kept.
void only(const toml::table &t, const std::string &ctx, const std::string &file,
          const std::vector<std::string> &keys) {
  for (auto &[k, v] : t)
    if (std::find(keys.begin(), keys.end(), std::string(k.str())) == keys.end()) {
      std::string list;
      for (auto &n : keys)
        list += (list.empty() ? "" : ", ") + n;
      throw BadScenario{file + ":" + std::to_string(v.source().begin.line) + ": unknown key '" +
                        ctx + std::string(k.str()) + "' (expected " + list + ")" +
                        did_you_mean(k.str(), keys)};
    }
}

std::string line_of(const toml::node &n, const std::string &file) {
  return file + ":" + std::to_string(n.source().begin.line);
}

// [[events]]: each t = seconds and one of ball = { x, y, vx, vy } (put there) or
// kick = { vx, vy } (its velocity set where it lies); sorted by time.
std::vector<BallEvent> parse_events(const toml::node &n, const std::string &file) {
  const toml::array *a = n.as_array();
  if (!a)
    throw BadScenario{line_of(n, file) + ": key 'events': expected an array of tables "
                                         "([[events]] with t and ball or kick)"};
  std::vector<BallEvent> out;
  for (std::size_t i = 0; i < a->size(); ++i) {
    const toml::node &en = *a->get(i);
    const std::string ctx = "events[" + std::to_string(i) + "].";
    const toml::table *e = en.as_table();
    if (!e)
      throw BadScenario{line_of(en, file) + ": key '" + ctx.substr(0, ctx.size() - 1) +
                        "': expected a table with t and ball or kick"};
    only(*e, ctx, file, {"t", "ball", "kick"});
    BallEvent ev;
    ev.t = num(*e, "t", -1, ctx, file);
    const toml::node *ball = e->get("ball"), *kick = e->get("kick");
    if (ev.t < 0 || (ball != nullptr) == (kick != nullptr))
      throw BadScenario{line_of(en, file) + ": key '" + ctx.substr(0, ctx.size() - 1) +
                        "': expected t >= 0 (seconds) and one of ball = { x, y, vx, vy } or "
                        "kick = { vx, vy }"};
    const toml::node *what = ball ? ball : kick;
    const toml::table *w = what->as_table();
    if (!w)
      throw BadScenario{line_of(*what, file) + ": key '" + ctx + (ball ? "ball" : "kick") +
                        "': expected a table { ... }"};
    const std::string wctx = ctx + (ball ? "ball." : "kick.");
    if (ball) {
      only(*w, wctx, file, {"x", "y", "vx", "vy"});
      ev.move = true;
      ev.x = num(*w, "x", 0, wctx, file), ev.y = num(*w, "y", 0, wctx, file);
    } else {
      only(*w, wctx, file, {"vx", "vy"});
    }
    ev.vx = num(*w, "vx", 0, wctx, file), ev.vy = num(*w, "vy", 0, wctx, file);
    out.push_back(ev);
  }
  std::stable_sort(out.begin(), out.end(),
                   [](const BallEvent &a, const BallEvent &b) { return a.t < b.t; });
  return out;
}

Scenario parse_or_throw(std::string_view text, const std::string &file) {
  Scenario s;
  toml::table t;
  try {
    t = toml::parse(text, file);
  } catch (const toml::parse_error &e) {
    throw BadScenario{file + ":" + std::to_string(e.source().begin.line) + ": " +
                      std::string(e.description())};
  } catch (const std::exception &e) {
    throw BadScenario{file + ": " + e.what()};
  }
  only(t, "", file,
       {"robot", "head", "ball", "camera", "field", "noise", "blur", "lighting", "auto_exposure",
        "duration", "seed", "model", "events"});
  if (auto *ev = t.get("events"))
    s.events = parse_events(*ev, file);
  auto tab = [&](const char *k) -> const toml::table * {
    const toml::node *n = t.get(k);
    if (!n)
      return nullptr;
    if (!n->is_table())
      throw BadScenario{file + ":" + std::to_string(n->source().begin.line) + ": key '" + k +
                        "': expected a table { ... }"};
    return n->as_table();
  };
  if (auto *r = tab("robot")) {
    only(*r, "robot.", file, {"x", "y", "theta"});
    s.world.robot.x = num(*r, "x", 0, "robot.", file);
    s.world.robot.y = num(*r, "y", 0, "robot.", file);
    s.world.robot.theta = num(*r, "theta", 0, "robot.", file);
  }
  if (auto *h = tab("head")) {
    only(*h, "head.", file, {"yaw", "pitch"});
    s.world.head_yaw = num(*h, "yaw", 0, "head.", file);
    s.world.head_pitch = num(*h, "pitch", 0.3, "head.", file);
    // The Nao V6's head joints' ranges: a pose outside them is refused, not clamped.
    if (s.world.head_yaw < nao::kHeadYawMin || s.world.head_yaw > nao::kHeadYawMax)
      throw BadScenario{
          file + ":" + std::to_string(h->get("yaw")->source().begin.line) +
          ": key 'head.yaw': expected radians in [-2.0857, 2.0857] (HeadYaw's range)"};
    if (s.world.head_pitch < nao::kHeadPitchMin || s.world.head_pitch > nao::kHeadPitchMax)
      throw BadScenario{file + ":" + std::to_string(h->get("pitch")->source().begin.line) +
                        ": key 'head.pitch': expected radians in [-0.672, 0.515] (HeadPitch's "
                        "range)"};
  }
  if (auto *b = tab("ball")) {
    only(*b, "ball.", file, {"x", "y", "vx", "vy", "friction"});
    s.world.ball = {num(*b, "x", 1, "ball.", file), num(*b, "y", 0, "ball.", file)};
    // The carpet's hold on a rolling ball: its deceleration, m/s^2 (BallRolling::decel).
    s.world.rolling.decel = num(*b, "friction", s.world.rolling.decel, "ball.", file);
    if (s.world.rolling.decel < 0 || s.world.rolling.decel > 10)
      throw BadScenario{file + ":" + std::to_string(b->get("friction")->source().begin.line) +
                        ": key 'ball.friction': expected a deceleration in 0..10 m/s^2"};
    s.world.ball_velocity = {num(*b, "vx", 0, "ball.", file), num(*b, "vy", 0, "ball.", file)};
  }
  if (auto *c = t.get("camera")) {
    if (!c->is_string() || (c->as_string()->get() != "v3" && c->as_string()->get() != "v4"))
      throw BadScenario{file + ":" + std::to_string(c->source().begin.line) +
                        ": key 'camera': expected \"v3\" or \"v4\""};
    s.camera = c->as_string()->get();
  }
  if (auto *f = t.get("field")) {
    if (!f->is_string() || (f->as_string()->get() != "spl" && f->as_string()->get() != "2009"))
      throw BadScenario{file + ":" + std::to_string(f->source().begin.line) +
                        ": key 'field': expected \"spl\" (9x6 m) or \"2009\" (6x4 m)"};
    s.field = f->as_string()->get();
  }
  s.noise = num(t, "noise", 0, "", file);
  s.blur = num(t, "blur", 0, "", file);
  s.lighting = num(t, "lighting", 1, "", file);
  s.duration = num(t, "duration", 60, "", file);
  if (s.duration <= 0)
    throw BadScenario{file + ": key 'duration': expected seconds > 0"};
  if (s.noise < 0 || s.blur < 0)
    throw BadScenario{file + ": keys 'noise' and 'blur' must be >= 0"};
  if (s.lighting < 0.1 || s.lighting > 3)
    throw BadScenario{file + ": key 'lighting': expected a brightness factor in 0.1..3 (1 = as "
                             "rendered)"};
  if (auto *ae = t.get("auto_exposure")) {
    if (!ae->is_boolean())
      throw BadScenario{file + ":" + std::to_string(ae->source().begin.line) +
                        ": key 'auto_exposure': expected true or false"};
    s.auto_exposure = ae->as_boolean()->get();
  }
  if (auto *m = t.get("model"))
    if (!m->is_string() || !parse_model(m->as_string()->get(), s.world.model))
      throw BadScenario{file + ":" + std::to_string(m->source().begin.line) +
                        ": key 'model': expected \"planar\" (the fast rigid body) or \"nao\" (the "
                        "articulated Nao)"};
  double seed = num(t, "seed", 1, "", file);
  if (seed < 0 || seed != std::floor(seed))
    throw BadScenario{file + ": key 'seed': expected an integer >= 0"};
  s.seed = std::uint64_t(seed);
  return s;
}

} // namespace

Result<Scenario> parse_scenario(std::string_view text, const std::string &file) {
  try {
    return parse_or_throw(text, file);
  } catch (const BadScenario &b) { // the parse unwinds to here, and no further
    return Error{Errc::invalid_argument, b.msg};
  }
}

bool parse_model(const std::string &s, Model &m) {
  if (s == "planar")
    m = Model::planar;
  else if (s == "nao")
    m = Model::nao;
  else
    return false;
  return true;
}

const char *model_name(Model m) {
  return m == Model::nao ? "nao" : "planar";
}

Result<Scenario> load_scenario(const std::string &file) {
  if (file.empty())
    return Scenario{};
  struct stat sb {};
  if (stat(file.c_str(), &sb) != 0 || !S_ISREG(sb.st_mode))
    return Error{Errc::invalid_argument, file + ": cannot read it (not a regular file)"};
  std::ifstream f(file);
  std::stringstream ss;
  ss << f.rdbuf();
  if (!f)
    return Error{Errc::invalid_argument, file + ": cannot read it"};
  return parse_scenario(ss.str(), file);
}

} // namespace fb::sim

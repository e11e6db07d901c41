// FollowBall's decisions as a pure function of what it sees (tested without processes): the FSM
// STOP / TURN / WALK of the paper's §V-E plus SEARCH. The component (follow_ball.cpp) reads the
// blackboard into FsmInputs, calls decide(), and carries the commands out (activations, writes).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <optional>
#include <ostream>
#include <string>

#include "fb/nao/io.hpp"
#include "pid.hpp"

namespace fb::followball {

// FollowBall's parameters, each once: X(type, name, default, min, max, doc). FsmParams gets a
// field with its default; the component a parameter with its range and doc (follow_ball.cpp).
// Adding a gain is one line here.
#define FB_FOLLOWBALL_PARAMS(X)                                                                    \
  X(double, yaw_turn, 0.9, 0, 2, "|yaw| above: TURN, rad")                                         \
  X(double, yaw_walk, 0.5, 0, 2, "|yaw| below: WALK again, rad")                                   \
  X(double, yaw_stop, 0.06, 0, 2, "|bearing| within: may STOP, rad")                               \
  X(double, yaw_hold, 0.15, 0, 2, "|bearing| within: STOP holds, rad")                             \
  X(double, yaw_arc, 1.6, 0, 3.2,                                                                  \
    "|bearing| above: TURN in place even when the ball is beyond arc_dist, rad")                   \
  X(double, arc_dist, 0.8, 0, 10, "ball beyond: WALK arcs toward it up to yaw_arc, m")             \
  X(double, stop_dist, 0.22, 0, 2, "ball within: may STOP, m")                                     \
  X(double, hold_dist, 0.25, 0, 2, "ball within: STOP holds, m")                                   \
  X(double, still_rate, 0.1, 0, 5, "STOP once the body turns slower than this, rad/s")             \
  X(double, turn_gain, 3.0, 0, 10, "Turn/rotation = -gain * yaw / MAX_PAN")                        \
  X(double, turn_kd, 0.3, 0, 10, "TURN's derivative gain (damps the turn as the bearing closes)")  \
  X(double, turn_near_max, 0.5, 0, 1, "largest Turn/rotation within 2 hold_dist of the ball")      \
  X(double, walk_min, 0.6, 0, 1, "translation at stop_dist (the speed follows the tilt)")          \
  X(double, slow_dist, 0.45, 0, 5, "full speed beyond this distance, m")                           \
  X(std::int64_t, explore_steps, 12, 0, 1000,                                                      \
    "SEARCH turned a full circle in vain: walk on this many steps")                                \
  X(double, steer_gain, 3.0, 0, 20, "GoStraight/heading = -gain * yaw (rad)")                      \
  X(double, walk_near, 0.85, 0, 1,                                                                 \
    "translation with the bottom camera when the ground distance is unknown")                      \
  X(std::int64_t, lost_steps, 2, 0, 100, "steps without the ball before SEARCH")                   \
  X(std::int64_t, sweeps_before_turn, 2, 0, 100,                                                   \
    "SEARCH: head sweeps (the feet, then near) before turning in place too")                       \
  X(std::int64_t, memory_steps, 20, 0, 1000,                                                       \
    "a sighting this many steps old still decides which way SEARCH turns")

struct FsmParams {
#define FB_FSM_FIELD(type, name, def, min, max, doc) type name = def;
  FB_FOLLOWBALL_PARAMS(FB_FSM_FIELD)
#undef FB_FSM_FIELD
  // Not parameters: from the camera model and the joints (the component computes them).
  double pitch_bottom = 0.45, pitch_top = -0.25, pitch_stop = 0.42; // without a ground distance
  // Cameras by the ground distance: the top one hands a ball nearer than to_bottom_dist to the
  // bottom one, which hands it back beyond to_top_dist (the top camera's nearest ground at full
  // pitch, plus the component's switch_margin and switch_back).
  double to_bottom_dist = 0.58, to_top_dist = 0.88;
  double half_fov = 0.417;           // rad, from the camera model
  double max_pan = nao::kHeadYawMax; // the paper's MAX_PANANGLE (HeadYaw's limit)
};

struct FsmInputs {
  bool seen = false;
  double x = 0, y = 0;          // BallPerception/ball's centroid, [-1,1]
  double yaw = 0, pitch = 0;    // the neck, rad
  bool bottom = false;          // Camera/active
  std::int64_t head_sweeps = 0; // Head/sweeps: sweeps the head has finished
  // The ball's bearing and distance from the body, from the camera model's ground projection
  // of the tilt and image position (the caller's geometry); missing: the neck's yaw corrected
  // by the image column, and the pitch rule for "at the feet".
  std::optional<double> ground_bearing, ground_dist;
  double body_theta = 0; // Walk/odometry's heading, rad
  double body_rate = 0;  // how fast the body turns, rad/s (from the odometry)
  double dt = 0.5;       // s since the last decision
};

// The paper's states plus SEARCH; none before the first step. Published as FollowBall/state by
// name (state_name): "SEARCH", "TURN", "WALK", "STOP".
enum class FsmState : std::uint8_t { none, search, turn, walk, stop };

inline const char *state_name(FsmState s) {
  switch (s) {
  case FsmState::search:
    return "SEARCH";
  case FsmState::turn:
    return "TURN";
  case FsmState::walk:
    return "WALK";
  case FsmState::stop:
    return "STOP";
  default:
    return "";
  }
}

// For test failures' messages.
inline std::ostream &operator<<(std::ostream &o, FsmState s) {
  return o << (s == FsmState::none ? "none" : state_name(s));
}

enum class SearchPhase { sweep, turn, check, walk };

// What persists from one step to the next.
struct FsmMemory {
  FsmState state = FsmState::none;
  int lost = 0;                      // steps without the ball
  std::int64_t sweeps_at_search = 0; // Head/sweeps when SEARCH began
  SearchPhase phase = SearchPhase::sweep;
  double turned_from = 0;      // body heading when the SEARCH turn began
  std::int64_t check_from = 0; // sweeps when the full circle ended (the look at the feet after)
  int walked = 0;              // SEARCH's exploring steps so far
  int last_side = 0;           // +1 left, -1 right: where the ball was last seen
  int since_seen = 1 << 20;    // steps since then
  int default_side = 1;        // no recent sighting: alternate, starting left
  int search_side = 1;         // the side this SEARCH turns to
  Pid turn_pid{PidGains{}};    // TURN's controller on the bearing
};

struct FsmCommands {
  FsmState state = FsmState::none;       // after this step
  std::optional<bool> camera_bottom;     // switch the camera
  std::optional<double> rotation;        // Turn/rotation
  std::optional<double> translation;     // GoStraight/translation
  std::optional<double> heading;         // GoStraight/heading
  std::optional<std::int64_t> scan_ring; // Head/scan_ring: 0 feet, 1 near, 2 far
  bool search_turn = false;              // SEARCH: Turn in place (now)
  bool search_walk = false;              // SEARCH: walk on instead (GoStraight)
};

// The ball within distance d: by the ground projection when there is one, else by the pitch.
inline bool within(const FsmInputs &in, double d, const FsmParams &p) {
  return in.ground_dist ? *in.ground_dist <= d : in.bottom && in.pitch >= p.pitch_stop;
}

// The state a step moves to, from the current one and what is seen.
inline FsmState next_state(const FsmMemory &m, const FsmInputs &in, double bearing,
                           const FsmParams &p) {
  if (!in.seen)
    return m.lost > p.lost_steps && m.state != FsmState::search ? FsmState::search : m.state;
  double ay = std::abs(bearing);
  if (m.state == FsmState::stop && within(in, p.hold_dist, p) && ay <= p.yaw_hold)
    return FsmState::stop; // held while the ball stays where it was
  bool close = within(in, p.stop_dist, p);
  // STOP only once the body has stopped turning: it would drift on past the tolerance.
  if (close && ay <= p.yaw_stop && std::abs(in.body_rate) <= p.still_rate)
    return FsmState::stop;
  // Far off, walking an arc (at the walk's top turn rate) beats turning in place first; near the
  // ball the arc's radius would circle it.
  bool arc = in.ground_dist && *in.ground_dist > p.arc_dist;
  double turn_at = arc ? p.yaw_arc : p.yaw_turn;
  double walk_at = arc ? p.yaw_arc - (p.yaw_turn - p.yaw_walk) : p.yaw_walk;
  if (ay > turn_at || (m.state == FsmState::turn && ay > walk_at))
    return FsmState::turn;
  if (close)
    return FsmState::turn; // at the ball but not facing it, or still turning: TURN settles it
  return FsmState::walk;
}

// SEARCH covers the ground nearest first, one head sweep per ring: the feet (bottom camera; the
// sweep goes edge to edge, both sides), then near and far (top camera), then far, feet, far,
// near, feet, ...; after sweeps_before_turn sweeps it also turns in place, toward the side the ball
// was last seen on if that was recent, else the other way from last time. A full circle in vain (a
// ball too far or too blurred to see): one more look at the feet, still turning, then it walks on
// for explore_steps and turns again.
inline void search(FsmMemory &m, const FsmInputs &in, const FsmParams &p, FsmCommands &c) {
  std::int64_t k = std::max<std::int64_t>(0, in.head_sweeps - m.sweeps_at_search);
  // Once turning, the far ring (beyond ~1.3 m: most of the field) gets every other sweep, all of
  // them moving with the default turn (Head's scans start to the right): a pattern of two far
  // sweeps in five, the feet twice (a feet sweep every ~3 rad of the turn), alternated their
  // direction and missed 5 of 100 balls 3-5 m away, so the feet stay at one sweep in four.
  static constexpr std::int64_t kTurning[] = {2, 1, 2, 0};
  std::int64_t ring = k < 2 ? k : kTurning[(k - 2) % 4];
  if (m.phase == SearchPhase::check)
    ring = 0;
  c.scan_ring = ring;
  if (in.bottom != (ring == 0))
    c.camera_bottom = ring == 0;
  if (m.phase == SearchPhase::sweep && k >= p.sweeps_before_turn) {
    m.phase = SearchPhase::turn, m.turned_from = in.body_theta;
    c.search_turn = true;
    bool recent = m.last_side != 0 && m.since_seen < p.memory_steps;
    m.search_side = recent ? m.last_side : m.default_side;
    if (!recent)
      m.default_side = -m.default_side;
  } else if (m.phase == SearchPhase::turn &&
             std::abs(in.body_theta - m.turned_from) >= 2 * M_PI - 0.2) {
    // Never walk away from a ball that may be just behind: the feet once more first (the sweep
    // under way when the circle closed, then a whole one).
    m.phase = SearchPhase::check, m.check_from = k;
    c.scan_ring = 0;
    c.camera_bottom = in.bottom ? std::nullopt : std::optional<bool>(true);
  } else if (m.phase == SearchPhase::check && k >= m.check_from + 2) {
    m.phase = SearchPhase::walk, m.walked = 0;
    c.search_walk = true;
  } else if (m.phase == SearchPhase::walk && ++m.walked > p.explore_steps) {
    m.phase = SearchPhase::turn, m.turned_from = in.body_theta;
    c.search_turn = true;
  }
  if (m.phase == SearchPhase::turn || m.phase == SearchPhase::check)
    c.rotation = m.search_side > 0 ? -0.8 : 0.8; // -1 turns left (the paper's sign)
  if (m.phase == SearchPhase::walk)
    c.translation = 1.0, c.heading = 0.0;
}

// TURN: a PD on the bearing (the derivative on the measurement: the body's own turn damps it),
// slower at the ball, where a 2 Hz decision overshoots easily.
inline double turn_command(FsmMemory &m, const FsmInputs &in, double bearing, const FsmParams &p) {
  double lim = within(in, 2 * p.hold_dist, p) ? p.turn_near_max : 1.0;
  m.turn_pid.set_gains({p.turn_gain / p.max_pan, 0, p.turn_kd, -lim, lim});
  return -m.turn_pid.update(bearing, -bearing, in.dt); // -1 turns left: toward a ball on the left
}

// WALK: full speed while far, slowing to walk_min near the ball (the paper's speed from the
// tilt: the ground distance is the tilt through the camera model).
inline double walk_speed(const FsmInputs &in, const FsmParams &p) {
  if (!in.ground_dist)
    return in.bottom ? p.walk_near : 1.0;
  double f = (*in.ground_dist - p.stop_dist) / std::max(1e-3, p.slow_dist - p.stop_dist);
  return std::clamp(p.walk_min + (1 - p.walk_min) * f, p.walk_min, 1.0);
}

inline FsmCommands decide(FsmMemory &m, const FsmInputs &in, const FsmParams &p) {
  FsmCommands c;
  m.lost = in.seen ? 0 : m.lost + 1;
  // Bearing of the ball from the neck: where the head points, corrected by where in the image
  // the ball sits (x = 1 is half the horizontal field of view to the right).
  double bearing = in.seen && in.ground_bearing ? *in.ground_bearing
                                                : in.yaw - (in.seen ? in.x : 0.0) * p.half_fov;
  if (in.seen && in.ground_dist) {
    if (!in.bottom && *in.ground_dist < p.to_bottom_dist)
      c.camera_bottom = true;
    if (in.bottom && *in.ground_dist > p.to_top_dist)
      c.camera_bottom = false;
  } else if (in.seen) {
    if (!in.bottom && in.pitch > p.pitch_bottom && in.y > 0.2)
      c.camera_bottom = true;
    if (in.bottom && in.pitch < p.pitch_top)
      c.camera_bottom = false;
  }
  c.state = next_state(m, in, bearing, p);
  if (in.seen) {
    m.last_side = bearing > 0 ? 1 : -1;
    m.since_seen = 0;
  } else if (m.since_seen < (1 << 20)) {
    ++m.since_seen;
  }
  if (c.state != m.state && c.state == FsmState::search) {
    m.sweeps_at_search = in.head_sweeps;
    m.phase = SearchPhase::sweep;
  }
  if (c.state != m.state && c.state == FsmState::turn)
    m.turn_pid.reset();
  m.state = c.state;
  // Modulate the active child every step (the paper: pan/MAX_PANANGLE into Turn/rotation).
  if (c.state == FsmState::turn)
    c.rotation = turn_command(m, in, bearing, p);
  if (c.state == FsmState::walk) {
    c.translation = walk_speed(in, p);
    c.heading = std::clamp(-p.steer_gain * bearing, -1.0, 1.0);
  }
  if (c.state == FsmState::search)
    search(m, in, p, c);
  return c;
}

} // namespace fb::followball

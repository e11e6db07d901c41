// FollowBall's decisions as a pure function of what it sees (tested without processes): the FSM
// STOP / TURN / WALK of the paper's §V-E plus SEARCH. The component (follow_ball.cpp) reads the
// blackboard into FsmInputs, calls decide(), and carries the commands out (activations, writes).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <optional>
#include <string>

namespace fb::followball {

struct FsmParams {
  double yaw_turn = 0.9, yaw_walk = 0.5, yaw_stop = 0.06; // rad
  double pitch_bottom = 0.45, pitch_top = -0.25, pitch_stop = 0.42;
  double turn_gain = 3.0, steer_gain = 3.0, walk_near = 0.85;
  std::int64_t lost_steps = 2;
  std::int64_t sweeps_before_turn = 2; // SEARCH: head sweeps (feet, near) before turning too
  std::int64_t memory_steps = 20;      // a sighting this recent decides the turn's side
  double half_fov = 0.417;             // rad, from the camera model
  double max_pan = 2.0857;             // the paper's MAX_PANANGLE (HeadYaw's limit)
};

struct FsmInputs {
  bool seen = false;
  double x = 0, y = 0;          // BallPerception/ball's centroid, [-1,1]
  double yaw = 0, pitch = 0;    // the neck, rad
  bool bottom = false;          // Camera/active
  std::int64_t head_sweeps = 0; // Head/sweeps: sweeps the head has finished
  // The ball's bearing from the body, from the camera model's ground projection (the caller's
  // geometry); missing: the neck's yaw corrected by the image column.
  std::optional<double> ground_bearing;
};

// What persists from one step to the next.
struct FsmMemory {
  std::string state;                 // "" before the first step
  int lost = 0;                      // steps without the ball
  std::int64_t sweeps_at_search = 0; // Head/sweeps when SEARCH began
  bool turning = false;              // SEARCH has started turning in place
  int last_side = 0;                 // +1 left, -1 right: where the ball was last seen
  int since_seen = 1 << 20;          // steps since then
  int default_side = 1;              // no recent sighting: alternate, starting left
  int search_side = 1;               // the side this SEARCH turns to
};

struct FsmCommands {
  std::string state;                     // after this step
  std::optional<bool> camera_bottom;     // switch the camera
  std::optional<double> rotation;        // Turn/rotation
  std::optional<double> translation;     // GoStraight/translation
  std::optional<double> heading;         // GoStraight/heading
  std::optional<std::int64_t> scan_ring; // Head/scan_ring: 0 feet, 1 near, 2 far
  bool search_turn = false;              // SEARCH swept without luck: Turn in place too
};

// The state a step moves to, from the current one and what is seen.
inline std::string next_state(const FsmMemory &m, const FsmInputs &in, double bearing,
                              const FsmParams &p) {
  if (!in.seen)
    return m.lost > p.lost_steps && m.state != "SEARCH" ? "SEARCH" : m.state;
  bool close = in.bottom && in.pitch >= p.pitch_stop;
  double ay = std::abs(bearing);
  if (close && ay <= p.yaw_stop)
    return "STOP";
  if (m.state == "STOP" && close && ay <= p.yaw_turn)
    return "STOP"; // hysteresis
  if (ay > p.yaw_turn || (m.state == "TURN" && ay > p.yaw_walk))
    return "TURN";
  if (close)
    return "TURN"; // at the ball but not facing it
  return "WALK";
}

// SEARCH covers the ground nearest first, one head sweep per ring: the feet (bottom camera),
// then near and far (top camera); after sweeps_before_turn sweeps it also turns in place, toward
// the side the ball was last seen on if that was recent, else the other way from last time.
inline void search(FsmMemory &m, const FsmInputs &in, const FsmParams &p, FsmCommands &c) {
  std::int64_t k = std::max<std::int64_t>(0, in.head_sweeps - m.sweeps_at_search);
  std::int64_t ring = k % 3;
  c.scan_ring = ring;
  if (in.bottom != (ring == 0))
    c.camera_bottom = ring == 0;
  if (k >= p.sweeps_before_turn && !m.turning) {
    m.turning = true;
    c.search_turn = true;
    bool recent = m.last_side != 0 && m.since_seen < p.memory_steps;
    m.search_side = recent ? m.last_side : m.default_side;
    if (!recent)
      m.default_side = -m.default_side;
  }
  if (m.turning)
    c.rotation = m.search_side > 0 ? -0.8 : 0.8; // -1 turns left (the paper's sign)
}

inline FsmCommands decide(FsmMemory &m, const FsmInputs &in, const FsmParams &p) {
  FsmCommands c;
  m.lost = in.seen ? 0 : m.lost + 1;
  // Bearing of the ball from the neck: where the head points, corrected by where in the image
  // the ball sits (x = 1 is half the horizontal field of view to the right).
  double bearing = in.seen && in.ground_bearing ? *in.ground_bearing
                                                : in.yaw - (in.seen ? in.x : 0.0) * p.half_fov;
  if (in.seen && !in.bottom && in.pitch > p.pitch_bottom && in.y > 0.2)
    c.camera_bottom = true;
  if (in.seen && in.bottom && in.pitch < p.pitch_top)
    c.camera_bottom = false;
  c.state = next_state(m, in, bearing, p);
  if (in.seen) {
    m.last_side = bearing > 0 ? 1 : -1;
    m.since_seen = 0;
  } else if (m.since_seen < (1 << 20)) {
    ++m.since_seen;
  }
  if (c.state != m.state && c.state == "SEARCH") {
    m.sweeps_at_search = in.head_sweeps;
    m.turning = false;
  }
  m.state = c.state;
  // Modulate the active child every step (the paper: pan/MAX_PANANGLE into Turn/rotation).
  if (c.state == "TURN")
    c.rotation = std::clamp(-p.turn_gain * bearing / p.max_pan, -1.0, 1.0);
  if (c.state == "WALK") {
    c.translation = in.bottom ? p.walk_near : 1.0;
    c.heading = std::clamp(-p.steer_gain * bearing, -1.0, 1.0);
  }
  if (c.state == "SEARCH")
    search(m, in, p, c);
  return c;
}

} // namespace fb::followball

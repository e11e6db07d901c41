// FollowBall (§V-E): the FSM STOP / TURN / WALK of the paper, plus SEARCH (its future work).
// Head and BallPerception are active in every state, BallPerception/x -> Head/pan and /y ->
// Head/tilt connected. The decisions read the neck, not the image: a large yaw means TURN
// (Turn/rotation = -yaw / MAX_PANANGLE, -1 = left as in the paper), a yaw near 0 means WALK
// (GoStraight/translation from the pitch), and a pitch that puts the ball at the feet means
// STOP — seen with the bottom camera, since the top one loses a ball nearer than ~0.5 m even at
// full pitch. Lost ball: SEARCH sweeps the head, then turns in place.
#include <algorithm>
#include <cmath>

#include "fb/component.hpp"
#include "fb/nao/camera.hpp"
#include "fb/nao/io.hpp"
#include "follow_ball_fsm.hpp"

using namespace fb;

class FollowBall : public Component {
public:
  static Contract contract() {
    return {
        .name = "FollowBall",
        .doc = "finds the ball and walks to it",
        .freq_hz = 2,
        .actuators = {},
        .inputs = {{"BallPerception/ball", Type::vector,
                    "the ball percept, one record: [x, y, n, seen, frame seq]"},
                   {std::string(nao::kHeadYawPosition), Type::float64, "rad"},
                   {std::string(nao::kHeadPitchPosition), Type::float64, "rad"},
                   {std::string(nao::kCameraActive), Type::string, "top / bottom"},
                   {"Head/sweeps", Type::int64, "head sweeps finished (SEARCH's rings)", 0, 0,
                    true}, // feedback from a child: read as the last tick left it
                   {std::string(nao::kCameraModel), Type::string,
                    "v3 / v4: the field of view the bearing is computed with"},
                   {std::string(nao::kWalkOdometry), Type::vector,
                    "[x, y, theta]: is the body still turning; has SEARCH turned a full circle"}},
        .outputs = {{"./state", Type::string, "STOP, TURN, WALK or SEARCH"},
                    {"./transitions", Type::int64, "state changes so far"},
                    {"./child_error", Type::string,
                     "the last child activation that was refused, and why"},
                    {std::string(nao::kCameraActive), Type::string,
                     "the camera BallPerception looks through: top / bottom"},
                    {"Turn/rotation", Type::float64, "-1 left .. 1 right", -1, 1},
                    {"GoStraight/translation", Type::float64, "-1 back .. 1 ahead", -1, 1},
                    {"GoStraight/heading", Type::float64,
                     "steering while walking, -1 left .. 1 right", -1, 1},
                    {"Head/scan", Type::boolean, "sweep the head"},
                    {"Head/scan_ring", Type::int64, "SEARCH's ring: 0 feet, 1 near, 2 far"}},
        .params = {{"yaw_turn", Type::float64, 0.9, 0, 2, "|yaw| above: TURN, rad"},
                   {"yaw_walk", Type::float64, 0.5, 0, 2, "|yaw| below: WALK again, rad"},
                   {"yaw_stop", Type::float64, 0.06, 0, 2, "|bearing| within: may STOP, rad"},
                   {"yaw_hold", Type::float64, 0.15, 0, 2, "|bearing| within: STOP holds, rad"},
                   {"yaw_arc", Type::float64, 1.6, 0, 3.2,
                    "|bearing| above: TURN in place even when the ball is beyond arc_dist, rad"},
                   {"arc_dist", Type::float64, 0.8, 0, 10,
                    "ball beyond: WALK arcs toward it up to yaw_arc, m"},
                   {"stop_dist", Type::float64, 0.22, 0, 2, "ball within: may STOP, m"},
                   {"hold_dist", Type::float64, 0.25, 0, 2, "ball within: STOP holds, m"},
                   {"still_rate", Type::float64, 0.1, 0, 5,
                    "STOP once the body turns slower than this, rad/s"},
                   {"switch_margin", Type::float64, 0.15, 0, 2,
                    "to the bottom camera this far outside the top one's nearest ground at full "
                    "pitch (the camera model's), m"},
                   {"switch_back", Type::float64, 0.3, 0, 2,
                    "back to the top camera this much further out, m"},
                   {"turn_gain", Type::float64, 3.0, 0, 10,
                    "Turn/rotation = -gain * yaw / MAX_PAN"},
                   {"turn_kd", Type::float64, 0.3, 0, 10,
                    "TURN's derivative gain (damps the turn as the bearing closes)"},
                   {"turn_near_max", Type::float64, 0.5, 0, 1,
                    "largest Turn/rotation within 2 hold_dist of the ball"},
                   {"walk_min", Type::float64, 0.6, 0, 1,
                    "translation at stop_dist (the speed follows the tilt)"},
                   {"slow_dist", Type::float64, 0.45, 0, 5, "full speed beyond this distance, m"},
                   {"explore_steps", Type::int64, 12, 0, 1000,
                    "SEARCH turned a full circle in vain: walk on this many steps"},
                   {"steer_gain", Type::float64, 3.0, 0, 20,
                    "GoStraight/heading = -gain * yaw (rad)"},
                   {"walk_near", Type::float64, 0.85, 0, 1,
                    "translation with the bottom camera when the ground distance is unknown"},
                   {"lost_steps", Type::int64, 2, 0, 100, "steps without the ball before SEARCH"},
                   {"sweeps_before_turn", Type::int64, 2, 0, 100,
                    "SEARCH: head sweeps (the feet, then near) before turning in place too"},
                   {"memory_steps", Type::int64, 20, 0, 1000,
                    "a sighting this many steps old still decides which way SEARCH turns"},
                   {"perception_hz", Type::float64, 10, 0.1, 100,
                    "BallPerception's and Head's frequency (Table I)"},
                   {"walk_hz", Type::float64, 5, 0.1, 100,
                    "Turn's and GoStraight's frequency (Table I)"}},
        .children = {"BallPerception", "Head", "Turn", "GoStraight"}};
  }

  Status on_activate() override {
    mem_ = {};
    last_t_ = 0;
    // The parent sets its children's rates, as the paper's parents do (Table I).
    for (const char *c : {"BallPerception", "Head"})
      if (auto st = activate(c, {.freq_hz = perception_hz_}); !st)
        return st;
    if (auto st = connect("BallPerception/x", "Head/pan"); !st)
      return st;
    if (auto st = connect("BallPerception/y", "Head/tilt"); !st)
      return st;
    // Head tracks the moment the ball is in the image, at its own rate, not at the next decision.
    if (auto st = connect("BallPerception/seen", "Head/seen"); !st)
      return st;
    // It starts searching, its rings counted from the head sweeps so far (Head keeps counting
    // across activations).
    mem_.state = followball::FsmState::search;
    mem_.sweeps_at_search = head_sweeps_.value_or(0);
    enter(mem_.state);
    return {};
  }

  void step() override {
    // One record, so x, y and seen are from the same frame.
    std::vector<double> ball = ball_.value_or({});
    followball::FsmInputs in;
    in.seen = ball.size() >= 4 && ball[3] != 0;
    in.x = in.seen ? ball[0] : 0.0;
    in.y = in.seen ? ball[1] : 0.0;
    in.yaw = yaw_pos_.value_or(0.0);
    in.pitch = pitch_pos_.value_or(0.0);
    in.bottom = camera_in_.value_or("top") == "bottom";
    in.head_sweeps = head_sweeps_.value_or(0);
    auto cam = nao::CameraModel::named(model_.value_or("v3"));
    if (in.seen) { // where on the ground, by the camera model: right at the feet too
      if (auto g = nao::ground_point(cam, in.yaw, in.pitch, in.bottom, in.x, in.y)) {
        in.ground_bearing = std::atan2(g->y(), g->x());
        in.ground_dist = g->norm();
      }
    }
    std::vector<double> odo = odometry_.value_or({});
    double t = now_s();
    in.body_theta = odo.size() >= 3 ? odo[2] : 0.0;
    in.dt = last_t_ > 0 ? std::max(1e-3, t - last_t_) : 0.5; // 0.5: the contract's 2 Hz
    in.body_rate = last_t_ > 0 ? (in.body_theta - last_theta_) / in.dt : 0.0;
    last_t_ = t, last_theta_ = in.body_theta;
    followball::FsmState was = mem_.state;
    followball::FsmCommands c = followball::decide(mem_, in, params(cam));
    if (c.camera_bottom)
      set_camera(*c.camera_bottom);
    if (c.state != was)
      enter(c.state);
    if (c.scan_ring)
      scan_ring_.write(*c.scan_ring);
    if (c.rotation)
      rotation_.write(*c.rotation);
    if (c.translation)
      translation_.write(*c.translation);
    if (c.heading)
      heading_.write(*c.heading);
    if (c.search_turn) { // one walk component at a time: the other goes first
      report(deactivate_if("GoStraight"));
      report(activate("Turn", {.freq_hz = walk_hz_}));
    }
    if (c.search_walk) {
      report(deactivate_if("Turn"));
      report(activate("GoStraight", {.freq_hz = walk_hz_}));
    }
  }

  void on_deactivate() override {
    for (const char *c : {"Turn", "GoStraight", "Head", "BallPerception"})
      (void)deactivate(c); // not held (never activated, or already let go): nothing to undo
    (void)bb().disconnect("Head/pan");
    (void)bb().disconnect("Head/tilt");
    (void)bb().disconnect("Head/seen");
    state_out_.write(state_name(followball::FsmState::stop));
  }

private:
  followball::FsmParams params(const nao::CameraModel &cam) const {
    followball::FsmParams p;
    p.yaw_turn = yaw_turn_, p.yaw_walk = yaw_walk_, p.yaw_stop = yaw_stop_;
    p.yaw_arc = yaw_arc_, p.arc_dist = arc_dist_;
    p.yaw_hold = yaw_hold_, p.stop_dist = stop_dist_, p.hold_dist = hold_dist_;
    p.still_rate = still_rate_, p.turn_kd = turn_kd_, p.turn_near_max = turn_near_max_;
    p.walk_min = walk_min_, p.slow_dist = slow_dist_, p.explore_steps = explore_steps_;
    p.to_bottom_dist = nao::nearest_ground(cam, nao::kHeadPitchMax, false) + switch_margin_;
    p.to_top_dist = p.to_bottom_dist + switch_back_;
    p.turn_gain = turn_gain_, p.steer_gain = steer_gain_, p.walk_near = walk_near_;
    p.lost_steps = lost_steps_, p.sweeps_before_turn = sweeps_before_turn_;
    p.memory_steps = memory_steps_;
    p.half_fov = cam.hfov / 2;
    p.max_pan = nao::kHeadYawMax;
    return p;
  }
  // The side effects of a change of state (decide() has changed mem_.state): who is active, and
  // what the head does.
  void enter(followball::FsmState s) {
    using S = followball::FsmState;
    // Never two walk components: let the old one go before the new one is asked for.
    if (s != S::turn && s != S::search)
      report(deactivate_if("Turn"));
    if (s != S::walk)
      report(deactivate_if("GoStraight"));
    scan_.write(s == S::search);
    if (s == S::turn)
      report(activate("Turn", {.freq_hz = walk_hz_}));
    if (s == S::walk)
      report(activate("GoStraight", {.freq_hz = walk_hz_}));
    if (s == S::search) // decide() picks each sweep's camera, and when to turn again
      report(deactivate_if("Turn"));
    state_out_.write(state_name(s));
    transitions_.write(++transitions_n_);
  }
  Status deactivate_if(const char *c) {
    auto info = component(bb(), c);
    if (!info)
      return {};
    for (auto &h : info->holders)
      if (h.name == name())
        return deactivate(c);
    return {};
  }
  void set_camera(bool bottom) { camera_out_.write(bottom ? "bottom" : "top"); }
  // A child that cannot be activated now (an operator holds the legs): the FSM goes on, and
  // says so in ./child_error; the next state change asks again.
  void report(const Status &s) {
    if (!s)
      child_error_.write(s.message());
  }
  Input<std::vector<double>> ball_{this, "BallPerception/ball"};
  Input<double> yaw_pos_{this, std::string(nao::kHeadYawPosition)};
  Input<double> pitch_pos_{this, std::string(nao::kHeadPitchPosition)};
  Input<std::string> camera_in_{this, std::string(nao::kCameraActive)};
  Output<std::string> state_out_{this, "./state"}, child_error_{this, "./child_error"};
  Output<std::string> camera_out_{this, std::string(nao::kCameraActive)};
  Output<std::int64_t> transitions_{this, "./transitions"};
  Output<double> rotation_{this, "Turn/rotation"}, translation_{this, "GoStraight/translation"};
  Output<double> heading_{this, "GoStraight/heading"};
  Output<bool> scan_{this, "Head/scan"};
  Param<double> yaw_turn_{this, "yaw_turn"}, yaw_walk_{this, "yaw_walk"};
  Param<double> yaw_stop_{this, "yaw_stop"}, switch_margin_{this, "switch_margin"};
  Param<double> switch_back_{this, "switch_back"};
  Param<double> turn_gain_{this, "turn_gain"}, steer_gain_{this, "steer_gain"};
  Param<double> walk_near_{this, "walk_near"};
  Param<double> yaw_arc_{this, "yaw_arc"}, arc_dist_{this, "arc_dist"};
  Param<double> yaw_hold_{this, "yaw_hold"}, stop_dist_{this, "stop_dist"};
  Param<double> hold_dist_{this, "hold_dist"}, still_rate_{this, "still_rate"};
  Param<double> turn_kd_{this, "turn_kd"}, turn_near_max_{this, "turn_near_max"};
  Param<double> walk_min_{this, "walk_min"}, slow_dist_{this, "slow_dist"};
  Param<std::int64_t> explore_steps_{this, "explore_steps"};
  Input<std::vector<double>> odometry_{this, std::string(nao::kWalkOdometry)};
  double last_t_ = 0, last_theta_ = 0; // the last decision's time and body heading
  Param<double> perception_hz_{this, "perception_hz"}, walk_hz_{this, "walk_hz"};
  Input<std::string> model_{this, std::string(nao::kCameraModel)};
  Param<std::int64_t> lost_steps_{this, "lost_steps"};
  Param<std::int64_t> sweeps_before_turn_{this, "sweeps_before_turn"};
  Param<std::int64_t> memory_steps_{this, "memory_steps"};
  Input<std::int64_t> head_sweeps_{this, "Head/sweeps"};
  Output<std::int64_t> scan_ring_{this, "Head/scan_ring"};
  followball::FsmMemory mem_;
  std::int64_t transitions_n_ = 0;
};

int main(int argc, char **argv) {
  return run_component<FollowBall>(argc, argv);
}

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
#include "fb/nao/joints.hpp"
#include "follow_ball_fsm.hpp"
#include "percepts.hpp"

using namespace fb;

class FollowBall : public Component {
public:
  static Contract contract() {
    return {.name = "FollowBall",
            .doc = "finds the ball and walks to it",
            .freq_hz = 2,
            .children = {"BallPerception", "Head", "Turn", "GoStraight"}};
  }

  Status on_activate() override {
    mem_ = {};
    aligning_ = false;
    last_t_ = 0;
    // Linked first, so the children's step orders (taken when they are activated) see the links:
    // Head steps after BallPerception in a tick, on that tick's percept.
    if (auto st = connect("BallPerception/x", "Head/pan"); !st)
      return st;
    if (auto st = connect("BallPerception/y", "Head/tilt"); !st)
      return st;
    // Head tracks the moment the ball is in the image, at its own rate, not at the next decision.
    if (auto st = connect("BallPerception/seen", "Head/seen"); !st)
      return st;
    // The parent sets its children's rates, as the paper's parents do (Table I).
    for (const char *c : {"BallPerception", "Head"})
      if (auto st = activate(c, {.freq_hz = perception_hz_}); !st)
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
    followball::BallPercept ball = ball_.value_or({});
    followball::FsmInputs in;
    in.seen = ball.seen;
    in.x = in.seen ? ball.x : 0.0;
    in.y = in.seen ? ball.y : 0.0;
    in.yaw = yaw_pos_.value_or(0.0);
    in.pitch = pitch_pos_.value_or(0.0);
    in.bottom = camera_in_.value_or("top") == "bottom";
    in.head_sweeps = head_sweeps_.value_or(0);
    auto cam = nao::CameraModel::named(model_.value_or("v3"));
    if (in.seen) { // where on the ground, by the camera model: right at the feet too
      nao::HeadGeometry geo = nao::tilted_by(imu_angles_.value_or({}));
      if (auto g = nao::ground_point(cam, in.yaw, in.pitch, in.bottom, in.x, in.y, nao::kBallRadius,
                                     geo)) {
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
    const followball::FsmParams p = params(cam);
    followball::FsmCommands c = followball::decide(mem_, in, p);
    align(in, p);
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
    aligning_ = false;
    for (const char *link : {"Head/pan", "Head/tilt", "Head/seen", "Turn/rotation"})
      (void)disconnect(link); // never connected (an activation refused early): nothing to undo
    state_out_.write(state_name(followball::FsmState::stop));
  }

private:
  followball::FsmParams params(const nao::CameraModel &cam) const {
    followball::FsmParams p;
#define FB_FSM_COPY(type, name, def, min, max, doc) p.name = name##_;
    FB_FOLLOWBALL_PARAMS(FB_FSM_COPY)
#undef FB_FSM_COPY
    p.to_bottom_dist = nao::nearest_ground(cam, nao::kHeadPitchMax, false) + switch_margin_;
    p.to_top_dist = p.to_bottom_dist + switch_back_;
    p.turn_gain = turn_gain_, p.steer_gain = steer_gain_, p.walk_near = walk_near_;
    p.lost_steps = lost_steps_, p.sweeps_before_turn = sweeps_before_turn_;
    p.memory_steps = memory_steps_;
    p.half_fov = cam.hfov / 2;
    p.max_pan = nao::kHeadYawMax;
    return p;
  }
  // The final alignment at the ball (TURN within 2 hold_dist, the ball seen) runs at Turn's rate
  // on BallPerception's 10 Hz ground bearing, not at this 2 Hz decision, which overshot a 16 deg
  // correction by +-8 deg for 3 s (and not on the neck's yaw, which lags the ball by 0.1-0.2 rad
  // while the body turns): while it lasts, BallPerception/bearing is connected to Turn/rotation
  // with TURN's gain, the paper's direct connection. A BallPerception without a bearing (a
  // user's own): the connection is refused, said in ./child_error, and the 2 Hz TURN goes on.
  void align(const followball::FsmInputs &in, const followball::FsmParams &p) {
    bool want = mem_.state == followball::FsmState::turn && in.seen &&
                followball::within(in, 2 * p.hold_dist, p);
    if (want == aligning_)
      return;
    Status st = want ? connect("BallPerception/bearing", "Turn/rotation", -p.turn_gain / p.max_pan)
                     : disconnect("Turn/rotation");
    report(st);
    aligning_ = want && st; // refused: the 2 Hz TURN goes on, and the next step asks again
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
    auto info = component(bb(), resolve(c));
    if (!info)
      return {};
    for (auto &h : info->holders)
      if (h.name == name())
        return deactivate(c);
    return {};
  }
  void set_camera(bool bottom) {
    camera_out_.write(bottom ? "bottom" : "top");
  }
  // A child that cannot be activated now (an operator holds the legs): the FSM goes on, and
  // says so in ./child_error; the next state change asks again.
  void report(const Status &s) {
    if (!s)
      child_error_.write(s.message());
  }
  Input<followball::BallPercept> ball_{this, "BallPerception/ball", "the ball percept, one record"};
  Input<double> yaw_pos_{this, nao::kHeadYawPosition, "rad"};
  Input<double> pitch_pos_{this, nao::kHeadPitchPosition, "rad"};
  Input<std::string> camera_in_{this, nao::kCameraActive, "top / bottom"};
  Input<std::int64_t> head_sweeps_{this,
                                   "Head/sweeps",
                                   "head sweeps finished (SEARCH's rings)",
                                   {},
                                   Flow::feedback}; // a child's: read as the last tick left it
  Input<std::string> model_{this, nao::kCameraModel,
                            "v3 / v4 / v6: the field of view the bearing is computed with"};
  Input<std::vector<double>> imu_angles_{this, nao::kImuAngles,
                                         "the torso's roll, pitch (rad): the cameras tilt with it"};
  Input<std::vector<double>> odometry_{
      this, nao::kWalkOdometry,
      "[x, y, theta]: is the body still turning; has SEARCH turned a full circle"};
  Output<std::string> state_out_{this, "./state", "STOP, TURN, WALK or SEARCH"};
  Output<std::int64_t> transitions_{this, "./transitions", "state changes so far"};
  Output<std::string> child_error_{this, "./child_error",
                                   "the last child activation that was refused, and why"};
  Output<std::string> camera_out_{this, nao::kCameraActive,
                                  "the camera BallPerception looks through: top / bottom"};
  Output<double> rotation_{this, "Turn/rotation", "-1 left .. 1 right", {-1, 1}};
  Output<double> translation_{this, "GoStraight/translation", "-1 back .. 1 ahead", {-1, 1}};
  Output<double> heading_{
      this, "GoStraight/heading", "steering while walking, -1 left .. 1 right", {-1, 1}};
  Output<bool> scan_{this, "Head/scan", "sweep the head"};
  Output<std::int64_t> scan_ring_{this, "Head/scan_ring", "SEARCH's ring: 0 feet, 1 near, 2 far"};
#define FB_FSM_PARAM(type, name, def, min, max, doc)                                               \
  Param<type> name##_{this, #name, {def, min, max}, doc};
  FB_FOLLOWBALL_PARAMS(FB_FSM_PARAM)
#undef FB_FSM_PARAM
  Param<double> switch_margin_{this,
                               "switch_margin",
                               {0.15, 0, 2},
                               "to the bottom camera this far outside the top one's nearest "
                               "ground at full pitch (the camera model's), m"};
  Param<double> switch_back_{
      this, "switch_back", {0.3, 0, 2}, "back to the top camera this much further out, m"};
  Param<double> perception_hz_{
      this, "perception_hz", {10, 0.1, 100}, "BallPerception's and Head's frequency (Table I)"};
  Param<double> walk_hz_{
      this, "walk_hz", {5, 0.1, 100}, "Turn's and GoStraight's frequency (Table I)"};
  double last_t_ = 0, last_theta_ = 0; // the last decision's time and body heading
  followball::FsmMemory mem_;
  bool aligning_ = false; // HeadYaw/position -> Turn/rotation connected (align)
  std::int64_t transitions_n_ = 0;
};

int main(int argc, char **argv) {
  return run_component<FollowBall>(argc, argv);
}

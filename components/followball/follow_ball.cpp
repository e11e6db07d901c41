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
#include "fb/nao/io.hpp"

using namespace fb;

namespace {
constexpr double kMaxPan = nao::kHeadYawMax; // the paper's MAX_PANANGLE
}

class FollowBall : public Component {
public:
  static Contract contract() {
    return {
        .name = "FollowBall",
        .doc = "finds the ball and walks to it",
        .freq_hz = 2,
        .order = 2,
        .actuators = {},
        .inputs = {{"BallPerception/ball", Type::vector,
                    "the ball percept, one record: [x, y, n, seen, frame seq]"},
                   {std::string(nao::kHeadYawPosition), Type::float64, "rad"},
                   {std::string(nao::kHeadPitchPosition), Type::float64, "rad"},
                   {std::string(nao::kCameraActive), Type::string, "top / bottom"}},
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
                    {"Head/scan", Type::boolean, "sweep the head"}},
        .params = {{"yaw_turn", Type::float64, 0.9, 0, 2, "|yaw| above: TURN, rad"},
                   {"yaw_walk", Type::float64, 0.5, 0, 2, "|yaw| below: WALK again, rad"},
                   {"yaw_stop", Type::float64, 0.08, 0, 2, "|bearing| within: may STOP, rad"},
                   {"pitch_bottom", Type::float64, 0.45, -0.7, 0.52,
                    "top-camera pitch above (ball low in the image): switch to bottom"},
                   {"pitch_top", Type::float64, -0.25, -0.7, 0.52,
                    "bottom-camera pitch below: back to top"},
                   {"pitch_stop", Type::float64, 0.42, -0.7, 0.52,
                    "bottom-camera pitch above: STOP (~0.25 m)"},
                   {"turn_gain", Type::float64, 3.0, 0, 10,
                    "Turn/rotation = -gain * yaw / MAX_PAN"},
                   {"steer_gain", Type::float64, 3.0, 0, 20,
                    "GoStraight/heading = -gain * yaw (rad)"},
                   {"walk_near", Type::float64, 0.85, 0, 1, "translation with the bottom camera"},
                   {"lost_steps", Type::int64, 2, 0, 100, "steps without the ball before SEARCH"},
                   {"half_fov", Type::float64, 0.417, 0, 1,
                    "half the camera's horizontal field of view, rad"},
                   {"scan_steps", Type::int64, 3, 0, 100, "SEARCH steps sweeping before turning"}},
        .children = {"BallPerception", "Head", "Turn", "GoStraight"}};
  }

  Status on_activate() override {
    state_ = "";
    lost_ = 0;
    search_ = 0;
    for (const char *c : {"BallPerception", "Head"})
      if (auto st = activate(c); !st)
        return st;
    if (auto st = connect("BallPerception/x", "Head/pan"); !st)
      return st;
    if (auto st = connect("BallPerception/y", "Head/tilt"); !st)
      return st;
    enter("SEARCH");
    return {};
  }

  void step() override {
    // One record, so x, y and seen are from the same frame.
    std::vector<double> ball = ball_.value_or({});
    bool seen = ball.size() >= 4 && ball[3] != 0;
    double bx = seen ? ball[0] : 0.0, by = seen ? ball[1] : 0.0;
    double yaw = yaw_pos_.value_or(0.0), pitch = pitch_pos_.value_or(0.0);
    bool bottom = camera_in_.value_or("top") == "bottom";
    lost_ = seen ? 0 : lost_ + 1;
    // Bearing of the ball from the neck: where the head points, corrected by where in the image
    // the ball sits (x = 1 is half the horizontal field of view to the right).
    yaw -= bx * half_fov_;
    if (seen && !bottom && pitch > pitch_bottom_ && by > 0.2)
      set_camera(true);
    if (seen && bottom && pitch < pitch_top_)
      set_camera(false);
    if (!seen) {
      if (lost_ > lost_steps_ && state_ != "SEARCH")
        enter("SEARCH");
    } else {
      bool close = bottom && pitch >= pitch_stop_;
      double ay = std::abs(yaw);
      std::string next;
      if (close && ay <= yaw_stop_)
        next = "STOP";
      else if (state_ == "STOP" && close && ay <= yaw_turn_)
        next = "STOP"; // hysteresis
      else if (ay > yaw_turn_ || (state_ == "TURN" && ay > yaw_walk_))
        next = "TURN";
      else if (close)
        next = "TURN"; // at the ball but not facing it
      else
        next = "WALK";
      enter(next);
    }
    // Modulate the active child every step (the paper: pan/MAX_PANANGLE into Turn/rotation).
    if (state_ == "TURN")
      rotation_.write(std::clamp(-turn_gain_ * yaw / kMaxPan, -1.0, 1.0));
    if (state_ == "WALK") {
      translation_.write(bottom ? double(walk_near_) : 1.0);
      heading_.write(std::clamp(-steer_gain_ * yaw, -1.0, 1.0));
    }
    if (state_ == "SEARCH") {
      ++search_;
      if (search_ == scan_steps_) { // swept without luck: turn in place too
        rotation_.write(-0.8);
        report(activate("Turn"));
      }
    }
  }

  void on_deactivate() override {
    for (const char *c : {"Turn", "GoStraight", "Head", "BallPerception"})
      (void)deactivate(c); // not held (never activated, or already let go): nothing to undo
    (void)bb().disconnect("Head/pan");
    (void)bb().disconnect("Head/tilt");
    state_out_.write("STOP");
  }

private:
  void enter(const std::string &s) {
    if (s == state_)
      return;
    // Never two walk components: let the old one go before the new one is asked for.
    if (s != "TURN" && s != "SEARCH")
      report(deactivate_if("Turn"));
    if (s != "WALK")
      report(deactivate_if("GoStraight"));
    scan_.write(s == "SEARCH");
    if (s == "TURN")
      report(activate("Turn"));
    if (s == "WALK")
      report(activate("GoStraight"));
    if (s == "SEARCH") {
      search_ = 0;
      set_camera(false); // search far with the top camera
      report(deactivate_if("Turn"));
    }
    state_ = s;
    state_out_.write(s);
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
  Param<double> yaw_stop_{this, "yaw_stop"}, pitch_bottom_{this, "pitch_bottom"};
  Param<double> pitch_top_{this, "pitch_top"}, pitch_stop_{this, "pitch_stop"};
  Param<double> turn_gain_{this, "turn_gain"}, steer_gain_{this, "steer_gain"};
  Param<double> walk_near_{this, "walk_near"}, half_fov_{this, "half_fov"};
  Param<std::int64_t> lost_steps_{this, "lost_steps"}, scan_steps_{this, "scan_steps"};
  std::string state_;
  int lost_ = 0, search_ = 0;
  std::int64_t transitions_n_ = 0;
};

int main(int argc, char **argv) {
  return run_component<FollowBall>(argc, argv);
}

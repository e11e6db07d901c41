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
        .inputs = {{"BallPerception/seen", Type::boolean, "ball in the image"},
                   {std::string(nao::kHeadYawPosition), Type::float64, "rad"},
                   {std::string(nao::kHeadPitchPosition), Type::float64, "rad"},
                   {std::string(nao::kCameraActive), Type::string, "top / bottom"},
                   {"BallPerception/y", Type::float64, "ball row, + = low", -1, 1},
                   {"BallPerception/x", Type::float64, "ball column, + = right", -1, 1}},
        .outputs = {{"./state", Type::string, "STOP, TURN, WALK or SEARCH"},
                    {"./transitions", Type::int64, "state changes so far"},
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

  void on_activate() override {
    state_ = "";
    lost_ = 0;
    search_ = 0;
    for (const char *c : {"BallPerception", "Head"})
      report(activate(c));
    report(connect("BallPerception/x", "Head/pan"));
    report(connect("BallPerception/y", "Head/tilt"));
    enter("SEARCH");
  }

  void step() override {
    bool seen = read_bool("BallPerception/seen");
    double yaw = read_num(nao::kHeadYawPosition), pitch = read_num(nao::kHeadPitchPosition);
    auto cam_s = bb().read(port(std::string(nao::kCameraActive)));
    bool bottom = cam_s && cam_s->seq && to_string(cam_s->value) == "bottom";
    lost_ = seen ? 0 : lost_ + 1;
    double by = read_num("BallPerception/y");
    // Bearing of the ball from the neck: where the head points, corrected by where in the image
    // the ball sits (x = 1 is half the horizontal field of view to the right).
    yaw -= read_num("BallPerception/x") * param("half_fov");
    if (seen && !bottom && pitch > param("pitch_bottom") && by > 0.2)
      set_camera(true);
    if (seen && bottom && pitch < param("pitch_top"))
      set_camera(false);
    if (!seen) {
      if (lost_ > param("lost_steps") && state_ != "SEARCH")
        enter("SEARCH");
    } else {
      bool close = bottom && pitch >= param("pitch_stop");
      double ay = std::abs(yaw);
      std::string next;
      if (close && ay <= param("yaw_stop"))
        next = "STOP";
      else if (state_ == "STOP" && close && ay <= param("yaw_turn"))
        next = "STOP"; // hysteresis
      else if (ay > param("yaw_turn") || (state_ == "TURN" && ay > param("yaw_walk")))
        next = "TURN";
      else if (close)
        next = "TURN"; // at the ball but not facing it
      else
        next = "WALK";
      enter(next);
    }
    // Modulate the active child every step (the paper: pan/MAX_PANANGLE into Turn/rotation).
    if (state_ == "TURN")
      (void)bb().write(port("Turn/rotation"),
                       std::clamp(-param("turn_gain") * yaw / kMaxPan, -1.0, 1.0));
    if (state_ == "WALK") {
      (void)bb().write(port("GoStraight/translation"), bottom ? param("walk_near") : 1.0);
      (void)bb().write(port("GoStraight/heading"),
                       std::clamp(-param("steer_gain") * yaw, -1.0, 1.0));
    }
    if (state_ == "SEARCH") {
      ++search_;
      if (search_ == int(param("scan_steps"))) { // swept without luck: turn in place too
        (void)bb().write(port("Turn/rotation"), -0.8);
        report(activate("Turn"));
      }
    }
  }

  void on_deactivate() override {
    for (const char *c : {"Turn", "GoStraight", "Head", "BallPerception"})
      (void)deactivate(c);
    (void)bb().disconnect("Head/pan");
    (void)bb().disconnect("Head/tilt");
    (void)bb().write(port("FollowBall/state"), "STOP");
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
    (void)bb().write(port("Head/scan"), s == "SEARCH");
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
    (void)bb().write(port("FollowBall/state"), s);
    auto h = port("FollowBall/transitions");
    (void)bb().write(h, bb().read_as<std::int64_t>(h)->value + 1);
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
  void set_camera(bool bottom) {
    (void)bb().write(port(std::string(nao::kCameraActive)), bottom ? "bottom" : "top");
  }
  void report(const Status &s) {
    if (!s)
      (void)bb().set("FollowBall/error", s.message());
  }
  double read_num(std::string_view v) {
    auto r = bb().read_as<double>(port(std::string(v)));
    return r ? r->value : 0.0;
  }
  bool read_bool(const char *v) {
    auto r = bb().read_as<bool>(port(v));
    return r && r->value;
  }
  std::string state_;
  int lost_ = 0, search_ = 0;
};

int main(int argc, char **argv) {
  return run_component<FollowBall>(argc, argv);
}

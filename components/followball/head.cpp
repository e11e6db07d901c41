// Head (§V-B): two PIDs turn the image error of the ball into neck joint velocities. Head/pan and
// Head/tilt are in [-1,1] (FollowBall connects them to BallPerception/x and /y); 0 means centred.
// With Head/scan set it sweeps the yaw instead (the search for a lost ball).
#include <algorithm>
#include <cmath>

#include "fb/component.hpp"
#include "fb/nao/actuators.hpp"
#include "fb/nao/camera.hpp"
#include "fb/nao/io.hpp"
#include "pid.hpp"

using namespace fb;

class Head : public Component {
public:
  static Contract contract() {
    return {.name = "Head",
            .doc = "centres the ball in the image with the neck",
            .freq_hz = 10,
            .actuators = {fb::nao::head()}};
  }
  Status on_activate() override {
    pan_.reset();
    tilt_.reset();
    last_ = now_s();
    had_target_ = false;
    was_scanning_ = false;
    return {};
  }
  void step() override {
    double t = now_s(), dt = std::max(1e-3, t - last_);
    last_ = t;
    double ms = max_speed_;
    pan_.set_gains({kp_pan_, 0, kd_pan_, -nao::kHeadYawMaxSpeed * ms, nao::kHeadYawMaxSpeed * ms});
    tilt_.set_gains({kp_tilt_, 0, 0, -nao::kHeadPitchMaxSpeed * ms, nao::kHeadPitchMaxSpeed * ms});
    double yaw_rate, pitch_rate;
    double yaw = yaw_pos_.value_or(0.0), pitch = pitch_pos_.value_or(0.0);
    bool bottom = camera_.value_or("top") == "bottom";
    bool seen = seen_in_.value_or(0.0) > 0.5;
    bool scanning = scan_.value_or(false) && !seen;
    if (bottom != bottom_ && scanning)
      bottom_ = bottom; // a search switches cameras to see another ring: no jump to undo
    if (bottom != bottom_) {
      // The other camera looks 38.5 deg lower: move the neck by as much so the ball stays where
      // it was in the image, in one jump at full speed (ALMotion setAngles).
      bottom_ = bottom;
      const nao::HeadGeometry g;
      const double kOffset = g.bottom_pitch - g.top_pitch;
      double to =
          std::clamp(pitch + (bottom ? -kOffset : kOffset), nao::kHeadPitchMin, nao::kHeadPitchMax);
      yaw_speed_.write(1.0);
      pitch_speed_.write(1.0);
      yaw_target_.write(yaw);
      pitch_target_.write(to);
      pan_.reset();
      tilt_.reset();
      return;
    }
    double theta = odometry_theta();
    if (seen) { // where it is, in the odometry frame: it stays put while the body turns
      double half_fov = nao::CameraModel::named(model_.value_or("v3")).hfov / 2;
      target_world_ = yaw - unit(pan_in_) * half_fov + theta;
      seen_at_ = t;
      had_target_ = true;
    }
    if (!seen && had_target_ && t - seen_at_ < predict_s_) {
      // Lost a moment ago: turn the neck to where it should be, not freeze (nor sweep yet).
      double want = std::clamp(target_world_ - theta, nao::kHeadYawMin, nao::kHeadYawMax);
      double top = nao::kHeadYawMaxSpeed * ms;
      yaw_rate = std::clamp(4.0 * (want - yaw), -top, top);
      pitch_rate = 0;
      pan_.reset();
    } else if (scanning) {
      // Sweep left and right, alternately looking near (scan_pitch) and far (scan_pitch_far):
      // one pitch alone cannot see both 0.5 m and 5 m away.
      // Back short of the yaw's limit (2.0857 rad): the neck is slowing there anyway.
      constexpr double kSweepEdge = 1.8;
      if (!was_scanning_) {
        // A scan begins mid-way: to the right edge first, then edge to edge. Only that full
        // sweep counts, so the first sweep of a ring covers both sides (one that counted the way
        // to the first edge saw half the feet, and a ball at the right was left for a turn).
        // Right first keeps SEARCH's far sweeps (every other one) moving left, with its default
        // turn: going against it, a turn's far sweeps covered a third less ground and missed
        // balls 3-5 m away (95/100 of the paper profile).
        partial_ = true;
        dir_ = -1;
      }
      if ((yaw > kSweepEdge && dir_ > 0) || (yaw < -kSweepEdge && dir_ < 0)) {
        dir_ = -dir_, far_ = !far_;
        if (!partial_)
          sweeps_out_.write(++sweeps_);
        partial_ = false;
      }
      auto ring = ring_.read(); // given: that ring; else near and far in turn
      bool far = ring ? ring->value == 2 : far_;
      bool feet = ring && ring->value == 0;
      yaw_rate = dir_ * (far ? scan_speed_far_ : feet ? scan_speed_feet_ : scan_speed_);
      double want = far ? scan_pitch_far_ : scan_pitch_;
      pitch_rate = std::clamp(4.0 * (want - pitch), -3.0, 3.0);
    } else {
      double pan = unit(pan_in_), tilt = unit(tilt_in_);
      // Ball right of centre (pan > 0) needs the yaw to go negative (right); below (tilt > 0)
      // needs the pitch to go positive (down).
      yaw_rate = pan_.update(-pan, pan, dt);
      pitch_rate = tilt_.update(tilt, -tilt, dt);
    }
    was_scanning_ = scanning;
    yaw_vel_.write(yaw_rate);
    pitch_vel_.write(pitch_rate);
  }
  void on_deactivate() override {
    yaw_vel_.write(0.0);
    pitch_vel_.write(0.0);
  }

private:
  // An error in [-1,1]; missing or not finite: 0 (centred, no motion).
  double odometry_theta() const {
    auto o = odometry_.value_or({});
    return o.size() >= 3 && std::isfinite(o[2]) ? o[2] : 0.0;
  }
  static double unit(const Input<double> &in) {
    double v = in.value_or(0.0);
    return std::isfinite(v) ? std::clamp(v, -1.0, 1.0) : 0.0;
  }
  Input<double> pan_in_{this, "./pan", "horizontal error, + = ball right of centre", {-1, 1}};
  Input<double> tilt_in_{this, "./tilt", "vertical error, + = ball below centre", {-1, 1}};
  Input<bool> scan_{this, "./scan", "sweep while the target is not seen"};
  Input<double> seen_in_{this, "./seen",
                         "> 0.5: the target is in the image (FollowBall links "
                         "BallPerception/seen): track it, never sweep"};
  Input<std::vector<double>> odometry_{
      this, nao::kWalkOdometry,
      "[x, y, theta]: the body's turn, to keep pointing at a lost target"};
  Input<std::string> model_{this, nao::kCameraModel, "v3 / v4 / v6 (field of view)"};
  Input<std::int64_t> ring_{this, "./scan_ring",
                            "the ground a sweep looks at: 0 the feet (bottom camera, scan_pitch), "
                            "1 near (scan_pitch), 2 far (scan_pitch_far); never written: near and "
                            "far in turn"};
  Input<double> yaw_pos_{this, nao::kHeadYawPosition, "rad"};
  Input<double> pitch_pos_{this, nao::kHeadPitchPosition, "rad"};
  Input<std::string> camera_{this, nao::kCameraActive, "top / bottom"};
  Output<double> yaw_vel_{
      this, nao::kHeadYawVelocity, "rad/s", {-nao::kHeadYawMaxSpeed, nao::kHeadYawMaxSpeed}};
  Output<double> pitch_vel_{
      this, nao::kHeadPitchVelocity, "rad/s", {-nao::kHeadPitchMaxSpeed, nao::kHeadPitchMaxSpeed}};
  Output<double> yaw_target_{this, nao::kHeadYawTarget, "rad (camera switch)"};
  Output<double> pitch_target_{this, nao::kHeadPitchTarget, "rad (camera switch)"};
  Output<double> yaw_speed_{this, nao::kHeadYawSpeed, "fraction"};
  Output<double> pitch_speed_{this, nao::kHeadPitchSpeed, "fraction"};
  Output<std::int64_t> sweeps_out_{this, "./sweeps",
                                   "sweeps finished (edge to edge) while scanning"};
  Param<double> kp_pan_{this, "kp_pan", {2.0, 0, 20}, "rad/s per unit of pan error"};
  Param<double> kd_pan_{this, "kd_pan", {0.0, 0, 5}, "derivative gain"};
  Param<double> kp_tilt_{this, "kp_tilt", {1.5, 0, 20}, "rad/s per unit of tilt error"};
  Param<double> max_speed_{this, "max_speed", {0.4, 0, 1}, "fraction of the joints' top speed"};
  Param<double> scan_speed_{this, "scan_speed", {3.5, 0, 8}, "rad/s while scanning"};
  Param<double> scan_speed_feet_{this,
                                 "scan_speed_feet",
                                 {5.0, 0, 8},
                                 "rad/s while scanning the feet (a ball there is big: the edge to "
                                 "edge sweep costs less)"};
  Param<double> scan_speed_far_{
      this,
      "scan_speed_far",
      {2.0, 0, 8},
      "rad/s while scanning the far ring (a far ball is small: more frames see it)"};
  Param<double> scan_pitch_{
      this,
      "scan_pitch",
      {0.5, -0.6, nao::kHeadPitchMax},
      "near pitch while scanning, rad (the top camera then sees ~0.49-3.5 m)"};
  Param<double> scan_pitch_far_{
      this, "scan_pitch_far", {0.0, -0.6, 0.5}, "far pitch while scanning, rad"};
  Param<double> predict_s_{this,
                           "predict_s",
                           {1.0, 0, 10},
                           "after the target left the image, point where it should be (its last "
                           "bearing and the body's turn) for this long, s"};
  std::int64_t sweeps_ = 0;
  double target_world_ = 0, seen_at_ = 0;
  bool had_target_ = false;
  Pid pan_, tilt_;
  double last_ = 0;
  bool bottom_ = false, far_ = false;
  bool was_scanning_ = false, partial_ = false; // partial_: on the way to a scan's first edge
  int dir_ = 1;
};

int main(int argc, char **argv) {
  return run_component<Head>(argc, argv);
}

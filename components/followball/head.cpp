// Head (§V-B): two PIDs turn the image error of the ball into neck joint velocities. Head/pan and
// Head/tilt are in [-1,1] (FollowBall connects them to BallPerception/x and /y); 0 means centred.
// With Head/scan set it sweeps the yaw instead (the search for a lost ball).
#include <algorithm>
#include <cmath>

#include "fb/component.hpp"
#include "fb/nao/actuators.hpp"
#include "fb/nao/io.hpp"
#include "pid.hpp"

using namespace fb;

class Head : public Component {
public:
  static Contract contract() {
    return {
        .name = "Head",
        .doc = "centres the ball in the image with the neck",
        .freq_hz = 10,
        .order = 1,
        .actuators = {fb::nao::head()},
        .inputs = {{"./pan", Type::float64, "horizontal error, + = ball right of centre", -1, 1},
                   {"./tilt", Type::float64, "vertical error, + = ball below centre", -1, 1},
                   {"./scan", Type::boolean, "sweep instead of tracking"},
                   {std::string(nao::kHeadYawPosition), Type::float64, "rad"},
                   {std::string(nao::kHeadPitchPosition), Type::float64, "rad"},
                   {std::string(nao::kCameraActive), Type::string, "top / bottom"}},
        .outputs = {{std::string(nao::kHeadYawVelocity), Type::float64, "rad/s", -8.27, 8.27},
                    {std::string(nao::kHeadPitchVelocity), Type::float64, "rad/s", -7.19, 7.19},
                    {std::string(nao::kHeadYawTarget), Type::float64, "rad (camera switch)"},
                    {std::string(nao::kHeadPitchTarget), Type::float64, "rad (camera switch)"},
                    {std::string(nao::kHeadYawSpeed), Type::float64, "fraction"},
                    {std::string(nao::kHeadPitchSpeed), Type::float64, "fraction"}},
        .params = {
            {"kp_pan", Type::float64, 2.0, 0, 20, "rad/s per unit of pan error"},
            {"kd_pan", Type::float64, 0.0, 0, 5, "derivative gain"},
            {"kp_tilt", Type::float64, 1.5, 0, 20, "rad/s per unit of tilt error"},
            {"max_speed", Type::float64, 0.4, 0, 1, "fraction of the joints' top speed"},
            {"scan_speed", Type::float64, 1.5, 0, 8, "rad/s while scanning"},
            {"scan_pitch", Type::float64, 0.5, -0.6, 0.515,
             "near pitch while scanning, rad (the top camera then sees ~0.49-3.5 m)"},
            {"scan_pitch_far", Type::float64, 0.0, -0.6, 0.5, "far pitch while scanning, rad"}}};
  }
  void on_activate() override {
    pan_.reset();
    tilt_.reset();
    last_ = now_s();
  }
  void step() override {
    double t = now_s(), dt = std::max(1e-3, t - last_);
    last_ = t;
    double ms = param("max_speed");
    pan_.set_gains({param("kp_pan"), 0, param("kd_pan"), -nao::kHeadYawMaxSpeed * ms,
                    nao::kHeadYawMaxSpeed * ms});
    tilt_.set_gains(
        {param("kp_tilt"), 0, 0, -nao::kHeadPitchMaxSpeed * ms, nao::kHeadPitchMaxSpeed * ms});
    double yaw_rate, pitch_rate;
    double yaw = bb().read_as<double>(port(std::string(nao::kHeadYawPosition)))->value;
    double pitch = bb().read_as<double>(port(std::string(nao::kHeadPitchPosition)))->value;
    auto cam = bb().read(port(std::string(nao::kCameraActive)));
    bool bottom = cam && cam->seq && to_string(cam->value) == "bottom";
    if (bottom != bottom_) {
      // The other camera looks 38.5 deg lower: move the neck by as much so the ball stays where
      // it was in the image, in one jump at full speed (ALMotion setAngles).
      bottom_ = bottom;
      constexpr double kOffset = 0.672;
      double to =
          std::clamp(pitch + (bottom ? -kOffset : kOffset), nao::kHeadPitchMin, nao::kHeadPitchMax);
      (void)bb().write(port(std::string(nao::kHeadYawSpeed)), 1.0);
      (void)bb().write(port(std::string(nao::kHeadPitchSpeed)), 1.0);
      (void)bb().write(port(std::string(nao::kHeadYawTarget)), yaw);
      (void)bb().write(port(std::string(nao::kHeadPitchTarget)), to);
      pan_.reset();
      tilt_.reset();
      return;
    }
    if (read_bool("Head/scan")) {
      // Sweep left and right, alternately looking near (scan_pitch) and far (scan_pitch_far):
      // one pitch alone cannot see both 0.5 m and 5 m away.
      if (yaw > 1.8 && dir_ > 0)
        dir_ = -1, far_ = !far_;
      if (yaw < -1.8 && dir_ < 0)
        dir_ = 1, far_ = !far_;
      yaw_rate = dir_ * param("scan_speed");
      double want = far_ ? param("scan_pitch_far") : param("scan_pitch");
      pitch_rate = std::clamp(4.0 * (want - pitch), -3.0, 3.0);
    } else {
      double pan = read_num("Head/pan"), tilt = read_num("Head/tilt");
      // Ball right of centre (pan > 0) needs the yaw to go negative (right); below (tilt > 0)
      // needs the pitch to go positive (down).
      yaw_rate = pan_.update(-pan, pan, dt);
      pitch_rate = tilt_.update(tilt, -tilt, dt);
    }
    (void)bb().write(port(std::string(nao::kHeadYawVelocity)), yaw_rate);
    (void)bb().write(port(std::string(nao::kHeadPitchVelocity)), pitch_rate);
  }
  void on_deactivate() override {
    (void)bb().write(port(std::string(nao::kHeadYawVelocity)), 0.0);
    (void)bb().write(port(std::string(nao::kHeadPitchVelocity)), 0.0);
  }

private:
  double read_num(const char *v) {
    auto r = bb().read_as<double>(port(v));
    return r && std::isfinite(r->value) ? std::clamp(r->value, -1.0, 1.0) : 0.0;
  }
  bool read_bool(const char *v) {
    auto r = bb().read_as<bool>(port(v));
    return r && r->value;
  }
  Pid pan_, tilt_;
  double last_ = 0;
  bool bottom_ = false, far_ = false;
  int dir_ = 1;
};

int main(int argc, char **argv) {
  return run_component<Head>(argc, argv);
}

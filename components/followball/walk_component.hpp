// Turn and GoStraight (§V-C, §V-D) share their shape: one input in [-1,1], one PID, one axis of
// Walk/target; both hold the actuator `legs`, so arbitration never lets them run together, and
// both stop the walk when deactivated. GoStraight also steers by GoStraight/heading.
#pragma once

#include <cmath>

#include "fb/component.hpp"
#include "fb/nao/io.hpp"
#include "pid.hpp"

namespace fb {

class WalkAxis : public Component {
public:
  // axis: 0 = vx (GoStraight), 2 = wtheta (Turn). sign maps the input's convention onto it.
  WalkAxis(int axis, double sign) : axis_(axis), sign_(sign) {}
  void on_activate() override {
    pid_.reset();
    last_ = now_s();
    // Looked up once, not by name in every step.
    in_ = port(name() + (axis_ == 0 ? "/translation" : "/rotation"));
    if (axis_ == 0)
      heading_ = port(name() + "/heading");
    target_ = port(std::string(nao::kWalkTarget));
  }
  void step() override {
    double t = now_s(), dt = std::max(1e-3, t - last_);
    last_ = t;
    pid_.set_gains({param("kp"), param("ki"), 0, -param("max"), param("max")});
    auto in = bb().read_as<double>(in_);
    double e = in && std::isfinite(in->value) ? std::clamp(in->value, -1.0, 1.0) : 0.0;
    double u = pid_.update(e, -e, dt);
    std::vector<double> target{0, 0, 0};
    target[std::size_t(axis_)] = sign_ * u;
    if (axis_ == 0) {
      // GoStraight steers while it walks (beyond the paper, whose robot stopped to turn): the
      // heading error turns the walk into an arc instead of a stop-and-turn.
      auto hd = bb().read_as<double>(heading_);
      double h = hd && std::isfinite(hd->value) ? std::clamp(hd->value, -1.0, 1.0) : 0.0;
      target[2] = -h * param("steer_max");
    }
    (void)bb().write(target_, target);
  }
  void on_deactivate() override { (void)bb().write(target_, std::vector<double>{0, 0, 0}); }

private:
  int axis_;
  double sign_;
  Pid pid_;
  double last_ = 0;
  Handle in_, heading_, target_;
};

} // namespace fb

// Turn and GoStraight (§V-C, §V-D) share their shape: one input in [-1,1], one PID, one axis of
// Walk/target; both hold the actuator `legs`, so arbitration never lets them run together, and
// both stop the walk when deactivated. GoStraight also steers by GoStraight/heading.
#pragma once

#include <algorithm>
#include <cmath>
#include <memory>
#include <vector>

#include "fb/component.hpp"
#include "fb/nao/io.hpp"
#include "pid.hpp"

namespace fb {

class WalkAxis : public Component {
public:
  // axis: 0 = vx (GoStraight, input ./translation, steered by ./heading), 2 = wtheta (Turn,
  // input ./rotation). sign maps the input's convention onto the axis.
  WalkAxis(int axis, double sign)
      : axis_(axis), sign_(sign), in_(this, axis == 0 ? "./translation" : "./rotation") {
    if (axis_ == 0) {
      heading_ = std::make_unique<Input<double>>(this, "./heading");
      steer_max_ = std::make_unique<Param<double>>(this, "steer_max");
    }
  }
  Status on_activate() override {
    pid_.reset();
    last_ = now_s();
    return {};
  }
  void step() override {
    double t = now_s(), dt = std::max(1e-3, t - last_);
    last_ = t;
    pid_.set_gains({kp_, ki_, 0, -max_, max_});
    double e = unit(in_);
    double u = pid_.update(e, -e, dt);
    std::vector<double> target{0, 0, 0};
    target[std::size_t(axis_)] = sign_ * u;
    if (heading_) {
      // GoStraight steers while it walks (beyond the paper, whose robot stopped to turn): the
      // heading error turns the walk into an arc instead of a stop-and-turn.
      target[2] = -unit(*heading_) * steer_max_->get();
    }
    target_.write(target);
  }
  void on_deactivate() override { target_.write(std::vector<double>{0, 0, 0}); }

private:
  static double unit(const Input<double> &in) {
    double v = in.value_or(0.0);
    return std::isfinite(v) ? std::clamp(v, -1.0, 1.0) : 0.0;
  }
  int axis_;
  double sign_;
  Input<double> in_;
  std::unique_ptr<Input<double>> heading_;
  std::unique_ptr<Param<double>> steer_max_;
  Output<std::vector<double>> target_{this, std::string(nao::kWalkTarget)};
  Param<double> kp_{this, "kp"}, ki_{this, "ki"}, max_{this, "max"};
  Pid pid_;
  double last_ = 0;
};

} // namespace fb

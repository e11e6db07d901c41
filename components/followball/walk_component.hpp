// Turn and GoStraight (§V-C, §V-D) share their shape: one input in [-1,1], one PID, one axis of
// Walk/target; both hold the actuator `legs`, so arbitration never lets them run together, and
// both stop the walk when deactivated. GoStraight also steers by GoStraight/heading. Each
// declares its own input and gains (their names, defaults and docs differ); this is the rest.
#pragma once

#include <algorithm>
#include <cmath>
#include <optional>
#include <vector>

#include "fb/component.hpp"
#include "fb/nao/io.hpp"
#include "pid.hpp"

namespace fb {

class WalkAxis : public Component {
public:
  Status on_activate() override {
    pid_.reset();
    last_ = now_s();
    return {};
  }
  void step() override {
    double t = now_s(), dt = std::max(1e-3, t - last_);
    last_ = t;
    Gains g = gains();
    pid_.set_gains({g.kp, g.ki, 0, -g.max, g.max});
    double e = error();
    double u = pid_.update(e, -e, dt);
    std::vector<double> target{0, 0, 0};
    target[std::size_t(axis_)] = sign_ * u;
    // GoStraight steers while it walks (beyond the paper, whose robot stopped to turn): the
    // heading error turns the walk into an arc instead of a stop-and-turn.
    if (auto w = turn_rate())
      target[2] = *w;
    target_.write(target);
  }
  void on_deactivate() override { target_.write(std::vector<double>{0, 0, 0}); }

protected:
  // axis: 0 = vx (GoStraight), 2 = wtheta (Turn); sign maps the input's convention onto it.
  WalkAxis(int axis, double sign) : axis_(axis), sign_(sign) {}
  struct Gains {
    double kp, ki, max;
  };
  virtual Gains gains() const = 0;
  virtual double error() const = 0;                              // the input, in [-1,1]
  virtual std::optional<double> turn_rate() const { return {}; } // steering, wtheta fraction
  // An input in [-1,1]; missing or not finite: 0 (no motion).
  static double unit(const Input<double> &in) {
    double v = in.value_or(0.0);
    return std::isfinite(v) ? std::clamp(v, -1.0, 1.0) : 0.0;
  }

private:
  int axis_;
  double sign_;
  Output<std::vector<double>> target_{this, nao::kWalkTarget,
                                      "[vx, 0, wtheta] fractions of the walk's top speeds"};
  Pid pid_;
  double last_ = 0;
};

} // namespace fb

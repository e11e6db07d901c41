// One PID for every controller of the behaviour: gains, output limits, anti-windup (the integral
// stops growing while the output saturates) and derivative on the measurement (no kick when the
// setpoint jumps).
#pragma once

#include <algorithm>

namespace fb {

struct PidGains {
  double kp = 1, ki = 0, kd = 0;
  double out_min = -1, out_max = 1;
};

class Pid {
public:
  explicit Pid(PidGains g = {}) : g_(g) {}
  void set_gains(const PidGains &g) { g_ = g; }
  void reset() {
    integral_ = 0;
    first_ = true;
  }
  // error = setpoint - measurement; measurement drives the derivative. dt in s (> 0).
  double update(double error, double measurement, double dt) {
    double d = first_ || dt <= 0 ? 0.0 : -(measurement - last_meas_) / dt;
    first_ = false;
    last_meas_ = measurement;
    double unsat = g_.kp * error + g_.ki * (integral_ + error * dt) + g_.kd * d;
    double out = std::clamp(unsat, g_.out_min, g_.out_max);
    // Anti-windup: integrate only while not pushing further into saturation.
    if (out == unsat || (unsat > g_.out_max && error < 0) || (unsat < g_.out_min && error > 0))
      integral_ += error * dt;
    return out;
  }
  double integral() const { return integral_; }

private:
  PidGains g_;
  double integral_ = 0, last_meas_ = 0;
  bool first_ = true;
};

} // namespace fb

// A component's step statistics (Name/stats/*): rate, jitter, step time, CPU, overruns.
#pragma once

#include <algorithm>
#include <cmath>
#include <ctime>
#include <vector>

#include "fb/blackboard.hpp"
#include "fb/os.hpp"

namespace fb {

inline double cpu_s() {
  timespec ts;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return double(ts.tv_sec) + double(ts.tv_nsec) / 1e9;
}

// Per-step statistics over a sliding window, like ROS 2 topic statistics.
class Stats {
public:
  // Declared before the component registers, so it can fail cleanly.
  static Result<Stats> make(Blackboard &bb, const std::string &n) {
    Stats st(bb);
    for (const char *k :
         {"rate_hz", "jitter_us_min", "jitter_us_max", "jitter_us_mean", "jitter_us_std",
          "step_us_mean", "step_us_max", "cpu_s", "jitter_us_p99", "cpu_pct"}) {
      auto h = bb.declare(n + "/stats/" + k, Type::float64);
      if (!h)
        return h.error();
      st.d_.push_back(*h);
    }
    auto o = bb.declare(n + "/stats/overruns", Type::int64);
    if (!o)
      return o.error();
    auto s = bb.declare(n + "/stats/steps", Type::int64);
    if (!s)
      return s.error();
    auto w = bb.declare(n + "/stats/write_errors", Type::int64);
    if (!w)
      return w.error();
    st.overruns_ = *o;
    st.steps_ = *s;
    st.write_errors_ = *w;
    return st;
  }
  void reset() {
    periods_.clear();
    wall_periods_.clear();
    durations_.clear();
    last_start_ = 0;
    last_mono_ = 0;
  }
  // start_ns on the blackboard's clock, start_mono on CLOCK_MONOTONIC: in lockstep the first is
  // exact by construction (the clock releases the step), the second is what the step really saw.
  void record(std::uint64_t start_ns, std::int64_t start_mono, double step_us, double period_s,
              std::uint64_t steps, std::uint64_t write_errors) {
    if (last_start_)
      periods_.push_back(double(start_ns - last_start_) / 1e9);
    if (last_mono_)
      wall_periods_.push_back(double(start_mono - last_mono_) / 1e9);
    last_start_ = start_ns;
    last_mono_ = start_mono;
    durations_.push_back(step_us);
    if (periods_.size() > 100)
      periods_.erase(periods_.begin());
    if (wall_periods_.size() > 100)
      wall_periods_.erase(wall_periods_.begin());
    if (durations_.size() > 100)
      durations_.erase(durations_.begin());
    if (step_us > period_s * 1e6)
      ++overruns_n_;
    // Publish at most ~100 times a second.
    if (++since_ > std::max(1.0, 0.01 / period_s)) {
      since_ = 0;
      publish(period_s, steps, write_errors);
    }
  }
  void publish(double period_s, std::uint64_t steps, std::uint64_t write_errors) {
    double mean = 0, mn = 1e30, mx = -1e30, var = 0;
    for (double p : periods_)
      mean += p;
    if (!periods_.empty())
      mean /= double(periods_.size());
    for (double p : periods_) {
      double j = (p - period_s) * 1e6;
      mn = std::min(mn, j);
      mx = std::max(mx, j);
      var += (p - mean) * (p - mean);
    }
    double sd = periods_.size() > 1 ? std::sqrt(var / double(periods_.size() - 1)) * 1e6 : 0;
    double dm = 0, dmax = 0;
    for (double d : durations_) {
      dm += d;
      dmax = std::max(dmax, d);
    }
    if (!durations_.empty())
      dm /= double(durations_.size());
    bool have = !periods_.empty();
    update_cpu_pct();
    double vals[] = {have ? 1.0 / mean : 0,
                     have ? mn : 0,
                     have ? mx : 0,
                     have ? (mean - period_s) * 1e6 : 0,
                     sd,
                     dm,
                     dmax,
                     cpu_s(),
                     wall_jitter_p99(period_s),
                     cpu_pct_};
    // fbd gone is the only way these fail: the loop exits 4 next.
    auto put = [&](Handle h, auto v) { (void)bb_->write(h, v); };
    for (std::size_t i = 0; i < d_.size(); ++i)
      put(d_[i], vals[i]);
    put(overruns_, std::int64_t(overruns_n_));
    put(steps_, std::int64_t(steps));
    put(write_errors_, std::int64_t(write_errors));
  }

private:
  explicit Stats(Blackboard &bb) : bb_(&bb) {}
  // The 99th percentile of |wall period - expected| in µs: expected is the nominal period on the
  // wall clock, and the mean wall period in lockstep (the simulator sets the pace there).
  double wall_jitter_p99(double period_s) const {
    if (wall_periods_.size() < 2)
      return 0;
    double expected = period_s;
    if (bb_->clock_mode() != ClockMode::wall) {
      expected = 0;
      for (double p : wall_periods_)
        expected += p;
      expected /= double(wall_periods_.size());
    }
    std::vector<double> dev;
    dev.reserve(wall_periods_.size());
    for (double p : wall_periods_)
      dev.push_back(std::abs(p - expected) * 1e6);
    auto k = dev.begin() + std::ptrdiff_t(std::ceil(0.99 * double(dev.size())) - 1);
    std::nth_element(dev.begin(), k, dev.end());
    return *k;
  }
  // The process's CPU over the last second or more of wall time, in % of one core (in any clock
  // mode: the blackboard's clock may be simulated).
  void update_cpu_pct() {
    std::int64_t now = mono_ns();
    double cpu = cpu_s();
    if (cpu_at_mono_ == 0) {
      cpu_at_mono_ = now, cpu_at_ = cpu;
      return;
    }
    if (now - cpu_at_mono_ < 1000000000)
      return;
    cpu_pct_ = 100 * (cpu - cpu_at_) / (double(now - cpu_at_mono_) / 1e9);
    cpu_at_mono_ = now, cpu_at_ = cpu;
  }
  Blackboard *bb_;
  std::vector<Handle> d_;
  Handle overruns_, steps_, write_errors_;
  std::vector<double> periods_, wall_periods_, durations_;
  std::uint64_t last_start_ = 0;
  std::int64_t last_mono_ = 0, cpu_at_mono_ = 0;
  double cpu_at_ = 0, cpu_pct_ = 0;
  std::uint64_t overruns_n_ = 0;
  double since_ = 1e9;
};

} // namespace fb

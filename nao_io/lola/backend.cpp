#include "backend.hpp"

#include <algorithm>
#include <cmath>

#include "fb/nao/actuators.hpp"
#include "fb/nao/io.hpp"

namespace fb::nao::lola {

namespace {

template <class A> std::vector<double> vec(const A &a, std::size_t from = 0, std::size_t n = 0) {
  auto b = a.begin() + std::ptrdiff_t(from);
  return std::vector<double>(b, n ? b + std::ptrdiff_t(n) : a.end());
}

} // namespace

Backend::Backend(Blackboard &bb, const BackendOptions &o)
    : bb_(&bb), o_(o), stale_ns_(std::uint64_t(std::llround(o.command_timeout * 1e9))) {
  stiffness_.fill(1.0);
}

Result<Backend> Backend::make(Blackboard &bb, const BackendOptions &o) {
  if (auto st = declare_actuators(bb, true); !st)
    return st.error();
  Backend b(bb, o);
  if (auto st = b.declare(); !st)
    return st.error();
  return b;
}

Status Backend::declare() {
  Status failed;
  auto decl = [&](std::string_view n, Type t) {
    auto h = bb_->declare(n, t);
    if (!h && failed)
      failed = h.status();
    return h.value_or(Handle{});
  };
  pos_ = decl(kJointPosition, Type::vector);
  for (std::size_t j = 0; j < v6::kJoints; ++j)
    each_[j] = decl(joint_variable(j), Type::float64);
  current_ = decl(kJointCurrent, Type::vector);
  temp_ = decl(kJointTemperature, Type::vector);
  gyro_ = decl(kImuGyroscope, Type::vector);
  accel_ = decl(kImuAccelerometer, Type::vector);
  angles_ = decl(kImuAngles, Type::vector);
  fsr_l_ = decl(kFsrLeft, Type::vector);
  fsr_r_ = decl(kFsrRight, Type::vector);
  cycle_ = decl(kJointCycle, Type::int64);
  battery_ = decl(kBatteryCharge, Type::float64);
  yaw_pos_ = decl(kHeadYawPosition, Type::float64);
  pitch_pos_ = decl(kHeadPitchPosition, Type::float64);
  synchro_ = decl(kMotionSynchro, Type::int64);
  cmd_ = decl(kJointCommand, Type::vector);
  stiff_ = decl(kJointStiffness, Type::vector);
  yaw_v_ = {decl(kHeadYawVelocity, Type::float64)};
  pitch_v_ = {decl(kHeadPitchVelocity, Type::float64)};
  yaw_t_ = {decl(kHeadYawTarget, Type::float64)};
  pitch_t_ = {decl(kHeadPitchTarget, Type::float64)};
  yaw_s_ = decl(kHeadYawSpeed, Type::float64);
  pitch_s_ = decl(kHeadPitchSpeed, Type::float64);
  connected_ = decl("LoLA/connected", Type::boolean);
  cycles_ = decl("LoLA/cycles", Type::int64);
  rejected_ = decl("LoLA/rejected", Type::int64);
  reconnects_ = decl("LoLA/reconnects", Type::int64);
  stale_stops_ = decl("LoLA/stale_stops", Type::int64);
  refused_ = decl("LoLA/refused", Type::int64);
  clamped_ = decl("LoLA/clamped", Type::int64);
  if (!failed)
    return failed;
  put(connected_, false);
  for (Handle h : {cycles_, rejected_, reconnects_, stale_stops_, refused_, clamped_})
    put(h, std::int64_t(0));
  return {};
}

void Backend::connected(bool yes) {
  put(connected_, yes);
}
void Backend::rejected() {
  count(rejected_, n_rejected_);
}
void Backend::reconnected() {
  count(reconnects_, n_reconnects_);
}

// A command older than the timeout (or never written) counts as its safe value.
bool Backend::stale(Handle h) {
  auto s = bb_->read(h);
  std::uint64_t now = bb_->now_ns();
  return !s || s->seq == 0 || now - std::min(now, s->stamp_ns) > stale_ns_;
}

bool Backend::fresh(In &in) {
  auto s = bb_->read(in.h);
  if (!s || s->seq == 0 || s->seq == in.seq)
    return false;
  in.seq = s->seq;
  return true;
}

void Backend::publish(const Sensors &s) {
  put(pos_, vec(s.position));
  for (std::size_t j = 0; j < v6::kJoints; ++j)
    put(each_[j], double(s.position[j]));
  put(current_, vec(s.current));
  put(temp_, vec(s.temperature));
  put(gyro_, vec(s.gyroscope));
  put(accel_, vec(s.accelerometer));
  put(angles_, vec(s.angles));
  put(fsr_l_, vec(s.fsr, 0, 4));
  put(fsr_r_, vec(s.fsr, 4, 4));
  put(battery_, double(s.battery[0]));
  put(yaw_pos_, double(s.position[0]));
  put(pitch_pos_, double(s.position[1]));
  put(synchro_, std::int64_t(bb_->now_ns() / 1'000'000));
  put(cycle_, std::int64_t(n_cycles_)); // last: a reader of the cycle finds the rest written
}

// The body's joints: Joints/command and Joints/stiffness, or the standing posture when both are
// stale.
void Backend::body(const Sensors &, Commands &c) {
  const bool pos_stale = stale(cmd_), stiff_stale = stale(stiff_);
  if (pos_stale && stiff_stale) {
    if (!stood_)
      count(stale_stops_, n_stale_);
    stood_ = true;
    position_ = kStandPosture;
    stiffness_.fill(1.0);
  } else {
    auto read = [&](Handle h, bool is_stale, const JointVector &fallback, JointVector &out) {
      if (is_stale) {
        out = fallback;
        return true;
      }
      auto s = bb_->read(h);
      auto *v = s ? std::get_if<std::vector<double>>(&s->value) : nullptr;
      if (!v || v->size() != v6::kJoints ||
          std::any_of(v->begin(), v->end(), [](double x) { return !std::isfinite(x); }))
        return false;
      std::copy(v->begin(), v->end(), out.begin());
      return true;
    };
    JointVector p, k, full;
    full.fill(1.0);
    if (read(cmd_, pos_stale, position_, p) && read(stiff_, stiff_stale, full, k)) {
      position_ = p, stiffness_ = k;
      stood_ = false;
    } else {
      count(refused_, n_refused_); // the last good command stays
    }
  }
  bool clamped = false;
  for (std::size_t j = 0; j < v6::kJoints; ++j) {
    const auto &spec = v6::kJointSpecs[j];
    double p = std::clamp(position_[j], spec.min, spec.max), k = std::clamp(stiffness_[j], 0., 1.);
    clamped |= p != position_[j] || k != stiffness_[j];
    c.position[j] = float(p);
    c.stiffness[j] = float(k);
  }
  if (clamped)
    count(clamped_, n_clamped_);
}

// The head joints: the Head's while it commands them, by velocity or by target.
void Backend::head(const Sensors &s, Commands &c) {
  const bool yt = fresh(yaw_t_), pt = fresh(pitch_t_), yv = fresh(yaw_v_), pv = fresh(pitch_v_);
  const bool mine =
      !stale(yaw_v_.h) || !stale(pitch_v_.h) || !stale(yaw_t_.h) || !stale(pitch_t_.h);
  if (!mine) {
    head_mine_ = false;
    return; // Joints/command's (or the standing posture's) head entries
  }
  if (!head_mine_) // taken over where the head is
    head_ = {s.position[0], s.position[1]};
  head_mine_ = true;
  if (yt || pt)
    by_target_ = true;
  else if (yv || pv)
    by_target_ = false;
  const double lo[2] = {kHeadYawMin, kHeadPitchMin}, hi[2] = {kHeadYawMax, kHeadPitchMax},
               top[2] = {kHeadYawMaxSpeed, kHeadPitchMaxSpeed};
  const Handle target[2] = {yaw_t_.h, pitch_t_.h}, speed[2] = {yaw_s_, pitch_s_},
               velocity[2] = {yaw_v_.h, pitch_v_.h};
  auto num = [&](Handle h, double fallback) {
    auto r = bb_->read_as<double>(h);
    return r && r->seq && std::isfinite(r->value) ? r->value : fallback;
  };
  for (int i = 0; i < 2; ++i) {
    double step;
    if (by_target_) {
      const double reach = std::clamp(num(speed[i], 1.0), 0.0, 1.0) * top[i] * kCycle;
      step = std::clamp(num(target[i], head_[i]) - head_[i], -reach, reach);
    } else {
      step = stale(velocity[i]) ? 0.0 : std::clamp(num(velocity[i], 0.0), -top[i], top[i]) * kCycle;
    }
    head_[i] = std::clamp(head_[i] + step, lo[i], hi[i]);
    c.position[std::size_t(i)] = float(head_[i]);
    c.stiffness[std::size_t(i)] = 1.0F;
  }
}

Commands Backend::cycle(const Sensors &s) {
  ++n_cycles_;
  publish(s);
  put(cycles_, n_cycles_);
  Commands c;
  body(s, c);
  head(s, c);
  return c;
}

} // namespace fb::nao::lola

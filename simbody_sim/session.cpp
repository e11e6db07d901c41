#include "session.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <optional>
#include <thread>

#include "fb/blackboard.hpp"
#include "fb/nao/actuators.hpp"
#include "fb/nao/camera.hpp"
#include "fb/nao/frame.hpp"
#include "fb/nao/io.hpp"
#include "fb/nao/joints.hpp"
#include "nao_world.hpp"
#include "render.hpp"
#include "scenario.hpp"
#include "trajectory.hpp"
#include "world.hpp"

namespace fb::sim {

namespace {

using namespace std::chrono_literals;
constexpr double kPlanarDt = 0.01;   // the planar model's physics and publishing step, s
constexpr int kPictureEvery = 10;    // steps between points of the PNG's paths
constexpr auto kStepClockWait = 30s; // a lockstep tick that takes longer is an error

// A variable this process reads, and the seq it last acted on.
struct In {
  Handle h;
  std::uint64_t seq = 0;
};

struct Failed {
  int code;
};

class Session {
public:
  Session(const SessionOptions &o, Blackboard &bb, Scenario sc)
      : o_(o), bb_(bb), sc_(std::move(sc)), traj_(o.csv),
        stale_ns_(std::uint64_t(std::llround(o.command_timeout * 1e9))) {
    if (sc_.world.model == Model::nao) {
      auto n = std::make_unique<NaoWorld>(sc_.world);
      nao_ = n.get();
      plant_ = std::move(n);
      dt_ = nao::kCycle; // LoLA's cycle: sensors out and commands in, every 12 ms
    } else {
      plant_ = std::make_unique<World>(sc_.world);
    }
    if (sc_.field == "2009")
      field_.length = 6, field_.width = 4;
    look_.noise_sigma = sc_.noise;
    look_.blur = sc_.blur;
    look_.brightness = sc_.lighting;
    declare();
    auto eq = o.until.find('=');
    if (!o.until.empty())
      until_var_ = o.until.substr(0, eq), until_val_ = o.until.substr(eq + 1);
  }

  int run(const std::atomic<bool> &stop);

private:
  Handle decl(std::string_view n, Type t) {
    auto h = bb_.declare(n, t);
    if (!h) {
      std::fprintf(stderr, "fb-sim: %s\n", h.message().c_str());
      throw Failed{1};
    }
    return *h;
  }
  void declare();
  void declare_joints();
  void publish(double t);
  void publish_joints();
  void take_joint_commands(bool head_commanded);
  void render_frame(const std::array<double, 3> &b);
  bool until_holds();
  bool until_done(double t);
  bool stale(Handle h);
  bool fresh(In &in);
  void take_commands();
  void report(double wall) const;

  const SessionOptions &o_;
  Blackboard &bb_;
  Scenario sc_;
  std::unique_ptr<Plant> plant_;
  NaoWorld *nao_ = nullptr; // plant_, when it is the articulated Nao
  double dt_ = kPlanarDt;
  Field field_;
  Look look_;
  Trajectory traj_;
  const std::uint64_t stale_ns_;
  Handle image_, yaw_pos_, pitch_pos_, odo_, synchro_, active_cam_, resolution_, fps_, colorspace_;
  In walk_, yaw_v_, pitch_v_, yaw_t_, pitch_t_, joint_cmd_, joint_stiff_;
  Handle joint_pos_, joint_current_, gyro_, accel_, angles_, fsr_l_, fsr_r_, cycle_;
  std::array<Handle, nao::v6::kJoints> joint_each_{};
  bool joints_stopped_ = true;
  Handle yaw_s_, pitch_s_;
  Handle gt_robot_, gt_ball_, gt_dist_, gt_bearing_, gt_time_, clamped_, done_h_, stale_h_,
      model_h_, until_at_;
  // Declared by other processes, maybe after we start: looked up by name until found, then read
  // by handle (a name lookup takes the segment lock; this runs every 10 ms).
  std::optional<Handle> until_h_;
  std::string until_var_, until_val_;
  double held_since_ = -1; // sim time the --until condition began to hold; -1: it does not
  double last_dist_ = 0, last_bearing_ = 0; // the ball as publish() last saw it
  std::int64_t stale_stops_ = 0;
  bool walk_stopped_ = true, head_by_velocity_ = false;
  std::uint64_t frame_ = 0, cycle_count_ = 0;
  double next_frame_ = 0, render_s_ = 0, physics_s_ = 0, lockstep_s_ = 0, publish_s_ = 0,
         last_t_ = 0;
};

void Session::declare() {
  image_ = decl(nao::kCameraImage, Type::blob);
  yaw_pos_ = decl(nao::kHeadYawPosition, Type::float64);
  pitch_pos_ = decl(nao::kHeadPitchPosition, Type::float64);
  odo_ = decl(nao::kWalkOdometry, Type::vector);
  synchro_ = decl(nao::kMotionSynchro, Type::int64);
  active_cam_ = decl(nao::kCameraActive, Type::string);
  resolution_ = decl(nao::kCameraResolution, Type::string);
  fps_ = decl(nao::kCameraFps, Type::int64);
  colorspace_ = decl(nao::kCameraColorspace, Type::string);
  walk_ = {decl(nao::kWalkTarget, Type::vector)};
  yaw_v_ = {decl(nao::kHeadYawVelocity, Type::float64)};
  pitch_v_ = {decl(nao::kHeadPitchVelocity, Type::float64)};
  yaw_t_ = {decl(nao::kHeadYawTarget, Type::float64)};
  pitch_t_ = {decl(nao::kHeadPitchTarget, Type::float64)};
  yaw_s_ = decl(nao::kHeadYawSpeed, Type::float64);
  pitch_s_ = decl(nao::kHeadPitchSpeed, Type::float64);
  gt_robot_ = decl("sim/robot", Type::vector);
  gt_ball_ = decl("sim/ball", Type::vector);
  gt_dist_ = decl("sim/ball_distance", Type::float64);
  gt_bearing_ = decl("sim/ball_bearing", Type::float64);
  gt_time_ = decl("sim/time_s", Type::float64);
  clamped_ = decl("sim/clamped", Type::int64);
  done_h_ = decl("sim/done", Type::boolean);
  (void)bb_.write(decl("sim/model", Type::string), std::string(model_name(sc_.world.model)));
  model_h_ = decl(nao::kCameraModel, Type::string);
  (void)bb_.write(model_h_, sc_.camera == "v4" ? std::string("v4") : std::string("v3"));
  stale_h_ = decl("sim/stale_stops", Type::int64);
  until_at_ = decl("sim/until_at", Type::vector);
  (void)bb_.write(done_h_, false);
  // The camera's settings, unless someone set them first.
  auto preset = [&](Handle h, const Value &v) {
    if (bb_.read(h)->seq == 0)
      (void)bb_.write(h, v);
  };
  preset(active_cam_, std::string("top"));
  preset(resolution_, std::string("640x480"));
  preset(fps_, std::int64_t(30));
  preset(colorspace_, std::string("BGR"));
  if (nao_)
    declare_joints();
}

// The joint-level contract (fb/nao/joints.hpp): sensors written every cycle, commands read.
void Session::declare_joints() {
  for (std::size_t j = 0; j < nao::v6::kJoints; ++j)
    joint_each_[j] = decl(nao::joint_variable(j), Type::float64);
  joint_pos_ = decl(nao::kJointPosition, Type::vector);
  joint_current_ = decl(nao::kJointCurrent, Type::vector);
  gyro_ = decl(nao::kImuGyroscope, Type::vector);
  accel_ = decl(nao::kImuAccelerometer, Type::vector);
  angles_ = decl(nao::kImuAngles, Type::vector);
  fsr_l_ = decl(nao::kFsrLeft, Type::vector);
  fsr_r_ = decl(nao::kFsrRight, Type::vector);
  cycle_ = decl(nao::kJointCycle, Type::int64);
  joint_cmd_ = {decl(nao::kJointCommand, Type::vector)};
  joint_stiff_ = {decl(nao::kJointStiffness, Type::vector)};
}

void Session::publish_joints() {
  auto vec = [](const auto &a) { return std::vector<double>(a.begin(), a.end()); };
  const auto q = nao_->joint_positions();
  (void)bb_.write(joint_pos_, vec(q));
  for (std::size_t j = 0; j < q.size(); ++j)
    (void)bb_.write(joint_each_[j], q[j]);
  (void)bb_.write(joint_current_, std::vector<double>(nao::v6::kJoints, 0.0));
  const NaoImu m = nao_->imu();
  (void)bb_.write(gyro_, vec(m.gyroscope));
  (void)bb_.write(accel_, vec(m.accelerometer));
  (void)bb_.write(angles_, vec(m.angles));
  const auto f = nao_->fsr();
  (void)bb_.write(fsr_l_, std::vector<double>(f.begin(), f.begin() + 4));
  (void)bb_.write(fsr_r_, std::vector<double>(f.begin() + 4, f.end()));
  (void)bb_.write(cycle_, std::int64_t(cycle_count_++));
}

// The world as it is at t.
void Session::publish(double t) {
  auto r = plant_->robot();
  auto b = plant_->ball();
  double dx = b[0] - r.x, dy = b[1] - r.y;
  double dist = std::hypot(dx, dy),
         bearing = std::remainder(std::atan2(dy, dx) - r.theta, 2 * M_PI);
  (void)bb_.write(yaw_pos_, plant_->head_yaw());
  (void)bb_.write(pitch_pos_, plant_->head_pitch());
  (void)bb_.write(odo_, std::vector<double>{r.x - sc_.world.robot.x, r.y - sc_.world.robot.y,
                                            r.theta - sc_.world.robot.theta});
  (void)bb_.write(synchro_, std::int64_t(std::llround(t * 1000)));
  (void)bb_.write(gt_robot_, std::vector<double>{r.x, r.y, r.theta});
  (void)bb_.write(gt_ball_, std::vector<double>{b[0], b[1], b[2]});
  last_dist_ = dist, last_bearing_ = bearing;
  (void)bb_.write(gt_dist_, dist);
  (void)bb_.write(gt_bearing_, bearing);
  (void)bb_.write(gt_time_, t);
  (void)bb_.write(clamped_, std::int64_t(plant_->clamped()));
  if (nao_)
    publish_joints();
  if (!o_.no_camera && t + 1e-9 >= next_frame_)
    render_frame(b);
  traj_.row(t, r.x, r.y, r.theta, plant_->head_yaw(), plant_->head_pitch(), b[0], b[1], dist,
            bearing);
}

void Session::render_frame(const std::array<double, 3> &b) {
  std::int64_t fps = std::clamp<std::int64_t>(bb_.read_as<std::int64_t>(fps_)->value, 1, 30);
  next_frame_ += 1.0 / double(fps);
  int w = 640, h = 480;
  if (auto rs = bb_.read(resolution_))
    (void)nao::parse_resolution(to_string(rs->value), w, h);
  bool bottom = to_string(bb_.read(active_cam_)->value) == "bottom";
  nao::CameraModel cam =
      sc_.camera == "v4" ? nao::CameraModel::v4(w, h) : nao::CameraModel::v3(w, h);
  // The head link as the body carries it: when the body sways, the image sways.
  const auto T = camera_pose(plant_->head(), bottom);
  std::string cs = to_string(bb_.read(colorspace_)->value);
  auto loan = bb_.loan(image_, std::size_t(w) * std::size_t(h) * 3);
  if (!loan)
    return;
  // Rendered straight into the chunk readers will view: no copy of the frame.
  cv::Mat m(h, w, CV_8UC3, loan->data().data());
  auto r0 = std::chrono::steady_clock::now();
  sim::render(cam, T, field_, Eigen::Vector3d(b[0], b[1], b[2]), look_, sc_.seed * 1000003 + frame_,
              m);
  auto lay = nao::to_colorspace(m, cs);
  render_s_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - r0).count();
  loan->header() = {lay.size, std::uint32_t(w), std::uint32_t(h), lay.stride, lay.format,
                    0,        bb_.now_ns(),     frame_++};
  (void)bb_.publish(std::move(*loan));
}

bool Session::until_holds() {
  if (until_var_.empty())
    return false;
  if (!until_h_)
    if (auto f = bb_.find(until_var_))
      until_h_ = *f;
  if (!until_h_)
    return false;
  auto v = bb_.read(*until_h_);
  return v && v->seq && to_string(v->value) == until_val_;
}

// --until with --hold: the condition must hold without a break for that long. When it begins to
// hold, sim/until_at gets [time, ball distance, ball bearing] (a referee judges the start of the
// hold as well as its end).
bool Session::until_done(double t) {
  if (!until_holds()) {
    held_since_ = -1;
    return false;
  }
  if (held_since_ < 0) {
    held_since_ = t; // the ball as publish(t) just put it on the blackboard
    (void)bb_.write(until_at_, std::vector<double>{t, last_dist_, last_bearing_});
  }
  return t - held_since_ + 1e-9 >= o_.hold;
}

// A command older than the timeout (or never written) counts as its safe value.
bool Session::stale(Handle h) {
  auto s = bb_.read(h);
  std::uint64_t now = bb_.now_ns();
  return !s || s->seq == 0 || now - std::min(now, s->stamp_ns) > stale_ns_;
}

bool Session::fresh(In &in) {
  auto s = bb_.read(in.h);
  if (!s || s->seq == in.seq || s->seq == 0)
    return false;
  in.seq = s->seq;
  return true;
}

void Session::take_commands() {
  bool walk_new = fresh(walk_);
  if (stale(walk_.h)) {
    if (!walk_stopped_) {
      plant_->set_walk(0, 0, 0);
      walk_stopped_ = true;
      (void)bb_.write(stale_h_, ++stale_stops_);
    }
  } else if (walk_new || walk_stopped_) {
    auto v = std::get<std::vector<double>>(bb_.read(walk_.h)->value);
    v.resize(3, 0.0);
    plant_->set_walk(v[0], v[1], v[2]);
    walk_stopped_ = false;
  }
  if (nao_) // the head is the Head's while it commands it (fb/nao/joints.hpp)
    take_joint_commands(!stale(yaw_v_.h) || !stale(pitch_v_.h) || !stale(yaw_t_.h) ||
                        !stale(pitch_t_.h));
  bool yv = fresh(yaw_v_), pv = fresh(pitch_v_), yt = fresh(yaw_t_), pt = fresh(pitch_t_);
  if (head_by_velocity_ && stale(yaw_v_.h) && stale(pitch_v_.h)) {
    plant_->set_head_velocity(0, 0);
    head_by_velocity_ = yv = pv = false;
    (void)bb_.write(stale_h_, ++stale_stops_);
  }
  if (yt || pt) {
    auto sp = [&](Handle h) {
      auto s = bb_.read_as<double>(h);
      return s && s->seq ? s->value : 1.0;
    };
    plant_->set_head_target(bb_.read_as<double>(yaw_t_.h)->value, sp(yaw_s_),
                            bb_.read_as<double>(pitch_t_.h)->value, sp(pitch_s_));
    head_by_velocity_ = false;
  } else if (yv || pv) {
    auto vel = [&](Handle h) { return stale(h) ? 0.0 : bb_.read_as<double>(h)->value; };
    plant_->set_head_velocity(vel(yaw_v_.h), vel(pitch_v_.h));
    head_by_velocity_ = true;
  }
}

// The joints' commands; stale ones (or none) hold the standing posture at full stiffness.
void Session::take_joint_commands(bool head_commanded) {
  bool is_new = fresh(joint_cmd_) | fresh(joint_stiff_); // not ||: each notes its seq
  if (stale(joint_cmd_.h) && stale(joint_stiff_.h)) {
    if (!joints_stopped_) {
      nao::JointVector one;
      one.fill(1.0);
      nao_->set_joints(nao::kStandPosture, one, !head_commanded);
      joints_stopped_ = true;
      (void)bb_.write(stale_h_, ++stale_stops_);
    }
    return;
  }
  if (!is_new && !joints_stopped_)
    return;
  joints_stopped_ = false;
  auto vec = [&](Handle h) {
    auto s = bb_.read(h);
    auto *v = s ? std::get_if<std::vector<double>>(&s->value) : nullptr;
    return v ? *v : std::vector<double>{};
  };
  // A position command alone runs at full stiffness; a stiffness command alone holds the posture
  // the servos have.
  auto pos = stale(joint_cmd_.h)
                 ? std::vector<double>(nao_->joint_commands().begin(), nao_->joint_commands().end())
                 : vec(joint_cmd_.h);
  auto stiff =
      stale(joint_stiff_.h) ? std::vector<double>(nao::v6::kJoints, 1.0) : vec(joint_stiff_.h);
  if (pos.size() != nao::v6::kJoints || stiff.size() != nao::v6::kJoints) {
    nao_->count_refused(); // one vector of the wrong length: the whole command is refused
    return;
  }
  nao::JointVector p{}, s{};
  std::copy(pos.begin(), pos.end(), p.begin());
  std::copy(stiff.begin(), stiff.end(), s.begin());
  nao_->set_joints(p, s, !head_commanded);
}

int Session::run(const std::atomic<bool> &stop) {
  auto wall0 = std::chrono::steady_clock::now();
  const std::uint64_t clock0 = o_.lockstep ? bb_.now_ns() : 0;
  auto step_clock = [&](double t) {
    auto w0 = std::chrono::steady_clock::now();
    auto st =
        bb_.step_clock_to(clock0 + std::uint64_t(std::llround(t * 1e9)), after(kStepClockWait));
    lockstep_s_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - w0).count();
    return st;
  };
  for (int k = 0;; ++k) {
    const double t = k * dt_;
    last_t_ = t;
    auto q0 = std::chrono::steady_clock::now();
    publish(t);
    publish_s_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - q0).count();
    if (k % kPictureEvery == 0) {
      auto r = plant_->robot();
      auto b = plant_->ball();
      traj_.sample(r.x, r.y, r.theta, b[0], b[1]);
    }
    if (until_done(t) || t + 1e-9 >= sc_.duration)
      break;
    if (o_.lockstep) { // every component due at t steps on what we just published
      if (auto st = step_clock(t); !st) {
        std::fprintf(stderr, "fb-sim: %s\n", st.message().c_str());
        return st.code() == Errc::no_daemon ? 4 : 1;
      }
    }
    if (stop)
      break;
    if (o_.realtime)
      std::this_thread::sleep_until(wall0 +
                                    std::chrono::microseconds(std::int64_t((t + dt_) * 1e6)));
    if (auto st = bb_.alive(); !st) { // fbd gone: nobody commands this robot any more
      std::fprintf(stderr, "fb-sim: %s\n", st.message().c_str());
      return 4;
    }
    take_commands();
    auto p0 = std::chrono::steady_clock::now();
    plant_->advance_to(t + dt_);
    physics_s_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - p0).count();
  }
  if (o_.lockstep)
    (void)step_clock(last_t_); // the last published instant gets its components' step too
  (void)bb_.write(done_h_, true);
  report(std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count());
  if (!o_.png.empty() && !traj_.write_png(o_.png, field_))
    std::fprintf(stderr, "fb-sim: cannot write %s\n", o_.png.c_str());
  return 0;
}

void Session::report(double wall) const {
  std::fprintf(stderr,
               "fb-sim: %.2f s simulated in %.2f s (real-time factor %.1f), %llu frames, %ld "
               "steps\n",
               last_t_, wall, last_t_ / wall, (unsigned long long)frame_, plant_->steps());
  std::fprintf(stderr,
               "fb-sim: physics %.3f s, rendering %.3f s (%.2f ms/frame), publishing %.3f s (the "
               "rendering included), waiting for the components' steps %.3f s\n",
               physics_s_, render_s_, frame_ ? 1000 * render_s_ / double(frame_) : 0.0, publish_s_,
               lockstep_s_);
}

} // namespace

int run_session(const SessionOptions &opts, const std::atomic<bool> &stop) {
  SessionOptions o = opts;
  auto loaded = load_scenario(o.scenario);
  if (!loaded) {
    std::fprintf(stderr, "fb-sim: %s\n", loaded.message().c_str());
    return 1;
  }
  Scenario sc = std::move(*loaded);
  if (o.duration > 0)
    sc.duration = o.duration;
  if (!o.model.empty() && !parse_model(o.model, sc.world.model)) {
    std::fprintf(stderr,
                 "fb-sim: bad --model '%s': expected planar (the fast rigid body) or nao (the "
                 "articulated Nao)\n",
                 o.model.c_str());
    return 1;
  }
  if (!o.until.empty()) {
    auto eq = o.until.find('=');
    if (eq == std::string::npos || eq == 0) {
      std::fprintf(stderr, "fb-sim: bad --until '%s': expected VAR=VALUE\n", o.until.c_str());
      return 1;
    }
  }
  auto bb = Blackboard::attach(o.bb_name, "fb-sim");
  if (!bb) {
    std::fprintf(stderr, "fb-sim: %s\n", bb.message().c_str());
    return 4;
  }
  if (o.lockstep && bb->clock_mode() != ClockMode::external) {
    std::fprintf(
        stderr,
        "fb-sim: --lockstep needs a blackboard on an external clock (fbd --clock external)\n");
    return 1;
  }
  if (bb->clock_mode() == ClockMode::external)
    o.lockstep = true; // someone must drive it
  if (auto st = nao::declare_actuators(*bb, sc.world.model == Model::nao);
      !st) { // commands guarded before any component runs
    std::fprintf(stderr, "fb-sim: %s\n", st.message().c_str());
    return st.code() == Errc::no_daemon ? 4 : 1;
  }
  try {
    Session s(o, *bb, std::move(sc));
    return s.run(stop);
  } catch (const Failed &f) {
    return f.code;
  }
}

} // namespace fb::sim

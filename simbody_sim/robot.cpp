#include "robot.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>

#include "fb/nao/camera.hpp"
#include "fb/nao/frame.hpp"
#include "fb/nao/io.hpp"
#include "lola_server.hpp"
#include "nao_world.hpp"
#include "trajectory.hpp"
#include "world.hpp"

namespace fb::sim {

namespace {
constexpr double kPlanarDt = 0.01; // the planar model's physics and publishing step, s
} // namespace

Robot::Robot(const RobotOptions &o, Blackboard &bb, const Scenario &sc, Trajectory *traj)
    : o_(o), bb_(bb), sc_(sc), traj_(traj), dt_(kPlanarDt),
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
  exposure_[0].on = exposure_[1].on = sc_.auto_exposure;
  if (!o.lola.empty()) {
    if (!nao_) {
      std::fprintf(stderr, "fb-sim: --lola needs --model nao (LoLA is the articulated Nao's)\n");
      throw Failed{1};
    }
    auto server = LolaServer::open(o.lola);
    if (!server) {
      std::fprintf(stderr, "fb-sim: --lola: %s\n", server.message().c_str());
      throw Failed{1};
    }
    lola_ = std::move(*server);
    lola_stiffness_.fill(1.0);
  }
  declare();
}

Robot::~Robot() = default;

Handle Robot::decl(std::string_view n, Type t) {
  auto h = bb_.declare(var(n), t);
  if (!h) {
    std::fprintf(stderr, "fb-sim: %s\n", h.message().c_str());
    throw Failed{1};
  }
  return *h;
}

void Robot::advance_to(double t) {
  auto p0 = std::chrono::steady_clock::now();
  // The scenario's events due by t: the physics to each one's time, the ball set, then on.
  for (; next_event_ < sc_.events.size() && sc_.events[next_event_].t <= t; ++next_event_) {
    const BallEvent &e = sc_.events[next_event_];
    plant_->advance_to(e.t);
    const std::array<double, 2> at{e.x, e.y};
    plant_->set_ball(e.move ? &at : nullptr, {e.vx, e.vy});
  }
  plant_->advance_to(t);
  physics_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - p0).count();
}

void Robot::finish() {
  put(done_h_, true);
}

void Robot::declare() {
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
  put(decl("sim/model", Type::string), std::string(model_name(sc_.world.model)));
  model_h_ = decl(nao::kCameraModel, Type::string);
  put(model_h_, sc_.camera == "v4" ? std::string("v4") : std::string("v3"));
  stale_h_ = decl("sim/stale_stops", Type::int64);
  put(done_h_, false);
  // The camera's settings, unless someone set them first.
  auto preset = [&](Handle h, const Value &v) {
    if (bb_.read(h)->seq == 0)
      put(h, v);
  };
  preset(active_cam_, std::string("top"));
  preset(resolution_, std::string("640x480"));
  preset(fps_, std::int64_t(30));
  preset(colorspace_, std::string("BGR"));
  if (nao_)
    declare_joints();
}

// The joint-level contract (fb/nao/joints.hpp): sensors written every cycle, commands read; with
// --lola, fb-lola's, and the simulator's own positions under sim/joints beside them.
void Robot::declare_joints() {
  // Ground truth and a hand for tests: sim/push [forward N, left N, duration s] pushes the torso
  // (each write once); sim/torso_down is the sim time the torso or head first touched the ground.
  push_ = {decl("sim/push", Type::vector)};
  torso_down_ = decl("sim/torso_down", Type::float64);
  if (lola_) {
    gt_joints_ = decl("sim/joints", Type::vector);
    lola_clients_ = decl("sim/lola_clients", Type::int64);
    lola_rejected_ = decl("sim/lola_rejected", Type::int64);
    lola_dropped_ = decl("sim/lola_dropped", Type::int64);
    lola_sent_ = decl("sim/lola_sent", Type::int64);
    for (Handle h : {lola_clients_, lola_rejected_, lola_dropped_, lola_sent_})
      put(h, std::int64_t(0));
    return;
  }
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

void Robot::publish_joints() {
  auto vec = [](const auto &a) { return std::vector<double>(a.begin(), a.end()); };
  const auto q = nao_->joint_positions();
  const NaoImu m = nao_->imu();
  const auto f = nao_->fsr();
  if (lola_) {
    serve_lola();
    put(gt_joints_, vec(q));
  } else {
    put(joint_pos_, vec(q));
    for (std::size_t j = 0; j < q.size(); ++j)
      put(joint_each_[j], q[j]);
    put(joint_current_, std::vector<double>(nao::v6::kJoints, 0.0));
    put(gyro_, vec(m.gyroscope));
    put(accel_, vec(m.accelerometer));
    put(angles_, vec(m.angles));
    put(fsr_l_, std::vector<double>(f.begin(), f.begin() + 4));
    put(fsr_r_, std::vector<double>(f.begin() + 4, f.end()));
    put(cycle_, std::int64_t(cycle_count_++));
  }
  if (traj_ && traj_->wants_joints()) {
    std::vector<double> row = vec(q);
    const auto c = nao_->joint_commands();
    row.insert(row.end(), c.begin(), c.end());
    row.insert(row.end(), m.angles.begin(), m.angles.end());
    row.insert(row.end(), m.gyroscope.begin(), m.gyroscope.end());
    row.insert(row.end(), m.accelerometer.begin(), m.accelerometer.end());
    row.insert(row.end(), f.begin(), f.end());
    row.push_back(nao_->torso_height());
    traj_->joints_row(nao_->time(), row);
  }
  if (!torso_down_seen_ && nao_->torso_on_ground()) {
    torso_down_seen_ = true;
    put(torso_down_, nao_->time());
  }
}

// The world as it is at t.
void Robot::publish(double t) {
  auto r = plant_->robot();
  auto b = plant_->ball();
  double dx = b[0] - r.x, dy = b[1] - r.y;
  double dist = std::hypot(dx, dy),
         bearing = std::remainder(std::atan2(dy, dx) - r.theta, 2 * M_PI);
  if (!lola_) { // with --lola, fb-lola's (from the joints it was sent)
    put(yaw_pos_, plant_->head_yaw());
    put(pitch_pos_, plant_->head_pitch());
    put(synchro_, std::int64_t(std::llround(t * 1000)));
  }
  if (!nao_) // the articulated Nao's odometry is its walking engine's, from what its legs did
    put(odo_, std::vector<double>{r.x - sc_.world.robot.x, r.y - sc_.world.robot.y,
                                  r.theta - sc_.world.robot.theta});
  put(gt_robot_, std::vector<double>{r.x, r.y, r.theta});
  put(gt_ball_, std::vector<double>{b[0], b[1], b[2]});
  last_dist_ = dist, last_bearing_ = bearing;
  put(gt_dist_, dist);
  put(gt_bearing_, bearing);
  put(gt_time_, t);
  put(clamped_, std::int64_t(plant_->clamped()));
  if (nao_)
    publish_joints();
  if (!o_.no_camera && t + 1e-9 >= next_frame_) {
    auto r0 = std::chrono::steady_clock::now();
    render_frame(b);
    render_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - r0).count();
  }
  if (traj_)
    traj_->row(t, r.x, r.y, r.theta, plant_->head_yaw(), plant_->head_pitch(), b[0], b[1], dist,
               bearing);
}

void Robot::render_frame(const std::array<double, 3> &b) {
  std::int64_t fps = std::clamp<std::int64_t>(bb_.read_as<std::int64_t>(fps_)->value, 1, 30);
  next_frame_ += 1.0 / double(fps);
  int w = 640, h = 480;
  if (auto rs = bb_.read(resolution_))
    (void)nao::parse_resolution(to_string(rs->value), w, h); // not one: 640x480 stays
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
  AutoExposure &ae = exposure_[bottom ? 1 : 0];
  look_.gain = ae.gain;
  sim::render(cam, T, field_, Eigen::Vector3d(b[0], b[1], b[2]), look_, sc_.seed * 1000003 + frames,
              m);
  ae.update(m); // the next frame's exposure, from this one (as a sensor's loop)
  auto lay = nao::to_colorspace(m, cs);
  loan->header() = {lay.size, std::uint32_t(w), std::uint32_t(h), lay.stride, lay.format,
                    0,        bb_.now_ns(),     frames++};
  if (!bb_.publish(std::move(*loan)))
    ++write_errors;
}

// A command older than the timeout (or never written) counts as its safe value.
bool Robot::stale(Handle h) {
  auto s = bb_.read(h);
  std::uint64_t now = bb_.now_ns();
  return !s || s->seq == 0 || now - std::min(now, s->stamp_ns) > stale_ns_;
}

bool Robot::fresh(In &in) {
  auto s = bb_.read(in.h);
  if (!s || s->seq == in.seq || s->seq == 0)
    return false;
  in.seq = s->seq;
  return true;
}

void Robot::take_commands() {
  bool walk_new = fresh(walk_);
  if (stale(walk_.h)) {
    if (!walk_stopped_) {
      plant_->set_walk(0, 0, 0);
      walk_stopped_ = true;
      put(stale_h_, ++stale_stops_);
    }
  } else if (walk_new || walk_stopped_) {
    auto v = std::get<std::vector<double>>(bb_.read(walk_.h)->value);
    v.resize(3, 0.0);
    plant_->set_walk(v[0], v[1], v[2]);
    walk_stopped_ = false;
  }
  if (lola_) { // the joints, the head's included, are LoLA's client's
    take_lola_commands(0);
    if (fresh(push_))
      push();
    return;
  }
  if (nao_) { // the head is the Head's while it commands it (fb/nao/joints.hpp)
    take_joint_commands(!stale(yaw_v_.h) || !stale(pitch_v_.h) || !stale(yaw_t_.h) ||
                        !stale(pitch_t_.h));
    if (fresh(push_))
      push();
  }
  bool yv = fresh(yaw_v_), pv = fresh(pitch_v_), yt = fresh(yaw_t_), pt = fresh(pitch_t_);
  if (head_by_velocity_ && stale(yaw_v_.h) && stale(pitch_v_.h)) {
    plant_->set_head_velocity(0, 0);
    head_by_velocity_ = yv = pv = false;
    put(stale_h_, ++stale_stops_);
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
void Robot::take_joint_commands(bool head_commanded) {
  bool is_new = fresh(joint_cmd_) | fresh(joint_stiff_); // not ||: each notes its seq
  if (stale(joint_cmd_.h) && stale(joint_stiff_.h)) {
    if (!joints_stopped_) {
      nao::JointVector one;
      one.fill(1.0);
      nao_->set_joints(nao::kStandPosture, one, !head_commanded);
      joints_stopped_ = true;
      put(stale_h_, ++stale_stops_);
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

void Robot::push() {
  auto v = std::get<std::vector<double>>(bb_.read(push_.h)->value);
  if (v.size() == 3)
    nao_->push(v[0], v[1], v[2]);
  else
    nao_->count_refused();
}

// The cycle's sensor packet, as the robot fills it: what the simulator does not model (currents,
// touch, sonar) reads as a robot at rest does, the battery full.
void Robot::serve_lola() {
  nao::lola::Sensors s;
  const auto q = nao_->joint_positions();
  const NaoImu m = nao_->imu();
  const auto f = nao_->fsr();
  for (std::size_t j = 0; j < nao::v6::kJoints; ++j) {
    s.position[j] = float(q[j]);
    s.stiffness[j] = float(lola_stiffness_[j]);
    s.temperature[j] = 27.0F;
  }
  for (std::size_t i = 0; i < 3; ++i)
    s.gyroscope[i] = float(m.gyroscope[i]), s.accelerometer[i] = float(m.accelerometer[i]);
  s.angles = {float(m.angles[0]), float(m.angles[1])};
  for (std::size_t i = 0; i < 8; ++i)
    s.fsr[i] = float(f[i]);
  s.sonar = {5.0F, 5.0F}; // nothing in range
  s.battery = {1.0F, 0.0F, 0.0F, 27.0F};
  s.robot_config = {"fb-sim", "6.0.0", "fb-sim", "6.0.0"};
  const bool had = lola_->connected();
  lola_->send(s);
  if (had && !lola_->connected())
    lost_lola_client();
  put(lola_clients_, lola_->clients);
  put(lola_sent_, lola_->sent);
}

bool Robot::await_lola(bool first) {
  if (!lola_)
    return true;
  if (first && !lola_->connected()) {
    if (!lola_->accept(30000))
      return false;
    serve_lola(); // this cycle's packet, which went to no one
  }
  take_lola_commands(1000);
  return true;
}

// The standing posture at full stiffness: what the joints hold with no one commanding them.
void Robot::stand_lola() {
  nao::JointVector one;
  one.fill(1.0);
  nao_->set_joints(nao::kStandPosture, one, true);
  lola_stiffness_ = one;
  joints_stopped_ = true;
  put(stale_h_, ++stale_stops_);
}

void Robot::lost_lola_client() {
  put(lola_dropped_, ++dropped_);
  if (!joints_stopped_)
    stand_lola(); // gone for certain: no reason to hold its last command for the timeout
}

// The client's newest command packet, taken at the next cycle. None for longer than the command
// timeout (the client frozen or late), or the client gone: the standing posture at full stiffness.
void Robot::take_lola_commands(int wait_ms) {
  const bool had = lola_->connected();
  auto c = lola_->receive(wait_ms);
  if (had && !lola_->connected())
    lost_lola_client();
  // Called twice a cycle (waiting for the reply, then applying it): written when it changes, so
  // a recorder sees each count once instead of a same-value write it has no time to read.
  if (lola_->rejected != lola_rejected_seen_)
    put(lola_rejected_, lola_rejected_seen_ = lola_->rejected);
  if (c) {
    nao::JointVector p, k;
    for (std::size_t j = 0; j < nao::v6::kJoints; ++j)
      p[j] = c->position[j], k[j] = c->stiffness[j];
    nao_->set_joints(p, k, true);
    lola_stiffness_ = k;
    lola_command_t_ = nao_->time();
    joints_stopped_ = false;
  } else if (wait_ms > 0 && lola_->connected()) {
    lola_->drop_late(); // a lockstep client that has not answered in a second is frozen
    lost_lola_client();
  } else if (!joints_stopped_ && nao_->time() - lola_command_t_ > o_.command_timeout) {
    stand_lola(); // connected but silent (frozen, or too slow for the cycle)
  }
}

} // namespace fb::sim

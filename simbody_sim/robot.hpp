// One simulated Nao on the blackboard: its world (the planar body or the articulated Nao, and its
// ball), the variables it publishes (joints, odometry, Motion/Synchro, ground truth under sim/, a
// camera frame at Camera/fps; the articulated Nao's joint-level sensors too) and the commands it
// takes (a stale one counts as its safe value). A session runs one or more of them on one clock;
// a second robot's variables are under its namespace (nao2/HeadYaw/position, nao2/sim/ball ...),
// and it lives in a world of its own (it sees its own ball, not the other robot).
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <string>

#include "fb/blackboard.hpp"
#include "fb/nao/joints.hpp"
#include "plant.hpp"
#include "render.hpp"
#include "scenario.hpp"

namespace fb::sim {

class LolaServer;
class NaoWorld;
class Trajectory;

// A declaration that failed (one line printed): the session ends with this status.
struct Failed {
  int code;
};

struct RobotOptions {
  std::string ns;               // "": the robot's variables under their own names
  bool no_camera = false;       // publish no frames
  double command_timeout = 0.5; // s of blackboard time: an older command is a stop
  // The articulated Nao's LoLA socket (lola_server.hpp): its joints, IMU and FSRs go out there and
  // its joint commands come in from there, not the blackboard ("": the blackboard's own).
  std::string lola;
};

class Robot {
public:
  // Declares every variable it publishes and reads (throws Failed when one cannot be).
  Robot(const RobotOptions &o, Blackboard &bb, const Scenario &sc, Trajectory *traj);
  ~Robot();
  double dt() const { return dt_; } // its physics and publishing step, s
  // The world as it is at t (and its trajectory's row, when it has one).
  void publish(double t);
  // The commands as they are now.
  void take_commands();
  void advance_to(double t);
  // --lola in lockstep: waits for the client's reply to the sensors just sent (so they are on the
  // blackboard before the components step); first, for the first client. False: none came.
  bool await_lola(bool first);
  void finish(); // sim/done
  const Plant &plant() const { return *plant_; }
  const Field &field() const { return field_; }
  double ball_distance() const { return last_dist_; }
  double ball_bearing() const { return last_bearing_; }
  // One of its variables: n, under its namespace.
  std::string var(std::string_view n) const {
    return o_.ns.empty() ? std::string(n) : o_.ns + "/" + std::string(n);
  }
  // Time spent, and writes that failed (fbd gone: the session's alive() check ends the run), for
  // the session's report.
  double render_s = 0, physics_s = 0;
  std::uint64_t frames = 0, write_errors = 0;

private:
  // A variable this robot reads, and the seq it last acted on.
  struct In {
    Handle h;
    std::uint64_t seq = 0;
  };
  Handle decl(std::string_view n, Type t);
  template <class T> void put(Handle h, const T &v) {
    if (!bb_.write(h, v))
      ++write_errors;
  }
  void declare();
  void declare_joints();
  void publish_joints();
  void take_joint_commands(bool head_commanded);
  void render_frame(const std::array<double, 3> &b);
  void push();
  void serve_lola();
  void take_lola_commands(int wait_ms);
  void stand_lola();
  void lost_lola_client();
  bool stale(Handle h);
  bool fresh(In &in);

  RobotOptions o_;
  Blackboard &bb_;
  Scenario sc_;
  Trajectory *traj_;
  std::unique_ptr<Plant> plant_;
  NaoWorld *nao_ = nullptr; // plant_, when it is the articulated Nao
  double dt_;
  Field field_;
  Look look_;
  std::size_t next_event_ = 0; // the scenario's first event not yet applied
  AutoExposure exposure_[2];   // the top camera's and the bottom's, each its own loop
  const std::uint64_t stale_ns_;
  Handle image_, yaw_pos_, pitch_pos_, odo_, synchro_, active_cam_, resolution_, fps_, colorspace_;
  In walk_, yaw_v_, pitch_v_, yaw_t_, pitch_t_, joint_cmd_, joint_stiff_, push_;
  Handle torso_down_; // sim/torso_down: when the torso first touched the ground, s
  bool torso_down_seen_ = false;
  Handle joint_pos_, joint_current_, gyro_, accel_, angles_, fsr_l_, fsr_r_, cycle_;
  std::array<Handle, nao::v6::kJoints> joint_each_{};
  bool joints_stopped_ = true;
  Handle yaw_s_, pitch_s_;
  Handle gt_robot_, gt_ball_, gt_dist_, gt_bearing_, gt_time_, clamped_, done_h_, stale_h_,
      model_h_;
  double last_dist_ = 0, last_bearing_ = 0; // the ball as publish() last saw it
  std::int64_t stale_stops_ = 0;
  bool walk_stopped_ = true, head_by_velocity_ = false;
  std::uint64_t cycle_count_ = 0;
  std::unique_ptr<LolaServer> lola_;
  nao::JointVector lola_stiffness_{}; // as last commanded through LoLA
  double lola_command_t_ = 0;         // sim time of its last command packet
  Handle gt_joints_, lola_clients_, lola_rejected_, lola_dropped_, lola_sent_;
  std::int64_t lola_rejected_seen_ = 0; // the count last written to sim/lola_rejected
  std::int64_t dropped_ = 0;
  double next_frame_ = 0;
};

} // namespace fb::sim

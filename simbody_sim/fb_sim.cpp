// fb-sim: the simulated Nao on the blackboard. Executes the nao_io motion commands in a Simbody
// world, renders the active camera into Camera/image (zero-copy, at Camera/fps), publishes joint
// positions, odometry, Motion/Synchro and ground truth under sim/, and writes a CSV trajectory
// and a top-down PNG of the run.
//   fb-sim [-b NAME] [--scenario FILE] [--realtime | --lockstep] [--duration S] [--csv F] [--png F]
//          [--no-camera] [--command-timeout S]
// --lockstep drives the blackboard clock with sim time (fbd --clock external): every component
// due at a tick steps before the world moves on, so a scenario and seed give one trajectory.
#include <CLI/CLI.hpp>

#include "fb/usage.hpp"
#include <toml++/toml.h>

#include <atomic>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <thread>

#include "fb/blackboard.hpp"
#include "fb/nao/actuators.hpp"
#include "fb/nao/camera.hpp"
#include "fb/nao/frame.hpp"
#include "fb/nao/io.hpp"
#include "render.hpp"
#include "scenario.hpp"
#include "world.hpp"

using namespace fb;
using namespace std::chrono_literals;

namespace {

std::atomic<bool> g_stop{false};
void on_signal(int) {
  g_stop = true;
} // ends the run cleanly: the CSV and PNG still get written

// A variable this process reads, and the seq it last acted on.
struct In {
  Handle h;
  std::uint64_t seq = 0;
};

} // namespace

int main(int argc, char **argv) {
  CLI::App app{"fb-sim: a simulated Nao (Simbody + OpenCV) on the blackboard"};
  std::string bb_name = Blackboard::default_name(), scen_file, csv_file, png_file;
  bool realtime = false, lockstep = false, no_camera = false;
  double duration = 0;
  app.add_option("-b,--blackboard", bb_name, "blackboard name");
  app.add_option("--scenario", scen_file, "scenario file (TOML)");
  auto *rt = app.add_flag("--realtime", realtime, "pace to the wall clock");
  app.add_flag("--lockstep", lockstep,
               "drive the blackboard clock with sim time (fbd --clock external)");
  (void)rt; // --realtime with an external clock: lockstep, paced to the wall clock
  app.add_option("--duration", duration, "seconds of sim time (overrides the scenario)");
  app.add_option("--csv", csv_file, "write the trajectory here");
  app.add_option("--png", png_file, "write a top-down picture of the run here");
  app.add_flag("--no-camera", no_camera, "physics only: publish no frames (for measuring)");
  double command_timeout = 0.5;
  app.add_option("--command-timeout", command_timeout,
                 "treat a walk or head velocity command older than this many seconds of blackboard "
                 "time as a stop (the robot must not walk on when its commander is gone)")
      ->check(CLI::Range(0.01, 3600.0));
  std::string until;
  app.add_option("--until", until,
                 "stop once VAR=VALUE holds (a string variable, e.g. FollowBall/state=STOP)");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError &e) {
    return fb::usage_error(app, e, "fb-sim");
  }
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  sim::Scenario sc;
  try {
    sc = sim::load_scenario(scen_file);
  } catch (const sim::BadScenario &b) {
    std::fprintf(stderr, "fb-sim: %s\n", b.msg.c_str());
    return 1;
  }
  if (duration > 0)
    sc.duration = duration;
  std::string until_var, until_val;
  if (!until.empty()) {
    auto eq = until.find('=');
    if (eq == std::string::npos || eq == 0) {
      std::fprintf(stderr, "fb-sim: bad --until '%s': expected VAR=VALUE\n", until.c_str());
      return 1;
    }
    until_var = until.substr(0, eq);
    until_val = until.substr(eq + 1);
  }
  auto att = Blackboard::attach(bb_name, "fb-sim");
  if (!att) {
    std::fprintf(stderr, "fb-sim: %s\n", att.message().c_str());
    return 4;
  }
  Blackboard &bb = *att;
  if (lockstep && bb.clock_mode() != ClockMode::external) {
    std::fprintf(
        stderr,
        "fb-sim: --lockstep needs a blackboard on an external clock (fbd --clock external)\n");
    return 1;
  }
  if (!lockstep && bb.clock_mode() == ClockMode::external)
    lockstep = true;                               // someone must drive it
  if (auto st = nao::declare_actuators(bb); !st) { // commands guarded before any component runs
    std::fprintf(stderr, "fb-sim: %s\n", st.message().c_str());
    return st.code() == Errc::no_daemon ? 4 : 1;
  }
  sim::World world(sc.world);
  sim::Field field;
  if (sc.field == "2009")
    field.length = 6, field.width = 4;
  sim::Look look;
  look.noise_sigma = sc.noise;
  look.blur = sc.blur;
  auto decl = [&](std::string_view n, Type t) {
    auto h = bb.declare(n, t);
    if (!h) {
      std::fprintf(stderr, "fb-sim: %s\n", h.message().c_str());
      std::exit(1);
    }
    return *h;
  };
  Handle image = decl(nao::kCameraImage, Type::blob),
         yaw_pos = decl(nao::kHeadYawPosition, Type::float64),
         pitch_pos = decl(nao::kHeadPitchPosition, Type::float64),
         odo = decl(nao::kWalkOdometry, Type::vector),
         synchro = decl(nao::kMotionSynchro, Type::int64),
         active_cam = decl(nao::kCameraActive, Type::string),
         resolution = decl(nao::kCameraResolution, Type::string),
         fps_h = decl(nao::kCameraFps, Type::int64),
         colorspace = decl(nao::kCameraColorspace, Type::string);
  In walk{decl(nao::kWalkTarget, Type::vector)}, yaw_v{decl(nao::kHeadYawVelocity, Type::float64)},
      pitch_v{decl(nao::kHeadPitchVelocity, Type::float64)},
      yaw_t{decl(nao::kHeadYawTarget, Type::float64)},
      pitch_t{decl(nao::kHeadPitchTarget, Type::float64)};
  Handle yaw_s = decl(nao::kHeadYawSpeed, Type::float64),
         pitch_s = decl(nao::kHeadPitchSpeed, Type::float64);
  Handle gt_robot = decl("sim/robot", Type::vector), gt_ball = decl("sim/ball", Type::vector),
         gt_dist = decl("sim/ball_distance", Type::float64),
         gt_bearing = decl("sim/ball_bearing", Type::float64),
         gt_time = decl("sim/time_s", Type::float64), clamped = decl("Sim/clamped", Type::int64),
         overlap_h = decl("sim/overlap_cycles", Type::int64),
         violations_h = decl("sim/head_limit_violations", Type::int64),
         done_h = decl("sim/done", Type::boolean), stale_h = decl("Sim/stale_stops", Type::int64);
  const std::uint64_t stale_ns = std::uint64_t(std::llround(command_timeout * 1e9));
  std::int64_t stale_stops = 0;
  bool walk_stopped = true, head_by_velocity = false;
  // A command older than the timeout (or never written) counts as its safe value.
  auto stale = [&](Handle h) {
    auto s = bb.read(h);
    std::uint64_t now = bb.now_ns();
    return !s || s->seq == 0 || now - std::min(now, s->stamp_ns) > stale_ns;
  };
  (void)bb.write(done_h, false);
  std::int64_t overlap = 0, violations = 0;
  // Variables other processes declare, maybe after we start: looked up by name until found, then
  // read by handle (a name lookup takes the segment lock; this runs every 10 ms tick).
  std::optional<Handle> turn_state, go_state, until_h;
  auto lazy = [&](std::optional<Handle> &h, const std::string &name) {
    if (!h)
      if (auto f = bb.find(name))
        h = *f;
    return h.has_value();
  };
  auto is_active = [&](std::optional<Handle> &h) {
    if (!lazy(h, &h == &turn_state ? "Turn/state" : "GoStraight/state"))
      return false;
    auto v = bb.read(*h);
    return v && v->seq && to_string(v->value) == "active";
  };
  if (bb.read(active_cam)->seq == 0)
    (void)bb.write(active_cam, "top");
  if (bb.read(resolution)->seq == 0)
    (void)bb.write(resolution, "640x480");
  if (bb.read(fps_h)->seq == 0)
    (void)bb.write(fps_h, std::int64_t(30));
  if (bb.read(colorspace)->seq == 0)
    (void)bb.write(colorspace, "BGR");
  const double dt = 0.01;
  std::ofstream csv;
  if (!csv_file.empty()) {
    csv.open(csv_file);
    csv << "t,robot_x,robot_y,robot_theta,head_yaw,head_pitch,ball_x,ball_y,ball_distance,ball_"
           "bearing\n";
  }
  std::vector<cv::Point2d> robot_path, ball_path;
  std::vector<double> robot_heading;
  std::uint64_t frame = 0;
  double next_frame = 0;
  auto wall0 = std::chrono::steady_clock::now();
  const std::uint64_t clock0 = lockstep ? bb.now_ns() : 0;
  cv::Mat scratch;
  double last_t = 0, render_s = 0, physics_s = 0;
  for (int k = 0;; ++k) {
    const double t = k * dt;
    last_t = t;
    // Publish the world as it is at t.
    auto r = world.robot();
    auto b = world.ball();
    double dx = b[0] - r.x, dy = b[1] - r.y;
    double dist = std::hypot(dx, dy),
           bearing = std::remainder(std::atan2(dy, dx) - r.theta, 2 * M_PI);
    (void)bb.write(yaw_pos, world.head_yaw());
    (void)bb.write(pitch_pos, world.head_pitch());
    (void)bb.write(odo, std::vector<double>{r.x - sc.world.robot.x, r.y - sc.world.robot.y,
                                            r.theta - sc.world.robot.theta});
    (void)bb.write(synchro, std::int64_t(std::llround(t * 1000)));
    (void)bb.write(gt_robot, std::vector<double>{r.x, r.y, r.theta});
    (void)bb.write(gt_ball, std::vector<double>{b[0], b[1], b[2]});
    (void)bb.write(gt_dist, dist);
    (void)bb.write(gt_bearing, bearing);
    (void)bb.write(gt_time, t);
    (void)bb.write(clamped, std::int64_t(world.clamped()));
    if (!no_camera && t + 1e-9 >= next_frame) {
      std::int64_t fps = std::clamp<std::int64_t>(bb.read_as<std::int64_t>(fps_h)->value, 1, 30);
      next_frame += 1.0 / double(fps);
      int w = 640, h = 480;
      if (auto rs = bb.read(resolution))
        (void)nao::parse_resolution(to_string(rs->value), w, h);
      bool bottom = to_string(bb.read(active_cam)->value) == "bottom";
      nao::CameraModel cam =
          sc.camera == "v4" ? nao::CameraModel::v4(w, h) : nao::CameraModel::v3(w, h);
      auto T = nao::camera_pose(r.x, r.y, r.theta, world.head_yaw(), world.head_pitch(), bottom);
      std::string cs = to_string(bb.read(colorspace)->value);
      auto loan = bb.loan(image, std::size_t(w) * std::size_t(h) * 3);
      if (loan) {
        // Rendered straight into the chunk readers will view: no copy of the frame.
        cv::Mat m(h, w, CV_8UC3, loan->data().data());
        auto r0 = std::chrono::steady_clock::now();
        struct AddTime {
          double &acc;
          std::chrono::steady_clock::time_point t0;
          ~AddTime() {
            acc += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
          }
        } timer{render_s, r0};
        sim::render(cam, T, field, Eigen::Vector3d(b[0], b[1], b[2]), look,
                    sc.seed * 1000003 + frame, m);
        auto lay = nao::to_colorspace(m, cs);
        loan->header() = {lay.size, std::uint32_t(w), std::uint32_t(h), lay.stride, lay.format,
                          0,        bb.now_ns(),      frame++};
        (void)bb.publish(std::move(*loan));
      }
    }
    if (csv.is_open())
      csv << t << "," << r.x << "," << r.y << "," << r.theta << "," << world.head_yaw() << ","
          << world.head_pitch() << "," << b[0] << "," << b[1] << "," << dist << "," << bearing
          << "\n";
    if (k % 10 == 0) {
      robot_path.emplace_back(r.x, r.y);
      robot_heading.push_back(r.theta);
      ball_path.emplace_back(b[0], b[1]);
    }
    // The judge's counters: Turn and GoStraight active in the same cycle; head outside its range.
    if (is_active(turn_state) && is_active(go_state))
      ++overlap;
    if (world.head_yaw() < nao::kHeadYawMin - 1e-9 || world.head_yaw() > nao::kHeadYawMax + 1e-9 ||
        world.head_pitch() < nao::kHeadPitchMin - 1e-9 ||
        world.head_pitch() > nao::kHeadPitchMax + 1e-9)
      ++violations;
    (void)bb.write(overlap_h, overlap);
    (void)bb.write(violations_h, violations);
    if (!until_var.empty()) {
      auto v = lazy(until_h, until_var) ? bb.read(*until_h) : Result<Sample>(Errc::not_found, "");
      if (v && v->seq && to_string(v->value) == until_val)
        break;
    }
    if (t + 1e-9 >= sc.duration)
      break;
    // Let every component due at t step on what we just published.
    if (lockstep) {
      auto st = bb.step_clock_to(clock0 + std::uint64_t(std::llround(t * 1e9)), after(30s));
      if (!st) {
        std::fprintf(stderr, "fb-sim: %s\n", st.message().c_str());
        return st.code() == Errc::no_daemon ? 4 : 1;
      }
    }
    if (g_stop)
      break;
    if (realtime) {
      std::this_thread::sleep_until(wall0 +
                                    std::chrono::microseconds(std::int64_t((t + dt) * 1e6)));
    }
    // Their commands.
    auto fresh = [&](In &in) {
      auto s = bb.read(in.h);
      if (!s || s->seq == in.seq || s->seq == 0)
        return false;
      in.seq = s->seq;
      return true;
    };
    if (auto st = bb.alive(); !st) { // fbd gone: nobody commands this robot any more
      std::fprintf(stderr, "fb-sim: %s\n", st.message().c_str());
      return 4;
    }
    bool walk_new = fresh(walk);
    if (stale(walk.h)) {
      if (!walk_stopped) {
        world.set_walk(0, 0, 0);
        walk_stopped = true;
        (void)bb.write(stale_h, ++stale_stops);
      }
    } else if (walk_new || walk_stopped) {
      auto v = std::get<std::vector<double>>(bb.read(walk.h)->value);
      v.resize(3, 0.0);
      world.set_walk(v[0], v[1], v[2]);
      walk_stopped = false;
    }
    bool yv = fresh(yaw_v), pv = fresh(pitch_v), yt = fresh(yaw_t), pt = fresh(pitch_t);
    if (head_by_velocity && stale(yaw_v.h) && stale(pitch_v.h)) {
      world.set_head_velocity(0, 0);
      head_by_velocity = yv = pv = false;
      (void)bb.write(stale_h, ++stale_stops);
    }
    if (yt || pt) {
      auto sp = [&](Handle h) {
        auto s = bb.read_as<double>(h);
        return s && s->seq ? s->value : 1.0;
      };
      world.set_head_target(bb.read_as<double>(yaw_t.h)->value, sp(yaw_s),
                            bb.read_as<double>(pitch_t.h)->value, sp(pitch_s));
      head_by_velocity = false;
    } else if (yv || pv) {
      auto vel = [&](Handle h) { return stale(h) ? 0.0 : bb.read_as<double>(h)->value; };
      world.set_head_velocity(vel(yaw_v.h), vel(pitch_v.h));
      head_by_velocity = true;
    }
    auto p0 = std::chrono::steady_clock::now();
    world.advance_to(t + dt);
    physics_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - p0).count();
  }
  // The last published instant gets its components' step too.
  if (lockstep)
    (void)bb.step_clock_to(clock0 + std::uint64_t(std::llround(last_t * 1e9)), after(30s));
  (void)bb.write(done_h, true);
  double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  sc.duration = last_t;
  std::fprintf(
      stderr,
      "fb-sim: %.2f s simulated in %.2f s (real-time factor %.1f), %llu frames, %ld steps\n",
      sc.duration, wall, sc.duration / wall, (unsigned long long)frame, world.steps());
  std::fprintf(stderr, "fb-sim: physics %.3f s, rendering %.3f s (%.2f ms/frame)\n", physics_s,
               render_s, frame ? 1000 * render_s / double(frame) : 0.0);
  if (!png_file.empty()) {
    const double scale = 80; // px per m
    int W = int((field.length + 2 * field.border) * scale),
        H = int((field.width + 2 * field.border) * scale);
    cv::Mat img(H, W, CV_8UC3, cv::Scalar(40, 120, 30));
    auto px = [&](cv::Point2d p) {
      return cv::Point(int((p.x + field.length / 2 + field.border) * scale),
                       int((field.width / 2 + field.border - p.y) * scale));
    };
    cv::rectangle(img, px({-field.length / 2, field.width / 2}),
                  px({field.length / 2, -field.width / 2}), cv::Scalar(245, 245, 245), 2);
    cv::line(img, px({0, field.width / 2}), px({0, -field.width / 2}), cv::Scalar(245, 245, 245),
             2);
    cv::circle(img, px({0, 0}), int(0.75 * scale), cv::Scalar(245, 245, 245), 2);
    for (std::size_t i = 1; i < ball_path.size(); ++i)
      cv::line(img, px(ball_path[i - 1]), px(ball_path[i]), cv::Scalar(0, 110, 255), 2);
    for (std::size_t i = 1; i < robot_path.size(); ++i)
      cv::line(img, px(robot_path[i - 1]), px(robot_path[i]), cv::Scalar(255, 80, 40), 2);
    for (std::size_t i = 0; i < robot_path.size(); i += 5) {
      cv::Point2d tip = robot_path[i] + cv::Point2d(0.15 * std::cos(robot_heading[i]),
                                                    0.15 * std::sin(robot_heading[i]));
      cv::line(img, px(robot_path[i]), px(tip), cv::Scalar(255, 255, 0), 1);
    }
    if (!ball_path.empty())
      cv::circle(img, px(ball_path.back()), 5, cv::Scalar(0, 110, 255), cv::FILLED);
    if (!robot_path.empty())
      cv::circle(img, px(robot_path.back()), 6, cv::Scalar(255, 80, 40), cv::FILLED);
    if (!cv::imwrite(png_file, img))
      std::fprintf(stderr, "fb-sim: cannot write %s\n", png_file.c_str());
  }
  return 0;
}

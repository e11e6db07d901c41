// fb-video: the `video` backend of the nao_io contract. Camera/image comes from a video file,
// /dev/videoN or a camera index (OpenCV VideoCapture), converted to Camera/resolution and
// Camera/colorspace like NaoCam would deliver it; the motion commands components write are
// recorded (CSV), not executed, so perception and behavior run unchanged on real footage.
//   fb-video --source FILE|/dev/videoN|N [-b NAME] [--loop] [--fps F] [--frames N]
//            [--lockstep] [--record CSV] [--head-yaw RAD] [--head-pitch RAD]
// Nothing moves here: HeadYaw/position and HeadPitch/position stay what --head-yaw/--head-pitch
// say (the pose the footage was shot from), Walk/odometry stays 0.
// With a blackboard on an external clock (fbd --clock external) the frames' times drive the
// clock in lockstep: every due component steps on each frame, as fast as the machine allows.
#include <CLI/CLI.hpp>

#include <atomic>
#include <csignal>

#include "fb/blackboard.hpp"
#include "fb/logging.hpp"
#include "fb/nao/io.hpp"
#include "fb/usage.hpp"
#include "video_session.hpp"

namespace {
std::atomic<bool> g_stop{false};
} // namespace

// NOLINTNEXTLINE(bugprone-exception-escape): only a bug throws here; terminate reports it.
int main(int argc, char **argv) {
  CLI::App app{"fb-video: camera frames from a video file or device; motion commands recorded, not "
               "executed"};
  fb::nao::VideoOptions o;
  o.bb_name = fb::Blackboard::default_name();
  app.add_option("-b,--blackboard", o.bb_name, "blackboard name");
  app.add_option("--source", o.source, "video file, /dev/videoN, or a camera index")->required();
  app.add_flag("--loop", o.loop, "start the file again at its end");
  app.add_option("--fps", o.fps,
                 "frame rate to publish at (default: the source's, else Camera/fps)")
      ->check(CLI::Range(0.1, 240.0));
  app.add_option("--frames", o.max_frames, "stop after this many frames (0: the whole source)")
      ->check(CLI::NonNegativeNumber);
  app.add_flag("--lockstep", o.lockstep,
               "drive the blackboard clock with frame time (fbd --clock external)");
  app.add_option("--record", o.record, "write the motion commands received to this CSV");
  app.add_option("--head-yaw", o.head_yaw, "HeadYaw/position to report, rad")
      ->check(CLI::Range(fb::nao::kHeadYawMin, fb::nao::kHeadYawMax));
  app.add_option("--head-pitch", o.head_pitch, "HeadPitch/position to report, rad")
      ->check(CLI::Range(fb::nao::kHeadPitchMin, fb::nao::kHeadPitchMax));
  fb::log::add_level_option(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError &e) {
    return fb::usage_error(app, e, "fb-video");
  }
  std::signal(SIGINT, [](int) { g_stop = true; });
  std::signal(SIGTERM, [](int) { g_stop = true; });
  return fb::nao::run_video(o, g_stop);
}

// fb-camera: the Nao V6's two cameras (V4L2, YUYV) into Camera/image, honouring Camera/active,
// Camera/resolution, Camera/fps and Camera/colorspace as NaoCam does (camera_backend.hpp). With
// --replay, a recorded raw YUYV stream instead of the devices, through the same backend.
//   fb-camera [-b NAME] [--top DEV] [--bottom DEV] [--model v3|v4|v6]
//             [--replay FILE [--replay-bottom FILE] [--size WxH]] [--frames N]
#include <CLI/CLI.hpp>

#include <atomic>
#include <csignal>

#include "camera_backend.hpp"
#include "fb/blackboard.hpp"
#include "fb/logging.hpp"
#include "fb/nao/frame.hpp"
#include "fb/usage.hpp"

namespace {
std::atomic<bool> g_stop{false};
} // namespace

// NOLINTNEXTLINE(bugprone-exception-escape): only a bug throws here; terminate reports it.
int main(int argc, char **argv) {
  CLI::App app{"fb-camera: the Nao's cameras (V4L2) into Camera/image"};
  fb::nao::camera::CameraOptions o;
  o.bb_name = fb::Blackboard::default_name();
  std::string size = "640x480";
  app.add_option("-b,--blackboard", o.bb_name, "blackboard name");
  app.add_option("--top", o.top, "the top camera's V4L2 device");
  app.add_option("--bottom", o.bottom, "the bottom camera's V4L2 device");
  app.add_option("--model", o.model, "Camera/model: the head's cameras (fields of view)")
      ->check(CLI::IsMember({"v3", "v4", "v6"}));
  app.add_option("--replay", o.replay_top, "a recorded raw YUYV stream as the top camera");
  app.add_option("--replay-bottom", o.replay_bottom, "... and as the bottom camera");
  app.add_option("--size", size, "the recorded frames' size: 640x480, 320x240 or 160x120");
  app.add_option("--frames", o.max_frames, "stop after this many frames (0: run on)")
      ->check(CLI::NonNegativeNumber);
  fb::log::add_level_option(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError &e) {
    return fb::usage_error(app, e, "fb-camera");
  }
  if (!fb::nao::parse_resolution(size, o.replay_width, o.replay_height)) {
    std::fprintf(stderr, "fb-camera: bad --size '%s': expected 640x480, 320x240 or 160x120\n",
                 fb::printable(size).c_str());
    return 1;
  }
  std::signal(SIGINT, [](int) { g_stop = true; });
  std::signal(SIGTERM, [](int) { g_stop = true; });
  return fb::nao::camera::run_camera(o, g_stop);
}

// fb-camera's loop: the active camera (Camera/active: top or bottom) streams at Camera/resolution
// and Camera/fps; each frame goes into Camera/image in Camera/colorspace (BGR, HSV or YUV422), the
// driver's YUYV converted or copied once, straight into the blackboard's chunk (no frame is copied
// twice). A change of camera, resolution or rate restarts the stream with it. A device not there
// yet is waited for (one line); a stream that fails is started again.
#pragma once

#include <atomic>
#include <string>

namespace fb::nao::camera {

struct CameraOptions {
  std::string bb_name;
  std::string top = "/dev/video-top", bottom = "/dev/video-bottom"; // the V6's udev names
  // Recorded YUYV streams instead of the devices (same backend after the source): replay_top
  // and replay_bottom of replay_width x replay_height frames.
  std::string replay_top, replay_bottom;
  int replay_width = 640, replay_height = 480;
  std::string model = "v6"; // Camera/model: the head's fields of view
  long max_frames = 0;      // > 0: stop after this many (tests)
};

// Exit status: 0 stopped (or the frames done), 1 bad input (one line), 4 the blackboard is gone.
int run_camera(const CameraOptions &o, const std::atomic<bool> &stop);

} // namespace fb::nao::camera

// The `video` backend of the nao_io contract as a unit: camera frames from a video file or device
// onto a blackboard, the motion commands recorded (fb-video is its command line).
#pragma once

#include <atomic>
#include <string>

namespace fb::nao {

struct VideoOptions {
  std::string bb_name, source, record;
  bool loop = false, lockstep = false;
  double fps = 0, head_yaw = 0, head_pitch = 0;
  long max_frames = 0;
};

// Until the source ends (or --frames, or stop). Exit status: 0, 1 bad input or a frame that
// cannot be published (one line on stderr), 4 the blackboard is gone.
int run_video(const VideoOptions &o, const std::atomic<bool> &stop);

} // namespace fb::nao

// The percepts the FollowBall tree passes between its components, one struct each (B-Human's
// representations). Each is one blackboard value (FB_RECORD): a reader sees all of its fields
// from the same frame, and the tools show them by name.
#pragma once

#include <cstdint>

#include "fb/typed_record.hpp"

namespace fb::followball {

// BallPerception/ball: the ball in one camera frame.
struct BallPercept {
  double x = 0, y = 0;    // the blob's centroid in [-1,1]: x right, y down, 0 the centre (fig. 5)
  std::int64_t n = 0;     // its pixels
  bool seen = false;      // n >= min_pixels, or a faint warm smudge
  std::int64_t frame = 0; // the Camera/image seq it was found in
  FB_RECORD(x, y, n, seen, frame)
};

} // namespace fb::followball

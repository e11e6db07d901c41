// A real blackboard inside the fuzzer's process (fbd's segment creation, no fbd), removed at exit.
#pragma once

#include <cstdlib>
#include <string>
#include <unistd.h>

#include "shared.hpp"

namespace fuzz {

inline fb::Blackboard make_board(const char *tag, fb::detail::SegmentConfig cfg) {
  static std::string name = std::string(tag) + "_" + std::to_string(getpid());
  auto s = fb::detail::create_segment(name, cfg);
  if (!s)
    std::abort();
  std::atexit([] { unlink(fb::detail::segment_path(name).c_str()); });
  return fb::detail::Access::make(*s);
}

} // namespace fuzz

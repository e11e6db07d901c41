// What a client session (the page's, a Foxglove one) sends; the server implements it on its
// WebSocket connection, tests on a vector.
#pragma once

#include <cstdint>
#include <string>

namespace fb::web {

struct Out {
  virtual ~Out() = default;
  virtual void text(std::string s) = 0;
  virtual void binary(std::string s) = 0;
  // A steering command to run off the server's thread (an activation waits up to a second for
  // the component); the session's reply() makes the answer once it ran.
  virtual void steer(std::uint32_t id, std::string command) = 0;
};

} // namespace fb::web

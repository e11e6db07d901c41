// fb-lola's loop: connect to LoLA's socket (again, whenever it is lost), and for each sensor
// packet the Backend's cycle and its command packet back at once, before the next read. The reply
// is never held for a component: a frozen commander cannot delay the body's cycle; a command
// written during a cycle goes out with the next packet (under 12 ms later).
#pragma once

#include <atomic>
#include <string>

#include "backend.hpp"
#include "fb/nao/lola_socket.hpp"

namespace fb::nao::lola {

struct ClientOptions {
  std::string socket = kDefaultSocket;
  BackendOptions backend;
};

// Until stop (0), or the blackboard is gone (4); 1: bad input (one line on stderr).
int run_client(Blackboard &bb, const ClientOptions &o, const std::atomic<bool> &stop);

} // namespace fb::nao::lola

// LoLA's socket: a Unix stream socket at a path (/tmp/robocup on the robot). The robot serves it
// (and fb-sim --lola, the simulated one); fb-lola connects. One sensor packet goes out each cycle
// and one command packet comes back; fb/nao/lola.hpp is what is in them.
#pragma once

#include <string>
#include <vector>

#include "fb/result.hpp"

namespace fb::nao::lola {

inline constexpr const char *kDefaultSocket = "/tmp/robocup";

// A listening socket at path, non-blocking. A socket file that no one serves (a dead server's) is
// replaced; a live server there, or a path that is not a socket, is refused and left as it is.
Result<int> listen_at(const std::string &path);
// A connection to the server at path (blocking, close-on-exec). Errc::not_found: no one serves
// it yet (no file, or no listener: worth trying again); anything else is final.
Result<int> connect_to(const std::string &path);
// All of data written within timeout_ms; false when the peer is gone or has not read for that long
// (then the connection is no use: LoLA's packets are a stream, half of one cannot be taken back).
bool send_all(int fd, const std::vector<char> &data, int timeout_ms);

} // namespace fb::nao::lola

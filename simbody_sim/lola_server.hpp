// fb-sim --lola PATH: the articulated Nao's LoLA socket, as the robot serves /tmp/robocup: one
// client at a time (a second is closed at once, as the robot does), one sensor packet out each
// cycle and the client's command packets in, the same layout (fb/nao/lola.hpp).
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <set>
#include <string>

#include "fb/nao/lola.hpp"
#include "fb/result.hpp"

namespace fb::sim {

class LolaServer {
public:
  static Result<std::unique_ptr<LolaServer>> open(const std::string &path);
  ~LolaServer(); // closes, and removes the socket file
  LolaServer(const LolaServer &) = delete;
  LolaServer &operator=(const LolaServer &) = delete;

  // Takes a client that connected since (if none is connected); true when one is.
  bool accept(int wait_ms = 0);
  // The cycle's sensors to the client; a client that does not take them is dropped.
  void send(const nao::lola::Sensors &s);
  // The client's newest whole command packet since the last call: wait_ms > 0 waits that long for
  // one (lockstep: the reply to what was just sent), 0 takes only what has arrived.
  std::optional<nao::lola::Commands> receive(int wait_ms);
  bool connected() const { return client_ >= 0; }
  // The client did not answer in time (lockstep): dropped, so a frozen one cannot stall the run.
  void drop_late() { drop("no reply within a second"); }
  std::int64_t clients = 0, rejected = 0, sent = 0; // connections taken; packets refused, sent

private:
  explicit LolaServer(const std::string &path, int fd) : path_(path), listen_(fd) {}
  void drop(const char *why);
  void refuse(const std::string &why);
  std::string path_;
  int listen_ = -1, client_ = -1;
  nao::lola::Framer framer_;
  std::set<std::string> logged_;
};

} // namespace fb::sim

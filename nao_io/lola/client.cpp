#include "client.hpp"

#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <poll.h>
#include <set>
#include <sys/socket.h>
#include <unistd.h>

#include "fb/os.hpp"

namespace fb::nao::lola {

namespace {

using namespace std::chrono_literals;
constexpr int kPollMs = 100;       // how often a quiet connection looks at stop and fbd
constexpr int kSendTimeoutMs = 12; // a server that has not read for a cycle is not one
constexpr auto kSilent = 1s;       // a connection with no packet this long is reported (once)

// One connection until it is lost ("" when stopped or fbd is gone: the caller looks which).
class Connection {
public:
  Connection(Blackboard &bb, Backend &b, const ClientOptions &o, int fd)
      : bb_(bb), b_(b), o_(o), fd_(fd) {}
  std::string serve(const std::atomic<bool> &stop);

private:
  bool take(std::string_view packet);
  void refuse(const std::string &why);

  Blackboard &bb_;
  Backend &b_;
  const ClientOptions &o_;
  int fd_;
  Framer framer_;
  std::set<std::string> logged_; // each reason a packet was refused for, printed once
};

void Connection::refuse(const std::string &why) {
  b_.rejected();
  if (logged_.size() < 16 && logged_.insert(why).second)
    std::fprintf(stderr, "fb-lola: refused a packet from %s: %s\n", o_.socket.c_str(),
                 printable(why).c_str());
}

// A packet: the sensors in, the commands out. False when they cannot be sent.
bool Connection::take(std::string_view packet) {
  auto s = decode_sensors(packet.data(), packet.size());
  if (!s) {
    refuse(s.message());
    return true;
  }
  return send_all(fd_, encode(b_.cycle(*s)), kSendTimeoutMs);
}

std::string Connection::serve(const std::atomic<bool> &stop) {
  auto last = std::chrono::steady_clock::now();
  bool said_silent = false;
  char buf[16384];
  while (!stop && bb_.alive()) {
    pollfd p{fd_, POLLIN, 0};
    int r = poll(&p, 1, kPollMs);
    if (r < 0 && errno != EINTR)
      return std::string("poll: ") + std::strerror(errno);
    if (r <= 0) {
      if (!said_silent && std::chrono::steady_clock::now() - last > kSilent) {
        said_silent = true;
        std::fprintf(stderr, "fb-lola: no packet from %s for 1 s (still connected)\n",
                     o_.socket.c_str());
      }
      continue;
    }
    ssize_t n = recv(fd_, buf, sizeof buf, 0);
    if (n == 0)
      return "the server closed the connection";
    if (n < 0) {
      if (errno == EINTR || errno == EAGAIN)
        continue;
      return std::strerror(errno);
    }
    last = std::chrono::steady_clock::now();
    said_silent = false;
    if (framer_.feed(buf, std::size_t(n), mono_ns()))
      refuse("a truncated packet (its bytes stopped coming)");
    std::string_view packet;
    std::string why;
    for (;;) {
      auto got = framer_.next(packet, why);
      if (got == Framer::Next::more)
        break;
      if (got == Framer::Next::bad)
        refuse(why);
      else if (!take(packet))
        return "the server does not take the commands (not reading, or gone)";
    }
  }
  return "";
}

} // namespace

int run_client(Blackboard &bb, const ClientOptions &o, const std::atomic<bool> &stop) {
  auto backend = Backend::make(bb, o.backend);
  if (!backend) {
    std::fprintf(stderr, "fb-lola: %s\n", backend.message().c_str());
    return backend.code() == Errc::no_daemon ? 4 : 1;
  }
  bool ever = false, said_waiting = false;
  while (!stop) {
    if (auto st = bb.alive(); !st) {
      std::fprintf(stderr, "fb-lola: %s\n", st.message().c_str());
      return 4;
    }
    auto fd = connect_to(o.socket);
    if (!fd) {
      if (fd.code() != Errc::not_found) {
        std::fprintf(stderr, "fb-lola: %s\n", fd.message().c_str());
        return 1;
      }
      if (!said_waiting)
        std::fprintf(stderr, "fb-lola: waiting for LoLA at %s\n", o.socket.c_str());
      said_waiting = true;
      (void)bb.wait_gone(after(100ms)); // gone: the next alive() says so
      continue;
    }
    if (ever)
      backend->reconnected();
    ever = true, said_waiting = false;
    std::fprintf(stderr, "fb-lola: connected to LoLA at %s\n", o.socket.c_str());
    backend->connected(true);
    std::string why = Connection(bb, *backend, o, *fd).serve(stop);
    close(*fd);
    if (!why.empty()) // said before LoLA/connected turns false: a reader of it finds the line
      std::fprintf(stderr, "fb-lola: lost LoLA at %s (%s); connecting again\n", o.socket.c_str(),
                   why.c_str());
    backend->connected(false);
  }
  return 0;
}

} // namespace fb::nao::lola

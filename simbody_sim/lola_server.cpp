#include "lola_server.hpp"

#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include "fb/nao/lola_socket.hpp"
#include "fb/os.hpp"
#include "fb/types.hpp"

namespace fb::sim {

namespace {
constexpr int kSendTimeoutMs = 12; // a client that has not read for a cycle is dropped
} // namespace

Result<std::unique_ptr<LolaServer>> LolaServer::open(const std::string &path) {
  auto fd = nao::lola::listen_at(path);
  if (!fd)
    return fd.error();
  return std::unique_ptr<LolaServer>(new LolaServer(path, *fd));
}

LolaServer::~LolaServer() {
  // The path first: a client that sees its connection end finds no server to connect to again.
  close(listen_);
  unlink(path_.c_str());
  if (client_ >= 0)
    close(client_);
}

bool LolaServer::accept(int wait_ms) {
  for (;;) {
    if (wait_ms > 0 && client_ < 0) {
      pollfd p{listen_, POLLIN, 0};
      if (poll(&p, 1, wait_ms) <= 0)
        return false;
    }
    int fd = accept4(listen_, nullptr, nullptr, SOCK_CLOEXEC | SOCK_NONBLOCK);
    if (fd < 0)
      return client_ >= 0;
    if (client_ >= 0) {
      std::fprintf(stderr, "fb-sim: LoLA at %s: a second client refused (one at a time)\n",
                   path_.c_str());
      close(fd);
      continue;
    }
    client_ = fd;
    framer_ = {};
    ++clients;
    std::fprintf(stderr, "fb-sim: LoLA at %s: a client connected\n", path_.c_str());
    wait_ms = 0;
  }
}

void LolaServer::drop(const char *why) {
  std::fprintf(stderr, "fb-sim: LoLA at %s: the client is gone (%s)\n", path_.c_str(), why);
  close(client_);
  client_ = -1;
}

void LolaServer::refuse(const std::string &why) {
  ++rejected;
  if (logged_.size() < 16 && logged_.insert(why).second)
    std::fprintf(stderr, "fb-sim: LoLA at %s: refused a packet: %s\n", path_.c_str(),
                 printable(why).c_str());
}

void LolaServer::send(const nao::lola::Sensors &s) {
  accept();
  if (client_ < 0)
    return;
  if (nao::lola::send_all(client_, nao::lola::encode(s), kSendTimeoutMs))
    ++sent;
  else
    drop("it does not read its sensors");
}

std::optional<nao::lola::Commands> LolaServer::receive(int wait_ms) {
  std::optional<nao::lola::Commands> got;
  auto end = std::chrono::steady_clock::now() + std::chrono::milliseconds(wait_ms);
  while (client_ >= 0) {
    char buf[16384];
    ssize_t n = recv(client_, buf, sizeof buf, MSG_DONTWAIT);
    if (n == 0 || (n < 0 && errno != EAGAIN && errno != EINTR)) {
      drop(n == 0 ? "it closed the connection" : std::strerror(errno));
      break;
    }
    if (n > 0) {
      if (framer_.feed(buf, std::size_t(n), mono_ns()))
        refuse("a truncated packet (its bytes stopped coming)");
      std::string_view packet;
      std::string why;
      for (auto next = framer_.next(packet, why); next != nao::lola::Framer::Next::more;
           next = framer_.next(packet, why)) {
        if (next == nao::lola::Framer::Next::bad) {
          refuse(why);
        } else if (auto c = nao::lola::decode_commands(packet.data(), packet.size())) {
          got = *c;
        } else {
          refuse(c.message());
        }
      }
      continue; // more may be there
    }
    auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
                    end - std::chrono::steady_clock::now())
                    .count();
    if (got || left <= 0)
      break;
    pollfd p{client_, POLLIN, 0};
    poll(&p, 1, int(left));
  }
  return got;
}

} // namespace fb::sim

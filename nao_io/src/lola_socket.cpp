#include "fb/nao/lola_socket.hpp"

#include <cerrno>
#include <cstring>
#include <fcntl.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

namespace fb::nao::lola {

namespace {

Result<sockaddr_un> address(const std::string &path) {
  sockaddr_un a{};
  a.sun_family = AF_UNIX;
  if (path.empty() || path.size() >= sizeof a.sun_path)
    return Error{Errc::invalid_argument, "bad LoLA socket path '" + path + "': expected 1 to " +
                                             std::to_string(sizeof a.sun_path - 1) + " bytes"};
  std::memcpy(a.sun_path, path.c_str(), path.size() + 1);
  return a;
}

Error sys_error(const std::string &what) {
  return {Errc::system, what + ": " + std::strerror(errno)};
}

} // namespace

Result<int> connect_to(const std::string &path) {
  auto a = address(path);
  if (!a)
    return a.error();
  int fd = socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0)
    return sys_error("socket");
  if (connect(fd, reinterpret_cast<const sockaddr *>(&*a), sizeof *a) == 0)
    return fd;
  int e = errno;
  close(fd);
  errno = e;
  if (e == ENOENT || e == ECONNREFUSED)
    return Error{Errc::not_found, "no LoLA at " + path + " (" + std::strerror(e) + ")"};
  return sys_error("cannot connect to LoLA at " + path);
}

Result<int> listen_at(const std::string &path) {
  auto a = address(path);
  if (!a)
    return a.error();
  struct stat st {};
  if (lstat(path.c_str(), &st) == 0) {
    if (!S_ISSOCK(st.st_mode))
      return Error{Errc::invalid_argument,
                   path + " exists and is not a socket (expected a free path for LoLA's socket)"};
    if (auto live = connect_to(path)) {
      close(*live);
      return Error{Errc::refused, "another LoLA server is listening at " + path};
    }
    unlink(path.c_str()); // a dead server's socket file
  }
  int fd = socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
  if (fd < 0)
    return sys_error("socket");
  if (bind(fd, reinterpret_cast<const sockaddr *>(&*a), sizeof *a) != 0 || listen(fd, 4) != 0) {
    auto err = sys_error("cannot serve LoLA at " + path);
    close(fd);
    return err;
  }
  return fd;
}

bool send_all(int fd, const std::vector<char> &data, int timeout_ms) {
  std::size_t done = 0;
  while (done < data.size()) {
    // MSG_NOSIGNAL: a peer gone is an EPIPE here, not a SIGPIPE that ends the process.
    ssize_t n = send(fd, data.data() + done, data.size() - done, MSG_NOSIGNAL | MSG_DONTWAIT);
    if (n > 0) {
      done += std::size_t(n);
      continue;
    }
    if (n < 0 && errno == EINTR)
      continue;
    if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) {
      pollfd p{fd, POLLOUT, 0};
      if (poll(&p, 1, timeout_ms) > 0 && !(p.revents & (POLLERR | POLLHUP)))
        continue;
    }
    return false;
  }
  return true;
}

} // namespace fb::nao::lola

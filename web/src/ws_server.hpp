// fb-web's transport: HTTP and WebSocket on one port (the page), WebSocket on another (Foxglove),
// one asio thread, websocketpp (Debian's). This header is plain C++17 and knows nothing of the
// blackboard, because websocketpp 0.8 compiles only as C++17: ws_server.cpp is the only file
// that includes it, and the rest of fb-web (C++20) talks to it through this.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>

namespace fb::web {

using ConnId = std::uint64_t;
enum class Endpoint { page, foxglove };

struct HttpReply {
  int status = 404;
  std::string content_type = "text/plain; charset=utf-8";
  std::string body;
};

struct Handlers {
  // GET path (query string included) on the page's port, with the request's Host header.
  std::function<HttpReply(const std::string &path, const std::string &host)> http;
  // Whether to take a WebSocket handshake; why: the refusal, logged and answered with 403.
  std::function<bool(Endpoint, const std::string &path, const std::string &origin,
                     const std::string &host, std::string &why)>
      accept;
  // A connection taken: path is its request's (query string included).
  std::function<void(Endpoint, ConnId, const std::string &path)> open;
  std::function<void(ConnId, bool binary, const std::string &payload)> message;
  std::function<void(ConnId)> close;
};

class WsServer {
public:
  // Largest message a client may send (a steering command, a published value).
  static constexpr std::size_t kMaxIncoming = 64 * 1024;

  explicit WsServer(Handlers h);
  ~WsServer();
  WsServer(const WsServer &) = delete;
  WsServer &operator=(const WsServer &) = delete;

  // port 0: any free one (port() says which). False with err naming the address.
  bool listen(Endpoint e, const std::string &bind, int port, std::string &err);
  int port(Endpoint e) const;
  // All of these run on the server's thread, or are posted to it from another.
  void send(ConnId c, bool binary, const std::string &payload);
  std::size_t buffered(ConnId c) const;
  void close(ConnId c, const std::string &reason);
  void post(std::function<void()> f);
  void after(int ms, std::function<void()> f);
  // Serves until stop() (from any thread).
  void run();
  void stop();

private:
  void stop_when_closed(int tries);
  struct Impl;
  std::unique_ptr<Impl> d_;
};

} // namespace fb::web

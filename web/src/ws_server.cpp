// websocketpp on standalone asio, both endpoints on one io_context: see ws_server.hpp. Every
// handler catches what it could throw (nothing a client sends may end the process), sends use
// the error_code overloads, and a connection's messages are capped at kMaxIncoming.
#define ASIO_STANDALONE
#include "ws_server.hpp"

#include <cstdio>
#include <map>
#include <websocketpp/config/asio_no_tls.hpp>
#include <websocketpp/server.hpp>

namespace fb::web {

namespace {
using Ws = websocketpp::server<websocketpp::config::asio>;
using Hdl = websocketpp::connection_hdl;
} // namespace

struct WsServer::Impl {
  Handlers h;
  asio::io_context io;
  Ws page, fox;
  std::map<ConnId, Hdl> conns;
  std::map<Hdl, ConnId, std::owner_less<Hdl>> ids;
  std::map<ConnId, Ws *> of;
  ConnId next = 1;
  int ports[2] = {0, 0};
  bool listening[2] = {false, false};

  Ws &ep(Endpoint e) { return e == Endpoint::page ? page : fox; }

  void setup(Ws &s, Endpoint e) {
    s.clear_access_channels(websocketpp::log::alevel::all);
    s.clear_error_channels(websocketpp::log::elevel::all);
    s.init_asio(&io);
    s.set_reuse_addr(true);
    s.set_max_message_size(kMaxIncoming);
    s.set_max_http_body_size(kMaxIncoming);
    s.set_validate_handler([this, &s, e](const Hdl &hdl) { return validate(s, e, hdl); });
    s.set_open_handler([this, &s, e](const Hdl &hdl) {
      ConnId id = next++;
      conns[id] = hdl, ids[hdl] = id, of[id] = &s;
      guard([&] { h.open(e, id, s.get_con_from_hdl(hdl)->get_resource()); });
    });
    auto gone = [this](const Hdl &hdl) {
      auto it = ids.find(hdl);
      if (it == ids.end())
        return;
      ConnId id = it->second;
      ids.erase(it), conns.erase(id), of.erase(id);
      guard([&] { h.close(id); });
    };
    s.set_close_handler(gone);
    s.set_fail_handler(gone);
    s.set_message_handler([this](const Hdl &hdl, const Ws::message_ptr &m) {
      auto it = ids.find(hdl);
      if (it == ids.end())
        return;
      bool bin = m->get_opcode() == websocketpp::frame::opcode::binary;
      guard([&] { h.message(it->second, bin, m->get_payload()); });
    });
    if (e == Endpoint::page)
      s.set_http_handler([this, &s](const Hdl &hdl) { http(s, hdl); });
  }

  bool validate(Ws &s, Endpoint e, const Hdl &hdl) {
    bool ok = false;
    guard([&] {
      auto c = s.get_con_from_hdl(hdl);
      std::string why;
      ok = h.accept(e, c->get_resource(), c->get_request_header("Origin"),
                    c->get_request_header("Host"), why);
      if (ok && e == Endpoint::foxglove) {
        ok = false;
        for (auto &p : c->get_requested_subprotocols())
          ok |= p == "foxglove.websocket.v1";
        if (ok)
          c->select_subprotocol("foxglove.websocket.v1");
        else
          why = "the Foxglove endpoint speaks only the subprotocol foxglove.websocket.v1";
      }
      if (!ok) {
        std::fprintf(stderr, "fb-web: refused a WebSocket from %s: %s\n",
                     c->get_remote_endpoint().c_str(), why.c_str());
        c->set_status(websocketpp::http::status_code::forbidden);
        c->set_body(why + "\n");
      }
    });
    return ok;
  }

  void http(Ws &s, const Hdl &hdl) {
    guard([&] {
      auto c = s.get_con_from_hdl(hdl);
      if (c->get_request().get_method() != "GET") {
        c->set_status(websocketpp::http::status_code::method_not_allowed);
        c->set_body("fb-web serves GET only\n");
        return;
      }
      HttpReply r = h.http(c->get_resource(), c->get_request_header("Host"));
      c->set_status(websocketpp::http::status_code::value(r.status));
      c->append_header("Content-Type", r.content_type);
      c->append_header("Cache-Control", "no-store");
      c->append_header("X-Content-Type-Options", "nosniff");
      // The page's script is its own file: no inline script runs, so a value that reaches the
      // page as markup (a hostile contract) cannot run as code in the page's origin.
      c->append_header("Content-Security-Policy",
                       "default-src 'none'; script-src 'self'; style-src 'self' 'unsafe-inline'; "
                       "img-src 'self' blob: data:; connect-src 'self'; base-uri 'none'; "
                       "form-action 'none'; frame-ancestors 'none'");
      c->set_body(r.body);
    });
  }

  template <class F> static void guard(F &&f) {
    try {
      f();
    } catch (const std::exception &x) {
      std::fprintf(stderr, "fb-web: %s\n", x.what());
    } catch (...) {
      std::fprintf(stderr, "fb-web: unknown error in a connection handler\n");
    }
  }
};

WsServer::WsServer(Handlers h) : d_(std::make_unique<Impl>()) {
  d_->h = std::move(h);
  d_->setup(d_->page, Endpoint::page);
  d_->setup(d_->fox, Endpoint::foxglove);
}

WsServer::~WsServer() = default;

bool WsServer::listen(Endpoint e, const std::string &bind, int port, std::string &err) {
  std::error_code ec;
  auto addr = asio::ip::make_address(bind, ec);
  if (ec) {
    err = "bad --bind address '" + bind + "': expected an IPv4 or IPv6 address";
    return false;
  }
  Ws &s = d_->ep(e);
  s.listen(asio::ip::tcp::endpoint(addr, std::uint16_t(port)), ec);
  if (!ec)
    s.start_accept(ec);
  if (ec) {
    err = "cannot listen on " + bind + ":" + std::to_string(port) + ": " + ec.message();
    return false;
  }
  auto local = s.get_local_endpoint(ec);
  d_->ports[int(e)] = ec ? port : local.port();
  d_->listening[int(e)] = true;
  return true;
}

int WsServer::port(Endpoint e) const {
  return d_->ports[int(e)];
}

void WsServer::send(ConnId c, bool binary, const std::string &payload) {
  auto it = d_->conns.find(c);
  if (it == d_->conns.end())
    return;
  std::error_code ec;
  d_->of[c]->send(it->second, payload,
                  binary ? websocketpp::frame::opcode::binary : websocketpp::frame::opcode::text,
                  ec);
}

std::size_t WsServer::buffered(ConnId c) const {
  auto it = d_->conns.find(c);
  if (it == d_->conns.end())
    return 0;
  std::error_code ec;
  auto con = d_->of.at(c)->get_con_from_hdl(it->second, ec);
  return ec ? 0 : con->get_buffered_amount();
}

void WsServer::close(ConnId c, const std::string &reason) {
  auto it = d_->conns.find(c);
  if (it == d_->conns.end())
    return;
  std::error_code ec;
  d_->of[c]->close(it->second, websocketpp::close::status::going_away, reason, ec);
}

void WsServer::post(std::function<void()> f) {
  asio::post(d_->io, [f = std::move(f)] { Impl::guard(f); });
}

void WsServer::after(int ms, std::function<void()> f) {
  auto t = std::make_shared<asio::steady_timer>(d_->io, std::chrono::milliseconds(ms));
  t->async_wait([t, f = std::move(f)](const std::error_code &ec) {
    if (!ec)
      Impl::guard(f);
  });
}

void WsServer::run() {
  auto work = asio::make_work_guard(d_->io);
  d_->io.run();
}

void WsServer::stop() {
  asio::post(d_->io, [this] {
    std::error_code ec;
    for (int e = 0; e < 2; ++e)
      if (d_->listening[e])
        d_->ep(Endpoint(e)).stop_listening(ec);
    for (auto &[id, hdl] : std::map<ConnId, Hdl>(d_->conns))
      d_->of[id]->close(hdl, websocketpp::close::status::going_away, "fb-web stops", ec);
    stop_when_closed(40); // the close frames go out first: 200 ms at most, none if no client
  });
}

void WsServer::stop_when_closed(int tries) {
  if (d_->conns.empty() || tries <= 0)
    return d_->io.stop();
  after(5, [this, tries] { stop_when_closed(tries - 1); });
}

} // namespace fb::web

// fb-web's server logic: sessions on connections, the per-client rate cap and back-pressure, the
// steering thread. A client is flushed when the hub changed and its last update is at least
// 1/var_hz old; a client whose socket has more than kMaxBuffered unsent bytes is skipped until it
// drained (it then gets the newest values, never a backlog), so no client can slow another or
// the blackboard.
#include "fb/web.hpp"

#include <arpa/inet.h>
#include <sys/random.h>
#include <unistd.h>

#include <cctype>
#include <condition_variable>
#include <cstdio>
#include <deque>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <thread>

#include "components.hpp"
#include "fb/blackboard.hpp"
#include "fb/logging.hpp"
#include "foxglove.hpp"
#include "page.hpp"
#include "ws_server.hpp"

namespace fb::web {

extern const char kIndexHtml[];
extern const char kAppJs[];

namespace {

constexpr std::size_t kMaxBuffered = 1 << 20;
constexpr int kRetryMs = 20;

struct Job {
  ConnId conn;
  std::uint32_t id;
  std::string command;
  bool steers; // the client gave the token (or none is needed): --allow-write applies
};

// A browser's Host must name this machine: an address, localhost or its host name. A site that
// re-binds its own name to this machine's address (DNS rebinding) would otherwise pass as the
// same origin and read the page, or steer through it.
bool host_ok(const std::string &host, std::string &why) {
  std::string name = host;
  if (!name.empty() && name[0] == '[') // [v6]:port
    name = name.substr(1, name.find(']') == std::string::npos ? 0 : name.find(']') - 1);
  else if (auto colon = name.rfind(':'); colon != std::string::npos)
    name = name.substr(0, colon);
  for (auto &c : name)
    c = char(std::tolower(static_cast<unsigned char>(c)));
  char self[256] = {};
  gethostname(self, sizeof self - 1);
  std::string me = self;
  in6_addr a6{};
  in_addr a4{};
  if (name.empty() || name == "localhost" || name == me || name == me + ".local" ||
      inet_pton(AF_INET, name.c_str(), &a4) == 1 || inet_pton(AF_INET6, name.c_str(), &a6) == 1)
    return true;
  why = "host '" + host + "' is not this machine's address or name";
  return false;
}

class Server {
public:
  Server(const Config &c, Blackboard bb)
      : cfg_(c), hub_(std::move(bb), HubConfig{c.image_hz, c.quality, "Camera/image"}),
        ws_(handlers()) {}

  int run(const std::atomic<bool> &stop);
  int port(Endpoint e) const { return ws_.port(e); }

private:
  struct Client : Out {
    Server *s = nullptr;
    ConnId id = 0;
    std::unique_ptr<PageSession> page;
    std::unique_ptr<fox::Session> fox;
    double last_ms = -1e18;
    bool timer = false;
    bool steers = false;
    void text(std::string m) override { s->ws_.send(id, false, m); }
    void binary(std::string m) override { s->ws_.send(id, true, m); }
    void steer(std::uint32_t call, std::string command) override {
      s->enqueue({id, call, std::move(command), steers});
    }
  };

  Handlers handlers();
  HttpReply http(const std::string &path, const std::string &host);
  bool accept(Endpoint e, const std::string &path, const std::string &origin,
              const std::string &host, std::string &why) const;
  void open(Endpoint e, ConnId id, const std::string &path);
  void message(ConnId id, bool binary, const std::string &payload);
  void flush_all();
  void flush(ConnId id);
  void enqueue(Job j);
  void steer_loop();
  void watch(const std::atomic<bool> &stop);

  Config cfg_;
  Hub hub_;
  WsServer ws_;
  fox::Channels channels_;
  std::map<ConnId, std::unique_ptr<Client>> clients_;
  std::atomic<bool> flush_posted_{false}, gone_{false}, done_{false};
  std::mutex jm_;
  std::condition_variable jcv_;
  std::deque<Job> jobs_;
};

Handlers Server::handlers() {
  Handlers h;
  h.http = [this](const std::string &p, const std::string &host) { return http(p, host); };
  h.accept = [this](Endpoint e, const std::string &p, const std::string &o, const std::string &ho,
                    std::string &why) { return accept(e, p, o, ho, why); };
  h.open = [this](Endpoint e, ConnId id, const std::string &p) { open(e, id, p); };
  h.message = [this](ConnId id, bool b, const std::string &p) { message(id, b, p); };
  h.close = [this](ConnId id) { clients_.erase(id); };
  return h;
}

HttpReply Server::http(const std::string &path, const std::string &host) {
  std::string why;
  if (!host_ok(host, why))
    return {403, "text/plain; charset=utf-8", "fb-web: " + why + "\n"};
  std::string p = path.substr(0, path.find('?'));
  if (p == "/" || p == "/index.html")
    return {200, "text/html; charset=utf-8", kIndexHtml};
  if (p == "/app.js")
    return {200, "text/javascript; charset=utf-8", kAppJs};
  if (p == "/api/components")
    return {200, "application/json", hub_.components().first};
  return {404, "text/plain; charset=utf-8",
          "fb-web: no page '" + p + "' (the monitor is at /, its live feed at /ws)\n"};
}

// Both sockets reach the robot (the page's steers what --allow-write names, Foxglove's reads
// every topic and calls fb/steer), so a page of another site that the user's browser opens must
// reach neither (cross-site WebSocket hijacking): a browser's Origin must be the page's own or
// one named by --allow-origin, and its Host this machine (DNS rebinding). Clients that are no
// browser send no Origin; off loopback, the token guards their steering (open()).
bool Server::accept(Endpoint e, const std::string &path, const std::string &origin,
                    const std::string &host, std::string &why) const {
  if (e == Endpoint::page && path.substr(0, path.find('?')) != "/ws") {
    why = "no WebSocket at '" + path + "' (the page's is /ws)";
    return false;
  }
  if (origin.empty())
    return true;
  if (!host_ok(host, why))
    return false;
  std::string name = host.substr(0, host[0] == '[' ? host.find(']') + 1 : host.rfind(':'));
  std::string page = "http://" + name + ":" + std::to_string(ws_.port(Endpoint::page));
  if (origin == page || (e == Endpoint::page && origin == "http://" + host))
    return true;
  for (auto &o : cfg_.allow_origins)
    if (origin == o)
      return true;
  why = "origin '" + origin + "' is not this server's page (" + page +
        "; fb-web --allow-origin ORIGIN admits another)";
  return false;
}

// 128 bits from the kernel, as hex.
std::string random_token() {
  unsigned char b[16] = {};
  if (getrandom(b, sizeof b, 0) != ssize_t(sizeof b))
    throw std::runtime_error("fb-web: no random bytes for a token");
  std::string t;
  for (unsigned char x : b) {
    t += "0123456789abcdef"[x >> 4];
    t += "0123456789abcdef"[x & 15];
  }
  return t;
}

// The value of key in a request path's query string ("" if absent).
std::string query_value(const std::string &path, const std::string &key) {
  auto q = path.find('?');
  for (std::size_t at = q; at != std::string::npos && at + 1 < path.size();) {
    std::size_t from = at + 1, next = path.find('&', from);
    std::string kv = path.substr(from, next == std::string::npos ? std::string::npos : next - from);
    if (kv.rfind(key + "=", 0) == 0)
      return kv.substr(key.size() + 1);
    at = next;
  }
  return {};
}

void Server::open(Endpoint e, ConnId id, const std::string &path) {
  auto c = std::make_unique<Client>();
  c->s = this, c->id = id;
  // Without the token a client watches and steers nothing: its allow list is empty.
  const std::vector<std::string> none;
  c->steers = cfg_.token.empty() || query_value(path, "token") == cfg_.token;
  const auto &allow = c->steers ? cfg_.allow : none;
  if (e == Endpoint::page) {
    c->page = std::make_unique<PageSession>(hub_, allow, cfg_.bb_name, cfg_.var_hz);
    c->page->open(*c);
  } else {
    c->fox = std::make_unique<fox::Session>(hub_, channels_, allow, cfg_.bb_name, "Camera/image");
    c->fox->open(*c);
  }
  clients_[id] = std::move(c);
  flush(id);
}

void Server::message(ConnId id, bool binary, const std::string &payload) {
  auto it = clients_.find(id);
  if (it == clients_.end())
    return;
  Client &c = *it->second;
  if (c.page) {
    if (binary)
      return c.text(PageSession::reply(0, false, 1, "the page's socket takes JSON text"));
    c.page->on_text(payload, c);
    return flush(id); // a camera switched on gets its frame now
  }
  if (binary)
    c.fox->on_binary(payload, c);
  else
    c.fox->on_text(payload, c);
}

void Server::flush_all() {
  flush_posted_ = false;
  if (gone_) {
    ws_.stop();
    return;
  }
  for (auto &[id, c] : clients_)
    flush(id);
}

void Server::flush(ConnId id) {
  auto it = clients_.find(id);
  if (it == clients_.end())
    return;
  Client &c = *it->second;
  double now = wall_ms(), gap = 1000.0 / cfg_.var_hz;
  int wait = 0;
  if (now - c.last_ms < gap)
    wait = int(gap - (now - c.last_ms)) + 1;
  else if (ws_.buffered(id) > kMaxBuffered)
    wait = kRetryMs; // a slow client: skip, then send the newest
  if (wait) {
    if (!c.timer) {
      c.timer = true;
      ws_.after(wait, [this, id] {
        if (auto i = clients_.find(id); i != clients_.end()) {
          i->second->timer = false;
          flush(id);
        }
      });
    }
    return;
  }
  c.last_ms = now;
  if (c.page)
    c.page->flush(c);
  else
    c.fox->flush(c);
}

void Server::enqueue(Job j) {
  std::lock_guard lk(jm_);
  if (jobs_.size() >= 64) { // a client flooding commands gets refusals, not a queue
    ConnId conn = j.conn;
    std::uint32_t call = j.id;
    ws_.post([this, conn, call] {
      if (auto it = clients_.find(conn); it != clients_.end() && it->second->page)
        it->second->text(PageSession::reply(call, false, 3, "too many commands queued"));
    });
    return;
  }
  jobs_.push_back(std::move(j));
  jcv_.notify_one();
}

void Server::steer_loop() {
  for (;;) {
    Job j;
    {
      std::unique_lock lk(jm_);
      jcv_.wait(lk, [&] { return done_ || !jobs_.empty(); });
      if (done_)
        return;
      j = std::move(jobs_.front());
      jobs_.pop_front();
    }
    const std::vector<std::string> none;
    Reply r = steer(hub_.bb(), j.steers ? cfg_.allow : none, cfg_.bb_name, j.command);
    if (!r.ok) // the client's text, escaped: it reaches terminals and the blackboard's log
      log::warn("refused {}: {}", printable(j.command), printable(r.message));
    ws_.post([this, j, r] {
      auto it = clients_.find(j.conn);
      if (it == clients_.end())
        return;
      Client &c = *it->second;
      if (c.page)
        return c.text(PageSession::reply(j.id, r.ok, r.code, r.message));
      nlohmann::json rep = {{"ok", r.ok}, {"code", r.code}, {"message", r.message}};
      c.binary(fox::Session::response(
          j.id, rep.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace)));
    });
  }
}

// The stop flag and the blackboard's life, every 100 ms.
void Server::watch(const std::atomic<bool> &stop) {
  if (stop || !hub_.alive())
    return ws_.stop();
  ws_.after(100, [this, &stop] { watch(stop); });
}

int Server::run(const std::atomic<bool> &stop) {
  std::string err;
  if (!ws_.listen(Endpoint::page, cfg_.bind, cfg_.port, err) ||
      (cfg_.foxglove_port >= 0 &&
       !ws_.listen(Endpoint::foxglove, cfg_.bind, cfg_.foxglove_port, err))) {
    std::fprintf(stderr, "fb-web: %s\n", err.c_str());
    return kNoListen;
  }
  std::string fox = cfg_.foxglove_port >= 0 ? ", Foxglove ws://" + cfg_.bind + ":" +
                                                  std::to_string(ws_.port(Endpoint::foxglove))
                                            : "";
  std::string allow;
  for (auto &a : cfg_.allow)
    allow += " " + a;
  // Beyond loopback anyone on the network can connect: steering then needs a secret the start
  // line hands to the operator (as Jupyter does).
  bool loopback = cfg_.bind.rfind("127.", 0) == 0 || cfg_.bind == "::1" || cfg_.bind == "localhost";
  if (cfg_.token.empty() && !loopback && !cfg_.allow.empty())
    cfg_.token = random_token();
  std::string query = cfg_.token.empty() ? "" : "?token=" + cfg_.token;
  if (!fox.empty() && !query.empty())
    fox += "/" + query;
  std::fprintf(stderr, "fb-web: http://%s:%d/%s on blackboard '%s'%s; allow-write%s\n",
               cfg_.bind.c_str(), ws_.port(Endpoint::page), query.c_str(), cfg_.bb_name.c_str(),
               fox.c_str(), allow.empty() ? " (none: read-only)" : allow.c_str());
  log::attach(hub_.bb()); // its refusals go into the blackboard's log too (fbctl log)
  hub_.start([this] {
    if (!hub_.alive())
      gone_ = true;
    if (!flush_posted_.exchange(true))
      ws_.post([this] { flush_all(); });
  });
  std::thread steering([this] { steer_loop(); });
  watch(stop);
  ws_.run();
  {
    std::lock_guard lk(jm_);
    done_ = true;
  }
  jcv_.notify_all();
  steering.join();
  clients_.clear();
  hub_.stop();
  log::detach();
  if (auto st = hub_.alive(); !st) {
    std::fprintf(stderr, "fb-web: %s\n", st.message().c_str());
    return kGone;
  }
  return kStopped;
}

} // namespace

int run(const Config &first, const std::atomic<bool> &stop) {
  Config c = first;
  auto bb = Blackboard::attach(c.bb_name, "fb-web");
  if (!bb) {
    std::fprintf(stderr, "fb-web: %s\n", bb.message().c_str());
    return kGone;
  }
  // fbd gone: the same page and Foxglove ports on the next fbd of the name (the page and
  // Foxglove reconnect by themselves), until a signal.
  for (;;) {
    {
      Server s(c, std::move(*bb));
      int rc = s.run(stop);
      if (rc != kGone || stop)
        return rc;
      c.port = s.port(Endpoint::page);
      if (c.foxglove_port >= 0)
        c.foxglove_port = s.port(Endpoint::foxglove);
    }
    std::fprintf(stderr, "fb-web: waiting for an fbd of '%s' to come back\n", c.bb_name.c_str());
    bb = Blackboard::attach_when_up(c.bb_name, "fb-web", stop);
    if (!bb)
      return stop ? 0 : kGone;
    std::fprintf(stderr, "fb-web: fbd of '%s' is back\n", c.bb_name.c_str());
  }
}

} // namespace fb::web

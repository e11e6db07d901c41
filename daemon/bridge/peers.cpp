// The registry, peers and this bridge: components go out when they change (fb_component), peers
// are watched through their fb_bridge liveliness (Bridge/peers, Bridge/peers_alive), and this
// bridge's own counters go out once a second or when they change.
#include <chrono>
#include <cstdio>
#include <unistd.h>

#include "bridge.hpp"
#include "fb/activation.hpp"
#include "fb/logging.hpp"

namespace fb::bridge {

namespace {

// Only changes go out: a fingerprint of what a reader would see.
std::string fingerprint(const ComponentSample &s) {
  std::string fp = std::to_string(int(s.state)) + "|" + std::to_string(s.pid) + "|" +
                   std::to_string(s.alive) + "|" + std::to_string(s.freq_hz) + "|" +
                   std::to_string(s.activations) + "|" + s.contract;
  for (auto &h : s.holders)
    fp += "|" + h.first;
  for (auto &a : s.actuators)
    fp += "|" + a;
  return fp;
}

} // namespace

void Bridge::publish_components() {
  if (cfg_.publish.empty())
    return;
  std::set<std::string> now;
  for (auto &c : components(bb_)) {
    now.insert(c.name);
    ComponentSample s;
    s.blackboard = cfg_.bb_name;
    s.name = c.name;
    s.origin = origin_;
    s.state = c.state;
    s.pid = c.pid;
    s.alive = c.alive;
    s.freq_hz = c.freq_hz;
    s.activations = c.activations;
    s.actuators = c.actuators;
    for (auto &h : c.holders)
      s.holders.emplace_back(h.name, h.component);
    if (auto h = bb_.find(c.name + "/contract"))
      if (auto v = bb_.view(*h))
        s.contract.assign(reinterpret_cast<const char *>(v->data().data()), v->data().size());
    std::string fp = fingerprint(s);
    if (comp_fp_[c.name] == fp)
      continue;
    comp_fp_[c.name] = fp;
    net_.publish_component(s);
  }
  for (auto it = comp_fp_.begin(); it != comp_fp_.end();) {
    if (now.count(it->first)) {
      ++it;
      continue;
    }
    net_.retire_component(cfg_.bb_name, it->first);
    it = comp_fp_.erase(it);
  }
  components_ = std::uint32_t(comp_fp_.size());
}

void Bridge::publish_info() {
  info_.published = published_;
  info_.received = received_;
  info_.rejected = rejected_;
  info_.components = components_;
  net_.publish_bridge(info_);
  (void)bb_.write(h_published_, std::int64_t(published_)); // a counter; fbd gone: the loop ends
  last_counters_ = std::make_tuple(info_.published, info_.received, info_.rejected, components_);
}

void Bridge::watch_peers() {
  std::map<std::string, bool> alive; // blackboard -> any of its bridges alive
  bool newcomer = false;
  std::set<std::string> seen;
  for (auto &p : net_.peers()) {
    if (p.origin == origin_)
      continue;
    seen.insert(p.origin);
    alive[p.blackboard] |= p.alive;
    auto it = peer_alive_.find(p.origin);
    if (it == peer_alive_.end() || it->second != p.alive) {
      newcomer |= p.alive;
      log::info("peer {} (blackboard {}) {}", printable(p.origin), printable(p.blackboard),
                p.alive ? "joined" : "lost"); // the network's names, escaped
      peer_alive_[p.origin] = p.alive;
    }
  }
  // What the reader forgot (30 s after a peer's writers went) is forgotten here too: the table is
  // never larger than the reader's.
  for (auto it = peer_alive_.begin(); it != peer_alive_.end();)
    it = seen.count(it->first) ? std::next(it) : peer_alive_.erase(it);
  std::string peers;
  std::int64_t up = 0;
  for (auto &[bbn, a] : alive) {
    peers += (peers.empty() ? "" : ",") + bbn + ":" + (a ? "alive" : "lost");
    up += a;
  }
  if (peers.size() > kMaxStringLen)
    peers = peers.substr(0, kMaxStringLen);
  if (peers != last_peers_) {
    (void)bb_.write(h_peers_, peers);    // for people; fbd gone: the loop ends
    (void)bb_.write(h_peers_alive_, up); // for people; fbd gone: the loop ends
    last_peers_ = peers;
  }
  // A peer that (re)joined has missed the streams' last values: send them once.
  if (newcomer) {
    std::lock_guard lk(mu_);
    for (auto &o : outs_)
      if (!o.state)
        publish_locked(o, true);
  }
}

// Samples the transport could not decode count as rejected; one log line a second at most.
void Bridge::count_undecodable() {
  std::string last;
  std::uint64_t n = net_.undecodable(last);
  if (n > bad_counted_) {
    rejected_ += n - bad_counted_;
    bad_counted_ = n;
    (void)bb_.write(h_rejected_, std::int64_t(rejected_)); // a counter; fbd gone: the loop ends
  }
  if (n > bad_logged_ && mono_ns() >= next_bad_log_ns_) {
    std::fprintf(
        stderr,
        "fb-bridge[%s]: rejected %llu sample(s) that did not deserialise or overran a reader's "
        "limit (%llu in all; "
        "last: %s)\n",
        cfg_.bb_name.c_str(), (unsigned long long)(n - bad_logged_), (unsigned long long)n,
        printable(last).c_str());
    bad_logged_ = n;
    next_bad_log_ns_ = mono_ns() + 1'000'000'000;
  }
}

} // namespace fb::bridge

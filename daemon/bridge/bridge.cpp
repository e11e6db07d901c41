// The bridge's life: its Bridge/* variables, the inbound command thread, and the main loop that
// finds new variables, components and peers every 100 ms.
#include "bridge.hpp"

#include "fb/logging.hpp"

#include <chrono>
#include <cstdio>
#include <unistd.h>

namespace fb::bridge {

namespace {
constexpr auto kScanPeriod = std::chrono::milliseconds(100); // new variables, components, peers
constexpr std::int64_t kInfoPeriodNs = 1'000'000'000;        // fb_bridge, at least this often
} // namespace

Bridge::Bridge(Config c, Blackboard bb, Transport &t, std::string origin)
    : cfg_(std::move(c)), bb_(std::move(bb)), net_(t), origin_(std::move(origin)),
      follower_(bb_, out_hooks()) {
  auto decl = [&](const char *n, Type ty) { return bb_.declare(n, ty).value(); };
  h_published_ = decl("Bridge/published", Type::int64);
  h_received_ = decl("Bridge/received", Type::int64);
  h_rejected_ = decl("Bridge/rejected", Type::int64);
  h_peers_ = decl("Bridge/peers", Type::string);
  h_peers_alive_ = decl("Bridge/peers_alive", Type::int64);
  for (Handle h : {h_published_, h_received_, h_rejected_, h_peers_alive_})
    (void)bb_.write(h, std::int64_t(0)); // counters for people; fbd gone: the loop ends
  (void)bb_.write(h_peers_, "");         // counters for people; fbd gone: the loop ends
  info_.started_ns = std::uint64_t(std::chrono::duration_cast<std::chrono::nanoseconds>(
                                       std::chrono::system_clock::now().time_since_epoch())
                                       .count());
  char host[64] = "";
  gethostname(host, sizeof host - 1);
  info_.origin = origin_;
  info_.blackboard = cfg_.bb_name;
  info_.host = host;
  info_.pid = getpid();
  info_.allow_write = cfg_.allow;
  if (!cfg_.subscribe.empty() || cfg_.ros2)
    net_.on_variable([this](const VariableSample &s) {
      // Nothing from the network may end the process: no exception leaves the transport's thread.
      try {
        variable(s);
      } catch (const std::exception &e) {
        reject("'" + s.name + "'", std::string("threw: ") + e.what());
      } catch (...) {
        reject("'" + s.name + "'", "threw");
      }
    });
}

Bridge::~Bridge() {
  stop_ = true;
  follower_.stop();
}

int Bridge::run(const std::atomic<bool> &stop) {
  // What a peer was refused and who joined go into this blackboard's log too (fbctl log).
  log::set_name("fb-bridge[" + cfg_.bb_name + "]");
  log::attach(bb_);
  net_.start();
  std::thread in([this, &stop] { inbound(stop); });
  std::int64_t next_info = 0;
  while (!stop && !dead_) {
    scan();
    publish_components();
    watch_peers();
    count_undecodable();
    auto counters =
        std::make_tuple(published_.load(), received_.load(), rejected_.load(), components_);
    if (mono_ns() >= next_info || counters != last_counters_) {
      publish_info();
      next_info = mono_ns() + kInfoPeriodNs;
    }
    if (auto st = bb_.alive(); !st) { // the library's watcher saw fbd die or shut down
      log::error("{}", st.message());
      dead_ = true;
    }
    dead_ = dead_ || follower_.blackboard_gone();
    std::this_thread::sleep_for(kScanPeriod);
  }
  stop_ = true;
  follower_.stop();
  in.join();
  log::detach();
  net_.withdraw_bridge(info_);
  return dead_ ? 4 : 0;
}

} // namespace fb::bridge

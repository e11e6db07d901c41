// fb-bridge's logic: a local blackboard on a Transport (transport.hpp; Cyclone DDS in fb-bridge).
// --publish sends the changes of matching variables (at most HZ per variable); --subscribe takes
// in matching variables other bridges publish; --mirror is both. Nothing from the network writes
// here unless it matches --allow-write: a variable's name, or VERB:TARGET for commands
// (activate:Head, modulate:*, connect:Head/pan; set is the variable's name). Rejections are
// answered (commands), counted (Bridge/rejected) and logged.
// Echo: what this bridge writes locally is never published again (its writer is the bridge), and
// samples carry their origin, so two mirroring bridges do not loop.
//
// The parts: outbound.cpp (local -> network: scan, one WaitSet thread per 128 variables, rate
// caps, quiet resends), images.cpp (blobs out: raw or JPEG), inbound.cpp (network -> local),
// commands.cpp (set, activate, ..., snapshot), peers.cpp (components, peers, Bridge/*).
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <string>
#include <thread>
#include <tuple>
#include <vector>

#include "fb/blackboard.hpp"
#include "fb/follower.hpp"
#include "fb/os.hpp"
#include "transport.hpp"

namespace fb::bridge {

struct Pattern {
  std::string glob;
  double max_hz = 0; // 0: every change
};
// "GLOB" or "GLOB@HZ"; false with err naming opt and s.
bool parse_pattern(const std::string &opt, const std::string &s, Pattern &p, std::string &err);

struct Config {
  std::string bb_name;
  std::vector<Pattern> publish, subscribe;
  std::vector<std::string> allow; // --allow-write
  bool jpeg = true;               // images as JPEG, else raw
  int quality = 80;
  double image_hz = 15; // rate cap of images without their own @HZ
  // Variables the network may create here (--max-remote-vars): a peer that sends ever new names
  // fills a cap, not the blackboard nor the bridge's memory; once hit, every new name is a
  // rejection (counted, logged once).
  std::size_t max_remote_vars = 256;
  bool ros2 = false; // --ros2: ROS 2 nodes' writes come in too (the transport's ros2.hpp)
};

// fnmatch without flags: '*' matches '/' too, as Blackboard::list does.
bool glob_match(const std::string &pattern, const std::string &s);
// Strings, booleans, contracts, component states, parameters and frequencies are states
// (reliable, late joiners get them); numbers, vectors and other blobs (images) are streams.
bool is_state(const std::string &name, Type t);

class Bridge {
public:
  // origin: this bridge's id on the network ("host:blackboard:pid").
  Bridge(Config c, Blackboard bb, Transport &t, std::string origin);
  ~Bridge();
  // Until stop is set or the blackboard goes (then 4); 0 after a stop.
  int run(const std::atomic<bool> &stop);

  // One round of the main loop's work (run() calls it every 100 ms); for tests.
  void scan();
  void publish_components();
  void watch_peers();
  void publish_info();
  void count_undecodable();
  // What the inbound thread does with one command; for tests.
  void command(const CommandSample &c);
  // What the transport's receive threads do with one variable.
  void variable(const VariableSample &s);

private:
  // A local variable this bridge publishes.
  struct Out {
    Handle h;
    std::string name;
    Type type = Type::none;
    bool state = false; // on fb_variable_state (else stream)
    std::int64_t min_interval_ns = 0;
    std::uint64_t last_seq = 0;
    std::int64_t last_pub_ns = 0;
    std::int64_t resend_at_ns = 0; // a stream's last value goes out once more when it went quiet
    bool pending = false, gone = false;
  };
  class OutWorker; // outbound.cpp: a Follower worker publishing what it follows

  // outbound.cpp
  const Pattern *publish_match(const std::string &name) const;
  Follower::Hooks out_hooks();
  Follower::Lane add_out(const VarInfo &v, Handle h);
  void publish_locked(Out &o, bool force);
  void publish_blob(Out &o, bool force, VariableSample &s);
  bool rate_ok(Out &o, bool force);
  void write_sample(Out &o, const VariableSample &s);
  void retire(Out &o);
  VariableSample keyed(const std::string &name) const;
  bool ours(const std::string &writer, std::int32_t pid) const;
  // images.cpp
  bool encode_blob(const BlobView &v, VariableSample &s, std::vector<unsigned char> &jpeg);
  // inbound.cpp
  bool allowed(const std::string &what) const;
  void reject(const std::string &what, const std::string &why);
  bool first_time(const VariableSample &s);
  // commands.cpp
  Status execute(const CommandSample &c, std::vector<VariableSample> &vars);
  Status snapshot(const std::string &glob, std::vector<VariableSample> &vars);
  Status set(const std::string &name, const Value &v);
  Status settle(const CommandSample &c); // activate, modulate
  void inbound(const std::atomic<bool> &stop);

  Config cfg_;
  Blackboard bb_;
  Transport &net_;
  std::string origin_;
  Handle h_published_, h_received_, h_rejected_, h_peers_, h_peers_alive_;
  std::atomic<bool> stop_{false}, dead_{false};
  // outbound
  std::mutex mu_; // outs_, by_name_, by_handle_
  std::vector<Out> outs_;
  std::map<std::string, std::size_t> by_name_;
  std::map<std::pair<std::uint32_t, std::uint32_t>, std::size_t> by_handle_; // index, gen
  Follower follower_; // after bb_ and the maps: its workers use them
  // counters
  std::atomic<std::uint64_t> published_{0}, received_{0}, rejected_{0};
  std::uint32_t components_ = 0;
  std::tuple<std::uint64_t, std::uint64_t, std::uint64_t, std::uint32_t> last_counters_{};
  std::uint64_t bad_counted_ = 0, bad_logged_ = 0;
  std::int64_t next_bad_log_ns_ = 0;
  // inbound
  std::mutex applied_mu_; // the transport may call variable() on several threads
  // name -> origin, seq: only names taken in (validated, allowed, within the cap), so bounded by
  // the cap and the blackboard's capacity; created_ the names the network created here.
  std::map<std::string, std::pair<std::string, std::uint64_t>> applied_;
  std::set<std::string> created_;
  std::mutex log_mu_;
  std::set<std::string> logged_;
  std::deque<std::pair<std::string, ReplySample>> recent_; // retried commands get the same reply
  // peers and this bridge
  std::map<std::string, std::string> comp_fp_;
  std::map<std::string, bool> peer_alive_;
  std::string last_peers_ = "-";
  BridgeSample info_;
};

} // namespace fb::bridge

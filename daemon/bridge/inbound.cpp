// Network -> local: a variable another bridge published is taken in only if --subscribe and
// --allow-write both match, it is not the bridge's or fbd's own, its value and seq fit the
// blackboard, and (an image) its bytes agree with its header (blob_in.cpp). Everything else is
// counted in Bridge/rejected and logged once per name and reason.
#include <cstdio>

#include "blob_in.hpp"
#include "bridge.hpp"
#include "fb/logging.hpp"
#include "fb/privileged.hpp"

namespace fb::bridge {

namespace {
constexpr std::size_t kMaxLoggedReasons = 1000; // a flood of rejections does not flood the log
// A variable keeps 56 bits of seq; a peer's may use half of them, so the local writes after the
// highest it may send have 2^55 seqs to go before a wrap (a seq of 2^56 - 3 from the network
// made the third local write after it vanish).
constexpr std::uint64_t kSeqLimit = 1ull << 55;
} // namespace

bool Bridge::allowed(const std::string &what) const {
  for (auto &g : cfg_.allow)
    if (glob_match(g, what))
      return true;
  return false;
}

void Bridge::reject(const std::string &what, const std::string &why) {
  ++rejected_;
  (void)bb_.write(h_rejected_, std::int64_t(rejected_)); // a counter; fbd gone: the loop ends
  std::lock_guard lk(log_mu_);
  // Network text is escaped: a name with a newline would forge a log line, ESC reach a terminal.
  if (logged_.size() < kMaxLoggedReasons && logged_.insert(what + why).second)
    log::warn("rejected {}: {}", printable(what), printable(why));
}

// The quiet resend, or a peer's resend on (re)joining: applied once.
bool Bridge::first_time(const VariableSample &s) {
  std::lock_guard lk(applied_mu_);
  auto &last = applied_[s.name];
  if (last.first == s.origin && last.second == s.seq)
    return false;
  last = {s.origin, s.seq};
  return true;
}

void Bridge::variable(const VariableSample &s) {
  // Our own writes never come back (the readers ignore the participant's own), so a sample that
  // claims our origin is an impostor's. Another bridge of this blackboard is a setup (two
  // bridges of one blackboard on one domain), not an attack: ignored uncounted, as documented.
  if (s.origin == origin_)
    return reject("'" + s.name + "' claiming this bridge's origin", "an impostor's sample");
  if (s.blackboard == cfg_.bb_name)
    return;
  bool wanted = s.from_ros2; // --ros2 chose its name
  for (auto &p : cfg_.subscribe)
    wanted |= glob_match(p.glob, s.name);
  if (!wanted)
    return;
  // Validated before any bookkeeping: what a peer sends is remembered only once it is taken in.
  std::string what = "'" + s.name + "' from " + s.blackboard;
  if (auto st = validate_name(s.name); !st)
    return reject(what, st.message());
  if (s.name.rfind("Bridge/", 0) == 0 || s.name.rfind("sys/", 0) == 0)
    return reject(what, "Bridge/ and sys/ belong to each blackboard's own bridge and fbd");
  if (!allowed(s.name))
    return reject(what, "not in --allow-write");
  if (s.malformed)
    return reject(what, "malformed value");
  Type t = s.blob ? Type::blob : type_of(s.value);
  if (t == Type::none)
    return reject(what, "no value");
  if (s.seq >= kSeqLimit)
    return reject(what, "seq " + std::to_string(s.seq) +
                            " is beyond the 2^55 a peer may use (the rest is the local writes')");
  if (s.blob)
    if (auto st = check_blob(*s.blob, largest_chunk(bb_)); !st)
      return reject(what, st.message()); // before a variable is declared for it
  if (!first_time(s))
    return;
  const bool exists = bb_.find(s.name).ok();
  if (!exists) {
    std::lock_guard lk(applied_mu_);
    if (!created_.count(s.name)) {
      if (created_.size() >= cfg_.max_remote_vars) {
        applied_.erase(s.name); // not taken in: a later sample of it is judged again
        return reject("'(new names)' from " + s.blackboard,
                      "--max-remote-vars " + std::to_string(cfg_.max_remote_vars) +
                          " variables from the network reached");
      }
      created_.insert(s.name);
    }
  }
  auto h = bb_.declare(s.name, t);
  if (!h)
    return reject(what, h.message());
  Status st;
  if (s.blob) {
    st = take_in_blob(bb_, *h, *s.blob);
  } else {
    // Stamped when it arrived here, on this blackboard's clock: the origin's stamp is on another
    // clock (another machine's boot, or a simulation's time), so its age here would mean
    // nothing, and a robot's check "a walk command older than 0.5 s is a stop" must see a dead
    // PC or link as such.
    st = Privileged::write_replica(bb_, *h, s.value, s.seq, bb_.now_ns());
  }
  if (!st)
    return reject(what, st.message());
  ++received_;
  (void)bb_.write(h_received_, std::int64_t(received_)); // a counter; fbd gone: the loop ends
}

} // namespace fb::bridge

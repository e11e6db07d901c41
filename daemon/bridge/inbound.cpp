// Network -> local: a variable another bridge published is taken in only if --subscribe and
// --allow-write both match, it is not the bridge's or fbd's own, its value and seq fit the
// blackboard, and (an image) its bytes agree with its header (blob_in.cpp). Everything else is
// counted in Bridge/rejected and logged once per name and reason.
#include <cstdio>

#include "blob_in.hpp"
#include "bridge.hpp"
#include "fb/privileged.hpp"

namespace fb::bridge {

namespace {
constexpr std::size_t kMaxLoggedReasons = 1000; // a flood of rejections does not flood the log
constexpr std::uint64_t kSeqLimit = 1ull << 56; // a variable keeps 56 bits of seq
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
  if (logged_.size() < kMaxLoggedReasons && logged_.insert(what + why).second)
    std::fprintf(stderr, "fb-bridge[%s]: rejected %s: %s\n", cfg_.bb_name.c_str(), what.c_str(),
                 why.c_str());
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
  if (s.origin == origin_ || s.blackboard == cfg_.bb_name)
    return; // ours, or our blackboard's
  bool wanted = false;
  for (auto &p : cfg_.subscribe)
    wanted |= glob_match(p.glob, s.name);
  if (!wanted || !first_time(s))
    return;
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
    return reject(what,
                  "seq " + std::to_string(s.seq) + " is beyond the 56 bits a blackboard keeps");
  auto h = bb_.declare(s.name, t);
  if (!h)
    return reject(what, h.message());
  Status st;
  if (s.blob) {
    st = take_in_blob(bb_, *h, *s.blob);
  } else {
    st = Privileged::write_replica(bb_, *h, s.value, s.seq, s.stamp_ns);
  }
  if (!st)
    return reject(what, st.message());
  ++received_;
  (void)bb_.write(h_received_, std::int64_t(received_)); // a counter; fbd gone: the loop ends
}

} // namespace fb::bridge

// Local -> network: new matching variables get a worker thread (a WaitSet of up to 128) and
// their current value sent; then every change goes out, at most at the pattern's rate.
#include <chrono>
#include <cstring>
#include <fnmatch.h>
#include <unistd.h>

#include "bridge.hpp"

namespace fb::bridge {

namespace {

// Best-effort can lose a stream's last sample, and a lost last sample is a stale value for good
// (a stop command that never arrives). So a stream variable that has been quiet this long is
// sent once more; receivers drop the duplicate by (origin, seq).
constexpr std::int64_t kQuietResendNs = 100'000'000;
// A worker wakes at least this often to notice new variables and due rate-capped changes.
constexpr std::int64_t kWorkerWakeNs = 100'000'000;

} // namespace

bool glob_match(const std::string &pattern, const std::string &s) {
  return fnmatch(pattern.c_str(), s.c_str(), 0) == 0;
}

bool is_state(const std::string &name, Type t) {
  if (t == Type::string || t == Type::boolean)
    return true;
  return glob_match("*/state", name) || glob_match("*/contract", name) ||
         glob_match("*/param/*", name) || glob_match("*/freq", name);
}

bool parse_pattern(const std::string &opt, const std::string &s, Pattern &p, std::string &err) {
  auto at = s.rfind('@');
  p.glob = s.substr(0, at);
  if (p.glob.empty()) {
    err = "bad " + opt + " '" + s + "': expected GLOB or GLOB@HZ";
    return false;
  }
  if (at != std::string::npos) {
    char *end = nullptr;
    p.max_hz = std::strtod(s.c_str() + at + 1, &end);
    if (!end || *end || !(p.max_hz > 0)) {
      err = "bad " + opt + " '" + s + "': the rate after @ must be a number of Hz > 0";
      return false;
    }
  }
  return true;
}

const Pattern *Bridge::publish_match(const std::string &name) const {
  for (auto &p : cfg_.publish)
    if (glob_match(p.glob, name))
      return &p;
  return nullptr;
}

void Bridge::scan() {
  if (!cfg_.publish.empty())
    follower_.scan();
}

// A Follower worker: what it follows goes out at once, or when a rate cap lets it; a stream that
// went quiet is sent once more.
class Bridge::OutWorker : public Follower::Worker {
public:
  explicit OutWorker(Bridge &b) : b_(b) {}
  bool changed(Handle h) override {
    std::lock_guard lk(b_.mu_);
    Out &o = b_.outs_[b_.by_handle_.at({h.index, h.gen})];
    b_.publish_locked(o, false);
    return !o.gone;
  }
  Deadline woke(const std::vector<Handle> &mine) override {
    std::int64_t due = mono_ns() + kWorkerWakeNs; // or when a rate-capped change falls due
    std::lock_guard lk(b_.mu_);
    const std::int64_t now = mono_ns();
    for (Handle h : mine) {
      Out &o = b_.outs_[b_.by_handle_.at({h.index, h.gen})];
      if (o.gone)
        continue;
      if (o.pending)
        b_.publish_locked(o, false);
      else if (o.resend_at_ns && now >= o.resend_at_ns) {
        b_.publish_locked(o, true);
        o.resend_at_ns = 0;
      }
      if (o.pending)
        due = std::min(due, o.last_pub_ns + o.min_interval_ns);
      if (o.resend_at_ns)
        due = std::min(due, o.resend_at_ns);
    }
    return std::chrono::steady_clock::time_point(std::chrono::nanoseconds(due));
  }

private:
  Bridge &b_;
};

Follower::Hooks Bridge::out_hooks() {
  return {.select =
              [this](const VarInfo &v) { // Bridge/ and sys/ are each blackboard's own:
                // every peer refuses them, so sending them only filled its Bridge/rejected
                return v.name.rfind("Bridge/", 0) != 0 && v.name.rfind("sys/", 0) != 0 &&
                       publish_match(v.name);
              },
          .added = [this](const VarInfo &v, Handle h) { return add_out(v, h); },
          .make_worker = [this](Follower::Lane) { return std::make_unique<OutWorker>(*this); }};
}

// On the scanning thread: a variable to publish (new, or declared again), its value sent now.
Follower::Lane Bridge::add_out(const VarInfo &v, Handle h) {
  const Pattern &p = *publish_match(v.name);
  Out o;
  o.h = h;
  o.name = v.name;
  o.type = v.type;
  o.state = is_state(v.name, v.type);
  double hz = p.max_hz > 0 ? p.max_hz : (v.type == Type::blob && !o.state ? cfg_.image_hz : 0);
  o.min_interval_ns = hz > 0 ? std::int64_t(1e9 / hz) : 0;
  std::lock_guard lk(mu_);
  std::size_t idx = outs_.size();
  if (by_name_.count(v.name)) {
    idx = by_name_[v.name];
    Out old = outs_[idx]; // the old handle keeps a retired entry of its own, which its worker
    old.gone = true;      // drops (if it has not read the removal yet)
    by_handle_[{old.h.index, old.h.gen}] = outs_.size();
    outs_.push_back(std::move(old));
    outs_[idx] = o;
  } else {
    outs_.push_back(o), by_name_[v.name] = idx;
  }
  by_handle_[{h.index, h.gen}] = idx;
  publish_locked(outs_[idx], true);
  return Follower::Lane::shared;
}

// Written by this bridge's own attachment (what it took in from the network): by pid and name, so
// another attachment in the same process (a test, an embedding) is still published.
bool Bridge::ours(const std::string &writer, std::int32_t pid) const {
  return pid == getpid() && writer == bb_.process_name();
}

VariableSample Bridge::keyed(const std::string &name) const {
  VariableSample s;
  s.blackboard = cfg_.bb_name;
  s.name = name;
  s.origin = origin_;
  return s;
}

// With mu_ held. force: send the current value even if already sent and regardless of the rate.
void Bridge::publish_locked(Out &o, bool force) {
  if (o.gone)
    return;
  VariableSample s = keyed(o.name);
  if (o.type == Type::blob)
    return publish_blob(o, force, s);
  auto v = bb_.read(o.h);
  if (!v) {
    if (v.code() == Errc::removed)
      retire(o);
    return;
  }
  if (v->seq == 0 || (v->seq == o.last_seq && !force))
    return;
  if (ours(v->writer, v->writer_pid)) { // our own write of a remote value: never sent back
    o.last_seq = v->seq;
    return;
  }
  if (!rate_ok(o, force))
    return;
  o.last_seq = v->seq;
  s.seq = v->seq;
  s.stamp_ns = v->stamp_ns;
  s.writer = v->writer;
  s.writer_pid = v->writer_pid;
  s.value = std::move(v->value);
  write_sample(o, s);
}

void Bridge::publish_blob(Out &o, bool force, VariableSample &s) {
  auto v = bb_.view(o.h);
  if (!v) {
    if (v.code() == Errc::removed)
      retire(o);
    return; // or never published yet
  }
  if (v->seq() == o.last_seq && !force)
    return;
  auto meta = bb_.read(o.h);                          // who published it
  if (meta && ours(meta->writer, meta->writer_pid)) { // an image we took in: never sent back
    o.last_seq = v->seq();
    return;
  }
  if (!rate_ok(o, force))
    return;
  o.last_seq = v->seq();
  s.seq = v->seq();
  s.stamp_ns = v->stamp_ns();
  if (meta)
    s.writer = meta->writer, s.writer_pid = meta->writer_pid;
  std::vector<unsigned char> jpeg; // the bytes a JPEG sample points at, alive until written
  if (!encode_blob(*v, s, jpeg))
    return;
  write_sample(o, s); // the view keeps the chunk while the transport reads it
}

bool Bridge::rate_ok(Out &o, bool force) {
  std::int64_t now = mono_ns();
  if (!force && o.min_interval_ns && now - o.last_pub_ns < o.min_interval_ns) {
    o.pending = true;
    return false;
  }
  o.pending = false;
  o.last_pub_ns = now;
  return true;
}

void Bridge::write_sample(Out &o, const VariableSample &s) {
  if (net_.publish(s, o.state))
    ++published_;
  if (!o.state && o.type != Type::blob)
    o.resend_at_ns = mono_ns() + kQuietResendNs;
}

void Bridge::retire(Out &o) {
  o.gone = true;
  net_.retire(keyed(o.name), o.state);
}

} // namespace fb::bridge

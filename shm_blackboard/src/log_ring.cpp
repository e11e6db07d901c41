// The log ring (fb/log.hpp): a multi-writer ring of fixed slots in the segment, each guarded by
// its own sequence word (see LogSlot in layout.hpp). Writers claim a line number with one
// fetch_add and never wait for anyone; readers copy a slot and keep it only if its sequence word
// and checksum say it is whole and still the line they wanted.
#include <algorithm>
#include <cctype>
#include <cstdio>
#include <cstring>
#include <ctime>

#include "fb/log.hpp"
#include "fb/os.hpp"
#include "var_access.hpp"

namespace fb {

using namespace detail;

namespace {

std::uint64_t checksum(const std::uint64_t *w, std::uint64_t n) {
  std::uint64_t h = 0xcbf29ce484222325ull ^ n;
  for (std::size_t i = 0; i < kLogWords; ++i)
    if (i != 3)
      h = (h ^ w[i]) * 0x100000001b3ull;
  return h;
}

void pack(std::uint64_t *w, std::string_view s, std::size_t bytes) {
  std::memset(w, 0, bytes);
  std::memcpy(w, s.data(), std::min(s.size(), bytes));
}

// Control characters as \xHH: any attached process writes the log, and a line must not move a
// terminal's cursor, forge a second line or ring its bell (UTF-8 stays as it is).
void append_shown(std::string &out, std::string_view s) {
  for (unsigned char c : s)
    if (c < 0x20 || c == 0x7f) {
      char b[8];
      std::snprintf(b, sizeof b, "\\x%02x", c);
      out += b;
    } else {
      out += char(c);
    }
}

} // namespace

std::int64_t wall_clock_ns() {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return std::int64_t(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

std::string format_line(const LogLine &l) {
  char tag[6] = "?    "; // the level's name in capitals, padded to 5
  if (unsigned(l.level) >= 1 && unsigned(l.level) <= 5) {
    std::string_view n = level_name(l.level);
    for (std::size_t i = 0; i < 5; ++i)
      tag[i] = i < n.size() ? char(std::toupper(static_cast<unsigned char>(n[i]))) : ' ';
  }
  time_t sec = time_t(l.wall_ns / 1'000'000'000);
  tm local{};
  localtime_r(&sec, &local);
  char head[48];
  std::snprintf(head, sizeof head, "%02d:%02d:%02d.%03d %s ", local.tm_hour, local.tm_min,
                local.tm_sec, int(l.wall_ns % 1'000'000'000 / 1'000'000), tag);
  std::string out = head;
  append_shown(out, l.name);
  out += ": ";
  append_shown(out, l.text);
  out += '\n';
  return out;
}

std::string_view level_name(LogLevel l) {
  switch (l) {
  case LogLevel::debug:
    return "debug";
  case LogLevel::info:
    return "info";
  case LogLevel::warn:
    return "warn";
  case LogLevel::error:
    return "error";
  case LogLevel::fatal:
    return "fatal";
  }
  return "info";
}

std::optional<LogLevel> parse_level(std::string_view s) {
  std::string low(s);
  for (char &c : low)
    c = char(std::tolower(static_cast<unsigned char>(c)));
  if (low == "warning")
    low = "warn";
  for (int i = 1; i <= 5; ++i)
    if (low == level_name(LogLevel(i)) || low == std::to_string(i))
      return LogLevel(i);
  return std::nullopt;
}

void Blackboard::log(LogLevel level, std::string_view text, std::string_view name) {
  Shared &s = *s_;
  Header &h = *s.hdr;
  if (name.empty())
    name = s.proc_name;
  std::string cut;
  if (text.size() > kLogTextBytes) {
    cut.assign(text.substr(0, kLogTextBytes - 3));
    cut += "...";
    text = cut;
  }
  name = name.substr(0, kLogNameBytes - 1);
  std::uint64_t w[kLogWords] = {};
  w[0] = std::uint64_t(wall_clock_ns());
  w[1] = s.now();
  w[2] = std::uint64_t(std::uint32_t(s.pid ? s.pid : getpid())) << 32 |
         std::uint64_t(std::uint8_t(level)) << 24 | std::uint64_t(name.size()) << 16 | text.size();
  pack(&w[kLogNameWord], name, kLogNameBytes);
  pack(&w[kLogTextWord], text, kLogTextBytes);
  const std::uint64_t n = h.log_head.fetch_add(1, std::memory_order_acq_rel);
  w[3] = checksum(w, n);
  LogSlot &slot = s.log(n);
  // Claim the slot unless a later line already has it (we were frozen while the ring wrapped).
  std::uint64_t cur = slot.seq.load(std::memory_order_relaxed);
  do
    if (cur >= 2 * n + 1)
      return;
  while (!slot.seq.compare_exchange_weak(cur, 2 * n + 1, std::memory_order_acquire));
  std::atomic_thread_fence(std::memory_order_release);
  for (std::size_t i = 0; i < kLogWords; ++i)
    store_word(slot.words[i], w[i]);
  std::uint64_t mine = 2 * n + 1;
  slot.seq.compare_exchange_strong(mine, 2 * n + 2, std::memory_order_release);
  h.log_notify.fetch_add(1, std::memory_order_seq_cst);
  if (h.log_waiters.load(std::memory_order_seq_cst))
    futex_wake(h.log_notify);
}

LogReader::LogReader(const Blackboard &bb, From from) : s_(Access::ptr(bb)) {
  const Header &h = *s_->hdr;
  std::uint64_t head = h.log_head.load(std::memory_order_acquire);
  cursor_ = from == From::end ? head : (head > kLogSlots ? head - kLogSlots : 0);
}

std::vector<LogLine> LogReader::poll() {
  Shared &s = *s_;
  std::vector<LogLine> out;
  const std::uint64_t head = s.hdr->log_head.load(std::memory_order_acquire);
  if (head > kLogSlots && cursor_ < head - kLogSlots) {
    lost_ += head - kLogSlots - cursor_;
    cursor_ = head - kLogSlots;
  }
  for (; cursor_ < head; ++cursor_) {
    const LogSlot &slot = s.log(cursor_);
    const std::uint64_t want = 2 * cursor_ + 2, s1 = slot.seq.load(std::memory_order_acquire);
    if (s1 < want) { // not finished yet: wait for it, but not for a writer that is frozen or dead
      if (stalled_at_ != cursor_)
        stalled_at_ = cursor_, stalled_since_ns_ = mono_ns();
      if (mono_ns() - stalled_since_ns_ < std::int64_t(kLogStallMs) * 1'000'000)
        break;
      ++lost_;
      continue;
    }
    std::uint64_t w[kLogWords];
    for (std::size_t i = 0; i < kLogWords; ++i)
      w[i] = load_word(slot.words[i]);
    std::atomic_thread_fence(std::memory_order_acquire);
    std::size_t name_len = (w[2] >> 16) & 0xff, text_len = w[2] & 0xffff;
    unsigned level = (w[2] >> 24) & 0xff;
    if (s1 != want || slot.seq.load(std::memory_order_relaxed) != s1 ||
        w[3] != checksum(w, cursor_) || name_len >= kLogNameBytes || text_len > kLogTextBytes ||
        level < 1 || level > 5) {
      ++lost_; // overwritten by a later line, or torn
      continue;
    }
    LogLine l;
    l.seq = cursor_;
    l.wall_ns = std::int64_t(w[0]);
    l.bb_ns = w[1];
    l.pid = std::int32_t(w[2] >> 32);
    l.level = LogLevel(level);
    l.name.assign(reinterpret_cast<const char *>(&w[kLogNameWord]), name_len);
    l.text.assign(reinterpret_cast<const char *>(&w[kLogTextWord]), text_len);
    out.push_back(std::move(l));
  }
  return out;
}

Status LogReader::wait(Deadline deadline) {
  Shared &s = *s_;
  Header &h = *s.hdr;
  for (;;) {
    if (gone(s))
      return gone_error(s);
    std::uint32_t v = h.log_notify.load(std::memory_order_seq_cst);
    std::uint64_t head = h.log_head.load(std::memory_order_seq_cst);
    if (head > cursor_ && s.log(cursor_).seq.load(std::memory_order_acquire) >= 2 * cursor_ + 2)
      return {};
    if (head > cursor_ && stalled_at_ == cursor_ &&
        mono_ns() - stalled_since_ns_ >= std::int64_t(kLogStallMs) * 1'000'000)
      return {}; // poll() skips it now
    std::int64_t until = to_mono_ns(deadline);
    if (head > cursor_) // a line under way: look again soon (its writer may be frozen)
      until = std::min(until, mono_ns() + 10'000'000);
    else if (mono_ns() >= until)
      return {Errc::timeout, "no log line before the deadline"};
    h.log_waiters.fetch_add(1, std::memory_order_seq_cst);
    if (h.log_head.load(std::memory_order_seq_cst) == head && !gone(s))
      futex_wait(h.log_notify, v, until);
    h.log_waiters.fetch_sub(1, std::memory_order_seq_cst);
    if (head == h.log_head.load() && mono_ns() >= to_mono_ns(deadline))
      return {Errc::timeout, "no log line before the deadline"};
    if (head > cursor_ && stalled_at_ != cursor_)
      stalled_at_ = cursor_, stalled_since_ns_ = mono_ns();
  }
}

} // namespace fb

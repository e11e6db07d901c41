#include <algorithm>
#include <bit>
#include <cerrno>
#include <climits>
#include <cmath>
#include <cstring>
#include <fnmatch.h>
#include <sched.h>

#include "shared.hpp"
#include "var_access.hpp"

namespace fb {

using namespace detail;

Blackboard::Blackboard(std::shared_ptr<Shared> s) : s_(std::move(s)) {}
Blackboard::Blackboard(Blackboard &&) noexcept = default;
Blackboard &Blackboard::operator=(Blackboard &&) noexcept = default;
Blackboard::~Blackboard() = default;

int Blackboard::slot() const {
  return s_->slot;
}
const std::string &Blackboard::blackboard_name() const {
  return s_->bb_name;
}

const std::string &Blackboard::process_name() const {
  return s_->proc_name;
}

// --- name table ----------------------------------------------------------------------------------

static std::uint64_t hash_name(std::string_view n) {
  std::uint64_t h = 1469598103934665603ull;
  for (unsigned char c : n)
    h = (h ^ c) * 1099511628211ull;
  return h;
}

static constexpr std::uint32_t kTomb = 0xffffffffu;

// Caller holds meta_lock. Returns the var index or UINT32_MAX.
static std::uint32_t lookup_locked(const Shared &s, std::string_view name) {
  std::uint32_t mask = s.geo.hash_cap - 1;
  for (std::uint32_t i = std::uint32_t(hash_name(name)) & mask, n = 0; n <= mask;
       i = (i + 1) & mask, ++n) {
    std::uint32_t e = s.hash(i).load(std::memory_order_acquire);
    if (e == 0)
      return UINT32_MAX;
    if (e == kTomb)
      continue;
    const VarSlot &v = s.var(e - 1);
    if (std::string_view(v.name, strnlen(v.name, sizeof v.name)) == name)
      return e - 1;
  }
  return UINT32_MAX;
}

// False when no entry is free: only a corrupted table is ever full (it has twice the slots of the
// variable table). An entry naming no variable slot is garbage and is taken as free.
static bool hash_insert_locked(Shared &s, std::string_view name, std::uint32_t idx) {
  std::uint32_t mask = s.geo.hash_cap - 1;
  for (std::uint32_t i = std::uint32_t(hash_name(name)) & mask, n = 0; n <= mask;
       i = (i + 1) & mask, ++n) {
    std::uint32_t e = s.hash(i).load();
    if (e == 0 || e == kTomb || e > s.geo.capacity) {
      s.hash(i).store(idx + 1, std::memory_order_release);
      return true;
    }
  }
  return false;
}

static void hash_erase_locked(Shared &s, std::string_view name) {
  std::uint32_t mask = s.geo.hash_cap - 1;
  for (std::uint32_t i = std::uint32_t(hash_name(name)) & mask, n = 0; n <= mask;
       i = (i + 1) & mask, ++n) {
    std::uint32_t e = s.hash(i).load();
    if (e == 0)
      return;
    if (e != kTomb &&
        std::string_view(s.var(e - 1).name, strnlen(s.var(e - 1).name, kMaxNameLen + 1)) == name) {
      s.hash(i).store(kTomb, std::memory_order_release);
      return;
    }
  }
}

static Result<Handle> declare_locked(Shared &s, std::string_view name, Type type, bool user) {
  std::uint32_t idx = lookup_locked(s, name);
  if (idx != UINT32_MAX) {
    VarSlot &v = s.var(idx);
    Type t = Type(v.type.load());
    if (t != type)
      return Error{Errc::type_mismatch, "variable '" + std::string(name) + "' exists as " +
                                            type_name(t) + ", not " + type_name(type)};
    return Handle{idx, v.gen.load()};
  }
  // User variables may fill user_capacity; fbd's own sys/ variables use the reserve above it.
  std::uint32_t used = s.hdr->vars_used.load() - s.hdr->sys_vars_used.load();
  std::uint32_t limit = s.hdr->user_capacity;
  if (user && used >= limit)
    return Error{Errc::full, "cannot declare '" + std::string(name) + "': blackboard '" +
                                 s.bb_name + "' is full (" + std::to_string(limit) +
                                 " variables; start fbd with a larger --capacity)"};
  std::uint32_t pick = UINT32_MAX;
  std::uint32_t cur = s.hdr->var_cursor.load();
  if (cur < s.geo.capacity) {
    pick = cur;
    s.hdr->var_cursor.store(cur + 1);
  } else {
    for (std::uint32_t i = 0; i < s.geo.capacity; ++i)
      if ((s.var(i).gen.load() & 1) == 0) {
        pick = i;
        break;
      }
  }
  if (pick == UINT32_MAX)
    return Error{Errc::full, "cannot declare '" + std::string(name) + "': blackboard '" +
                                 s.bb_name + "' has no free variable slot"};
  VarSlot &v = s.var(pick);
  // A re-used slot restarts at seq 0; a straggling writer of the old variable re-checks gen.
  v.ctrl.store(0);
  v.type.store(std::uint32_t(type));
  v.link_src.store(0);
  v.link_out.store(0);
  v.reserved.store(user ? 0 : 1);
  v.actuator.store(0);
  v.ranged.store(kRangeNone);
  take_ownership(s, v);
  std::memset(v.name, 0, sizeof v.name);
  std::memcpy(v.name, name.data(), name.size());
  std::uint32_t gen = v.gen.load() + 1; // odd: declared
  v.gen.store(gen, std::memory_order_release);
  // Inserted last: a crash above leaves an unreachable slot, never a half-made variable.
  if (!hash_insert_locked(s, name, pick)) {
    v.gen.store(gen + 1); // free again
    return Error{Errc::full, "cannot declare '" + std::string(name) + "': the name table of '" +
                                 s.bb_name + "' is full (corrupt: restart fbd)"};
  }
  s.hdr->vars_used.fetch_add(1);
  if (!user)
    s.hdr->sys_vars_used.fetch_add(1);
  return Handle{pick, gen};
}

Result<Handle> Blackboard::declare(std::string_view name, Type type) {
  if (auto st = validate_name(name); !st)
    return st.error();
  if (type == Type::none)
    return Error{Errc::invalid_argument, "cannot declare '" + std::string(name) + "' of type none"};
  bool user = !(name.starts_with("sys/") && s_->slot >= 0 && s_->owner);
  if (gone(*s_))
    return gone_error(*s_);
  LockGuard g(s_->hdr->meta_lock);
  return declare_locked(*s_, name, type, user);
}

Result<Handle> Blackboard::find(std::string_view name) const {
  if (auto st = validate_name(name); !st)
    return st.error();
  if (gone(*s_))
    return gone_error(*s_);
  LockGuard g(s_->hdr->meta_lock);
  std::uint32_t idx = lookup_locked(*s_, name);
  if (idx == UINT32_MAX)
    return Error{Errc::not_found,
                 "no variable '" + std::string(name) + "' on blackboard '" + s_->bb_name + "'"};
  return Handle{idx, s_->var(idx).gen.load()};
}

void detail::take_ownership(const Shared &s, VarSlot &v) {
  bool mine = s.slot >= 0 && !s.owner; // fbd's own variables belong to no one process
  v.owner_slot.store(mine ? std::uint32_t(s.slot + 1) : 0);
  v.owner_pid.store(mine ? s.pid : 0);
  v.owner_start.store(mine ? s.proc(s.slot).start_time.load() : 0);
}

// Why this attachment may not remove v (empty: it may). Removing another's variable and declaring
// it again would bypass everything bound to it: an actuator's holder, a parameter's range, fbd's
// safe value, the owner's own writes. The owner's death frees the name.
static std::string remove_refusal(const Shared &s, const VarSlot &v, std::string_view name) {
  std::string n(name);
  if (v.reserved.load() && !s.owner)
    return "'" + n + "' belongs to fbd";
  if (std::uint32_t a = v.actuator.load(); a != 0 && a <= std::uint32_t(kMaxActuators)) {
    const ActSlot &as = s.acts()[a - 1];
    return "'" + n + "' is the command of actuator '" +
           std::string(as.name, strnlen(as.name, sizeof as.name)) +
           "': it stays while the actuator does";
  }
  std::uint32_t os = v.owner_slot.load();
  if (os == 0 || int(os - 1) == s.slot || os > std::uint32_t(kMaxProcesses))
    return {};
  const ProcSlot &p = s.proc(int(os - 1));
  bool alive = p.state.load() == kProcAlive && p.pid.load() == v.owner_pid.load() &&
               p.start_time.load() == v.owner_start.load();
  if (!alive)
    return {};
  return "'" + n + "' belongs to " + std::string(p.name, strnlen(p.name, sizeof p.name)) +
         " (pid " + std::to_string(v.owner_pid.load()) + "): only it may remove it" +
         (v.ranged.load() ? " (a component's parameter or frequency)" : "");
}

Status Blackboard::remove(std::string_view name) {
  return remove_var(name, false);
}

Status Blackboard::remove_forced(std::string_view name) {
  return remove_var(name, true);
}

Status Blackboard::remove_var(std::string_view name, bool force) {
  if (auto st = validate_name(name); !st)
    return st;
  std::uint32_t c0 = 0, c1 = 0;
  bool blob = false;
  {
    LockGuard g(s_->hdr->meta_lock);
    std::uint32_t idx = lookup_locked(*s_, name);
    if (idx == UINT32_MAX)
      return {Errc::not_found, "no variable '" + std::string(name) + "' to remove"};
    VarSlot &v = s_->var(idx);
    if (std::string why = force ? "" : remove_refusal(*s_, v, name); !why.empty())
      return {Errc::refused, why + " (fbctl rm --force overrides, as an operator)"};
    hash_erase_locked(*s_, name);
    // Links into or out of it go with it.
    for (std::uint32_t i = 0; i < kMaxLinks; ++i) {
      LinkSlot &l = s_->link(i);
      if (!l.used.load())
        continue;
      if (l.src.load() == idx || l.dst.load() == idx) {
        s_->var(l.dst.load()).link_src.store(0);
        s_->var(l.src.load()).link_out.fetch_sub(1);
        l.used.store(0);
      }
    }
    blob = Type(v.type.load()) == Type::blob;
    c0 = std::uint32_t(load_word(value_word(v, 0, 2)) >> 32);
    c1 = std::uint32_t(load_word(value_word(v, 1, 2)) >> 32);
    v.gen.fetch_add(1); // even: free
    s_->hdr->vars_used.fetch_sub(1);
    if (v.reserved.load())
      s_->hdr->sys_vars_used.fetch_sub(1);
    // Wake its subscribers so they see the removal.
    notify_changed(*s_, v, true);
  }
  if (blob) {
    if (c0 < s_->geo.total_chunks)
      try_free_chunk(*s_, c0);
    if (c1 < s_->geo.total_chunks)
      try_free_chunk(*s_, c1);
  }
  return {};
}

Result<Type> Blackboard::type(Handle h) const {
  if (!h.valid() || h.index >= s_->geo.capacity)
    return Error{Errc::invalid_argument, "bad handle"};
  const VarSlot &v = s_->var(h.index);
  if (v.gen.load(std::memory_order_acquire) != h.gen)
    return Error{Errc::removed, "variable was removed"};
  return Type(v.type.load());
}

std::string Blackboard::name(Handle h) const {
  if (!h.valid() || h.index >= s_->geo.capacity)
    return {};
  const VarSlot &v = s_->var(h.index);
  std::string n(v.name, strnlen(v.name, sizeof v.name));
  if (v.gen.load(std::memory_order_acquire) != h.gen)
    return {};
  return n;
}

// --- writes -----------------------------------------------------------------------------------

Status Blackboard::write(Handle h, bool v) {
  std::uint64_t w = v ? 1 : 0;
  return write_words(*s_, h, Type::boolean, &w, 1, 0);
}
Status Blackboard::write(Handle h, std::int64_t v) {
  std::uint64_t w = std::bit_cast<std::uint64_t>(v);
  return write_words(*s_, h, Type::int64, &w, 1, 0);
}
Status Blackboard::write(Handle h, double v) {
  std::uint64_t w = std::bit_cast<std::uint64_t>(v);
  return write_words(*s_, h, Type::float64, &w, 1, 0);
}
Status Blackboard::write(Handle h, std::string_view v) {
  if (v.size() > kMaxStringLen)
    return {Errc::too_large, "string of " + std::to_string(v.size()) + " bytes for '" + name(h) +
                                 "': the limit is " + std::to_string(kMaxStringLen)};
  std::uint64_t w[kValueWords] = {};
  std::memcpy(w, v.data(), v.size());
  return write_words(*s_, h, Type::string, w, (v.size() + 7) / 8, std::uint16_t(v.size()));
}
Status Blackboard::write(Handle h, std::span<const double> v) {
  if (v.size() > kMaxVectorLen)
    return {Errc::too_large, "vector of " + std::to_string(v.size()) + " elements for '" + name(h) +
                                 "': the limit is " + std::to_string(kMaxVectorLen)};
  std::uint64_t w[kValueWords];
  std::memcpy(w, v.data(), v.size() * 8);
  return write_words(*s_, h, Type::vector, w, v.size(), std::uint16_t(v.size()));
}

Status Blackboard::write(Handle h, const Value &v) {
  switch (v.index()) {
  case 1:
    return write(h, std::get<bool>(v));
  case 2:
    return write(h, std::get<std::int64_t>(v));
  case 3:
    return write(h, std::get<double>(v));
  case 4:
    return write(h, std::string_view(std::get<std::string>(v)));
  case 5:
    return write(h, std::span<const double>(std::get<std::vector<double>>(v)));
  case 6:
    return {Errc::invalid_argument, "blobs are written with loan() and publish()"};
  default:
    return {Errc::invalid_argument, "cannot write an empty value"};
  }
}

Status Blackboard::write_replica(Handle h, const Value &v, std::uint64_t origin_seq,
                                 std::uint64_t origin_stamp_ns) {
  const Replica rep{origin_seq, origin_stamp_ns};
  std::uint64_t w[kValueWords] = {};
  switch (v.index()) {
  case 1:
    w[0] = std::get<bool>(v) ? 1 : 0;
    return write_words(*s_, h, Type::boolean, w, 1, 0, &rep);
  case 2:
    w[0] = std::bit_cast<std::uint64_t>(std::get<std::int64_t>(v));
    return write_words(*s_, h, Type::int64, w, 1, 0, &rep);
  case 3:
    w[0] = std::bit_cast<std::uint64_t>(std::get<double>(v));
    return write_words(*s_, h, Type::float64, w, 1, 0, &rep);
  case 4: {
    auto &str = std::get<std::string>(v);
    if (str.size() > kMaxStringLen)
      return write(h, std::string_view(str)); // the same error
    std::memcpy(w, str.data(), str.size());
    return write_words(*s_, h, Type::string, w, (str.size() + 7) / 8, std::uint16_t(str.size()),
                       &rep);
  }
  case 5: {
    auto &vec = std::get<std::vector<double>>(v);
    if (vec.size() > kMaxVectorLen)
      return write(h, std::span<const double>(vec));
    if (!vec.empty())
      std::memcpy(w, vec.data(), vec.size() * 8);
    return write_words(*s_, h, Type::vector, w, vec.size(), std::uint16_t(vec.size()), &rep);
  }
  default:
    return write(h, v); // blob or empty: write()'s error
  }
}

Status Blackboard::set(std::string_view name, const Value &v) {
  Type t = type_of(v);
  if (t == Type::none || t == Type::blob)
    return {Errc::invalid_argument,
            "set('" + std::string(name) + "'): needs a scalar, string or vector"};
  auto h = declare(name, t);
  if (!h)
    return h.status();
  return write(*h, v);
}

Status Blackboard::check_write(Handle h, const Value &v) const {
  if (auto e = check_handle(*s_, h); !e)
    return e;
  const VarSlot &vs = s_->var(h.index);
  if (vs.gen.load(std::memory_order_acquire) != h.gen)
    return removed_error(*s_, h);
  Type t = type_of(v), have = Type(vs.type.load());
  if (t != have)
    return type_error(*s_, h.index, have, t);
  if (vs.ranged.load()) {
    std::uint64_t w = t == Type::boolean   ? std::uint64_t(std::get<bool>(v))
                      : t == Type::int64   ? std::bit_cast<std::uint64_t>(std::get<std::int64_t>(v))
                      : t == Type::float64 ? std::bit_cast<std::uint64_t>(std::get<double>(v))
                                           : 0;
    if (auto e = check_range(vs, t, w); !e)
      return e;
  }
  if (std::uint32_t a = vs.actuator.load())
    if (auto e = check_actuator(*s_, a - 1, h.index); !e)
      return e;
  return {};
}

Status Blackboard::write_forced(Handle h, const Value &v) {
  g_force_write = true;
  Status st = write(h, v);
  g_force_write = false;
  if (!st)
    return st;
  std::uint32_t a = s_->var(h.index).actuator.load();
  if (a == 0 || a > std::uint32_t(kMaxActuators))
    return st;
  LockGuard g(s_->hdr->meta_lock);
  ActSlot &as = s_->acts()[a - 1];
  if (std::atomic_ref<std::int32_t>(as.holder).load() == 0)
    return st; // nobody held it
  std::string by = s_->proc_name + " (pid " + std::to_string(s_->pid) + ")";
  std::memset(as.override_by, 0, sizeof as.override_by);
  std::memcpy(as.override_by, by.data(), std::min(by.size(), sizeof as.override_by - 1));
  std::atomic_ref<std::uint64_t>(as.overrides).fetch_add(1);
  return st;
}

Status Blackboard::write_many(std::span<const std::pair<Handle, Value>> writes) {
  for (auto &[h, v] : writes)
    if (auto st = write(h, v); !st)
      return st;
  return {};
}

// --- reads ------------------------------------------------------------------------------------

std::string detail::writer_name(const Shared &s, std::uint32_t slot, std::int32_t pid) {
  if (slot >= std::uint32_t(kMaxProcesses))
    return {};
  const ProcSlot &p = s.proc(int(slot));
  if (p.pid.load() != pid)
    return {};
  return std::string(p.name, strnlen(p.name, sizeof p.name));
}

Result<Sample> Blackboard::read(Handle h) const {
  return read_sample(*s_, h, 0);
}

Result<Sample> Blackboard::read_before(Handle h) const {
  return read_sample_before(*s_, h);
}

Result<Sample> Blackboard::get(std::string_view name) const {
  auto h = find(name);
  if (!h)
    return h.error();
  return read(*h);
}

template <class T> Result<Read<T>> Blackboard::read_as(Handle h) const {
  double d;
  Read<T> r;
  auto st = read_number(*s_, h, 0, d, r.seq, r.stamp_ns, std::is_same_v<T, bool>);
  if (!st)
    return st.error();
  if constexpr (std::is_same_v<T, bool>)
    r.value = d != 0;
  else if constexpr (std::is_same_v<T, std::int64_t>)
    r.value = std::int64_t(std::llround(d));
  else
    r.value = d;
  return r;
}

template Result<Read<bool>> Blackboard::read_as<bool>(Handle) const;
template Result<Read<std::int64_t>> Blackboard::read_as<std::int64_t>(Handle) const;
template Result<Read<double>> Blackboard::read_as<double>(Handle) const;

Result<std::vector<Sample>> Blackboard::read_many(std::span<const Handle> hs) const {
  // Double collect: read all, then check that no control word moved. Equal words twice around
  // the reads mean every sample existed at one instant between them.
  for (int attempt = 0; attempt < 1000; ++attempt) {
    std::vector<std::uint64_t> before(hs.size());
    for (std::size_t i = 0; i < hs.size(); ++i) {
      if (!hs[i].valid() || hs[i].index >= s_->geo.capacity)
        return Error{Errc::invalid_argument, "bad handle in read_many"};
      before[i] = effective_ctrl(*s_, hs[i].index);
    }
    std::vector<Sample> out;
    out.reserve(hs.size());
    for (auto h : hs) {
      auto r = read(h);
      if (!r)
        return r.error();
      out.push_back(std::move(*r));
    }
    bool same = true;
    for (std::size_t i = 0; i < hs.size() && same; ++i)
      same = effective_ctrl(*s_, hs[i].index) == before[i] && ctrl_seq(before[i]) == out[i].seq;
    if (same)
      return out;
    if (attempt > 16)
      sched_yield();
  }
  return Error{Errc::timeout, "read_many: the variables kept changing; no consistent snapshot"};
}

std::vector<VarInfo> Blackboard::list(std::string_view glob) const {
  std::vector<std::pair<std::uint32_t, std::uint32_t>> live;
  {
    LockGuard g(s_->hdr->meta_lock);
    std::uint32_t n = std::min(s_->hdr->var_cursor.load(), s_->geo.capacity);
    for (std::uint32_t i = 0; i < n; ++i) {
      std::uint32_t gen = s_->var(i).gen.load();
      if (gen & 1)
        live.emplace_back(i, gen);
    }
  }
  std::string pat(glob.empty() ? "*" : glob);
  std::vector<VarInfo> out;
  for (auto [i, gen] : live) {
    VarSlot &v = s_->var(i);
    std::string n(v.name, strnlen(v.name, sizeof v.name));
    if (fnmatch(pat.c_str(), n.c_str(), 0) != 0)
      continue;
    auto r = read_sample(*s_, Handle{i, gen}, 0);
    if (!r)
      continue;
    VarInfo vi;
    vi.name = n;
    vi.type = r->type;
    vi.seq = r->seq;
    vi.stamp_ns = r->stamp_ns;
    vi.writer_pid = r->writer_pid;
    vi.writer = r->writer;
    std::uint32_t ls = v.link_src.load();
    if (ls) {
      VarSlot &src = s_->var(ls - 1);
      vi.link_src = std::string(src.name, strnlen(src.name, sizeof src.name));
    }
    out.push_back(std::move(vi));
  }
  std::sort(out.begin(), out.end(), [](auto &a, auto &b) { return a.name < b.name; });
  return out;
}

// --- links ----------------------------------------------------------------------------------

static bool numeric(Type t) {
  return t == Type::int64 || t == Type::float64 || t == Type::boolean;
}

// The longest chain of links hanging below v (0: nothing reads v through a link). Caller holds
// meta_lock; links are acyclic, and the bound stops a corrupt table from looping.
static int link_depth_below(const Shared &s, std::uint32_t v, int depth) {
  if (depth > kLinkDepth)
    return depth;
  int best = 0;
  for (std::uint32_t i = 0; i < kMaxLinks; ++i) {
    const LinkSlot &l = s.link(i);
    if (l.used.load() && l.src.load() == v)
      best = std::max(best, 1 + link_depth_below(s, l.dst.load(), depth + 1));
  }
  return best;
}

Status Blackboard::connect(std::string_view src, std::string_view dst, double gain, double offset) {
  if (auto st = validate_name(src); !st)
    return st;
  if (auto st = validate_name(dst); !st)
    return st;
  if (!std::isfinite(gain) || !std::isfinite(offset))
    return {Errc::invalid_argument, "connect: gain and offset must be finite numbers"};
  LockGuard g(s_->hdr->meta_lock);
  std::uint32_t si = lookup_locked(*s_, src), di = lookup_locked(*s_, dst);
  if (si == UINT32_MAX)
    return {Errc::not_found, "connect: no variable '" + std::string(src) + "'"};
  if (di == UINT32_MAX)
    return {Errc::not_found, "connect: no variable '" + std::string(dst) + "'"};
  Type st = Type(s_->var(si).type.load()), dt = Type(s_->var(di).type.load());
  if (!numeric(st) || !(dt == Type::int64 || dt == Type::float64))
    return {Errc::type_mismatch, "connect " + std::string(src) + " (" + type_name(st) + ") -> " +
                                     std::string(dst) + " (" + type_name(dt) +
                                     "): links carry numbers into an int or double variable"};
  if (si == di)
    return {Errc::cycle, "connect: '" + std::string(src) + "' to itself is a cycle"};
  // Walk up from src: reaching dst means dst already feeds src.
  std::uint32_t cur = si;
  for (std::uint32_t d = 0; d < kMaxLinks; ++d) {
    std::uint32_t up = s_->var(cur).link_src.load();
    if (!up)
      break;
    if (up - 1 == di)
      return {Errc::cycle, "connect " + std::string(src) + " -> " + std::string(dst) + ": '" +
                               std::string(dst) + "' already feeds '" + std::string(src) +
                               "' (cycle)"};
    cur = up - 1;
  }
  if (s_->var(di).actuator.load() != 0)
    return {Errc::refused, "connect: '" + std::string(dst) +
                               "' commands an actuator; a link cannot "
                               "drive it (only the actuator's holder writes it)"};
  if (s_->var(di).ranged.load())
    return {Errc::refused, "connect: '" + std::string(dst) +
                               "' is a component's parameter or "
                               "frequency; set it with modulate"};
  // Depth bound, checked before anything changes: the chain above src, this link, and the
  // longest chain already hanging below dst must stay within kLinkDepth, however chains join.
  int up = 0;
  for (std::uint32_t c = si; s_->var(c).link_src.load() && up <= kLinkDepth; ++up)
    c = s_->var(c).link_src.load() - 1;
  int down = link_depth_below(*s_, di, 0);
  if (up + 1 + down > kLinkDepth)
    return {Errc::invalid_argument, "connect " + std::string(src) + " -> " + std::string(dst) +
                                        ": the chain would be " + std::to_string(up + 1 + down) +
                                        " links deep, the limit is " + std::to_string(kLinkDepth)};
  std::uint32_t free_slot = UINT32_MAX, existing = UINT32_MAX;
  for (std::uint32_t i = 0; i < kMaxLinks; ++i) {
    LinkSlot &l = s_->link(i);
    if (l.used.load()) {
      if (l.dst.load() == di)
        existing = i;
    } else if (free_slot == UINT32_MAX) {
      free_slot = i;
    }
  }
  if (existing == UINT32_MAX && free_slot == UINT32_MAX)
    return {Errc::full, "connect: all " + std::to_string(kMaxLinks) + " links are in use"};
  VarSlot &d = s_->var(di);
  // Nothing was refused: only now is an old link of dst replaced (a refusal changes nothing).
  if (existing != UINT32_MAX) { // rewire: replace the old source
    LinkSlot &l = s_->link(existing);
    s_->var(l.src.load()).link_out.fetch_sub(1);
    l.used.store(0);
    free_slot = existing;
  }
  LinkSlot &l = s_->link(free_slot);
  l.src.store(si);
  l.dst.store(di);
  l.used.store(1);
  d.gain_bits.store(std::bit_cast<std::uint64_t>(gain));
  d.offset_bits.store(std::bit_cast<std::uint64_t>(offset));
  s_->var(si).link_out.fetch_add(1);
  d.link_src.store(si + 1, std::memory_order_release);
  notify_changed(*s_, d, true);
  return {};
}

Status Blackboard::disconnect(std::string_view dst) {
  if (auto st = validate_name(dst); !st)
    return st;
  LockGuard g(s_->hdr->meta_lock);
  std::uint32_t di = lookup_locked(*s_, dst);
  if (di == UINT32_MAX)
    return {Errc::not_found, "disconnect: no variable '" + std::string(dst) + "'"};
  for (std::uint32_t i = 0; i < kMaxLinks; ++i) {
    LinkSlot &l = s_->link(i);
    if (l.used.load() && l.dst.load() == di) {
      s_->var(di).link_src.store(0, std::memory_order_release);
      s_->var(l.src.load()).link_out.fetch_sub(1);
      l.used.store(0);
      notify_changed(*s_, s_->var(di), true);
      return {};
    }
  }
  return {Errc::not_found, "disconnect: '" + std::string(dst) + "' is not connected"};
}

std::vector<LinkInfo> Blackboard::links() const {
  std::vector<LinkInfo> out;
  LockGuard g(s_->hdr->meta_lock);
  for (std::uint32_t i = 0; i < kMaxLinks; ++i) {
    LinkSlot &l = s_->link(i);
    if (!l.used.load())
      continue;
    VarSlot &s = s_->var(l.src.load()), &d = s_->var(l.dst.load());
    out.push_back({std::string(s.name, strnlen(s.name, sizeof s.name)),
                   std::string(d.name, strnlen(d.name, sizeof d.name)),
                   std::bit_cast<double>(d.gain_bits.load()),
                   std::bit_cast<double>(d.offset_bits.load())});
  }
  std::sort(out.begin(), out.end(), [](auto &a, auto &b) { return a.dst < b.dst; });
  return out;
}

// --- introspection ---------------------------------------------------------------------------

DaemonInfo Blackboard::daemon_info() const {
  DaemonInfo d;
  const Header &h = *s_->hdr;
  d.name = s_->bb_name;
  d.pid = h.daemon_pid;
  d.layout_version = h.layout_version;
  d.segment_bytes = h.total_size;
  d.capacity = h.user_capacity;
  d.used = h.vars_used.load() - h.sys_vars_used.load();
  d.clock = h.clock_external ? ClockMode::external : ClockMode::wall;
  d.now_ns = s_->now();
  d.deaths = h.deaths.load();
  for (std::uint32_t i = 0; i < kMaxSubs; ++i)
    d.subscriptions += s_->sub(i).owner.load() != 0;
  for (std::uint32_t i = 0; i < kMaxLinks; ++i)
    d.links += s_->link(i).used.load() != 0;
  for (int i = 0; i < kMaxProcesses; ++i)
    d.processes += s_->proc(i).state.load() == kProcAlive;
  for (std::uint32_t p = 0; p < h.pool_count; ++p) {
    PoolInfo pi;
    pi.chunk_size = h.pools[p].chunk_size;
    pi.count = h.pools[p].count;
    for (std::uint32_t k = 0; k < pi.count; ++k)
      if (meta_state(s_->chunk(h.pools[p].first_chunk + k).meta.load()) != kChunkFree)
        ++pi.used;
    d.pools.push_back(pi);
  }
  return d;
}

std::vector<ProcessInfo> Blackboard::processes() const {
  std::vector<ProcessInfo> out;
  for (int i = 0; i < kMaxProcesses; ++i) {
    ProcSlot &p = s_->proc(i);
    std::uint32_t st = p.state.load();
    if (st == kProcFree)
      continue;
    ProcessInfo pi;
    pi.slot = i;
    pi.pid = p.pid.load();
    pi.name = std::string(p.name, strnlen(p.name, sizeof p.name));
    pi.state = st == kProcAlive ? (p.hung.load() ? "hung" : "alive") : "dead";
    pi.attach_ns = p.attach_ns.load();
    pi.heartbeat_ns = p.heartbeat_ns.load();
    out.push_back(std::move(pi));
  }
  return out;
}

void Blackboard::heartbeat(std::uint32_t timeout_ms) {
  if (s_->slot < 0)
    return;
  ProcSlot &p = s_->proc(s_->slot);
  p.heartbeat_ns.store(std::uint64_t(mono_ns()), std::memory_order_relaxed);
  if (p.heartbeat_timeout_ms.load(std::memory_order_relaxed) != timeout_ms)
    p.heartbeat_timeout_ms.store(timeout_ms);
}

Status Blackboard::alive() const {
  if (gone(*s_))
    return gone_error(*s_);
  return {};
}

Status Blackboard::wait_gone(Deadline deadline) const {
  std::int64_t until = to_mono_ns(deadline);
  while (!gone(*s_))
    if (!futex_wait(s_->hdr->shutdown, 0, until) && !gone(*s_))
      return {};
  return gone_error(*s_);
}

std::uint64_t Blackboard::now_ns() const {
  return s_->now();
}
ClockMode Blackboard::clock_mode() const {
  return s_->hdr->clock_external ? ClockMode::external : ClockMode::wall;
}

} // namespace fb

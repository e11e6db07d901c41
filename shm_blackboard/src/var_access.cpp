#include <cmath>

#include "var_access.hpp"

namespace fb::detail {

bool slot_dead(const Shared &s, int slot) {
  if (slot < 0 || slot >= kMaxProcesses)
    return true;
  const ProcSlot &p = s.proc(slot);
  if (p.state.load() != kProcAlive)
    return true;
  return !pid_alive(p.pid.load());
}

Status type_error(const Shared &s, std::uint32_t idx, Type have, Type want) {
  const VarSlot &v = s.var(idx);
  return {Errc::type_mismatch, "variable '" + std::string(v.name, strnlen(v.name, sizeof v.name)) +
                                   "' is " + type_name(have) + ", not " + type_name(want)};
}

thread_local bool g_force_write = false;

Status check_range(const VarSlot &v, Type t, std::uint64_t w) {
  double x = t == Type::boolean ? double(w != 0)
             : t == Type::int64 ? double(std::bit_cast<std::int64_t>(w))
                                : std::bit_cast<double>(w);
  double lo = std::bit_cast<double>(v.range_lo_bits.load(std::memory_order_relaxed));
  double hi = std::bit_cast<double>(v.range_hi_bits.load(std::memory_order_relaxed));
  bool freq = v.ranged.load(std::memory_order_relaxed) == kRangeFreq;
  bool ok = std::isfinite(x) && (freq ? (x > 0 && x <= hi) : (x >= lo && x <= hi));
  if (ok)
    return {};
  std::string n(v.name, strnlen(v.name, sizeof v.name));
  return {Errc::invalid_argument,
          "'" + n + "' = " + to_string(t == Type::float64 ? Value{x} : Value{std::int64_t(x)}) +
              " is out of range " + (freq ? "(0, " : "[" + to_string(Value{lo}) + ", ") +
              to_string(Value{hi}) + "]" + (freq ? " Hz" : "") + " (the range modulate enforces)"};
}

Status check_actuator(const Shared &s, std::uint32_t act, std::uint32_t var) {
  if (act >= std::uint32_t(kMaxActuators) || s.owner || g_force_write)
    return {};
  const auto *acts = s.acts();
  const ActSlot &a = acts[act];
  std::int32_t holder = std::atomic_ref<std::int32_t>(const_cast<std::int32_t &>(a.holder))
                            .load(std::memory_order_acquire);
  if (holder <= 0 || holder > 64)
    return {}; // kMaxComponents
  const auto *comps = s.comps();
  const CompSlot &c = comps[holder - 1];
  auto ld32 = [](const std::int32_t &x) {
    return std::atomic_ref<std::int32_t>(const_cast<std::int32_t &>(x))
        .load(std::memory_order_relaxed);
  };
  std::int32_t pid = ld32(c.pid);
  if (ld32(c.proc_slot) == s.slot && pid == s.pid)
    return {};
  const VarSlot &v = s.var(var);
  return {Errc::refused,
          "cannot write '" + std::string(v.name, strnlen(v.name, sizeof v.name)) +
              "': it commands actuator '" + std::string(a.name, strnlen(a.name, sizeof a.name)) +
              "', held by '" + std::string(c.name, strnlen(c.name, sizeof c.name)) + "' (pid " +
              std::to_string(pid) + "); an operator may override with fbctl set --force"};
}

Status removed_error(const Shared &s, Handle h) {
  (void)s;
  return {Errc::removed, "variable (slot " + std::to_string(h.index) + ") was removed"};
}

void propagate_links(Shared &s, std::uint32_t src, int depth) {
  if (depth > kLinkDepth)
    return;
  for (std::uint32_t i = 0; i < kMaxLinks; ++i) {
    LinkSlot &l = s.link(i);
    if (!l.used.load(std::memory_order_acquire) || l.src.load(std::memory_order_relaxed) != src)
      continue;
    std::uint32_t d = l.dst.load(std::memory_order_relaxed);
    VarSlot &dv = s.var(d);
    notify_changed(s, dv);
    if (dv.link_out.load(std::memory_order_relaxed))
      propagate_links(s, d, depth + 1);
  }
}

static double word_to_double(Type t, std::uint64_t w) {
  switch (t) {
  case Type::boolean:
    return w ? 1.0 : 0.0;
  case Type::int64:
    return double(std::bit_cast<std::int64_t>(w));
  default:
    return std::bit_cast<double>(w);
  }
}

Status read_number(const Shared &s, Handle h, int depth, double &out, std::uint64_t &seq,
                   std::uint64_t &stamp, bool want_bool) {
  if (auto e = check_handle(s, h); !e)
    return e;
  const VarSlot &v = s.var(h.index);
  Type t = Type(v.type.load(std::memory_order_relaxed));
  if (want_bool ? t != Type::boolean
                : !(t == Type::boolean || t == Type::int64 || t == Type::float64))
    return type_error(s, h.index, t, want_bool ? Type::boolean : Type::float64);
  std::uint32_t link = v.link_src.load(std::memory_order_acquire);
  if (link && depth < kLinkDepth) {
    double gain = std::bit_cast<double>(v.gain_bits.load(std::memory_order_relaxed));
    double off = std::bit_cast<double>(v.offset_bits.load(std::memory_order_relaxed));
    const VarSlot &src = s.var(link - 1);
    double x;
    auto st = read_number(s, Handle{link - 1, src.gen.load(std::memory_order_acquire)}, depth + 1,
                          x, seq, stamp, false);
    if (!st)
      return st;
    out = gain * x + off;
  } else {
    std::uint64_t w0 = 0;
    seq = read_scalar(v, stamp, w0);
    out = seq ? word_to_double(t, w0) : 0.0;
    if (!seq)
      stamp = 0;
  }
  if (v.gen.load(std::memory_order_acquire) != h.gen)
    return removed_error(s, h);
  return {};
}

// A buffer's words (stamp, writer, payload) into out's stamp, writer and value.
static void decode_words(const Shared &s, Type t, const std::uint64_t *w, Sample &out) {
  out.stamp_ns = w[0];
  out.writer_pid = std::int32_t(w[1] >> 32);
  out.writer = writer_name(s, std::uint32_t((w[1] >> 16) & 0xffff), out.writer_pid);
  std::uint16_t len = std::uint16_t(w[1] & 0xffff);
  switch (t) {
  case Type::boolean:
    out.value = w[2] != 0;
    break;
  case Type::int64:
    out.value = std::bit_cast<std::int64_t>(w[2]);
    break;
  case Type::float64:
    out.value = std::bit_cast<double>(w[2]);
    break;
  case Type::string: {
    std::size_t n = std::min<std::size_t>(len, kMaxStringLen);
    out.value = std::string(reinterpret_cast<const char *>(&w[2]), n);
    break;
  }
  case Type::vector: {
    std::size_t n = std::min<std::size_t>(len, kMaxVectorLen);
    std::vector<double> vec(n);
    std::memcpy(vec.data(), &w[2], n * 8);
    out.value = std::move(vec);
    break;
  }
  case Type::blob:
    out.value = BlobRef{std::uint32_t(w[3]), std::uint32_t(w[2] >> 32)};
    break;
  default:
    break;
  }
}

Result<Sample> read_sample(const Shared &s, Handle h, int depth) {
  if (auto e = check_handle(s, h); !e)
    return e.error();
  const VarSlot &v = s.var(h.index);
  Sample out;
  Type t = Type(v.type.load(std::memory_order_relaxed));
  out.type = t;
  out.name = std::string(v.name, strnlen(v.name, sizeof v.name));
  std::uint32_t link = v.link_src.load(std::memory_order_acquire);
  if (link && depth < kLinkDepth && (t == Type::int64 || t == Type::float64)) {
    double d;
    auto st = read_number(s, h, depth, d, out.seq, out.stamp_ns, false);
    if (!st)
      return st.error();
    const VarSlot &src = s.var(link - 1);
    std::uint64_t w[2 + kValueWords];
    read_words(src, Type(src.type.load()), w);
    out.writer_pid = std::int32_t(w[1] >> 32);
    out.writer = writer_name(s, std::uint32_t((w[1] >> 16) & 0xffff), out.writer_pid);
    if (t == Type::int64)
      out.value = std::int64_t(std::llround(d));
    else
      out.value = d;
    if (!out.seq)
      out.value = std::monostate{};
    return out;
  }
  std::uint64_t w[2 + kValueWords];
  out.seq = read_words(v, t, w);
  if (v.gen.load(std::memory_order_acquire) != h.gen)
    return removed_error(s, h).error();
  if (out.seq)
    decode_words(s, t, w, out);
  return out;
}

Result<Sample> read_sample_before(const Shared &s, Handle h) {
  if (auto e = check_handle(s, h); !e)
    return e.error();
  const VarSlot &v = s.var(h.index);
  Sample out;
  out.type = Type(v.type.load(std::memory_order_relaxed));
  out.name = std::string(v.name, strnlen(v.name, sizeof v.name));
  if (v.link_src.load(std::memory_order_acquire))
    return Error{Errc::not_found, "'" + out.name + "' is linked: it has no write of its own"};
  std::uint64_t w[2 + kValueWords];
  out.seq = read_words_before(v, out.type, w);
  if (v.gen.load(std::memory_order_acquire) != h.gen)
    return removed_error(s, h).error();
  if (!out.seq)
    return Error{Errc::not_found, "'" + out.name + "': the write before the latest is not held"};
  decode_words(s, out.type, w, out);
  return out;
}

} // namespace fb::detail

// The hot path: locking, writing and reading one variable's double buffer.
//
// Why a double buffer with an owner field rather than a plain seqlock: a seqlock writer killed
// mid-write leaves the sequence odd and every reader spinning forever. Here the last complete
// value always sits in the buffer the writer is *not* touching, so readers never wait on a
// writer, and a dead writer's lock is taken over by the next writer (or cleared by fbd).
#pragma once

#include <bit>
#include <cstring>
#include <sched.h>

#include "shared.hpp"

namespace fb::detail {

using Word = std::atomic_ref<std::uint64_t>;
inline std::uint64_t load_word(const std::uint64_t &w) {
  return Word(const_cast<std::uint64_t &>(w)).load(std::memory_order_relaxed);
}
inline void store_word(std::uint64_t &w, std::uint64_t v) {
  Word(w).store(v, std::memory_order_relaxed);
}

bool slot_dead(const Shared &s, int slot);
std::string writer_name(const Shared &s, std::uint32_t slot, std::int32_t pid);

// Takes the variable's write lock. Returns the control word as it was (its seq).
inline std::uint64_t lock_var(const Shared &s, VarSlot &v) {
  const std::uint64_t me = std::uint64_t(s.slot) + 1;
  for (std::uint32_t i = 0;; ++i) {
    std::uint64_t c = v.ctrl.load(std::memory_order_relaxed);
    std::uint64_t owner = ctrl_owner(c);
    if (owner == 0 || owner == kDirty) {
      if (v.ctrl.compare_exchange_weak(c, (c & ~kOwnerMask) | me, std::memory_order_acquire)) {
        // Our buffer stores must not become visible before the owner field (readers' fences).
        std::atomic_thread_fence(std::memory_order_release);
        return c & ~kOwnerMask;
      }
      continue;
    }
    if (i >= 256 && (i & 255) == 0 && slot_dead(s, int(owner) - 1)) {
      // The holder died mid-write: its half-written buffer is the one we overwrite anyway.
      if (v.ctrl.compare_exchange_strong(c, (c & ~kOwnerMask) | me, std::memory_order_acquire)) {
        std::atomic_thread_fence(std::memory_order_release);
        return c & ~kOwnerMask;
      }
      continue;
    }
    if (i < 2048)
      cpu_relax();
    else
      sched_yield();
  }
}

void propagate_links(Shared &s, std::uint32_t src, int depth);

inline void notify_var(Shared &s, std::uint32_t idx, VarSlot &v) {
  notify_changed(s, v);
  if (v.link_out.load(std::memory_order_relaxed))
    propagate_links(s, idx, 0);
}

inline Status check_handle(const Shared &s, Handle h) {
  if (!h.valid() || h.index >= s.geo.capacity)
    return {Errc::invalid_argument, "invalid variable handle"};
  // A dead attachment never succeeds silently: its fbd is gone, its writes would reach no one.
  if (gone(s)) [[unlikely]]
    return gone_error(s);
  return {};
}

Status type_error(const Shared &s, std::uint32_t idx, Type have, Type want);
// An actuator's command variable: only its holder's process (or fbd, or a forced operator write)
// may write it while it is held.
Status check_actuator(const Shared &s, std::uint32_t act, std::uint32_t var);
extern thread_local bool g_force_write;
// A component's parameter or frequency (VarSlot::ranged): the range modulate() enforces.
Status check_range(const VarSlot &v, Type t, std::uint64_t word);
Status removed_error(const Shared &s, Handle h);

// A bridge's write of a value that was written elsewhere first: it keeps the origin's stamp and,
// where the origin's seq is ahead of ours, its seq too (seqs only move forward).
struct Replica {
  std::uint64_t seq = 0, stamp_ns = 0;
};

inline Status write_words(Shared &s, Handle h, Type t, const std::uint64_t *data,
                          std::size_t nwords, std::uint16_t len, const Replica *rep = nullptr) {
  if (auto e = check_handle(s, h); !e)
    return e;
  VarSlot &v = s.var(h.index);
  if (v.gen.load(std::memory_order_acquire) != h.gen)
    return removed_error(s, h);
  Type vt = Type(v.type.load(std::memory_order_relaxed));
  if (vt != t)
    return type_error(s, h.index, vt, t);
  // The control word keeps 56 bits of seq: a replica beyond them would wrap it to "never written"
  // and make the next local write vanish.
  if (rep && rep->seq >= (std::uint64_t(1) << 56) - 2) [[unlikely]]
    return {Errc::invalid_argument, "write_replica: seq " + std::to_string(rep->seq) +
                                        " is beyond the 56 bits a variable keeps"};
  if (v.ranged.load(std::memory_order_relaxed)) [[unlikely]]
    if (auto e = check_range(v, t, nwords ? data[0] : 0); !e)
      return e;
  if (std::uint32_t a = v.actuator.load(std::memory_order_relaxed)) [[unlikely]]
    if (auto e = check_actuator(s, a - 1, h.index); !e)
      return e;
  std::uint64_t c = lock_var(s, v);
  if (v.gen.load(std::memory_order_acquire) != h.gen) {
    v.ctrl.store(c | kDirty, std::memory_order_release); // nothing written, but be conservative
    return removed_error(s, h);
  }
  const std::uint64_t seq = ctrl_seq(c);
  std::uint64_t next = seq + 1;
  if (rep && rep->seq > next)
    next = rep->seq;
  const std::uint64_t stamp = rep ? rep->stamp_ns : s.now();
  auto fill = [&](std::uint64_t b) {
    store_word(value_word(v, b, 0), stamp);
    store_word(value_word(v, b, 1),
               std::uint64_t(std::uint32_t(s.pid)) << 32 | std::uint64_t(s.slot) << 16 | len);
    // Payload word i >= 1 lives at rest[i - 1] (indexed so: a pointer before the array's start
    // would be undefined behaviour, which clang's UBSan reports).
    std::uint64_t *rest = v.rest[b & 1];
    const std::size_t half = nwords / 2;
    if (nwords)
      store_word(v.word0[b & 1], data[0]);
    for (std::size_t i = 1; i < half; ++i)
      store_word(rest[i - 1], data[i]);
    if (auto hook = g_mid_write_hook.load(std::memory_order_relaxed))
      hook();
    for (std::size_t i = std::max<std::size_t>(half, 1); i < nwords; ++i)
      store_word(rest[i - 1], data[i]);
  };
  if (((next - seq) & 1) == 0) {
    // An even jump would land on the buffer readers are copying (buf[seq & 1]). So publish the
    // value at next-1 first, still holding the lock: readers then take that buffer while we
    // write the other one.
    fill(next - 1);
    v.ctrl.store((next - 1) << 8 | (std::uint64_t(s.slot) + 1), std::memory_order_release);
  }
  fill(next);
  v.ctrl.store(next << 8, std::memory_order_release);
  notify_var(s, h.index, v);
  return {};
}

inline std::size_t payload_words(Type t, std::uint16_t len) {
  switch (t) {
  case Type::string:
    return std::min<std::size_t>((len + 7) / 8, kValueWords);
  case Type::vector:
    return std::min<std::size_t>(len, kValueWords);
  case Type::blob:
    return 2;
  default:
    return 1;
  }
}

// Buffer b's words into out (out[0..1] header, out[2..] payload), then an acquire fence: the
// caller re-reads the control word to know whether they are whole.
inline void copy_buffer(const VarSlot &v, Type t, std::uint64_t b, std::uint64_t *out) {
  out[0] = load_word(value_word(v, b, 0));
  out[1] = load_word(value_word(v, b, 1));
  std::size_t n = payload_words(t, std::uint16_t(out[1] & 0xffff));
  const std::uint64_t *rest = v.rest[b & 1];
  if (n)
    out[2] = load_word(v.word0[b & 1]);
  for (std::size_t i = 1; i < n; ++i)
    out[2 + i] = load_word(rest[i - 1]);
  std::atomic_thread_fence(std::memory_order_acquire);
}

// Copies the last complete value of v: out[0..1] header words, out[2..] payload. Returns its seq
// (0: never written). Lock-free: retries only if a writer lapped us onto our own buffer.
inline std::uint64_t read_words(const VarSlot &v, Type t, std::uint64_t *out) {
  for (;;) {
    std::uint64_t c = v.ctrl.load(std::memory_order_acquire);
    std::uint64_t seq = ctrl_seq(c);
    if (seq == 0)
      return 0;
    copy_buffer(v, t, seq, out);
    std::uint64_t c2 = v.ctrl.load(std::memory_order_relaxed);
    std::uint64_t s2 = ctrl_seq(c2);
    // Same seq: any writer is on the other buffer. seq+1 with no owner: the next write went to
    // the other buffer and no one has started on ours. Anything else may have overwritten ours.
    if (s2 == seq || (s2 == seq + 1 && ctrl_owner(c2) == 0))
      return seq;
    cpu_relax();
  }
}

// The write before the current one, while the blackboard still holds it: its buffer is the one
// the next write takes, so it is whole only while no write is under way (owner 0, and the control
// word unchanged across the copy; a dead writer's kDirty is an owner too). Returns its seq, or 0
// when it is not held (written fewer than twice, a write under way or done meanwhile).
inline std::uint64_t read_words_before(const VarSlot &v, Type t, std::uint64_t *out) {
  std::uint64_t c = v.ctrl.load(std::memory_order_acquire);
  std::uint64_t seq = ctrl_seq(c);
  if (seq < 2 || ctrl_owner(c) != 0)
    return 0;
  copy_buffer(v, t, seq - 1, out);
  return v.ctrl.load(std::memory_order_relaxed) == c ? seq - 1 : 0;
}

// The scalar fast path: stamp and first payload word, both on line 0.
inline std::uint64_t read_scalar(const VarSlot &v, std::uint64_t &stamp, std::uint64_t &w0) {
  for (;;) {
    std::uint64_t c = v.ctrl.load(std::memory_order_acquire);
    std::uint64_t seq = ctrl_seq(c);
    if (seq == 0)
      return 0;
    stamp = load_word(v.stamp[seq & 1]);
    w0 = load_word(v.word0[seq & 1]);
    std::atomic_thread_fence(std::memory_order_acquire);
    std::uint64_t c2 = v.ctrl.load(std::memory_order_relaxed);
    std::uint64_t s2 = ctrl_seq(c2);
    if (s2 == seq || (s2 == seq + 1 && ctrl_owner(c2) == 0))
      return seq;
    cpu_relax();
  }
}

// A linked variable's control word is its source's (what its reads follow).
inline std::uint64_t effective_ctrl(const Shared &s, std::uint32_t idx) {
  for (int d = 0; d <= kLinkDepth; ++d) {
    const VarSlot &v = s.var(idx);
    std::uint32_t l = v.link_src.load(std::memory_order_acquire);
    if (!l)
      return v.ctrl.load(std::memory_order_acquire) & ~kOwnerMask;
    idx = l - 1;
  }
  return 0;
}

Status read_number(const Shared &s, Handle h, int depth, double &out, std::uint64_t &seq,
                   std::uint64_t &stamp, bool want_bool);
Result<Sample> read_sample(const Shared &s, Handle h, int depth);
// read_words_before() as a Sample: not_found when that write is no longer held (or h is linked).
Result<Sample> read_sample_before(const Shared &s, Handle h);

} // namespace fb::detail

#include "shared.hpp"
#include "var_access.hpp"

namespace fb::detail {

Reclaimed reclaim(Shared &s, int slot) {
  Reclaimed r;
  const std::uint64_t owner = std::uint64_t(slot) + 1;
  // Write locks: mark dirty (unlocked, "a write was in progress") so no reader that started on
  // the half-written buffer can validate, and the next writer simply overwrites it.
  std::uint32_t n = std::min(s.hdr->var_cursor.load(), s.geo.capacity);
  for (std::uint32_t i = 0; i < n; ++i) {
    VarSlot &v = s.var(i);
    std::uint64_t c = v.ctrl.load();
    while (ctrl_owner(c) == owner) {
      if (v.ctrl.compare_exchange_weak(c, (c & ~kOwnerMask) | kDirty)) {
        ++r.locks;
        break;
      }
    }
  }
  // Views (holder bits) and loans.
  const std::uint64_t bit = 1ull << (slot % 64);
  for (std::uint32_t ci = 0; ci < s.geo.total_chunks; ++ci) {
    ChunkSlot &c = s.chunk(ci);
    if (c.holders[slot / 64].fetch_and(~bit) & bit)
      ++r.views;
    std::uint64_t m = c.meta.load();
    if (meta_state(m) == kChunkLoaned && meta_owner(m) == owner)
      ++r.loans;
    try_free_chunk(s, ci);
  }
  // Subscriptions: un-count blocked waiters, free the slots, let a lockstep driver re-check.
  for (std::uint32_t i = 0; i < kMaxSubs; ++i) {
    SubSlot &sub = s.sub(i);
    if (sub.owner.load() != owner)
      continue;
    if (sub.kind.load() == kSubChange && sub.waiting.exchange(0))
      s.var(sub.var.load()).waiters.fetch_sub(1);
    sub.owner.store(0);
    ++r.subs;
  }
  s.hdr->ack.fetch_add(1);
  futex_wake(s.hdr->ack);
  return r;
}

int sweep(Shared &s) {
  int freed = 0;
  for (std::uint32_t ci = 0; ci < s.geo.total_chunks; ++ci) {
    ChunkSlot &c = s.chunk(ci);
    std::uint64_t before = c.meta.load();
    if (meta_state(before) == kChunkFree)
      continue;
    try_free_chunk(s, ci);
    if (meta_state(c.meta.load()) == kChunkFree)
      ++freed;
  }
  return freed;
}

} // namespace fb::detail

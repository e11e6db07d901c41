#include "fb/blob.hpp"

#include <algorithm>
#include <sched.h>

#include "shared.hpp"
#include "var_access.hpp"

namespace fb {
using namespace detail;

namespace detail {

// Is chunk c still reachable by a reader of its variable? Monotone: once false, false forever,
// because the variable's control word only moves forward (see layout.hpp).
static bool referenced(const Shared &s, const ChunkSlot &c, std::uint32_t idx, std::uint32_t gen) {
  std::uint32_t vi = c.var.load(std::memory_order_acquire);
  if (vi >= s.geo.capacity)
    return false;
  const VarSlot &v = s.var(vi);
  std::uint64_t p = c.pub_seq.load(std::memory_order_acquire);
  std::uint64_t ctrl = v.ctrl.load(std::memory_order_seq_cst);
  if (v.gen.load() != c.var_gen.load())
    return false;
  std::uint64_t seq = ctrl_seq(ctrl);
  bool reachable = p == seq || (p + 1 == seq && ctrl_owner(ctrl) == 0);
  if (!reachable)
    return false;
  std::uint64_t ref = load_word(value_word(v, p, 2));
  return ref == (std::uint64_t(idx) << 32 | gen);
}

void try_free_chunk(Shared &s, std::uint32_t idx) {
  ChunkSlot &c = s.chunk(idx);
  std::uint64_t m = c.meta.load(std::memory_order_seq_cst);
  std::uint64_t state = meta_state(m);
  if (state == kChunkFree)
    return;
  if (state == kChunkLoaned) {
    int owner = int(meta_owner(m)) - 1;
    if (!slot_dead(s, owner))
      return;
    // The loaner died. If it got as far as publishing the control word, the chunk is the
    // variable's current value: keep it, as published. Otherwise it was never visible.
    std::uint64_t next = referenced(s, c, idx, meta_gen(m))
                             ? chunk_meta(kChunkPublished, 0, meta_gen(m))
                             : chunk_meta(kChunkFree, 0, meta_gen(m));
    c.meta.compare_exchange_strong(m, next);
    return;
  }
  // Order matters: unreferenced first, then no holders (see view()).
  if (referenced(s, c, idx, meta_gen(m)))
    return;
  if (c.holders[0].load(std::memory_order_seq_cst) | c.holders[1].load(std::memory_order_seq_cst))
    return;
  c.meta.compare_exchange_strong(m, chunk_meta(kChunkFree, 0, meta_gen(m)));
}

} // namespace detail

BlobLoan::BlobLoan(BlobLoan &&o) noexcept {
  *this = std::move(o);
}
BlobLoan &BlobLoan::operator=(BlobLoan &&o) noexcept {
  if (this != &o) {
    release(); // our own chunk back first (not this->~BlobLoan(): a live object's destructor is UB)
    shared_ = std::move(o.shared_);
    var_ = o.var_;
    var_gen_ = o.var_gen_;
    chunk_ = o.chunk_;
    chunk_gen_ = o.chunk_gen_;
    data_ = o.data_;
    capacity_ = o.capacity_;
    header_ = o.header_;
    o.shared_.reset();
  }
  return *this;
}
BlobLoan::~BlobLoan() {
  release();
}
// An unpublished loan's chunk goes back to its pool.
void BlobLoan::release() noexcept {
  if (!shared_)
    return;
  ChunkSlot &c = shared_->chunk(chunk_);
  std::uint64_t m = chunk_meta(kChunkLoaned, std::uint64_t(shared_->slot) + 1, chunk_gen_);
  c.meta.compare_exchange_strong(m, chunk_meta(kChunkFree, 0, chunk_gen_));
  shared_.reset();
}

BlobView::BlobView(BlobView &&o) noexcept {
  *this = std::move(o);
}
BlobView &BlobView::operator=(BlobView &&o) noexcept {
  if (this != &o) {
    release();
    shared_ = std::move(o.shared_);
    chunk_ = o.chunk_;
    data_ = o.data_;
    header_ = o.header_;
    seq_ = o.seq_;
    stamp_ = o.stamp_;
    o.shared_.reset();
  }
  return *this;
}
BlobView::~BlobView() {
  release();
}

static void drop_hold(Shared &s, std::uint32_t chunk) {
  bool last;
  {
    std::lock_guard g(s.view_mu);
    last = --s.view_counts[chunk] == 0;
    if (last)
      s.chunk(chunk).holders[s.slot / 64].fetch_and(~(1ull << (s.slot % 64)),
                                                    std::memory_order_seq_cst);
  }
  if (last)
    try_free_chunk(s, chunk);
}

static void take_hold(Shared &s, std::uint32_t chunk) {
  std::lock_guard g(s.view_mu);
  if (s.view_counts[chunk]++ == 0)
    s.chunk(chunk).holders[s.slot / 64].fetch_or(1ull << (s.slot % 64), std::memory_order_seq_cst);
}

void BlobView::release() {
  if (!shared_)
    return;
  drop_hold(*shared_, chunk_);
  shared_.reset();
}

Result<BlobLoan> Blackboard::loan(Handle h, std::size_t bytes) {
  if (auto e = check_handle(*s_, h); !e)
    return e.error();
  VarSlot &v = s_->var(h.index);
  if (v.gen.load(std::memory_order_acquire) != h.gen)
    return removed_error(*s_, h).error();
  Type t = Type(v.type.load());
  if (t != Type::blob)
    return type_error(*s_, h.index, t, Type::blob).error();
  Header &hd = *s_->hdr;
  std::uint64_t largest = 0;
  for (std::uint32_t p = 0; p < hd.pool_count; ++p)
    largest = std::max(largest, hd.pools[p].chunk_size);
  if (bytes > largest)
    return Error{Errc::too_large, "blob of " + std::to_string(bytes) + " bytes for '" + name(h) +
                                      "': the largest pool chunk is " + std::to_string(largest) +
                                      " bytes (fbd --pool SIZE:COUNT)"};
  std::string tried;
  // Smallest pool that fits first, then larger ones.
  std::vector<std::uint32_t> order;
  for (std::uint32_t p = 0; p < hd.pool_count; ++p)
    if (hd.pools[p].chunk_size >= bytes)
      order.push_back(p);
  std::sort(order.begin(), order.end(),
            [&](auto a, auto b) { return hd.pools[a].chunk_size < hd.pools[b].chunk_size; });
  for (std::uint32_t p : order) {
    PoolDesc &pd = hd.pools[p];
    std::uint32_t start = pd.cursor.load(std::memory_order_relaxed);
    for (std::uint32_t k = 0; k < pd.count; ++k) {
      std::uint32_t ci = pd.first_chunk + (start + k) % pd.count;
      ChunkSlot &c = s_->chunk(ci);
      std::uint64_t m = c.meta.load();
      if (meta_state(m) != kChunkFree)
        continue;
      std::uint32_t gen = meta_gen(m) + 1;
      if (!c.meta.compare_exchange_strong(
              m, chunk_meta(kChunkLoaned, std::uint64_t(s_->slot) + 1, gen)))
        continue;
      pd.cursor.store((start + k + 1) % pd.count, std::memory_order_relaxed);
      c.var.store(UINT32_MAX); // not yet aimed at a variable: unreferenced if we die now
      BlobLoan l;
      l.shared_ = s_;
      l.var_ = h.index;
      l.var_gen_ = h.gen;
      l.chunk_ = ci;
      l.chunk_gen_ = gen;
      l.data_ = s_->chunk_data(ci);
      l.capacity_ = c.capacity;
      l.header_.size = std::uint32_t(bytes);
      return l;
    }
    if (!tried.empty())
      tried += ", ";
    tried += std::to_string(pd.chunk_size) + "x" + std::to_string(pd.count);
  }
  return Error{Errc::pool_exhausted, "no free blob chunk of >= " + std::to_string(bytes) +
                                         " bytes for '" + name(h) + "' (pools " + tried +
                                         " all in use: release views or add --pool)"};
}

Status Blackboard::publish(BlobLoan &&loan) {
  if (!loan.shared_)
    return {Errc::invalid_argument, "publish: empty loan"};
  if (loan.shared_ != s_)
    return {Errc::invalid_argument, "publish: loan from another blackboard"};
  BlobLoan l = std::move(loan);
  if (l.header_.size > l.capacity_)
    return {Errc::too_large, "publish: header.size " + std::to_string(l.header_.size) +
                                 " exceeds the chunk's " + std::to_string(l.capacity_) + " bytes"};
  Handle h{l.var_, l.var_gen_};
  VarSlot &v = s_->var(l.var_);
  if (v.gen.load(std::memory_order_acquire) != l.var_gen_)
    return removed_error(*s_, h);
  ChunkSlot &c = s_->chunk(l.chunk_);
  c.header = l.header_;
  std::uint64_t ctrl = lock_var(*s_, v);
  std::uint64_t seq = ctrl_seq(ctrl);
  const std::uint64_t b = seq + 1;
  std::uint64_t old = load_word(value_word(v, b, 2));
  bool had_old = load_word(value_word(v, b, 1)) != 0 || old != 0;
  c.var_gen.store(l.var_gen_);
  c.pub_seq.store(seq + 1);
  c.var.store(l.var_, std::memory_order_release);
  store_word(value_word(v, b, 0), s_->now());
  store_word(value_word(v, b, 1),
             std::uint64_t(std::uint32_t(s_->pid)) << 32 | std::uint64_t(s_->slot) << 16);
  store_word(value_word(v, b, 2), std::uint64_t(l.chunk_) << 32 | l.chunk_gen_);
  if (auto hook = g_mid_write_hook.load(std::memory_order_relaxed))
    hook();
  store_word(value_word(v, b, 3), l.header_.size);
  v.ctrl.store((seq + 1) << 8, std::memory_order_seq_cst);
  std::uint64_t m = chunk_meta(kChunkLoaned, std::uint64_t(s_->slot) + 1, l.chunk_gen_);
  c.meta.compare_exchange_strong(m, chunk_meta(kChunkPublished, 0, l.chunk_gen_));
  l.shared_.reset(); // the variable owns the chunk now
  if (had_old && std::uint32_t(old >> 32) < s_->geo.total_chunks)
    try_free_chunk(*s_, std::uint32_t(old >> 32));
  notify_var(*s_, l.var_, v);
  return {};
}

Result<BlobView> Blackboard::view(Handle h) const {
  if (auto e = check_handle(*s_, h); !e)
    return e.error();
  VarSlot &v = s_->var(h.index);
  Type t = Type(v.type.load());
  if (t != Type::blob)
    return type_error(*s_, h.index, t, Type::blob).error();
  for (int attempt = 0; attempt < 100000; ++attempt) {
    if (v.gen.load(std::memory_order_acquire) != h.gen)
      return removed_error(*s_, h).error();
    std::uint64_t w[4];
    std::uint64_t seq = read_words(v, Type::blob, w);
    if (seq == 0)
      return Error{Errc::not_found, "blob '" + name(h) + "' has no value yet"};
    std::uint32_t ci = std::uint32_t(w[2] >> 32), gen = std::uint32_t(w[2]);
    if (ci >= s_->geo.total_chunks)
      continue;
    take_hold(*s_, ci);
    ChunkSlot &c = s_->chunk(ci);
    // Holder bit first, then re-validate (seq_cst both): a freer that missed our bit must have
    // seen the chunk unreferenced before we look, and then we see that too and back off.
    std::uint64_t m = c.meta.load(std::memory_order_seq_cst);
    std::uint64_t c2 = v.ctrl.load(std::memory_order_seq_cst);
    std::uint64_t s2 = ctrl_seq(c2);
    bool ok = meta_state(m) == kChunkPublished && meta_gen(m) == gen &&
              (s2 == seq || (s2 == seq + 1 && ctrl_owner(c2) == 0));
    if (!ok) {
      drop_hold(*s_, ci);
      if (attempt > 64)
        sched_yield();
      continue;
    }
    BlobView bv;
    bv.shared_ = s_;
    bv.chunk_ = ci;
    bv.data_ = s_->chunk_data(ci);
    bv.header_ = c.header;
    bv.header_.size = std::uint32_t(std::min<std::uint64_t>(w[3], c.capacity));
    bv.seq_ = seq;
    bv.stamp_ = w[0];
    return bv;
  }
  return Error{Errc::timeout, "view('" + name(h) + "'): could not pin a stable value"};
}

} // namespace fb

// Process-local state of one attachment, and the segment operations fbd needs (create, reclaim a
// dead process, sweep). Internal: components use fb/blackboard.hpp.
#pragma once

#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "fb/blackboard.hpp"
#include "layout.hpp"

namespace fb::detail {

struct DaemonWatch;

// Where each table is and how long, copied from the header once it is validated: every access
// goes through this private copy, so a process that rewrites the shared header afterwards moves
// nothing, and an index read from shared memory (a hash entry, a link's ends, a chunk's variable)
// that is out of its table's range lands on a private zeroed slot (free, empty) instead of
// outside the table.
struct Geometry {
  std::uint64_t procs_off = 0, subs_off = 0, links_off = 0, hash_off = 0, vars_off = 0,
                chunks_off = 0, comps_off = 0, acts_off = 0, logs_off = 0;
  std::uint32_t capacity = 0, hash_cap = 0, total_chunks = 0;
};

struct Shared {
  std::string bb_name;
  std::string proc_name;
  std::byte *base = nullptr;
  std::size_t size = 0;
  Header *hdr = nullptr;
  Geometry geo;
  int slot = -1;        // registry slot, -1 = not registered (fbd while creating)
  std::int32_t pid = 0; // cached: getpid() is a syscall on current glibc
  bool owner = false;
  std::mutex view_mu; // guards view_counts: several views of one chunk share one holder bit
  std::vector<std::uint32_t> view_counts;
  DaemonWatch *watch = nullptr; // the thread that sees fbd die (liveness.cpp)

  ~Shared();
  void set_geometry(); // from *hdr, validated
  ProcSlot &proc(int i) const {
    return unsigned(i) < unsigned(kMaxProcesses) ? at<ProcSlot>(geo.procs_off, i) : junk_->proc;
  }
  SubSlot &sub(std::uint32_t i) const {
    return i < kMaxSubs ? at<SubSlot>(geo.subs_off, i) : junk_->sub;
  }
  LinkSlot &link(std::uint32_t i) const {
    return i < kMaxLinks ? at<LinkSlot>(geo.links_off, i) : junk_->link;
  }
  std::atomic<std::uint32_t> &hash(std::uint32_t i) const {
    return i < geo.hash_cap ? at<std::atomic<std::uint32_t>>(geo.hash_off, i) : junk_->hash;
  }
  VarSlot &var(std::uint32_t i) const {
    return i < geo.capacity ? at<VarSlot>(geo.vars_off, i) : junk_->var;
  }
  ChunkSlot &chunk(std::uint32_t i) const {
    return i < geo.total_chunks ? at<ChunkSlot>(geo.chunks_off, i) : junk_->chunk;
  }
  CompSlot *comps() const { return &at<CompSlot>(geo.comps_off, 0); }
  ActSlot *acts() const { return &at<ActSlot>(geo.acts_off, 0); }
  LogSlot &log(std::uint64_t n) const {
    return at<LogSlot>(geo.logs_off, std::uint32_t(n % kLogSlots));
  }
  std::byte *chunk_data(std::uint32_t i) const { return base + chunk(i).data_offset; }
  std::uint64_t now() const;

private:
  template <class T> T &at(std::uint64_t off, std::uint32_t i) const {
    return reinterpret_cast<T *>(base + off)[i];
  }
  struct Junk {
    ProcSlot proc{};
    SubSlot sub{};
    LinkSlot link{};
    std::atomic<std::uint32_t> hash{0};
    VarSlot var{};
    ChunkSlot chunk{};
  };
  std::unique_ptr<Junk> junk_ = std::make_unique<Junk>();
};

struct SegmentConfig {
  std::uint32_t capacity = 1024;
  std::vector<std::pair<std::uint64_t, std::uint32_t>> pools; // chunk size, count
  unsigned mode = 0660;
  bool external_clock = false;
  std::uint32_t max_attach_per_process = 0; // 0: no limit
};

std::string segment_path(const std::string &name); // /dev/shm/fb.NAME
Status validate_blackboard_name(std::string_view name);
// Creates and initialises the segment (the caller holds the daemon lock) and maps it.
Result<std::shared_ptr<Shared>> create_segment(const std::string &name, const SegmentConfig &cfg);
Result<std::shared_ptr<Shared>> open_segment(const std::string &name);
// Every offset, count and size of a mapped header against the file's size (attach runs it
// before using any of them; a fuzzer runs it on anything).
Status validate_layout(const std::string &name, const Header &h, std::uint64_t size);
std::uint64_t layout_size(const SegmentConfig &cfg, std::uint32_t *hash_cap = nullptr);

bool pid_alive(std::int32_t pid);
std::uint64_t proc_start_time(std::int32_t pid); // 0 if unknown
// Exited (a zombie counts), or the pid names another process than the one started at
// start_time (0: unknown, not compared). The pidfd-less way to see a death (fb/kernel.hpp).
bool proc_gone(std::int32_t pid, std::uint64_t start_time);

// fbd's side. reclaim(): a dead process's write locks, views, loans and subscriptions. sweep():
// frees chunks orphaned by a crash at any point of a publish (a backstop, idempotent).
struct Reclaimed {
  int locks = 0, views = 0, loans = 0, subs = 0;
};
Reclaimed reclaim(Shared &s, int slot);
int sweep(Shared &s);
void try_free_chunk(Shared &s, std::uint32_t c);
bool slot_dead(const Shared &s, int slot);
// v's owner becomes this attachment's process (declare, a parameter's or command's registration).
void take_ownership(const Shared &s, VarSlot &v);

// fbd, on a process death: its components are crashed, their actuators and subtrees released.
int release_components_of(Blackboard &bb, int proc_slot, std::int32_t pid);
// fbd, on a missed heartbeat: the process's actuators go to their safe values and are released,
// remembered as suspended; on its recovery they are given back where still free (else the
// component is deactivated). Both return the number of actuators moved.
int suspend_actuators_of(Blackboard &bb, int proc_slot, std::int32_t pid);
int resume_actuators_of(Blackboard &bb, int proc_slot, std::int32_t pid);

// Daemon liveness (liveness.cpp). hdr->shutdown: 0 live, kGoneShutdown after SIGINT/SIGTERM to
// fbd, kGoneDied once any attached process saw fbd die.
inline constexpr std::uint32_t kGoneShutdown = 1, kGoneDied = 2;
void start_watch(Shared &s);
void stop_watch(Shared &s);
// Marks the segment gone (first reason wins) and wakes every waiter of every kind.
void announce_gone(Shared &s, std::uint32_t why);
void wake_everyone(Shared &s);
// Wakes every periodic wait on the external clock (the clock word and each lockstep
// subscriber's own), so each re-checks its state: a component's state changed, or fbd is gone.
void nudge_clock_waiters(Shared &s);
std::string gone_message(const Shared &s);
Error gone_error(const Shared &s);
inline bool gone(const Shared &s) {
  return s.hdr->shutdown.load(std::memory_order_relaxed) != 0;
}

// A variable changed (written, linked, removed): +1 on its futex word and a wake of whoever
// sleeps on it. always: wake without looking at its waiters count (rare paths). The segment-wide
// word is for WaitSets on kernels without futex_waitv; both loads pair, seq_cst, with a waiter's
// count increment before its re-check (Dekker).
inline void notify_changed(Shared &s, VarSlot &v, bool always = false) {
  v.notify.fetch_add(1, std::memory_order_seq_cst);
  if (always || v.waiters.load(std::memory_order_seq_cst))
    futex_wake(v.notify);
  Header &h = *s.hdr;
  if (h.any_waiters.load(std::memory_order_seq_cst)) {
    h.any_notify.fetch_add(1, std::memory_order_seq_cst);
    futex_wake(h.any_notify);
  }
}

struct Access {
  static Blackboard make(std::shared_ptr<Shared> s) { return Blackboard(std::move(s)); }
  static Shared &shared(Blackboard &b) { return *b.s_; }
  static std::shared_ptr<Shared> ptr(const Blackboard &b) { return b.s_; }
};

} // namespace fb::detail

// The shared-memory segment: one fixed layout, created by fbd, mapped by every process.
//
//   Header | ProcSlot[128] | SubSlot[max_subs] | LinkSlot[max_links] | hash[hash_cap]
//          | VarSlot[capacity] | LogSlot[kLogSlots] | ChunkSlot[total_chunks]
//          | chunk payloads (pool by pool)
//
// Everything is addressed by index or offset, never by pointer, so each process may map the
// segment anywhere. Bump kLayoutVersion on any change here.
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <iterator>

#include "fb/activation.hpp"
#include "fb/blob.hpp"
#include "fb/log.hpp"
#include "fb/types.hpp"
#include "futex.hpp"

namespace fb::detail {

inline constexpr std::uint64_t kMagic = 0x31424C4B4F424246ull; // "FBBOKLB1"
inline constexpr std::uint32_t kLayoutVersion = 12;
inline constexpr std::size_t kValueWords = kMaxVectorLen; // 512 bytes: vector, string or blob ref
inline constexpr int kMaxPools = 8;
inline constexpr std::uint32_t kMaxSubs = 1024;
inline constexpr std::uint32_t kMaxLinks = 256;
inline constexpr int kLinkDepth = 16;
// Variable slots fbd adds above --capacity for its own sys/ variables.
inline constexpr std::uint32_t kSysReserve = std::uint32_t(kMaxProcesses) + 64;

// --- variable control word -------------------------------------------------------------------
// ctrl = seq << 8 | owner. owner: 0 = unlocked, 1..128 = registry slot+1 writing, kDirty =
// unlocked after a writer died mid-write. A write goes to buf[(seq+1) & 1] while buf[seq & 1]
// keeps the last complete value, so readers never wait on a writer, live or dead. kDirty keeps
// the "a write is in progress" meaning for readers that started on the older buffer, so a dead
// writer's half-written buffer can never validate (see read_words()).
inline constexpr std::uint64_t kOwnerMask = 0xff;
inline constexpr std::uint64_t kDirty = 0xff;
inline std::uint64_t ctrl_seq(std::uint64_t c) {
  return c >> 8;
}
inline std::uint64_t ctrl_owner(std::uint64_t c) {
  return c & kOwnerMask;
}

// A variable is two buffers (see ctrl above) whose words are, by index: 0 stamp_ns, 1 writer
// pid << 32 | slot << 16 | len, 2.. payload. Line 0 holds everything a scalar read or write
// touches (control, notify, both stamps and both first payload words), so a scalar ping-pong
// moves one cache line per direction. All buffer words are accessed through std::atomic_ref
// (relaxed) because readers copy them while a writer may overwrite them.
struct alignas(64) VarSlot {
  // --- line 0
  std::atomic<std::uint64_t> ctrl;
  std::atomic<std::uint32_t> notify; // futex word: +1 per write (and per linked source write)
  std::atomic<std::uint32_t>
      waiters;                    // blocked subscribers; may over-count after a crash, never under
  std::atomic<std::uint32_t> gen; // odd: declared. Bumped on declare and on remove.
  std::atomic<std::uint32_t> type;
  std::atomic<std::uint32_t> link_src; // dst side: src index + 1, 0 = not linked
  std::atomic<std::uint32_t> link_out; // src side: number of links reading this variable
  std::uint64_t stamp[2];
  std::uint64_t word0[2];
  // --- line 1..
  std::uint64_t info[2];
  std::atomic<std::uint64_t> gain_bits, offset_bits;
  std::atomic<std::uint32_t> reserved; // 1: one of fbd's sys/ variables (not counted in --capacity)
  std::atomic<std::uint32_t> actuator; // ActSlot index + 1 when it commands an actuator, else 0
  // A component's parameter or frequency: every write, by any path, is range-checked as
  // modulate() checks it (a RangeKind).
  std::atomic<std::uint32_t> ranged;
  std::atomic<std::uint64_t> range_lo_bits, range_hi_bits;
  // Who may remove it: the process that declared it, or the one that made it a component's
  // parameter or an actuator's command (registry slot + 1, its pid and start time; 0 = fbd or
  // nobody). Anyone else is refused while that process lives (Blackboard::remove).
  std::atomic<std::uint32_t> owner_slot;
  std::atomic<std::int32_t> owner_pid;
  std::atomic<std::uint64_t> owner_start;
  char name[kMaxNameLen + 1];
  std::uint64_t rest[2][kValueWords - 1];
};
static_assert(offsetof(VarSlot, word0) + sizeof(VarSlot::word0) <= 64, "line 0 overflows");

// Word i of buffer b (see VarSlot).
inline std::uint64_t &value_word(VarSlot &v, std::uint64_t b, std::size_t i) {
  b &= 1;
  switch (i) {
  case 0:
    return v.stamp[b];
  case 1:
    return v.info[b];
  case 2:
    return v.word0[b];
  default:
    return v.rest[b][i - 3];
  }
}
inline const std::uint64_t &value_word(const VarSlot &v, std::uint64_t b, std::size_t i) {
  return value_word(const_cast<VarSlot &>(v), b, i);
}

enum ProcState : std::uint32_t { kProcFree = 0, kProcAlive = 1, kProcDying = 2, kProcDead = 3 };

struct alignas(64) ProcSlot {
  std::atomic<std::uint32_t> state;
  std::atomic<std::uint32_t> hung;
  std::atomic<std::int32_t> pid;
  std::atomic<std::uint32_t> heartbeat_timeout_ms;
  std::atomic<std::uint64_t> start_time; // /proc/PID/stat starttime: tells pid reuse apart
  std::atomic<std::uint64_t> attach_ns;
  std::atomic<std::uint64_t> heartbeat_ns;
  std::atomic<std::uint64_t> dead_ns;
  char name[32];
};

// VarSlot::ranged: none, a parameter's [lo, hi], or a frequency's (0, hi].
enum RangeKind : std::uint32_t { kRangeNone = 0, kRangeParam = 1, kRangeFreq = 2 };

enum SubKind : std::uint32_t { kSubChange = 1, kSubPeriodic = 2 };

struct alignas(64) SubSlot {
  std::atomic<std::uint32_t> owner; // registry slot + 1; 0 = free
  std::atomic<std::uint32_t> kind;
  std::atomic<std::uint32_t> var;
  std::atomic<std::uint32_t> waiting; // 1 while counted in var's waiters
  std::atomic<std::uint32_t> lockstep;
  std::atomic<std::int32_t> order;
  std::atomic<std::uint64_t> period_ns;
  std::atomic<std::uint64_t> next_due_ns;
  std::atomic<std::uint64_t> delivered;
  std::atomic<std::uint32_t> joined_phase; // lockstep: release_phase when it was made
  // futex: a lockstep subscriber sleeps here, so the clock wakes only the subscribers it
  // releases (on the shared clock word every step woke every component of the tree).
  std::atomic<std::uint32_t> wake;
};

// One line of the log (fb/log.hpp). seq: 0 never written, 2n+1 while line n is written, 2n+2 once
// it is whole. words: 0 wall_ns, 1 bb_ns, 2 pid << 32 | level << 24 | name_len << 16 | text_len,
// 3 a checksum of the rest and n (a writer frozen mid-copy while the ring wrapped past it can tear
// a slot another writer then completes: the checksum tells), 4..7 name, 8..30 text.
struct alignas(64) LogSlot {
  std::atomic<std::uint64_t> seq;
  std::uint64_t words[31];
};
inline constexpr std::size_t kLogNameWord = 4, kLogTextWord = 8, kLogWords = 31;
static_assert(sizeof(LogSlot) == 256);

struct alignas(64) LinkSlot {
  std::atomic<std::uint32_t> used;
  std::atomic<std::uint32_t> src;
  std::atomic<std::uint32_t> dst;
};

// --- chunk meta word -------------------------------------------------------------------------
// gen << 32 | owner << 2 | state. A PUBLISHED chunk is "referenced" while its variable's buffer
// still holds it at a seq a reader may be on; it is freed when it is unreferenced and no process
// holds a view (holder bits, one per registry slot, so a dead holder is cleared exactly).
enum ChunkState : std::uint64_t { kChunkFree = 0, kChunkLoaned = 1, kChunkPublished = 2 };
inline std::uint64_t chunk_meta(std::uint64_t state, std::uint64_t owner, std::uint64_t gen) {
  return gen << 32 | owner << 2 | state;
}
inline std::uint64_t meta_state(std::uint64_t m) {
  return m & 3;
}
inline std::uint64_t meta_owner(std::uint64_t m) {
  return (m >> 2) & 0xff;
}
inline std::uint32_t meta_gen(std::uint64_t m) {
  return std::uint32_t(m >> 32);
}

struct alignas(64) ChunkSlot {
  std::atomic<std::uint64_t> meta;
  std::atomic<std::uint64_t> holders[2];
  std::atomic<std::uint32_t> var; // where it is (to be) published
  std::atomic<std::uint32_t> var_gen;
  std::atomic<std::uint64_t> pub_seq;
  std::uint64_t data_offset;
  std::uint64_t capacity;
  std::uint32_t pool;
  BlobHeader header; // written by the loaner before publish, immutable after
};

// --- the activation tree (see fb/activation.hpp); every field is used under meta_lock ---------
inline constexpr int kMaxActuators = 32;
inline constexpr std::size_t kComponentNameBytes = 32; // 31 chars and the NUL
inline constexpr std::size_t kActuatorNameBytes = 24;  // 23 chars and the NUL
inline constexpr std::size_t kParamNameBytes = 24;
inline constexpr std::size_t kMaxSafeVectorLen =
    32; // doubles in a vector command's safe value (25 joints)
// Who holds a component active: another component (its parent) or an operator (fbctl,
// fb-launch, a remote command).
enum HolderKind : std::uint32_t { kHolderNone = 0, kHolderComponent = 1, kHolderOperator = 2 };
struct HolderRec {
  std::uint32_t kind; // HolderKind
  char name[kComponentNameBytes];
};
struct ParamRec {
  char name[kParamNameBytes];
  std::uint32_t type;
  std::uint32_t var, gen; // Name/param/P
  double def, min, max;
};
struct alignas(64) CompSlot {
  std::uint32_t used;
  std::atomic<std::uint32_t> state; // fb::ComponentState
  // Lockstep: 1 once the active component's runtime has its periodic subscription. A step of an
  // external clock waits for active components that are not ticking yet, so an activation made
  // during a tick takes effect at a tick that does not depend on process scheduling.
  std::atomic<std::uint32_t> ticking;
  std::int32_t order;
  std::int32_t pid;
  std::int32_t proc_slot;
  char name[kComponentNameBytes];
  double default_hz;
  std::uint32_t state_var, state_gen, freq_var, freq_gen;
  std::uint32_t n_act;
  char act[kMaxActuatorsPerComponent][kActuatorNameBytes];
  HolderRec holders[kMaxHolders];
  HolderRec previous[kMaxHolders]; // holders at the crash, for a restart to restore
  std::uint32_t n_params;
  ParamRec params[kMaxParams];
  std::uint64_t activations;
};
struct ActCmd {
  std::uint32_t var, gen;  // the command variable
  std::uint32_t type, len; // the safe value: Type, and its length for a vector
  double safe[kMaxSafeVectorLen];
};
struct ActSlot {
  std::uint32_t used;
  char name[kActuatorNameBytes];
  std::int32_t holder;    // component slot + 1 (read without the lock by writers: atomic_ref)
  std::int32_t suspended; // component slot + 1 whose hold was taken while it was hung
  std::uint32_t n_cmd;
  ActCmd cmd[kMaxCommandsPerActuator];
  std::uint64_t overrides; // operator writes past the holder (fbd logs new ones)
  char override_by[48];
};

// A holder is a component or a requester named like one; an activation record names actuators as
// their slots do; the public limits fit the arrays sized for them.
static_assert(sizeof(HolderRec::name) == sizeof(CompSlot::name));
static_assert(sizeof(CompSlot::act[0]) == sizeof(ActSlot::name));
static_assert(std::size(CompSlot{}.holders) == std::size_t(kMaxHolders));
static_assert(std::size(CompSlot{}.params) == std::size_t(kMaxParams));
static_assert(std::size(ActSlot{}.cmd) == std::size_t(kMaxCommandsPerActuator));

struct PoolDesc {
  std::uint64_t chunk_size;
  std::uint32_t count;
  std::uint32_t first_chunk;
  std::atomic<std::uint32_t> cursor;
};

struct alignas(64) Header {
  std::atomic<std::uint64_t> magic; // stored last by fbd
  std::uint32_t layout_version;
  std::uint32_t header_size;
  std::uint64_t total_size;
  char name[72];
  std::int32_t daemon_pid;
  std::uint64_t daemon_start_time;
  std::uint32_t capacity, user_capacity, hash_cap, total_chunks, pool_count;
  PoolDesc pools[kMaxPools];
  std::uint64_t procs_off, subs_off, links_off, hash_off, vars_off, chunks_off, comps_off, acts_off,
      logs_off;

  RobustMutex meta_lock; // declare/remove, links, registry, subscription table
  std::atomic<std::uint32_t> vars_used;
  std::atomic<std::uint32_t> sys_vars_used; // of vars_used, fbd's own (the reserve)
  std::atomic<std::uint32_t> var_cursor;    // never-used slots are handed out first
  std::atomic<std::uint32_t> shutdown;      // fbd is going away: waiters return an error
  std::atomic<std::uint64_t> deaths;

  // The blackboard clock. wall: CLOCK_MONOTONIC - epoch. external: clock_now, set by a driver.
  std::uint32_t clock_external;
  std::atomic<std::uint64_t> clock_now;
  std::atomic<std::uint32_t> clock_tick;   // futex: +1 whenever time or release_order moves
  std::atomic<std::int32_t> release_order; // lockstep: subscribers with order <= it may step
  // +1 at every release of an order (and at each step_clock_to). A lockstep subscriber made during
  // a release (a child activated in its parent's step) waits for the next one, so it steps after
  // its parent has finished and written the child's inputs, whatever the scheduling.
  std::atomic<std::uint32_t> release_phase;
  std::atomic<std::uint32_t> ack; // futex: +1 per periodic ack or removed subscriber
  // Kernels without futex_waitv (fb/kernel.hpp): while any_waiters > 0, every notify of any
  // variable also bumps and wakes any_notify, the one word such a WaitSet sleeps on.
  std::atomic<std::uint32_t> any_notify;
  std::atomic<std::uint32_t> any_waiters; // may over-count after a crash, never under
  std::int64_t epoch_mono_ns;
  std::uint32_t max_attach_per_process; // 0: no limit (fbd --max-attach-per-process)

  // The log ring (LogSlot): lines claimed so far (the next line's n), and the futex word a
  // reader sleeps on (+1 per line written).
  alignas(64) std::atomic<std::uint64_t> log_head;
  std::atomic<std::uint32_t> log_notify;
  std::atomic<std::uint32_t> log_waiters; // may over-count after a crash, never under
};

// Test hook: called in the middle of a write (after half the payload is stored), so a test can
// SIGKILL a writer at the worst moment.
extern std::atomic<void (*)()> g_mid_write_hook;

} // namespace fb::detail

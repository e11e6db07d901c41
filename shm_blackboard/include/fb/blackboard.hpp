// fb::Blackboard: one process's attachment to a shared-memory blackboard owned by fbd.
//
//   auto bb = fb::Blackboard::attach("default", "BallPerception").value();
//   auto x = bb.declare("BallPerception/x", fb::Type::float64).value();
//   // Any process may write it (an actuator's commands: only its holder).
//   if (auto st = bb.write(x, 0.25); !st)
//     std::fprintf(stderr, "%s\n", st.message().c_str());
//   // Never blocks, never torn, O(1) by handle.
//   double v = bb.read_as<double>(x).value().value;
//
// Thread-safe: one Blackboard may be used from many threads. Do not use it across fork().
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "fb/blob.hpp"
#include "fb/result.hpp"
#include "fb/subscription.hpp"
#include "fb/types.hpp"

namespace fb {

namespace detail {
struct Access;
}

// A typed read with no allocation, for the hot path.
template <class T> struct Read {
  T value{};
  std::uint64_t seq = 0;
  std::uint64_t stamp_ns = 0;
};

struct VarInfo {
  std::string name;
  Type type = Type::none;
  std::uint64_t seq = 0;
  std::uint64_t stamp_ns = 0;
  std::int32_t writer_pid = 0;
  std::string writer;
  std::string link_src; // non-empty when connect()ed
};

struct LinkInfo {
  std::string src, dst;
  double gain = 1, offset = 0;
};

enum class LogLevel : std::uint8_t; // fb/log.hpp

enum class ClockMode : std::uint8_t { wall, external };

struct PoolInfo {
  std::uint64_t chunk_size = 0;
  std::uint32_t count = 0;
  std::uint32_t used = 0;
};

struct ProcessInfo {
  int slot = -1;
  std::int32_t pid = 0;
  std::string name;
  std::string state; // alive, hung, dead
  std::uint64_t attach_ns = 0, heartbeat_ns = 0;
};

struct DaemonInfo {
  std::string name;
  std::int32_t pid = 0;
  std::uint32_t layout_version = 0;
  std::uint64_t segment_bytes = 0;
  std::uint32_t capacity = 0, used = 0;
  std::vector<PoolInfo> pools;
  ClockMode clock = ClockMode::wall;
  std::uint64_t now_ns = 0;
  std::uint64_t deaths = 0; // processes found dead since fbd started
  std::uint32_t subscriptions = 0, links = 0, processes = 0;
};

// operator_tool: fbctl and the like, which may also take the slots kept for the operator
// (kOperatorSlots), so that no slot hog locks the operator out.
enum class AttachRole : std::uint8_t { process, operator_tool };

class Blackboard {
public:
  // "" -> default_name(). process_name shows up as the writer of this process's writes. One
  // process holds at most fbd's --max-attach-per-process attachments (Errc::full past it).
  static Result<Blackboard> attach(std::string_view name = {}, std::string_view process_name = {},
                                   AttachRole role = AttachRole::process);
  // attach() tried every 100 ms until an fbd serves the name (a monitor waiting out an fbd
  // restart), or until stop is set (Errc::timeout). Any error but no_daemon ends it at once.
  static Result<Blackboard> attach_when_up(std::string_view name, std::string_view process_name,
                                           const std::atomic<bool> &stop,
                                           AttachRole role = AttachRole::process);
  // $FB_BLACKBOARD, else "default".
  static std::string default_name();

  Blackboard(Blackboard &&) noexcept;
  Blackboard &operator=(Blackboard &&) noexcept;
  ~Blackboard();

  // --- variables -------------------------------------------------------------------------
  // Declaring an existing variable of the same type returns its handle; another type is an error.
  Result<Handle> declare(std::string_view name, Type type);
  Result<Handle> find(std::string_view name) const;
  // Only the variable's owner may remove it while the owner lives: its declarer, or the
  // component whose parameter or frequency it is; an actuator's command stays while the actuator
  // does. Others get Errc::refused naming the owner. remove_forced is the operator's override
  // (fbctl rm --force): allowed, and the tool says so.
  Status remove(std::string_view name);
  Status remove_forced(std::string_view name);
  Result<Type> type(Handle h) const;
  std::string name(Handle h) const;

  Status write(Handle h, bool v);
  Status write(Handle h, std::int64_t v);
  Status write(Handle h, int v) { return write(h, std::int64_t{v}); }
  Status write(Handle h, double v);
  Status write(Handle h, std::string_view v);
  Status write(Handle h, const char *v) { return write(h, std::string_view{v}); }
  Status write(Handle h, const std::string &v) { return write(h, std::string_view{v}); }
  Status write(Handle h, std::span<const double> v);
  Status write(Handle h, const std::vector<double> &v) {
    return write(h, std::span<const double>(v));
  }
  Status write(Handle h, const Value &v);
  // By name: declares on first write with the value's type.
  Status set(std::string_view name, const Value &v);
  // Would write(h, v) be accepted now (type, a component parameter's range, an actuator's
  // holder)? Writes nothing: for tools that must check a whole batch before changing anything.
  Status check_write(Handle h, const Value &v) const;

  Result<Sample> read(Handle h) const;
  Result<Sample> get(std::string_view name) const;
  // bool, std::int64_t or double: numeric variables convert (a link's result included).
  template <class T> Result<Read<T>> read_as(Handle h) const;

  // --- batch (ALMemory getListData / insertListData) ---------------------------------------
  // All samples are from one instant: no variable changed between the first and the last read.
  Result<std::vector<Sample>> read_many(std::span<const Handle> hs) const;
  // Each write is atomic per variable, applied in order; stops at the first error.
  Status write_many(std::span<const std::pair<Handle, Value>> writes);
  // Variables whose name matches a glob (fnmatch: *, ?, [..]), sorted by name.
  std::vector<VarInfo> list(std::string_view glob = "*") const;

  // --- links (the paper's direct connection BallPerception/x -> Head/pan) ------------------
  // Reads of numeric dst return gain*src+offset and dst's subscribers wake when src changes.
  Status connect(std::string_view src, std::string_view dst, double gain = 1, double offset = 0);
  Status disconnect(std::string_view dst);
  std::vector<LinkInfo> links() const;

  // --- blobs -------------------------------------------------------------------------------
  Result<BlobLoan> loan(Handle h, std::size_t bytes);
  Status publish(BlobLoan &&loan);
  Result<BlobView> view(Handle h) const;

  // --- waiting -----------------------------------------------------------------------------
  // Returns the variable's seq once it is > after_seq (a link's source counts), or timeout.
  Result<std::uint64_t> wait_for_change(std::string_view name, std::uint64_t after_seq,
                                        Deadline deadline) const;
  Result<Subscription> subscribe(Handle h, OnChange policy = {});
  Result<Subscription> subscribe_periodic(Periodic policy);

  // --- the blackboard clock ----------------------------------------------------------------
  std::uint64_t now_ns() const;
  ClockMode clock_mode() const;
  // Earliest due time of any lockstep subscriber (UINT64_MAX if none).
  std::uint64_t next_due_ns() const;

  // --- the log (fb/log.hpp; components and tools write through fb/logging.hpp) ----------------
  // Appends one line under name (this attachment's process name if empty). Never blocks, never
  // fails: the oldest line makes room, the text is cut to kLogTextBytes.
  void log(LogLevel level, std::string_view text, std::string_view name = {});

  // --- introspection -----------------------------------------------------------------------
  DaemonInfo daemon_info() const;
  std::vector<ProcessInfo> processes() const;
  // Ok while fbd serves this attachment; once it shut down or died (seen within milliseconds by
  // every attached process), the error every other call now returns: `blackboard 'X' is gone:
  // fbd (pid N) died`. Blocking waits of every kind end with it too.
  Status alive() const;
  // Sleeps until the deadline (ok) or until the blackboard is gone (alive()'s error), whichever
  // comes first: a tool's idle pause that still ends within milliseconds of fbd's death.
  Status wait_gone(Deadline deadline) const;
  // Tells fbd this process is alive; with a timeout set, missing it marks the process hung.
  void heartbeat(std::uint32_t timeout_ms = 0);
  int slot() const;
  const std::string &blackboard_name() const;
  // The process_name given to attach(): the writer of this attachment's writes.
  const std::string &process_name() const;

private:
  // The privileged operations (fb/privileged.hpp, not installed with the SDK): only the processes
  // that need them include it — the clock's driver, the bridge, the operator's tool.
  friend struct Privileged;
  Status write_replica(Handle h, const Value &v, std::uint64_t origin_seq,
                       std::uint64_t origin_stamp_ns);
  Status write_forced(Handle h, const Value &v);
  Result<Sample> read_before(Handle h) const;
  Status step_clock_to(std::uint64_t t_ns, Deadline deadline);

  Status remove_var(std::string_view name, bool force);
  friend struct detail::Access;
  explicit Blackboard(std::shared_ptr<detail::Shared> s);
  std::shared_ptr<detail::Shared> s_;
};

extern template Result<Read<bool>> Blackboard::read_as<bool>(Handle) const;
extern template Result<Read<std::int64_t>> Blackboard::read_as<std::int64_t>(Handle) const;
extern template Result<Read<double>> Blackboard::read_as<double>(Handle) const;

} // namespace fb

#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fcntl.h>
#include <fstream>
#include <sstream>
#include <sys/mman.h>
#include <sys/stat.h>
#include <thread>
#include <unistd.h>

#include "shared.hpp"

namespace fb::detail {

std::atomic<void (*)()> g_mid_write_hook{nullptr};

static std::uint64_t align_up(std::uint64_t v, std::uint64_t a) {
  return (v + a - 1) / a * a;
}

std::string segment_path(const std::string &name) {
  return "/dev/shm/fb." + name;
}

Status validate_blackboard_name(std::string_view name) {
  bool ok = !name.empty() && name.size() <= 64;
  for (char c : name)
    ok = ok && ((c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                c == '_' || c == '.' || c == '-');
  if (!ok)
    return {Errc::invalid_argument, "bad blackboard name '" + std::string(name) +
                                        "': expected 1-64 chars of [A-Za-z0-9_.-]"};
  return {};
}

struct Offsets {
  std::uint64_t procs, subs, links, comps, acts, hash, vars, logs, chunks, data, total;
  std::uint32_t hash_cap, total_chunks;
};

static Offsets compute(const SegmentConfig &cfg) {
  Offsets o{};
  std::uint32_t hcap = 16;
  const std::uint64_t cap = std::uint64_t(cfg.capacity) + kSysReserve;
  while (hcap < cap * 2)
    hcap <<= 1;
  o.hash_cap = hcap;
  o.total_chunks = 0;
  for (auto &p : cfg.pools)
    o.total_chunks += p.second;
  std::uint64_t off = align_up(sizeof(Header), 64);
  o.procs = off;
  off = align_up(off + sizeof(ProcSlot) * kMaxProcesses, 64);
  o.subs = off;
  off = align_up(off + sizeof(SubSlot) * kMaxSubs, 64);
  o.links = off;
  off = align_up(off + sizeof(LinkSlot) * kMaxLinks, 64);
  o.comps = off;
  off = align_up(off + sizeof(CompSlot) * 64, 64);
  o.acts = off;
  off = align_up(off + sizeof(ActSlot) * kMaxActuators, 64);
  o.hash = off;
  off = align_up(off + sizeof(std::uint32_t) * hcap, 64);
  o.vars = off;
  off = align_up(off + sizeof(VarSlot) * cap, 64);
  o.logs = off;
  off = align_up(off + sizeof(LogSlot) * kLogSlots, 64);
  o.chunks = off;
  off = align_up(off + sizeof(ChunkSlot) * std::uint64_t(o.total_chunks), 4096);
  o.data = off;
  for (auto &p : cfg.pools)
    off += align_up(p.first, 64) * p.second;
  o.total = align_up(off, 4096);
  return o;
}

std::uint64_t layout_size(const SegmentConfig &cfg, std::uint32_t *hash_cap) {
  Offsets o = compute(cfg);
  if (hash_cap)
    *hash_cap = o.hash_cap;
  return o.total;
}

bool pid_alive(std::int32_t pid) {
  if (pid <= 0)
    return false;
  return kill(pid, 0) == 0 || errno == EPERM;
}

namespace {
// /proc/PID/stat's state (field 3) and starttime (field 22), from one read; false if unreadable.
// read(2), not an ifstream: a process that exits between the open and the read makes the read
// fail with ESRCH, which libstdc++'s filebuf throws as ios_failure (it killed fbd's watcher).
bool read_stat(std::int32_t pid, char &state, std::uint64_t &start) {
  const std::string path = "/proc/" + std::to_string(pid) + "/stat";
  int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0)
    return false;
  char buf[1024]; // pid, a 16-byte comm (escaped at most 4x), 50 numbers: well under 1 KiB
  ssize_t n;
  do
    n = ::read(fd, buf, sizeof buf);
  while (n < 0 && errno == EINTR);
  ::close(fd);
  if (n <= 0)
    return false;
  std::string s(buf, std::size_t(n));
  auto p = s.rfind(')'); // the command may hold anything, ')' included
  if (p == std::string::npos || p + 2 >= s.size())
    return false;
  state = s[p + 2];
  std::istringstream in(s.substr(p + 2));
  std::string field;
  for (int i = 3; i <= 22 && in >> field; ++i)
    if (i == 22) {
      start = std::strtoull(field.c_str(), nullptr, 10);
      return true;
    }
  return false;
}
} // namespace

std::uint64_t proc_start_time(std::int32_t pid) {
  char state = 0;
  std::uint64_t start = 0;
  return read_stat(pid, state, start) ? start : 0;
}

bool proc_gone(std::int32_t pid, std::uint64_t start_time) {
  if (!pid_alive(pid))
    return true;
  char state = 0;
  std::uint64_t start = 0;
  if (!read_stat(pid, state, start))
    return !pid_alive(pid); // unreadable /proc (hidepid), or it just exited: trust kill(pid, 0)
  // A zombie (killed, not yet reaped) has exited: what a pidfd would have said.
  return state == 'Z' || state == 'X' || (start_time && start != start_time);
}

std::uint64_t Shared::now() const {
  if (hdr->clock_external)
    return hdr->clock_now.load(std::memory_order_acquire);
  return std::uint64_t(mono_ns() - hdr->epoch_mono_ns);
}

Shared::~Shared() {
  if (!base)
    return;
  stop_watch(*this);
  if (slot >= 0) {
    ProcSlot &p = proc(slot);
    // Our subscriptions, loans and views are gone (they hold this object), so only the slot.
    for (std::uint32_t i = 0; i < kMaxSubs; ++i)
      if (sub(i).owner.load() == std::uint32_t(slot + 1))
        sub(i).owner.store(0);
    p.state.store(kProcFree, std::memory_order_release);
  }
  munmap(base, size);
}

void Shared::set_geometry() {
  geo = {hdr->procs_off, hdr->subs_off,   hdr->links_off, hdr->hash_off,
         hdr->vars_off,  hdr->chunks_off, hdr->comps_off, hdr->acts_off,
         hdr->logs_off,  hdr->capacity,   hdr->hash_cap,  hdr->total_chunks};
}

// A slot for this process: free, else the longest dead. An operator tool may also take the
// reserved last kOperatorSlots; no process holds more than the header's per-process limit.
static Status register_process(Shared &s, AttachRole role) {
  LockGuard g(s.hdr->meta_lock);
  std::int32_t me = getpid();
  std::uint32_t mine = 0, limit = s.hdr->max_attach_per_process;
  for (int i = 0; i < kMaxProcesses; ++i)
    mine += s.proc(i).state.load() == kProcAlive && s.proc(i).pid.load() == me;
  if (limit && mine >= limit)
    return {Errc::full, "blackboard '" + s.bb_name + "': this process (pid " + std::to_string(me) +
                            ") already holds " + std::to_string(mine) +
                            " attachments, its limit (fbd --max-attach-per-process)"};
  int usable = role == AttachRole::operator_tool ? kMaxProcesses : kMaxProcesses - kOperatorSlots;
  int pick = -1;
  std::uint64_t oldest = UINT64_MAX;
  for (int i = 0; i < usable; ++i) {
    ProcSlot &p = s.proc(i);
    std::uint32_t st = p.state.load();
    if (st == kProcFree) {
      pick = i;
      break;
    }
    if (st == kProcDead && p.dead_ns.load() < oldest) {
      oldest = p.dead_ns.load();
      pick = i;
    }
  }
  if (pick < 0)
    return {Errc::full,
            "blackboard '" + s.bb_name + "': all " + std::to_string(usable) +
                " process slots are in use" +
                (role == AttachRole::operator_tool
                     ? ""
                     : " (the last " + std::to_string(kOperatorSlots) + " are kept for fbctl)")};
  ProcSlot &p = s.proc(pick);
  std::int32_t pid = getpid();
  p.pid.store(pid);
  p.start_time.store(proc_start_time(pid));
  p.attach_ns.store(s.now());
  p.heartbeat_ns.store(std::uint64_t(mono_ns()));
  p.heartbeat_timeout_ms.store(0);
  p.hung.store(0);
  p.dead_ns.store(0);
  std::memset(p.name, 0, sizeof p.name);
  std::strncpy(p.name, s.proc_name.c_str(), sizeof p.name - 1);
  p.state.store(kProcAlive, std::memory_order_release);
  s.slot = pick;
  s.pid = pid;
  return {};
}

Result<std::shared_ptr<Shared>> create_segment(const std::string &name, const SegmentConfig &cfg) {
  if (auto st = validate_blackboard_name(name); !st)
    return st.error();
  Offsets o = compute(cfg);
  std::string path = segment_path(name);
  std::string tmp = path + ".init." + std::to_string(getpid());
  // Built under a temporary name and renamed into place: an attacher sees a whole segment or none.
  int fd = open(tmp.c_str(), O_RDWR | O_CREAT | O_EXCL | O_CLOEXEC, cfg.mode);
  if (fd < 0)
    return Error{Errc::system, "cannot create " + tmp + ": " + std::strerror(errno)};
  fchmod(fd, cfg.mode); // umask must not narrow the mode asked for
  // Reserved now, not on first touch: a pool larger than /dev/shm is refused here with this
  // message instead of a SIGBUS in the first writer past the real size (and then in fbd).
  int fe = ftruncate(fd, off_t(o.total)) != 0 ? errno : posix_fallocate(fd, 0, off_t(o.total));
  if (fe != 0) {
    errno = fe;
    int e = errno;
    close(fd);
    unlink(tmp.c_str());
    return Error{Errc::system, "cannot size " + tmp + " to " + std::to_string(o.total) +
                                   " bytes: " + std::strerror(e) + " (is /dev/shm large enough?)"};
  }
  void *m = mmap(nullptr, o.total, PROT_READ | PROT_WRITE, MAP_SHARED, fd, 0);
  close(fd);
  if (m == MAP_FAILED) {
    unlink(tmp.c_str());
    return Error{Errc::system, "cannot map " + tmp + ": " + std::strerror(errno)};
  }
  auto s = std::make_shared<Shared>();
  s->bb_name = name;
  s->proc_name = "fbd";
  s->base = static_cast<std::byte *>(m);
  s->size = o.total;
  s->owner = true;
  Header *h = new (m) Header{};
  s->hdr = h;
  h->layout_version = kLayoutVersion;
  h->header_size = sizeof(Header);
  h->total_size = o.total;
  std::strncpy(h->name, name.c_str(), sizeof h->name - 1);
  h->daemon_pid = getpid();
  h->daemon_start_time = proc_start_time(getpid());
  h->capacity = cfg.capacity + kSysReserve;
  h->user_capacity = cfg.capacity;
  h->hash_cap = o.hash_cap;
  h->total_chunks = o.total_chunks;
  h->pool_count = std::uint32_t(cfg.pools.size());
  h->procs_off = o.procs;
  h->subs_off = o.subs;
  h->links_off = o.links;
  h->hash_off = o.hash;
  h->vars_off = o.vars;
  h->chunks_off = o.chunks;
  h->comps_off = o.comps;
  h->acts_off = o.acts;
  h->logs_off = o.logs;
  s->set_geometry();
  h->meta_lock.init();
  h->clock_external = cfg.external_clock ? 1 : 0;
  h->max_attach_per_process = cfg.max_attach_per_process;
  h->epoch_mono_ns = mono_ns();
  // External clock: no lockstep step before the driver's first step_clock_to.
  h->release_order.store(cfg.external_clock ? INT32_MIN : INT32_MAX);
  std::uint64_t data = o.data;
  std::uint32_t chunk = 0;
  for (std::size_t p = 0; p < cfg.pools.size(); ++p) {
    PoolDesc &pd = h->pools[p];
    pd.chunk_size = cfg.pools[p].first;
    pd.count = cfg.pools[p].second;
    pd.first_chunk = chunk;
    for (std::uint32_t k = 0; k < pd.count; ++k, ++chunk) {
      ChunkSlot &c = s->chunk(chunk);
      new (&c) ChunkSlot{};
      c.data_offset = data;
      c.capacity = pd.chunk_size;
      c.pool = std::uint32_t(p);
      data += align_up(pd.chunk_size, 64);
    }
  }
  for (std::uint32_t i = 0; i < s->geo.capacity; ++i)
    new (&s->var(i)) VarSlot{};
  s->view_counts.assign(o.total_chunks, 0);
  h->magic.store(kMagic, std::memory_order_release);
  if (rename(tmp.c_str(), path.c_str()) != 0) {
    int e = errno;
    unlink(tmp.c_str());
    return Error{Errc::system, "cannot publish " + path + ": " + std::strerror(e)};
  }
  if (auto st = register_process(*s, AttachRole::process); !st)
    return st.error();
  return s;
}

// Whose segments an attacher maps: its own, root's, or the uid in $FB_TRUST_OWNER. Anyone can
// create /dev/shm/fb.NAME first; mapping a stranger's segment would let that user feed us
// values, hold our locks, or crash us.
static bool trusted_owner(uid_t owner) {
  if (owner == geteuid() || owner == 0)
    return true;
  const char *t = std::getenv("FB_TRUST_OWNER");
  if (!t || !*t)
    return false;
  char *end = nullptr;
  unsigned long v = std::strtoul(t, &end, 10);
  return end && !*end && uid_t(v) == owner;
}

// Every offset, count and size of the header against the layout fbd makes for the header's own
// capacity and pools (compute()), before any is used: a crafted file must give an error, never a
// wild pointer. In range of the file is not enough: a hash table placed on the variable table is
// in the file and still lets a crafted name steer reads anywhere.
Status validate_layout(const std::string &name, const Header &h, std::uint64_t size) {
  auto bad = [&](const char *field) {
    return Status{Errc::version_mismatch,
                  "blackboard '" + name + "' is corrupt: " + field + " out of range"};
  };
  if (h.total_size != size)
    return bad("total_size");
  if (h.user_capacity == 0 || h.user_capacity > (1u << 21) ||
      h.capacity != h.user_capacity + kSysReserve)
    return bad("capacity");
  if (h.pool_count > std::uint32_t(kMaxPools))
    return bad("pool_count");
  SegmentConfig cfg;
  cfg.capacity = h.user_capacity;
  std::uint64_t chunks = 0;
  for (std::uint32_t p = 0; p < h.pool_count; ++p) {
    const PoolDesc &pd = h.pools[p];
    if (pd.first_chunk != chunks || pd.count > 65536u || pd.chunk_size == 0 || pd.chunk_size > size)
      return bad("pools");
    cfg.pools.emplace_back(pd.chunk_size, pd.count);
    chunks += pd.count;
  }
  Offsets o = compute(cfg);
  if (h.hash_cap != o.hash_cap)
    return bad("hash_cap");
  if (h.total_chunks != chunks || h.total_chunks != o.total_chunks)
    return bad("total_chunks");
  if (o.total != size)
    return bad("total_size");
  struct Field {
    const char *field;
    std::uint64_t got, want;
  } fields[] = {{"procs_off", h.procs_off, o.procs}, {"subs_off", h.subs_off, o.subs},
                {"links_off", h.links_off, o.links}, {"comps_off", h.comps_off, o.comps},
                {"acts_off", h.acts_off, o.acts},    {"hash_off", h.hash_off, o.hash},
                {"vars_off", h.vars_off, o.vars},    {"chunks_off", h.chunks_off, o.chunks},
                {"logs_off", h.logs_off, o.logs}};
  for (auto &f : fields)
    if (f.got != f.want)
      return bad(f.field);
  const auto *cs =
      reinterpret_cast<const ChunkSlot *>(reinterpret_cast<const std::byte *>(&h) + h.chunks_off);
  std::uint64_t data = o.data;
  for (std::uint32_t p = 0, c = 0; p < h.pool_count; ++p)
    for (std::uint32_t k = 0; k < h.pools[p].count; ++k, ++c) {
      if (cs[c].pool != p || cs[c].capacity != h.pools[p].chunk_size || cs[c].data_offset != data)
        return bad("chunk data_offset");
      data += align_up(h.pools[p].chunk_size, 64);
    }
  return {};
}

Result<std::shared_ptr<Shared>> open_segment(const std::string &name) {
  if (auto st = validate_blackboard_name(name); !st)
    return st.error();
  std::string path = segment_path(name);
  // No symlinks: /dev/shm is writable by everyone, so the name may point anywhere.
  int fd = open(path.c_str(), O_RDWR | O_CLOEXEC | O_NOFOLLOW);
  if (fd < 0) {
    int e = errno;
    if (e == ENOENT)
      return Error{Errc::no_daemon, "no blackboard '" + name + "': is fbd running?"};
    if (e == ELOOP)
      return Error{Errc::permission, "blackboard '" + name + "': " + path +
                                         " is a symbolic link, not a segment; refusing it"};
    if (e == EACCES) {
      struct stat sb {};
      stat(path.c_str(), &sb);
      char mode[8];
      std::snprintf(mode, sizeof mode, "%04o", unsigned(sb.st_mode & 07777));
      return Error{Errc::permission, "blackboard '" + name + "': permission denied on " + path +
                                         " (mode " + mode + ", owner uid " +
                                         std::to_string(sb.st_uid) + ", gid " +
                                         std::to_string(sb.st_gid) + ")"};
    }
    return Error{Errc::system, "cannot open " + path + ": " + std::strerror(e)};
  }
  struct stat sb {};
  fstat(fd, &sb);
  if (!S_ISREG(sb.st_mode)) {
    close(fd);
    return Error{Errc::permission, "blackboard '" + name + "': " + path + " is not a regular file"};
  }
  if (!trusted_owner(sb.st_uid)) {
    close(fd);
    return Error{Errc::permission, "blackboard '" + name + "': " + path + " belongs to uid " +
                                       std::to_string(sb.st_uid) +
                                       ", neither you nor root; refusing to attach "
                                       "(FB_TRUST_OWNER=" +
                                       std::to_string(sb.st_uid) + " trusts that user)"};
  }
  if (std::uint64_t(sb.st_size) < sizeof(Header)) {
    close(fd);
    return Error{Errc::version_mismatch,
                 "blackboard '" + name + "': " + path + " is too small to be a blackboard"};
  }
  void *m = mmap(nullptr, std::size_t(sb.st_size), PROT_READ | PROT_WRITE, MAP_SHARED, fd, 0);
  close(fd);
  if (m == MAP_FAILED)
    return Error{Errc::system, "cannot map " + path + ": " + std::strerror(errno)};
  auto s = std::make_shared<Shared>();
  s->bb_name = name;
  s->base = static_cast<std::byte *>(m);
  s->size = std::size_t(sb.st_size);
  s->hdr = static_cast<Header *>(m);
  Header *h = s->hdr;
  if (h->magic.load(std::memory_order_acquire) != kMagic)
    return Error{Errc::version_mismatch, "blackboard '" + name + "': " + path +
                                             " is not a followball blackboard (bad magic)"};
  if (h->layout_version != kLayoutVersion || h->header_size != sizeof(Header))
    return Error{Errc::version_mismatch,
                 "blackboard '" + name + "' has layout version " +
                     std::to_string(h->layout_version) + ", this library speaks " +
                     std::to_string(kLayoutVersion) + ": restart fbd with the same build"};
  if (auto st = validate_layout(name, *h, s->size); !st)
    return st.error();
  if (!pid_alive(h->daemon_pid) || proc_start_time(h->daemon_pid) != h->daemon_start_time)
    return Error{Errc::no_daemon, "blackboard '" + name + "' is stale: its fbd (pid " +
                                      std::to_string(h->daemon_pid) + ") is dead; start fbd again"};
  if (h->shutdown.load())
    return Error{Errc::no_daemon, "blackboard '" + name + "' is shutting down"};
  s->set_geometry();
  s->view_counts.assign(s->geo.total_chunks, 0);
  return s;
}

} // namespace fb::detail

namespace fb {

std::string Blackboard::default_name() {
  const char *e = std::getenv("FB_BLACKBOARD");
  return (e && *e) ? e : "default";
}

Result<Blackboard> Blackboard::attach_when_up(std::string_view name, std::string_view process_name,
                                              const std::atomic<bool> &stop, AttachRole role) {
  for (;;) {
    auto r = attach(name, process_name, role);
    if (r || r.code() != Errc::no_daemon)
      return r;
    if (stop.load())
      return Error{Errc::timeout, "stopped before an fbd served '" + std::string(name) + "'"};
    // A name nobody serves has no event to wait on: polled, ten times a second.
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
}

Result<Blackboard> Blackboard::attach(std::string_view name, std::string_view process_name,
                                      AttachRole role) {
  std::string n = name.empty() ? default_name() : std::string(name);
  auto s = detail::open_segment(n);
  if (!s)
    return s.error();
  std::string pn(process_name);
  if (pn.empty()) {
    std::ifstream f("/proc/self/comm");
    std::getline(f, pn);
  }
  (*s)->proc_name = pn;
  if (auto st = detail::register_process(**s, role); !st)
    return st.error();
  detail::start_watch(**s);
  return Blackboard(std::move(*s));
}

} // namespace fb

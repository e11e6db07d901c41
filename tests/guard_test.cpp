// [guard]: a process on the machine that holds nothing must not be able to steer, lock out or
// fool the robot through the blackboard: remove-and-redeclare, a slot hog, a corrupted live table.
#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>

#include <algorithm>
#include <cstring>
#include <fstream>

#include "fb/activation.hpp"
#include "fb/nao/actuators.hpp"
#include "fb/nao/io.hpp"
#include "fb_test_util.hpp"
#include "layout.hpp"

using namespace fbtest;
using namespace fb;

namespace {

// A pipe a forked child blocks on until the parent closes its end (the child then exits).
struct Hold {
  int fds[2] = {-1, -1};
  Hold() { EXPECT_EQ(pipe(fds), 0); }
  ~Hold() { release(); }
  void in_child() const {
    ::close(fds[1]);
    char c;
    while (::read(fds[0], &c, 1) > 0) {
    }
  }
  void release() {
    if (fds[1] >= 0)
      ::close(fds[1]), fds[1] = -1;
    if (fds[0] >= 0)
      ::close(fds[0]), fds[0] = -1;
  }
};

int reap(pid_t pid) {
  return exit_code(wait_exit(pid, std::chrono::milliseconds(20000)));
}

} // namespace

// Item 3: a variable's owner alone removes it while it lives; others are refused naming it, the
// operator's --force overrides (and says so), and the owner's death frees the name.
TEST(Guard, OnlyTheOwnerRemovesAVariableWhileItLives) {
  Fbd fbd;
  ASSERT_TRUE(fbd.ready());
  auto owner = fbd.attach("owner");
  ASSERT_TRUE(owner.set("Own/x", Value{1.0}));
  pid_t thief = fork_child([&] {
    auto bb = Blackboard::attach(fbd.name(), "thief");
    auto st = bb->remove("Own/x");
    if (st.code() != Errc::refused ||
        st.message().find("belongs to owner (pid") == std::string::npos)
      return 1;
    return bb->declare("Own/x", Type::string) ? 2 : 0; // it still exists, as a double
  });
  EXPECT_EQ(reap(thief), 0);
  auto r = run_capture({bin("fbctl"), "-b", fbd.name(), "rm", "Own/x"});
  EXPECT_NE(r.rc, 0);
  EXPECT_NE(r.err.find("'Own/x' belongs to owner (pid " + std::to_string(getpid()) + ")"),
            std::string::npos)
      << r.err;
  EXPECT_NE(r.err.find("--force"), std::string::npos) << r.err;
  EXPECT_TRUE(owner.set("Own/x", Value{2.0})) << "the owner's writes still land";
  r = run_capture({bin("fbctl"), "-b", fbd.name(), "rm", "--force", "Own/x"});
  EXPECT_EQ(r.rc, 0) << r.err;
  EXPECT_NE(r.err.find("removed 'Own/x' (--force"), std::string::npos) << r.err;
  EXPECT_EQ(owner.get("Own/x").code(), Errc::not_found);
  // The owner removes its own; a dead owner's variables are free to remove.
  ASSERT_TRUE(owner.set("Own/y", Value{1.0}));
  EXPECT_TRUE(owner.remove("Own/y"));
  pid_t gone = fork_child([&] {
    auto bb = Blackboard::attach(fbd.name(), "shortlived");
    return bb && bb->set("Dead/x", Value{1.0}) ? 0 : 1;
  });
  ASSERT_EQ(reap(gone), 0);
  r = run_capture({bin("fbctl"), "-b", fbd.name(), "rm", "Dead/x"});
  EXPECT_EQ(r.rc, 0) << r.err;
  // fbd's own health variables are fbd's.
  r = run_capture({bin("fbctl"), "-b", fbd.name(), "rm", "sys/vars/capacity"});
  EXPECT_NE(r.err.find("'sys/vars/capacity' belongs to fbd"), std::string::npos) << r.err;
}

// Item 3 on a real component: the actuator's command, a ranged parameter and the frequency stay;
// the holder's writes keep working and the range still holds.
TEST(Guard, CommandsParametersAndFrequenciesCannotBeRemovedAndRedeclared) {
  Fbd fbd;
  ASSERT_TRUE(fbd.ready());
  auto backend = fbd.attach("backend"); // declares the legs, as fb-sim does
  ASSERT_TRUE(nao::declare_actuators(backend));
  Child turn({bin("fb-stub-component"), "-b", fbd.name(), "--name", "Stub", "--actuators", "legs"});
  ASSERT_TRUE(eventually([&] {
    auto c = component(backend, "Stub");
    return c && c->state == ComponentState::inactive;
  }));
  ASSERT_TRUE(activate(backend, "Stub", "test", true));
  for (std::string name :
       {std::string(nao::kWalkTarget), std::string("Stub/param/gain"), std::string("Stub/freq")}) {
    auto r = run_capture({bin("fbctl"), "-b", fbd.name(), "rm", name});
    EXPECT_NE(r.rc, 0) << name;
    EXPECT_TRUE(r.err.find("it stays while the actuator does") != std::string::npos ||
                r.err.find("only it may remove it (a component's parameter or frequency)") !=
                    std::string::npos)
        << name << ": " << r.err;
    EXPECT_TRUE(backend.find(name)) << name << " is still there";
  }
  // The range is still enforced on the variable the component reads.
  auto r = run_capture({bin("fbctl"), "-b", fbd.name(), "set", "Stub/param/gain", "1000"});
  EXPECT_NE(r.rc, 0) << r.err;
  auto c = component(backend, "Stub");
  ASSERT_TRUE(c);
  EXPECT_EQ(c->state, ComponentState::active) << "the component lives on";
}

// Item 4: one process takes at most --max-attach-per-process slots, and the last kOperatorSlots
// are fbctl's: many processes filling every other slot still leave the operator get, set --force
// and deactivate.
TEST(Guard, ASlotHogCannotLockTheOperatorOut) {
  Fbd fbd({"--max-attach-per-process", "16"});
  ASSERT_TRUE(fbd.ready());
  auto bb = fbd.attach("tester");
  ASSERT_TRUE(nao::declare_actuators(bb));
  Child stub({bin("fb-stub-component"), "-b", fbd.name(), "--name", "Stub", "--actuators", "legs"});
  ASSERT_TRUE(eventually([&] { return component(bb, "Stub").ok(); }));
  ASSERT_TRUE(activate(bb, "Stub", "test", true));
  Hold hold;
  std::vector<pid_t> hogs;
  // Each hog attaches until refused and reports how many it got and why it stopped, then holds
  // them. One after another (the next starts once the last has reported): racing, none of them
  // might reach its limit before the slots run out. 112 ordinary slots: 7 hogs of 16, then two
  // that find every ordinary slot taken.
  int pipe_fd[2];
  ASSERT_EQ(pipe(pipe_fd), 0);
  std::string reports;
  char buf[4096];
  for (int i = 0; i < 9; ++i) {
    hogs.push_back(fork_child([&] {
      std::vector<Blackboard> mine;
      std::string last;
      for (;;) {
        auto b = Blackboard::attach(fbd.name(), "hog");
        if (!b) {
          last = b.message();
          break;
        }
        mine.push_back(std::move(*b));
      }
      std::string line = std::to_string(mine.size()) + " " + last + "\n";
      (void)!::write(pipe_fd[1], line.data(), line.size());
      hold.in_child();
      return 0;
    }));
    std::size_t lines = std::count(reports.begin(), reports.end(), '\n');
    while (std::size_t(std::count(reports.begin(), reports.end(), '\n')) == lines) {
      ssize_t n = ::read(pipe_fd[0], buf, sizeof buf);
      ASSERT_GT(n, 0) << "hog " << i << " did not report";
      reports.append(buf, std::size_t(n));
    }
  }
  ::close(pipe_fd[1]);
  ::close(pipe_fd[0]);
  EXPECT_NE(reports.find("already holds 16 attachments, its limit (fbd --max-attach-per-process)"),
            std::string::npos)
      << reports;
  EXPECT_NE(reports.find("(the last 8 are kept for fbctl)"), std::string::npos) << reports;
  // Every ordinary slot is taken now: a new process is refused ...
  auto r = run_capture({bin("fb-stub-component"), "-b", fbd.name(), "--name", "Late"});
  EXPECT_NE(r.rc, 0);
  // ... and the operator still gets in.
  r = run_capture({bin("fbctl"), "-b", fbd.name(), "get", "Stub/freq"});
  EXPECT_EQ(r.rc, 0) << r.err;
  r = run_capture(
      {bin("fbctl"), "-b", fbd.name(), "set", "--force", std::string(nao::kWalkTarget), "[0,0,0]"});
  EXPECT_EQ(r.rc, 0) << r.err;
  r = run_capture({bin("fbctl"), "-b", fbd.name(), "deactivate", "--force", "Stub"});
  EXPECT_EQ(r.rc, 0) << r.err;
  EXPECT_TRUE(eventually([&] { // deactivate returns once asked; the component then stops
    auto c = component(bb, "Stub");
    return c && c->state == ComponentState::inactive;
  }));
  hold.release();
  for (pid_t p : hogs)
    EXPECT_EQ(reap(p), 0);
}

// Item 8: a header whose hash table lies on the variable table is refused (it is in the file, so
// a range check alone passed it) ...
TEST(Guard, AHashTableOverlappingAnotherTableIsRefused) {
  Fbd fbd;
  ASSERT_TRUE(fbd.ready());
  std::string good = slurp_file("/dev/shm/fb." + fbd.name());
  detail::Header h;
  std::memcpy(static_cast<void *>(&h), good.data(), sizeof h);
  std::string name = unique_name("bad"), path = "/dev/shm/fb." + name;
  for (std::uint64_t off : {h.vars_off, h.procs_off, h.hash_off + 64}) {
    std::string bytes = good;
    std::memcpy(bytes.data() + offsetof(detail::Header, hash_off), &off, 8);
    { std::ofstream(path, std::ios::binary) << bytes; }
    for (const char *verb : {"ls", "daemon"}) {
      auto r = run_capture({bin("fbctl"), "-b", name, verb});
      EXPECT_EQ(r.rc, 4) << verb << ": " << r.err;
      EXPECT_NE(r.err.find("is corrupt: hash_off out of range"), std::string::npos) << r.err;
    }
  }
  unlink(path.c_str());
}

// ... and garbage written into a live segment's interior tables (hash entries, link ends, names
// without their NUL) by a process with write access crashes neither the tools nor fbd.
TEST(Guard, GarbageInALiveSegmentsTablesCrashesNoOne) {
  Fbd fbd;
  ASSERT_TRUE(fbd.ready());
  auto bb = fbd.attach("tester");
  for (int i = 0; i < 20; ++i)
    ASSERT_TRUE(bb.set("G/v" + std::to_string(i), Value{double(i)}));
  ASSERT_TRUE(bb.connect("G/v1", "G/v2"));
  std::string path = "/dev/shm/fb." + fbd.name();
  int fd = ::open(path.c_str(), O_RDWR);
  ASSERT_GE(fd, 0);
  struct stat sb {};
  ASSERT_EQ(fstat(fd, &sb), 0);
  void *m = mmap(nullptr, std::size_t(sb.st_size), PROT_READ | PROT_WRITE, MAP_SHARED, fd, 0);
  ::close(fd);
  ASSERT_NE(m, MAP_FAILED);
  auto *base = static_cast<std::byte *>(m);
  auto *h = reinterpret_cast<detail::Header *>(base);
  auto *hash = reinterpret_cast<std::uint32_t *>(base + h->hash_off);
  std::uint32_t x = 12345;
  for (std::uint32_t i = 0; i < h->hash_cap; ++i) { // every entry a wild index, none empty
    x = x * 1103515245u + 12345u;
    hash[i] = x | 0x80000000u;
  }
  auto *links = reinterpret_cast<detail::LinkSlot *>(base + h->links_off);
  links[0].src.store(0xfffffff0u), links[0].dst.store(0x7ffffff0u), links[0].used.store(1);
  auto *vars = reinterpret_cast<detail::VarSlot *>(base + h->vars_off);
  std::memset(vars[0].name, 'A', sizeof vars[0].name);
  for (auto argv : std::vector<std::vector<std::string>>{{"ls"},
                                                         {"get", "G/v3"},
                                                         {"set", "--declare", "G/new", "1"},
                                                         {"links"},
                                                         {"daemon"},
                                                         {"rm", "G/v4"}}) {
    std::string verb = argv[0];
    argv.insert(argv.begin(), {bin("fbctl"), "-b", fbd.name()});
    auto r = run_capture(argv);
    EXPECT_TRUE(r.rc >= 0 && r.rc < 128) << verb << " died by a signal: " << r.err;
  }
  // A live header rewritten after this process validated it moves nothing here.
  h->capacity = 0xffffffu;
  h->hash_off = 8;
  h->vars_off = std::uint64_t(sb.st_size) * 4;
  (void)bb.get("G/v3");
  (void)bb.set("G/other", Value{1.0});
  (void)bb.remove("G/v5");
  (void)bb.links();
  (void)bb.list("*");
  munmap(m, std::size_t(sb.st_size));
  EXPECT_EQ(kill(fbd.pid(), 0), 0) << "fbd lives";
  EXPECT_EQ(waitpid(fbd.pid(), nullptr, WNOHANG), 0) << "fbd has not exited";
}

// kill -9 at the worst moments: mid-write, holding a view, holding a loan, blocked in a wait,
// owing a lockstep ack. The rest keep working, pools return to baseline, the death is reported.
#include "fb_test_util.hpp"

#include <csignal>
#include <cstring>
#include <sys/wait.h>
#include <thread>

#include "fb/privileged.hpp"
#include "layout.hpp"
#include "shared.hpp"

using namespace fb;
using namespace fbtest;

namespace {

std::uint32_t pool_used(Blackboard &bb) {
  std::uint32_t u = 0;
  for (auto &p : bb.daemon_info().pools)
    u += p.used;
  return u;
}

void die_now() {
  raise(SIGKILL);
}

class Crash : public ::testing::Test {
protected:
  void SetUp() override { ASSERT_TRUE(fbd.ready()); }
  Fbd fbd{{"--pool", "1M:3", "--pool", "4K:2"}};
  Blackboard bb = fbd.attach("survivor");
};

} // namespace

TEST_F(Crash, WriterKilledMidWriteLeavesTheLastCompleteValueAndNoLock) {
  auto v = bb.declare("K/vec", Type::vector).value();
  std::vector<double> ones(64, 1.0);
  ASSERT_TRUE(bb.write(v, ones));
  pid_t child = fork_child([&] {
    auto b = fbd.attach("doomed-writer");
    auto h = b.find("K/vec").value();
    detail::g_mid_write_hook.store(&die_now); // half of the 64 doubles stored, then SIGKILL
    std::vector<double> twos(64, 2.0);
    (void)b.write(h, twos);
    return 0; // not reached
  });
  int st = wait_exit(child);
  ASSERT_TRUE(WIFSIGNALED(st) && WTERMSIG(st) == SIGKILL);
  auto r = bb.read(v).value();
  EXPECT_EQ(r.seq, 1u);
  EXPECT_EQ(std::get<std::vector<double>>(r.value), ones) << "the half-written value never shows";
  ASSERT_TRUE(eventually([&] { return bb.daemon_info().deaths == 1; }, 5000ms));
  ASSERT_TRUE(eventually([&] { return bb.get("sys/procs/last_death").ok(); }));
  EXPECT_NE(to_string(bb.get("sys/procs/last_death")->value).find("doomed-writer"),
            std::string::npos);
  EXPECT_NE(to_string(bb.get("sys/procs/last_death")->value).find("locks=1"), std::string::npos);
  std::vector<double> threes(64, 3.0);
  ASSERT_TRUE(bb.write(v, threes)) << "the dead writer's lock is gone";
  EXPECT_EQ(bb.read(v)->seq, 2u);
  EXPECT_EQ(std::get<std::vector<double>>(bb.read(v)->value), threes);
}

TEST_F(Crash, WriterKilledMidWriteIsTakenOverEvenBeforeFbdReacts) {
  auto v = bb.declare("K/x", Type::vector).value();
  ASSERT_TRUE(bb.write(v, std::vector<double>(8, 1.0)));
  pid_t child = fork_child([&] {
    auto b = fbd.attach("doomed");
    auto h = b.find("K/x").value();
    detail::g_mid_write_hook.store(&die_now);
    (void)b.write(h, std::vector<double>(8, 2.0));
    return 0;
  });
  kill(fbd.pid(), SIGSTOP); // fbd frozen: the next writer must find the dead owner itself
  wait_exit(child);
  Status st = bb.write(v, std::vector<double>(8, 4.0));
  kill(fbd.pid(), SIGCONT);
  ASSERT_TRUE(st);
  EXPECT_EQ(std::get<std::vector<double>>(bb.read(v)->value), std::vector<double>(8, 4.0));
}

TEST_F(Crash, ReaderKilledHoldingAViewGivesItsChunkBack) {
  auto img = bb.declare("Camera/image", Type::blob).value();
  auto publish = [&](std::uint8_t fill) {
    auto l = bb.loan(img, 640 * 480 * 3);
    if (!l)
      return l.status();
    std::memset(l->data().data(), fill, 640 * 480 * 3);
    l->header().size = 640 * 480 * 3;
    return bb.publish(std::move(*l));
  };
  ASSERT_TRUE(bb.declare("K/held", Type::boolean));
  const std::uint32_t base = pool_used(bb);
  ASSERT_TRUE(publish(1));
  pid_t child = fork_child([&] {
    auto b = fbd.attach("viewer");
    auto h = b.find("Camera/image").value();
    auto view = b.view(h).value();
    (void)b.set("K/held", true);
    pause(); // holds the view until killed
    return 0;
  });
  ASSERT_TRUE(bb.wait_for_change("K/held", 0, after(10s)));
  ASSERT_TRUE(publish(2));
  ASSERT_TRUE(publish(3));
  EXPECT_EQ(pool_used(bb), base + 3) << "held + previous + current";
  EXPECT_EQ(publish(4).code(), Errc::pool_exhausted) << "the held frame is not reused";
  kill(child, SIGKILL);
  wait_exit(child);
  ASSERT_TRUE(eventually([&] { return pool_used(bb) == base + 2; }, 5000ms))
      << "used=" << pool_used(bb);
  EXPECT_TRUE(publish(5));
  EXPECT_EQ(std::to_integer<int>(bb.view(img)->data()[0]), 5);
}

TEST_F(Crash, LoanerKilledGivesItsChunkBack) {
  auto img = bb.declare("Camera/image", Type::blob).value();
  const std::uint32_t base = pool_used(bb);
  (void)bb.declare("K/loaned", Type::boolean);
  pid_t child = fork_child([&] {
    auto b = fbd.attach("loaner");
    auto h = b.find("Camera/image").value();
    auto l1 = b.loan(h, 1 << 20).value();
    auto l2 = b.loan(h, 1 << 20).value();
    (void)b.set("K/loaned", true);
    pause();
    return 0;
  });
  ASSERT_TRUE(bb.wait_for_change("K/loaned", 0, after(10s)));
  EXPECT_EQ(pool_used(bb), base + 2);
  kill(child, SIGKILL);
  wait_exit(child);
  ASSERT_TRUE(eventually([&] { return pool_used(bb) == base; }, 5000ms));
  EXPECT_TRUE(bb.loan(img, 1 << 20));
}

TEST_F(Crash, PublisherKilledMidPublishKeepsThePreviousFrame) {
  auto img = bb.declare("Camera/image", Type::blob).value();
  const std::uint32_t base = pool_used(bb);
  {
    auto l = bb.loan(img, 1000).value();
    std::memset(l.data().data(), 7, 1000);
    l.header().size = 1000;
    ASSERT_TRUE(bb.publish(std::move(l)));
  }
  pid_t child = fork_child([&] {
    auto b = fbd.attach("doomed-publisher");
    auto h = b.find("Camera/image").value();
    auto l = b.loan(h, 1000).value();
    std::memset(l.data().data(), 9, 1000);
    l.header().size = 1000;
    detail::g_mid_write_hook.store(&die_now);
    (void)b.publish(std::move(l));
    return 0;
  });
  wait_exit(child);
  auto v = bb.view(img).value();
  EXPECT_EQ(v.seq(), 1u);
  EXPECT_EQ(std::to_integer<int>(v.data()[999]), 7);
  ASSERT_TRUE(
      eventually([&] { return bb.daemon_info().deaths == 1 && pool_used(bb) == base + 1; }, 5000ms))
      << "used=" << pool_used(bb);
  auto l = bb.loan(img, 1000).value();
  l.header().size = 1000;
  std::memset(l.data().data(), 8, 1000);
  ASSERT_TRUE(bb.publish(std::move(l)));
  EXPECT_EQ(std::to_integer<int>(bb.view(img)->data()[0]), 8);
}

TEST_F(Crash, BlockedSubscriberKilledIsReclaimedAndWritesGoOn) {
  auto x = bb.declare("K/x", Type::int64).value();
  const std::uint32_t subs0 = bb.daemon_info().subscriptions;
  pid_t child = fork_child([&] {
    auto b = fbd.attach("subscriber");
    auto h = b.find("K/x").value();
    auto sub = b.subscribe(h).value();
    for (;;)
      (void)sub.wait();
    return 0;
  });
  ASSERT_TRUE(eventually([&] { return bb.daemon_info().subscriptions == subs0 + 1; }));
  kill(child, SIGKILL);
  wait_exit(child);
  ASSERT_TRUE(eventually([&] { return bb.daemon_info().subscriptions == subs0; }, 5000ms));
  // fbd counts the death after reclaiming (subscriptions first).
  EXPECT_TRUE(eventually([&] { return bb.daemon_info().deaths == 1u; }, 5000ms));
  EXPECT_TRUE(bb.write(x, std::int64_t(5)));
  bool dead_listed = false;
  for (auto &p : bb.processes())
    dead_listed |= p.name == "subscriber" && p.state == "dead";
  EXPECT_TRUE(dead_listed) << "the death stays visible";
}

// The pid-poll death watch (no pidfd: a Nao's 4.4 kernel) reads /proc/PID/stat of processes that
// may exit and be reaped at any moment: between its open and its read the read fails with ESRCH,
// which an ifstream once threw out of fbd's watcher thread (fbd died). 200 processes reaped
// while they are being looked at: every look answers, and a reaped one is gone.
TEST(DeathWatch, ALookAtAProcessReapedMidReadAnswersAndSaysGone) {
  for (int i = 0; i < 200; ++i) {
    pid_t p = fork();
    if (p == 0)
      _exit(0);
    ASSERT_GT(p, 0);
    std::uint64_t start = fb::detail::proc_start_time(p);
    std::thread reaper([p] { waitpid(p, nullptr, 0); });
    bool gone = false;
    for (int k = 0; k < 100000 && !gone; ++k)
      gone = fb::detail::proc_gone(p, start);
    reaper.join();
    EXPECT_TRUE(gone || fb::detail::proc_gone(p, start)) << "pid " << p;
    EXPECT_EQ(fb::detail::proc_start_time(p), 0u) << "a reaped pid has no /proc entry";
  }
}

TEST(CrashLockstep, SubscriberKilledOwingAnAckDoesNotWedgeTheClock) {
  Fbd fbd({"--clock", "external"});
  ASSERT_TRUE(fbd.ready());
  auto bb = fbd.attach("sim");
  ASSERT_TRUE(bb.declare("K/ticked", Type::boolean));
  pid_t child = fork_child([&] {
    auto b = fbd.attach("stuck");
    auto sub = b.subscribe_periodic({10.0, true}).value();
    if (!sub.wait(after(20s)).value())
      return 1;
    (void)b.set("K/ticked", true);
    pause(); // never acks
    return 0;
  });
  ASSERT_TRUE(eventually([&] { return bb.next_due_ns() != UINT64_MAX; }));
  Status stepped;
  std::thread sim([&] { stepped = Privileged::step_clock_to(bb, 0, after(30s)); });
  ASSERT_TRUE(bb.wait_for_change("K/ticked", 0, after(20s)));
  kill(child, SIGKILL);
  sim.join();
  EXPECT_TRUE(stepped) << stepped.message();
  EXPECT_TRUE(Privileged::step_clock_to(bb, 1'000'000'000, after(5s)));
  wait_exit(child);
}

TEST(CrashLockstep, AStuckSubscriberTimesOutNamingIt) {
  Fbd fbd({"--clock", "external"});
  ASSERT_TRUE(fbd.ready());
  auto bb = fbd.attach("sim");
  ASSERT_TRUE(bb.declare("K/ticked", Type::boolean));
  pid_t child = fork_child([&] {
    auto b = fbd.attach("slowpoke");
    auto sub = b.subscribe_periodic({10.0, true}).value();
    if (!sub.wait(after(20s)).value())
      return 1;
    (void)b.set("K/ticked", true);
    pause();
    return 0;
  });
  ASSERT_TRUE(eventually([&] { return bb.next_due_ns() != UINT64_MAX; }));
  auto st = Privileged::step_clock_to(bb, 0, after(300ms));
  EXPECT_EQ(st.code(), Errc::timeout);
  EXPECT_NE(st.message().find("slowpoke"), std::string::npos) << st.message();
  kill(child, SIGKILL);
  wait_exit(child);
}

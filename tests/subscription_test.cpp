// Subscriptions: rate limits with latest-value semantics, on-change filtering, periodic ticks on
// the wall clock, and lockstep on an external clock (deterministic order, acknowledgement).
#include <sys/prctl.h>

#include "fb/privileged.hpp"
#include "fb/waitset.hpp"
#include "fb_test_util.hpp"

using namespace fb;
using namespace fbtest;

TEST(Subscription, RateLimitedCoalescesAndAlwaysDeliversTheLatest) {
  Fbd fbd;
  ASSERT_TRUE(fbd.ready());
  { ASSERT_TRUE(fbd.attach().declare("R/x", Type::int64)); }
  auto bb = fbd.attach("sub");
  auto h = bb.find("R/x").value();
  auto sub = bb.subscribe(h, {Trigger::on_write, 20.0}).value();
  const int kWrites = 2000;
  pid_t w = fork_child([&] {
    auto b = fbd.attach("writer");
    auto x = b.find("R/x").value();
    // ~1 kHz for ~2 s: write, then wait on nothing but time (the rate is the point).
    for (int k = 1; k <= kWrites; ++k) {
      if (!b.write(x, std::int64_t(k)))
        return 1;
      std::this_thread::sleep_for(1ms);
    }
    return 0;
  });
  int wakes = 0;
  std::int64_t last = 0;
  std::uint64_t missed = 0; // missed() is per delivery: the writes coalesced into it
  auto t0 = std::chrono::steady_clock::now();
  while (last < kWrites) {
    auto got = sub.wait(after(10s));
    ASSERT_TRUE(got.ok() && *got) << "writer stalled";
    ++wakes;
    missed += sub.missed();
    auto v = bb.read_as<std::int64_t>(h)->value;
    EXPECT_GE(v, last);
    last = v;
  }
  double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_EQ(exit_code(wait_exit(w)), 0);
  EXPECT_EQ(last, kWrites) << "the final write is delivered";
  EXPECT_LT(wakes, kWrites / 4) << "intermediate writes were coalesced";
  EXPECT_LE(wakes, int(secs * 20 * 1.5) + 3) << wakes << " wakes in " << secs << " s at max 20 Hz";
  EXPECT_GT(missed, 0u) << "coalesced writes are counted";
}

TEST(Subscription, OnChangeSkipsWritesOfTheSameValue) {
  Fbd fbd;
  ASSERT_TRUE(fbd.ready());
  auto bb = fbd.attach();
  auto h = bb.declare("C/x", Type::float64).value();
  ASSERT_TRUE(bb.write(h, 1.0));
  auto every = bb.subscribe(h, {Trigger::on_write}).value();
  auto change = bb.subscribe(h, {Trigger::on_change}).value();
  ASSERT_TRUE(bb.write(h, 1.0));
  EXPECT_TRUE(every.wait(after(1s)).value());
  EXPECT_FALSE(change.wait(after(50ms)).value()) << "same value: no change";
  ASSERT_TRUE(bb.write(h, 2.0));
  EXPECT_TRUE(change.wait(after(1s)).value());
}

TEST(Subscription, PeriodicOnTheWallClockTicksAtItsRate) {
  Fbd fbd;
  ASSERT_TRUE(fbd.ready());
  auto bb = fbd.attach();
  auto sub = bb.subscribe_periodic({100.0, false}).value();
  auto t0 = std::chrono::steady_clock::now();
  std::uint64_t prev = 0;
  int ticks = 0;
  while (std::chrono::steady_clock::now() - t0 < 500ms) {
    ASSERT_TRUE(sub.wait(after(1s)).value());
    if (ticks) {
      EXPECT_GT(sub.tick_ns(), prev);
    }
    prev = sub.tick_ns();
    sub.ack();
    ++ticks;
  }
  EXPECT_GE(ticks, 25) << "sanity only: 100 Hz for 0.5 s";
  EXPECT_LE(ticks, 60);
  sub.set_hz(10);
  ASSERT_TRUE(sub.wait(after(1s)).value());
  sub.ack();
  auto t1 = std::chrono::steady_clock::now();
  ASSERT_TRUE(sub.wait(after(1s)).value());
  EXPECT_GE(std::chrono::steady_clock::now() - t1, 50ms) << "new rate from the next tick";
}

// A thread that waits for wall-clock ticks runs with a 1 ns timer slack: the default 50 us made
// every wake up to that late (scripts/bench's step_jitter rows set it beside the limit).
TEST(Subscription, AThreadWaitingForTicksHasATimerSlackOf1ns) {
  Fbd fbd;
  ASSERT_TRUE(fbd.ready());
  auto bb = fbd.attach();
  const long main_slack = prctl(PR_GET_TIMERSLACK, 0, 0, 0, 0);
  long before = -1, after_wait = -1;
  std::thread t([&] {
    before = prctl(PR_GET_TIMERSLACK, 0, 0, 0, 0);
    auto sub = bb.subscribe_periodic({200.0, false}).value();
    if (sub.wait(after(1s)).value_or(false))
      after_wait = prctl(PR_GET_TIMERSLACK, 0, 0, 0, 0);
  });
  t.join();
  EXPECT_EQ(before, main_slack) << "a new thread's, inherited";
  EXPECT_EQ(after_wait, 1);
  EXPECT_EQ(prctl(PR_GET_TIMERSLACK, 0, 0, 0, 0), main_slack) << "only the waiting thread's";
}

TEST(Subscription, LockstepWaitsForEveryAckAndStepsInOrder) {
  Fbd fbd({"--clock", "external"});
  ASSERT_TRUE(fbd.ready());
  {
    auto bb = fbd.attach();
    ASSERT_TRUE(bb.declare("L/a", Type::int64));
    ASSERT_TRUE(bb.declare("L/b", Type::int64));
    ASSERT_TRUE(bb.declare("L/ready/A", Type::boolean));
    ASSERT_TRUE(bb.declare("L/ready/B", Type::boolean));
  }
  // Component A (order 0) counts ticks into L/a; B (order 1) copies L/a into L/b on the same
  // tick. Only ordered, acknowledged stepping makes L/b == L/a after every step.
  auto component = [&](const char *name, int order) {
    return fork_child([&, name, order] {
      auto bb = fbd.attach(name);
      auto a = bb.find("L/a").value(), b = bb.find("L/b").value();
      auto sub = bb.subscribe_periodic({10.0, true, order}).value();
      std::int64_t n = 0;
      (void)bb.set(std::string("L/ready/") + name, true); // subscribed
      for (;;) {
        auto got = sub.wait(after(20s));
        if (!got.ok())
          return 0; // fbd went away: done
        if (!*got)
          return 1;
        if (order == 0)
          (void)bb.write(a, ++n);
        else
          (void)bb.write(b, bb.read_as<std::int64_t>(a)->value);
        sub.ack();
      }
    });
  };
  pid_t pa = component("A", 0);
  pid_t pb = component("B", 1);
  auto bb = fbd.attach("sim");
  auto a = bb.find("L/a").value(), b = bb.find("L/b").value();
  ASSERT_TRUE(bb.wait_for_change("L/ready/A", 0, after(10s)));
  ASSERT_TRUE(bb.wait_for_change("L/ready/B", 0, after(10s)));
  // Both subscribed; their first tick is due at t=0.
  for (int step = 0; step <= 20; ++step) {
    std::uint64_t t = std::uint64_t(step) * 100'000'000;
    ASSERT_TRUE(Privileged::step_clock_to(bb, t, after(20s))) << step;
    std::int64_t va = bb.read_as<std::int64_t>(a)->value, vb = bb.read_as<std::int64_t>(b)->value;
    EXPECT_EQ(va, step + 1) << "one step per 100 ms tick of sim time";
    EXPECT_EQ(vb, va) << "B stepped after A within the tick";
  }
  EXPECT_EQ(bb.now_ns(), 2'000'000'000u);
  EXPECT_EQ(Privileged::step_clock_to(bb, 0).code(), Errc::invalid_argument)
      << "time never goes back";
  fbd.stop();
  EXPECT_EQ(exit_code(wait_exit(pa)), 0);
  EXPECT_EQ(exit_code(wait_exit(pb)), 0);
}

TEST(Subscription, StepClockOnAWallClockBlackboardIsRefused) {
  Fbd fbd;
  ASSERT_TRUE(fbd.ready());
  auto bb = fbd.attach();
  auto st = Privileged::step_clock_to(bb, 1000);
  EXPECT_EQ(st.code(), Errc::invalid_argument);
  EXPECT_NE(st.message().find("--clock external"), std::string::npos);
  EXPECT_EQ(bb.subscribe_periodic({0.0}).code(), Errc::invalid_argument);
  auto h = bb.declare("X/y", Type::int64).value();
  EXPECT_EQ(bb.subscribe(h, {Trigger::on_write, -1}).code(), Errc::invalid_argument);
}

TEST(Subscription, WaitersGetAnErrorWhenFbdShutsDown) {
  Fbd fbd;
  ASSERT_TRUE(fbd.ready());
  auto bb = fbd.attach();
  auto h = bb.declare("Q/x", Type::int64).value();
  auto sub = bb.subscribe(h).value();
  std::thread t([&] { fbd.stop(); });
  Result<bool> got = sub.wait(after(20s));
  while (got.ok() && *got)
    got = sub.wait(after(20s)); // shutdown bumps every word once
  t.join();
  EXPECT_EQ(got.code(), Errc::no_daemon);
}

// Another process's write wakes a WaitSet (the fallback path relies on the writer seeing its
// count in the segment, never on a private word).
TEST(WaitSetProcesses, WakesOnAnotherProcessWrite) {
  Fbd fbd;
  ASSERT_TRUE(fbd.ready());
  auto bb = fbd.attach("waiter");
  auto h = bb.declare("W/remote", Type::int64).value();
  auto go = bb.declare("W/go", Type::int64).value();
  WaitSet ws(bb);
  ASSERT_TRUE(ws.attach(h));
  std::string name = fbd.name();
  pid_t child = fork_child([name] {
    auto b = Blackboard::attach(name, "writer").value();
    auto w = b.find("W/remote").value();
    // Wait for the parent's go (it is about to block), then write.
    if (!b.wait_for_change("W/go", 0, after(10s)))
      return 2;
    return b.write(w, 7) ? 0 : 1;
  });
  ASSERT_TRUE(bb.write(go, 1));
  auto got = ws.wait(after(10s)).value();
  int st = 0;
  waitpid(child, &st, 0);
  EXPECT_EQ(exit_code(st), 0);
  ASSERT_EQ(got.size(), 1u) << "woken by the other process's write, not the deadline";
  EXPECT_EQ(bb.read_as<std::int64_t>(h)->value, 7);
}

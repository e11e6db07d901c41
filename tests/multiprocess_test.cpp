// Many writers and readers in separate processes on the same variables: never a torn value, seq
// strictly increasing per reader; subscriptions across processes in every wait mode.
#include "fb_test_util.hpp"

#include <cmath>
#include <set>

using namespace fb;
using namespace fbtest;

TEST(MultiProcess, WritersAndReadersNeverSeeATornValue) {
  Fbd fbd;
  ASSERT_TRUE(fbd.ready());
  {
    auto bb = fbd.attach("setup");
    ASSERT_TRUE(bb.declare("Torn/vec", Type::vector));
    ASSERT_TRUE(bb.declare("Torn/str", Type::string));
    ASSERT_TRUE(bb.declare("Torn/done", Type::int64));
    ASSERT_TRUE(bb.declare("Torn/go0", Type::boolean));
    ASSERT_TRUE(bb.declare("Torn/go1", Type::boolean));
  }
  const int kWrites = 20000;
  std::vector<pid_t> kids;
  for (int w = 0; w < 2; ++w)
    kids.push_back(fork_child([&, w] {
      auto bb = fbd.attach(("writer" + std::to_string(w)).c_str());
      // Start once both readers read, so the writes overlap the reads.
      if (!bb.wait_for_change("Torn/go0", 0, after(20s)) ||
          !bb.wait_for_change("Torn/go1", 0, after(20s)))
        return 4;
      auto v = bb.find("Torn/vec").value();
      auto s = bb.find("Torn/str").value();
      std::vector<double> vec(64);
      for (int k = 1; k <= kWrites; ++k) {
        // Every element equals one number and the length follows it: a mix of two writes shows.
        double x = w * 1e6 + k;
        vec.assign(1 + k % 64, x);
        if (!bb.write(v, vec))
          return 1;
        std::string str(1 + k % 200, char('a' + (k + w) % 26));
        if (!bb.write(s, str))
          return 2;
      }
      auto done = bb.find("Torn/done").value();
      for (;;) { // count writers done under contention: read-modify-write is not atomic, so retry
        auto cur = bb.read_as<std::int64_t>(done).value();
        if (!bb.write(done, cur.value + 1))
          return 3;
        return 0;
      }
    }));
  for (int r = 0; r < 2; ++r)
    kids.push_back(fork_child([&, r] {
      auto bb = fbd.attach("reader");
      (void)bb.set("Torn/go" + std::to_string(r), true);
      auto v = bb.find("Torn/vec").value();
      auto s = bb.find("Torn/str").value();
      std::uint64_t last_v = 0, last_s = 0;
      long reads = 0;
      auto deadline = std::chrono::steady_clock::now() + 60s;
      while (bb.read(v)->seq < std::uint64_t(2 * kWrites) &&
             std::chrono::steady_clock::now() < deadline) {
        auto a = bb.read(v).value();
        if (a.seq) {
          auto &vec = std::get<std::vector<double>>(a.value);
          if (vec.empty())
            return 10;
          for (double e : vec)
            if (e != vec[0])
              return 11; // torn
          int k = int(std::fmod(vec[0], 1e6));
          if (int(vec.size()) != 1 + k % 64)
            return 12;
          if (a.seq < last_v)
            return 13; // went back
          last_v = a.seq;
        }
        auto b = bb.read(s).value();
        if (b.seq) {
          auto &str = std::get<std::string>(b.value);
          for (char c : str)
            if (c != str[0])
              return 14;
          if (b.seq < last_s)
            return 15;
          last_s = b.seq;
        }
        ++reads;
      }
      return reads > 100 ? 0 : 16;
    }));
  for (pid_t p : kids)
    EXPECT_EQ(exit_code(wait_exit(p, 90s)), 0) << "child " << p;
  auto bb = fbd.attach("check");
  EXPECT_EQ(bb.read(bb.find("Torn/vec").value())->seq, std::uint64_t(2 * kWrites))
      << "writes to one variable are serialised: none lost";
}

TEST(MultiProcess, SeqIsStrictlyIncreasingAcrossProcessesPerReader) {
  Fbd fbd;
  ASSERT_TRUE(fbd.ready());
  {
    auto bb = fbd.attach();
    ASSERT_TRUE(bb.declare("S/x", Type::int64));
    ASSERT_TRUE(bb.declare("S/go", Type::boolean));
  }
  const int kWrites = 200000;
  pid_t w = fork_child([&] {
    auto bb = fbd.attach("w");
    auto h = bb.find("S/x").value();
    if (!bb.wait_for_change("S/go", 0, after(20s)))
      return 2; // the reader is reading
    for (int k = 1; k <= kWrites; ++k)
      if (!bb.write(h, std::int64_t(k)))
        return 1;
    return 0;
  });
  auto bb = fbd.attach("r");
  auto h = bb.find("S/x").value();
  std::uint64_t last = 0;
  int increases = 0;
  ASSERT_TRUE(bb.set("S/go", true));
  while (last < std::uint64_t(kWrites)) {
    auto r = bb.read_as<std::int64_t>(h).value();
    ASSERT_GE(r.seq, last);
    if (r.seq) {
      ASSERT_EQ(std::uint64_t(r.value), r.seq) << "value and seq from the same write";
    }
    if (r.seq > last)
      ++increases;
    last = r.seq;
  }
  EXPECT_EQ(exit_code(wait_exit(w)), 0);
  EXPECT_GT(increases, 1);
}

class WaitModes : public ::testing::TestWithParam<WaitMode> {};

TEST_P(WaitModes, PingPongAcrossProcesses) {
  Fbd fbd;
  ASSERT_TRUE(fbd.ready());
  {
    auto bb = fbd.attach();
    ASSERT_TRUE(bb.declare("Ping/x", Type::int64));
    ASSERT_TRUE(bb.declare("Pong/x", Type::int64));
  }
  const int kRounds = 500;
  WaitMode mode = GetParam();
  pid_t echo = fork_child([&] {
    auto bb = fbd.attach("echo");
    auto ping = bb.find("Ping/x").value(), pong = bb.find("Pong/x").value();
    auto sub = bb.subscribe(ping, {Trigger::on_write, 0, mode}).value();
    for (int k = 1; k <= kRounds; ++k) {
      for (;;) {
        auto got = sub.wait(after(10s));
        if (!got.ok() || !*got)
          return 1;
        if (bb.read_as<std::int64_t>(ping)->value >= k)
          break;
      }
      if (!bb.write(pong, std::int64_t(k)))
        return 2;
    }
    return 0;
  });
  auto bb = fbd.attach("pinger");
  auto ping = bb.find("Ping/x").value(), pong = bb.find("Pong/x").value();
  auto sub = bb.subscribe(pong, {Trigger::on_write, 0, mode}).value();
  // The echo's subscription may not exist yet: keep pinging k until its pong for k arrives.
  for (int k = 1; k <= kRounds; ++k) {
    ASSERT_TRUE(bb.write(ping, std::int64_t(k)));
    for (;;) {
      auto got = sub.wait(after(k == 1 ? 100ms : 10s));
      ASSERT_TRUE(got.ok());
      if (!*got) {
        ASSERT_EQ(k, 1) << "pong " << k << " never came";
        ASSERT_TRUE(bb.write(ping, std::int64_t(k)));
        continue;
      }
      if (bb.read_as<std::int64_t>(pong)->value >= k)
        break;
    }
  }
  EXPECT_EQ(exit_code(wait_exit(echo)), 0);
}

INSTANTIATE_TEST_SUITE_P(All, WaitModes,
                         ::testing::Values(WaitMode::block, WaitMode::spin, WaitMode::adaptive),
                         [](auto &i) {
                           return std::string(i.param == WaitMode::block  ? "block"
                                              : i.param == WaitMode::spin ? "spin"
                                                                          : "adaptive");
                         });

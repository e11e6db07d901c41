// Threads of one process on the shared segment: the same protocols as across processes, but
// visible to ThreadSanitizer (the suite runs it under TSan; see scripts/test --sanitize).
#include "fb_test_util.hpp"

#include <cstring>

using namespace fb;
using namespace fbtest;

TEST(Concurrency, ThreadsWritingAndReadingOneVariableNeverTear) {
  Fbd fbd;
  ASSERT_TRUE(fbd.ready());
  auto bb = fbd.attach("threads");
  auto v = bb.declare("C/vec", Type::vector).value();
  const int kWrites = 20000;
  std::atomic<int> writers_done{0};
  std::atomic<int> bad{0};
  std::vector<std::thread> ts;
  for (int w = 0; w < 2; ++w)
    ts.emplace_back([&, w] {
      std::vector<double> vec;
      for (int k = 1; k <= kWrites; ++k) {
        vec.assign(1 + k % 64, w * 1e6 + k);
        if (!bb.write(v, vec))
          bad++;
      }
      writers_done++;
    });
  for (int r = 0; r < 2; ++r)
    ts.emplace_back([&] {
      std::uint64_t last = 0;
      while (writers_done < 2) {
        auto s = bb.read(v).value();
        if (!s.seq)
          continue;
        auto &vec = std::get<std::vector<double>>(s.value);
        for (double e : vec)
          if (e != vec[0])
            bad++;
        if (s.seq < last)
          bad++;
        last = s.seq;
      }
    });
  for (auto &t : ts)
    t.join();
  EXPECT_EQ(bad.load(), 0);
  EXPECT_EQ(bb.read(v)->seq, std::uint64_t(2 * kWrites));
}

TEST(Concurrency, BlobViewsStayIntactWhileThePublisherRuns) {
  Fbd fbd({"--pool", "64K:8"});
  ASSERT_TRUE(fbd.ready());
  auto bb = fbd.attach("threads");
  auto img = bb.declare("C/img", Type::blob).value();
  std::atomic<bool> stop{false};
  std::atomic<int> bad{0}, views{0};
  std::thread pub([&] {
    // At least 3000 frames, and on until the readers got a few hundred views (or 20 s).
    auto end = std::chrono::steady_clock::now() + 20s;
    for (int k = 1; (k <= 3000 || views < 300) && std::chrono::steady_clock::now() < end; ++k) {
      auto l = bb.loan(img, 4096);
      if (!l)
        continue; // pool briefly exhausted by readers: skip a frame
      std::memset(l->data().data(), k & 0xff, 4096);
      l->header().size = 4096;
      l->header().frame = std::uint64_t(k);
      if (!bb.publish(std::move(*l)))
        bad++;
    }
    stop = true;
  });
  std::vector<std::thread> readers;
  for (int r = 0; r < 2; ++r)
    readers.emplace_back([&] {
      while (!stop) {
        auto v = bb.view(img);
        if (!v)
          continue;
        auto first = v->data()[0];
        for (std::size_t i = 0; i < v->data().size(); i += 512)
          if (v->data()[i] != first)
            bad++;
        if (std::to_integer<int>(first) != int(v->header().frame & 0xff))
          bad++;
        views++;
      }
    });
  pub.join();
  for (auto &t : readers)
    t.join();
  EXPECT_EQ(bad.load(), 0);
  EXPECT_GT(views.load(), 0);
  std::uint32_t used = 0;
  for (auto &p : bb.daemon_info().pools)
    used += p.used;
  EXPECT_LE(used, 2u) << "every view released its chunk";
}

TEST(Concurrency, SubscriberThreadSeesEveryRoundOfAPingPong) {
  Fbd fbd;
  ASSERT_TRUE(fbd.ready());
  auto bb = fbd.attach("threads");
  auto ping = bb.declare("C/ping", Type::int64).value();
  auto pong = bb.declare("C/pong", Type::int64).value();
  auto sub_ping = bb.subscribe(ping).value();
  auto sub_pong = bb.subscribe(pong).value();
  const int kRounds = 2000;
  std::thread echo([&] {
    for (int k = 1; k <= kRounds; ++k) {
      while (bb.read_as<std::int64_t>(ping)->value < k)
        if (!sub_ping.wait(after(10s)).value())
          return;
      (void)bb.write(pong, std::int64_t(k));
    }
  });
  for (int k = 1; k <= kRounds; ++k) {
    ASSERT_TRUE(bb.write(ping, std::int64_t(k)));
    while (bb.read_as<std::int64_t>(pong)->value < k)
      ASSERT_TRUE(sub_pong.wait(after(10s)).value());
  }
  echo.join();
  EXPECT_EQ(bb.read_as<std::int64_t>(pong)->value, kRounds);
}

TEST(Concurrency, DeclareAndLinkRacesKeepTheTableConsistent) {
  Fbd fbd({"--capacity", "256"});
  ASSERT_TRUE(fbd.ready());
  auto bb = fbd.attach("threads");
  std::vector<std::thread> ts;
  std::atomic<int> bad{0};
  for (int t = 0; t < 4; ++t)
    ts.emplace_back([&, t] {
      for (int k = 0; k < 50; ++k) {
        std::string n = "R/v" + std::to_string(k); // every thread declares the same names
        auto h = bb.declare(n, Type::float64);
        if (!h)
          bad++;
        else if (!bb.write(*h, double(t)))
          bad++;
      }
    });
  for (auto &t : ts)
    t.join();
  EXPECT_EQ(bad.load(), 0);
  EXPECT_EQ(bb.list("R/*").size(), 50u) << "one variable per name, however many declared it";
}

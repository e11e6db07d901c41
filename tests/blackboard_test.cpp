// The blackboard API in one process against a real fbd: types, errors, links, batch, blobs.
#include "fb/kernel.hpp"
#include "fb/privileged.hpp"
#include "fb/waitset.hpp"
#include "fb_test_util.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>

using namespace fb;
using namespace fbtest;

class BlackboardTest : public ::testing::Test {
protected:
  void SetUp() override { ASSERT_TRUE(fbd.ready()); }
  Fbd fbd{{"--capacity", "64", "--pool", "4K:4", "--pool", "1M:2"}};
  Blackboard bb = fbd.attach("BlackboardTest");
};

TEST_F(BlackboardTest, EveryTypeRoundTripsWithSeqStampAndWriter) {
  auto b = bb.declare("T/bool", Type::boolean).value();
  auto i = bb.declare("T/int", Type::int64).value();
  auto d = bb.declare("T/double", Type::float64).value();
  auto s = bb.declare("T/string", Type::string).value();
  auto v = bb.declare("T/vector", Type::vector).value();
  EXPECT_EQ(bb.read(d)->seq, 0u) << "declared, never written";
  ASSERT_TRUE(bb.write(b, true));
  ASSERT_TRUE(bb.write(i, std::int64_t(-42)));
  ASSERT_TRUE(bb.write(d, 0.25));
  ASSERT_TRUE(bb.write(s, "orange"));
  std::vector<double> vec{1, 2, 3};
  ASSERT_TRUE(bb.write(v, std::span<const double>(vec)));
  EXPECT_EQ(std::get<bool>(bb.read(b)->value), true);
  EXPECT_EQ(std::get<std::int64_t>(bb.read(i)->value), -42);
  EXPECT_EQ(std::get<double>(bb.read(d)->value), 0.25);
  EXPECT_EQ(std::get<std::string>(bb.read(s)->value), "orange");
  EXPECT_EQ(std::get<std::vector<double>>(bb.read(v)->value), vec);
  auto smp = bb.read(d).value();
  EXPECT_EQ(smp.seq, 1u);
  EXPECT_EQ(smp.writer, "BlackboardTest");
  EXPECT_EQ(smp.writer_pid, getpid());
  EXPECT_GT(smp.stamp_ns, 0u);
  ASSERT_TRUE(bb.write(d, 0.5));
  auto smp2 = bb.read(d).value();
  EXPECT_EQ(smp2.seq, 2u);
  EXPECT_GE(smp2.stamp_ns, smp.stamp_ns);
  EXPECT_EQ(bb.read_as<double>(d)->value, 0.5);
  EXPECT_EQ(bb.read_as<double>(i)->value, -42.0) << "int widens to double on read";
  EXPECT_EQ(bb.read_as<std::int64_t>(i)->value, -42);
  EXPECT_EQ(bb.read_as<bool>(d).code(), Errc::type_mismatch);
  EXPECT_EQ(bb.read_as<double>(s).code(), Errc::type_mismatch);
}

// The write before the latest stays readable in the variable's second buffer until the next
// write begins (what fb-record takes when it woke one write late), with its own stamp and value.
TEST_F(BlackboardTest, TheWriteBeforeTheLatestIsHeldUntilTheNextBegins) {
  auto h = bb.declare("Prev/x", Type::int64);
  ASSERT_TRUE(h.ok());
  EXPECT_EQ(Privileged::read_before(bb, *h).code(), Errc::not_found) << "never written";
  ASSERT_TRUE(bb.write(*h, std::int64_t{1}));
  EXPECT_EQ(Privileged::read_before(bb, *h).code(), Errc::not_found) << "written once";
  ASSERT_TRUE(bb.write(*h, std::int64_t{2}));
  ASSERT_TRUE(bb.write(*h, std::int64_t{3}));
  auto before = Privileged::read_before(bb, *h);
  ASSERT_TRUE(before.ok()) << before.message();
  EXPECT_EQ(before->seq, 2u);
  EXPECT_EQ(std::get<std::int64_t>(before->value), 2);
  EXPECT_LE(before->stamp_ns, bb.read(*h)->stamp_ns);
  auto v = bb.declare("Prev/v", Type::vector);
  ASSERT_TRUE(bb.write(*v, std::vector<double>{1, 2, 3}));
  ASSERT_TRUE(bb.write(*v, std::vector<double>{4}));
  EXPECT_EQ(std::get<std::vector<double>>(Privileged::read_before(bb, *v)->value),
            (std::vector<double>{1, 2, 3}));
}

TEST_F(BlackboardTest, PaperNamesAreValidAndBadNamesAreRejectedWithTheName) {
  EXPECT_TRUE(bb.declare("BallPerception/x", Type::float64));
  EXPECT_TRUE(bb.declare("Motion/Synchro", Type::int64));
  EXPECT_TRUE(bb.declare("a.b-c_d/E9", Type::int64));
  for (const std::string &bad :
       std::vector<std::string>{"", "/x", "x/", "a//b", "has space", "ünï", std::string(64, 'a'),
                                std::string("nul\0x", 5), "semi;colon"}) {
    auto r = bb.declare(bad, Type::float64);
    EXPECT_EQ(r.code(), Errc::invalid_argument) << bad;
    EXPECT_NE(r.message().find("bad variable name"), std::string::npos) << r.message();
  }
  EXPECT_TRUE(bb.declare(std::string(63, 'a'), Type::int64)) << "63 chars is the limit";
}

TEST_F(BlackboardTest, WriteOfAnotherTypeIsAnErrorAndChangesNothing) {
  auto d = bb.declare("T/x", Type::float64).value();
  ASSERT_TRUE(bb.write(d, 1.5));
  auto st = bb.write(d, std::int64_t(3));
  EXPECT_EQ(st.code(), Errc::type_mismatch);
  EXPECT_NE(st.message().find("'T/x' is double, not int"), std::string::npos) << st.message();
  EXPECT_EQ(bb.read(d)->seq, 1u);
  EXPECT_EQ(std::get<double>(bb.read(d)->value), 1.5);
  EXPECT_EQ(bb.declare("T/x", Type::string).code(), Errc::type_mismatch);
  EXPECT_EQ(bb.set("T/x", std::string("no")).code(), Errc::type_mismatch);
  EXPECT_EQ(bb.declare("T/x", Type::float64)->index, d.index) << "same type: same variable";
}

TEST_F(BlackboardTest, LimitsOnStringsAndVectors) {
  auto s = bb.declare("T/s", Type::string).value();
  EXPECT_TRUE(bb.write(s, std::string(255, 'x')));
  auto st = bb.write(s, std::string(256, 'x'));
  EXPECT_EQ(st.code(), Errc::too_large);
  EXPECT_EQ(std::get<std::string>(bb.read(s)->value), std::string(255, 'x'));
  auto v = bb.declare("T/v", Type::vector).value();
  std::vector<double> ok(64, 1.0), big(65, 1.0);
  EXPECT_TRUE(bb.write(v, std::span<const double>(ok)));
  EXPECT_EQ(bb.write(v, std::span<const double>(big)).code(), Errc::too_large);
  EXPECT_EQ(std::get<std::vector<double>>(bb.read(v)->value).size(), 64u);
}

TEST_F(BlackboardTest, CapacityFullIsAClearErrorAndRemoveFreesASlot) {
  std::vector<std::string> names;
  Status last;
  for (int k = 0; k < 100; ++k) {
    std::string n = "Fill/v" + std::to_string(k);
    auto h = bb.declare(n, Type::int64);
    if (!h) {
      last = h.status();
      break;
    }
    names.push_back(n);
  }
  EXPECT_EQ(last.code(), Errc::full);
  EXPECT_NE(last.message().find("--capacity"), std::string::npos) << last.message();
  EXPECT_LE(names.size(), 64u);
  ASSERT_TRUE(bb.remove(names[3]));
  EXPECT_TRUE(bb.declare("Fill/again", Type::int64));
}

TEST_F(BlackboardTest, RemovedVariableInvalidatesHandles) {
  auto h = bb.declare("T/gone", Type::int64).value();
  ASSERT_TRUE(bb.write(h, std::int64_t(1)));
  ASSERT_TRUE(bb.remove("T/gone"));
  EXPECT_EQ(bb.read(h).code(), Errc::removed);
  EXPECT_EQ(bb.write(h, std::int64_t(2)).code(), Errc::removed);
  EXPECT_EQ(bb.find("T/gone").code(), Errc::not_found);
  EXPECT_EQ(bb.remove("T/gone").code(), Errc::not_found);
  auto h2 = bb.declare("T/gone", Type::string).value();
  EXPECT_EQ(bb.read(h2)->seq, 0u) << "a re-declared variable starts empty";
  EXPECT_EQ(bb.read(h).code(), Errc::removed) << "old handle stays invalid";
}

TEST_F(BlackboardTest, SetDeclaresOnFirstWriteAndListFiltersByGlob) {
  ASSERT_TRUE(bb.set("BallPerception/x", 0.1));
  ASSERT_TRUE(bb.set("BallPerception/y", -0.2));
  ASSERT_TRUE(bb.set("BallPerception/n", std::int64_t(40)));
  ASSERT_TRUE(bb.set("Head/pan", 0.0));
  auto l = bb.list("BallPerception/*");
  ASSERT_EQ(l.size(), 3u);
  EXPECT_EQ(l[0].name, "BallPerception/n");
  EXPECT_EQ(l[0].type, Type::int64);
  EXPECT_EQ(l[2].name, "BallPerception/y");
  EXPECT_EQ(l[2].seq, 1u);
  EXPECT_EQ(l[2].writer, "BlackboardTest");
  EXPECT_EQ(bb.list("Head/*").size(), 1u);
  EXPECT_TRUE(eventually([&] { return bb.list("sys/*").size() >= 5; }))
      << "fbd publishes its health";
}

TEST_F(BlackboardTest, BatchReadIsOneSnapshotAndBatchWriteAppliesInOrder) {
  auto a = bb.declare("B/a", Type::int64).value();
  auto b = bb.declare("B/b", Type::float64).value();
  std::vector<std::pair<Handle, Value>> w{{a, std::int64_t(7)}, {b, 2.5}};
  ASSERT_TRUE(bb.write_many(w));
  Handle hs[] = {a, b};
  auto r = bb.read_many(hs).value();
  EXPECT_EQ(std::get<std::int64_t>(r[0].value), 7);
  EXPECT_EQ(std::get<double>(r[1].value), 2.5);
  std::vector<std::pair<Handle, Value>> bad{{a, std::int64_t(8)}, {b, std::string("x")}};
  EXPECT_EQ(bb.write_many(bad).code(), Errc::type_mismatch);
  EXPECT_EQ(std::get<std::int64_t>(bb.read(a)->value), 8) << "writes before the error stay";
}

TEST_F(BlackboardTest, LinksTransformReadsAndRefuseCyclesAndMismatches) {
  auto x = bb.declare("BallPerception/x", Type::float64).value();
  auto pan = bb.declare("Head/pan", Type::float64).value();
  auto label = bb.declare("Head/label", Type::string).value();
  (void)label;
  ASSERT_TRUE(bb.write(pan, 0.9));
  ASSERT_TRUE(bb.connect("BallPerception/x", "Head/pan", 2.0, 0.5));
  ASSERT_TRUE(bb.write(x, 0.25));
  EXPECT_DOUBLE_EQ(bb.read_as<double>(pan)->value, 1.0);
  EXPECT_DOUBLE_EQ(std::get<double>(bb.read(pan)->value), 1.0);
  EXPECT_EQ(bb.read(pan)->seq, bb.read(x)->seq) << "a link reads its source's seq";
  EXPECT_EQ(bb.connect("Head/pan", "BallPerception/x").code(), Errc::cycle);
  EXPECT_EQ(bb.connect("Head/pan", "Head/pan").code(), Errc::cycle);
  EXPECT_EQ(bb.connect("BallPerception/x", "Head/label").code(), Errc::type_mismatch);
  EXPECT_EQ(bb.connect("Nope/x", "Head/pan").code(), Errc::not_found);
  auto links = bb.links();
  ASSERT_EQ(links.size(), 1u);
  EXPECT_EQ(links[0].src, "BallPerception/x");
  EXPECT_EQ(links[0].gain, 2.0);
  // Chains compose, and a cycle through the chain is refused.
  auto tilt = bb.declare("Head/tilt", Type::float64).value();
  ASSERT_TRUE(bb.connect("Head/pan", "Head/tilt", -1.0, 0.0));
  EXPECT_DOUBLE_EQ(bb.read_as<double>(tilt)->value, -1.0);
  EXPECT_EQ(bb.connect("Head/tilt", "BallPerception/x").code(), Errc::cycle);
  ASSERT_TRUE(bb.disconnect("Head/pan"));
  EXPECT_DOUBLE_EQ(bb.read_as<double>(pan)->value, 0.9) << "own value back after disconnect";
  EXPECT_EQ(bb.disconnect("Head/pan").code(), Errc::not_found);
}

TEST_F(BlackboardTest, LinkWakesTheDestinationsSubscribers) {
  auto x = bb.declare("BallPerception/x", Type::float64).value();
  auto pan = bb.declare("Head/pan", Type::float64).value();
  ASSERT_TRUE(bb.connect("BallPerception/x", "Head/pan"));
  auto sub = bb.subscribe(pan).value();
  std::thread w([&] { (void)bb.write(x, 0.75); });
  auto got = sub.wait(after(5s));
  w.join();
  ASSERT_TRUE(got.ok());
  EXPECT_TRUE(*got);
  EXPECT_DOUBLE_EQ(bb.read_as<double>(pan)->value, 0.75);
  auto seq = bb.wait_for_change("Head/pan", 0, after(1s));
  EXPECT_EQ(seq.value(), 1u);
}

TEST_F(BlackboardTest, WaitForChangeTimesOutWithAClearError) {
  ASSERT_TRUE(bb.set("W/x", 1.0));
  auto r = bb.wait_for_change("W/x", 1, after(50ms));
  EXPECT_EQ(r.code(), Errc::timeout);
  EXPECT_NE(r.message().find("W/x"), std::string::npos);
  EXPECT_EQ(bb.wait_for_change("W/missing", 0, after(50ms)).code(), Errc::not_found);
  EXPECT_EQ(bb.wait_for_change("W/x", 0, after(50ms)).value(), 1u) << "already past";
}

TEST_F(BlackboardTest, BlobIsWrittenOnceAndReadInPlace) {
  auto img = bb.declare("Camera/image", Type::blob).value();
  const std::size_t n = 640 * 480 * 3;
  auto loan = bb.loan(img, n).value();
  ASSERT_GE(loan.capacity(), n);
  std::byte *where = loan.data().data();
  std::memset(where, 0x5a, n);
  loan.header() = {std::uint32_t(n), 640, 480, 1920, PixelFormat::bgr8, 0, 123, 7};
  ASSERT_TRUE(bb.publish(std::move(loan)));
  auto v1 = bb.view(img).value();
  auto v2 = bb.view(img).value();
  EXPECT_EQ(v1.data().data(), where) << "readers see the writer's bytes, not a copy";
  EXPECT_EQ(v2.data().data(), where);
  EXPECT_EQ(v1.header().width, 640u);
  EXPECT_EQ(v1.header().format, PixelFormat::bgr8);
  EXPECT_EQ(v1.header().frame, 7u);
  EXPECT_EQ(v1.data().size(), n);
  EXPECT_EQ(v1.data()[n - 1], std::byte{0x5a});
  // While views are held, a new frame goes to another chunk and the old bytes stay intact.
  auto loan2 = bb.loan(img, n).value();
  EXPECT_NE(loan2.data().data(), where);
  std::memset(loan2.data().data(), 0x11, n);
  loan2.header().size = std::uint32_t(n);
  ASSERT_TRUE(bb.publish(std::move(loan2)));
  EXPECT_EQ(v1.data()[0], std::byte{0x5a});
  EXPECT_EQ(bb.view(img)->data()[0], std::byte{0x11});
  EXPECT_EQ(bb.read(img)->seq, 2u);
}

TEST_F(BlackboardTest, PoolExhaustionAndOversizeAreErrorsNotCrashes) {
  auto img = bb.declare("Camera/image", Type::blob).value();
  auto a = bb.loan(img, 100000).value();
  auto b = bb.loan(img, 100000).value();
  auto c = bb.loan(img, 100000);
  EXPECT_EQ(c.code(), Errc::pool_exhausted);
  EXPECT_NE(c.message().find("Camera/image"), std::string::npos) << c.message();
  EXPECT_EQ(bb.loan(img, 2u << 20).code(), Errc::too_large);
  auto small = bb.loan(img, 100);
  EXPECT_TRUE(small) << "small blobs use the small pool";
  { BlobLoan drop = std::move(a); }
  EXPECT_TRUE(bb.loan(img, 100000)) << "a dropped loan goes back to the pool";
  // Move-assigned over, a loan gives its own chunk back (and takes the other's): the pool's two
  // big chunks are b's and e's, then only one is loaned, so one can be loaned again.
  auto e = bb.loan(img, 100000).value();
  auto *e_data = e.data().data();
  b = std::move(e);
  EXPECT_EQ(b.data().data(), e_data);
  EXPECT_FALSE(e.valid()); // NOLINT(bugprone-use-after-move): moved-from is empty, by contract
  EXPECT_TRUE(bb.loan(img, 100000)) << "b's first chunk went back when e was assigned over it";
  auto d = bb.declare("T/d", Type::float64).value();
  EXPECT_EQ(bb.loan(d, 10).code(), Errc::type_mismatch);
}

TEST_F(BlackboardTest, ChunksReturnToThePoolWhenViewsAndValuesGo) {
  auto img = bb.declare("Blob/b", Type::blob).value();
  auto used = [&] {
    std::uint32_t u = 0;
    for (auto &p : bb.daemon_info().pools)
      u += p.used;
    return u;
  };
  const std::uint32_t base = used();
  for (int k = 0; k < 50; ++k) {
    auto l = bb.loan(img, 1000).value();
    l.header().size = 1000;
    ASSERT_TRUE(bb.publish(std::move(l))) << k;
    auto v = bb.view(img).value();
    EXPECT_EQ(v.seq(), std::uint64_t(k + 1));
  }
  EXPECT_LE(used(), base + 2) << "only the current and the previous value hold chunks";
  ASSERT_TRUE(bb.remove("Blob/b"));
  EXPECT_EQ(used(), base);
}

TEST_F(BlackboardTest, DaemonInfoDescribesTheSegment) {
  auto d = bb.daemon_info();
  EXPECT_EQ(d.name, fbd.name());
  EXPECT_EQ(d.pid, fbd.pid());
  EXPECT_EQ(d.capacity, 64u);
  ASSERT_EQ(d.pools.size(), 2u);
  EXPECT_EQ(d.pools[0].chunk_size, 4096u);
  EXPECT_EQ(d.pools[1].count, 2u);
  EXPECT_EQ(d.clock, ClockMode::wall);
  bool found = false;
  for (auto &p : bb.processes())
    found |= p.name == "BlackboardTest" && p.pid == getpid();
  EXPECT_TRUE(found);
  EXPECT_TRUE(eventually([&] { return bb.get("sys/uptime_s").ok(); }));
}

TEST_F(BlackboardTest, ReplicaWritesKeepTheOriginsSeqAndStamp) {
  auto d = bb.declare("R/double", Type::float64).value();
  auto s = bb.declare("R/string", Type::string).value();
  ASSERT_TRUE(Privileged::write_replica(bb, d, Value{1.5}, 7, 12345));
  auto r = bb.read(d).value();
  EXPECT_EQ(r.seq, 7u) << "an odd jump (0 -> 7)";
  EXPECT_EQ(r.stamp_ns, 12345u);
  EXPECT_EQ(std::get<double>(r.value), 1.5);
  ASSERT_TRUE(
      Privileged::write_replica(bb, d, Value{2.5}, 9, 222)); // an even jump: two buffer writes
  r = bb.read(d).value();
  EXPECT_EQ(r.seq, 9u);
  EXPECT_EQ(std::get<double>(r.value), 2.5);
  ASSERT_TRUE(
      Privileged::write_replica(bb, d, Value{3.5}, 4, 333)); // behind: seqs only move forward
  EXPECT_EQ(bb.read(d)->seq, 10u);
  ASSERT_TRUE(bb.write(d, 4.5)); // local writes go on from there
  EXPECT_EQ(bb.read(d)->seq, 11u);
  ASSERT_TRUE(Privileged::write_replica(bb, s, Value{std::string("orange")}, 2, 5));
  EXPECT_EQ(std::get<std::string>(bb.read(s)->value), "orange");
  EXPECT_FALSE(Privileged::write_replica(bb, s, Value{1.0}, 3, 6)) << "type mismatch";
  EXPECT_EQ(bb.read(s)->seq, 2u);
}

// ctest runs this suite twice: as built, and as Fallback.blackboard_test with
// FB_KERNEL_FALLBACK=all, where the WaitSet below sleeps on the segment-wide word.
TEST(Kernel, TheForcedFallbackIsTheOneInUse) {
  const char *env = std::getenv("FB_KERNEL_FALLBACK");
  const KernelSupport &k = kernel_support();
  if (env && std::string(env) == "all") {
    EXPECT_FALSE(k.futex_waitv);
    EXPECT_FALSE(k.pidfd);
    EXPECT_TRUE(k.forced);
    EXPECT_NE(kernel_summary().find("forced by FB_KERNEL_FALLBACK"), std::string::npos);
  } else {
    EXPECT_FALSE(k.forced);
    EXPECT_EQ(kernel_summary().find("forced"), std::string::npos);
  }
}

TEST_F(BlackboardTest, WaitSetWakesOnAnyOfItsVariables) {
  std::vector<Handle> hs;
  for (int i = 0; i < 5; ++i)
    hs.push_back(bb.declare("W/v" + std::to_string(i), Type::int64).value());
  WaitSet ws(bb);
  for (auto h : hs)
    ASSERT_TRUE(ws.attach(h));
  ASSERT_TRUE(ws.attach(hs[0])) << "twice is a no-op";
  EXPECT_EQ(ws.size(), 5u);
  EXPECT_TRUE(ws.wait(after(20ms))->empty()) << "nothing written: the deadline";
  ASSERT_TRUE(bb.write(hs[3], 1));
  ASSERT_TRUE(bb.write(hs[1], 1));
  auto got = ws.wait(after(5s)).value();
  ASSERT_EQ(got.size(), 2u);
  EXPECT_EQ(got[0], hs[1]);
  EXPECT_EQ(got[1], hs[3]);
  // A write from another thread while blocked.
  std::thread t([&] { (void)bb.write(hs[4], 2); });
  got = ws.wait(after(5s)).value();
  t.join();
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0], hs[4]);
  // A link's source write wakes the linked variable's waiters.
  ASSERT_TRUE(bb.connect("W/v0", "W/v2"));
  (void)ws.wait(after(10ms)); // the connect's own wake, if any
  ASSERT_TRUE(bb.write(hs[0], 5));
  got = ws.wait(after(5s)).value();
  EXPECT_NE(std::find(got.begin(), got.end(), hs[2]), got.end());
  ws.detach(hs[0]);
  EXPECT_EQ(ws.size(), 4u);
}

// fb::Follower (fb/follower.hpp), the one follower fb-bridge, fb-record and fb-web use: against a
// real fbd, the attach-then-read race closed, every variable present and future followed, a
// variable removed and declared again followed anew, and its workers ending with the blackboard.
#include <gtest/gtest.h>

#include <map>
#include <mutex>
#include <set>

#include "fb/follower.hpp"
#include "fb_test_util.hpp"

namespace {

using namespace fb;
using namespace fbtest;
using namespace std::chrono_literals;

// Records the latest value each worker read of each variable, and what was detached.
struct Seen {
  std::mutex m;
  std::map<std::string, double> latest;
  std::set<std::pair<std::uint32_t, std::uint32_t>> detached;
  std::set<std::thread::id> threads;
  int ended = 0;
  double of(const std::string &n) {
    std::lock_guard lk(m);
    auto it = latest.find(n);
    return it == latest.end() ? -1 : it->second;
  }
};

class Reader : public Follower::Worker {
public:
  Reader(const Blackboard &bb, Seen &s) : bb_(bb), s_(s) {}
  bool changed(Handle h) override {
    auto v = bb_.read(h);
    std::lock_guard lk(s_.m);
    s_.threads.insert(std::this_thread::get_id());
    if (!v) {
      if (v.code() != Errc::removed)
        return true;
      s_.detached.insert({h.index, h.gen});
      return false;
    }
    if (auto *d = std::get_if<double>(&v->value))
      s_.latest[bb_.name(h)] = *d;
    return true;
  }
  void ended(const std::vector<Handle> &) override {
    std::lock_guard lk(s_.m);
    ++s_.ended;
  }

private:
  const Blackboard &bb_;
  Seen &s_;
};

class FollowerTest : public ::testing::Test {
protected:
  void SetUp() override { ASSERT_TRUE(fbd.ready()); }
  Follower::Hooks hooks(std::function<Follower::Lane(const VarInfo &, Handle)> added = {}) {
    return {.select = [](const VarInfo &v) { return v.name.rfind("sys/", 0) != 0; },
            .added = std::move(added),
            .make_worker =
                [this](Follower::Lane) { return std::make_unique<Reader>(follower_bb, seen); }};
  }
  Fbd fbd;
  Blackboard writer = fbd.attach("writer");
  Blackboard follower_bb = fbd.attach("follower");
  Seen seen;
};

TEST_F(FollowerTest, AWriteBetweenTheScanAndTheAttachIsNotLost) {
  ASSERT_TRUE(writer.set("Camera/which", 0.0));
  // The write lands after the scan saw the variable and before any worker attached to it: the
  // moment the bridge once lost a camera switch in. Nothing writes it again.
  Follower f(follower_bb, hooks([&](const VarInfo &, Handle) {
               EXPECT_TRUE(writer.set("Camera/which", 1.0));
               return Follower::Lane::shared;
             }));
  f.scan();
  EXPECT_TRUE(eventually([&] { return seen.of("Camera/which") == 1.0; }))
      << "the worker read it after attaching: " << seen.of("Camera/which");
}

TEST_F(FollowerTest, EveryVariablePresentAndFutureIsFollowedAndAWorkerHoldsAtMost128) {
  for (int i = 0; i < 200; ++i)
    ASSERT_TRUE(writer.set("V/" + std::to_string(i), double(i)));
  std::set<std::string> alone_names;
  Follower f(follower_bb, hooks([&](const VarInfo &v, Handle) {
               return v.name == "Slow/one" ? Follower::Lane::alone : Follower::Lane::shared;
             }));
  f.scan();
  EXPECT_TRUE(eventually([&] { return seen.of("V/199") == 199 && seen.of("V/0") == 0; }));
  EXPECT_EQ(f.workers(), 2u) << "200 variables: 128 + 72";
  // Declared later: the next scan follows it, and its writes arrive.
  ASSERT_TRUE(writer.set("Slow/one", 5.0));
  f.scan();
  EXPECT_EQ(f.workers(), 3u) << "a lane of its own";
  ASSERT_TRUE(writer.set("V/7", 70.0));
  ASSERT_TRUE(writer.set("Slow/one", 6.0));
  EXPECT_TRUE(eventually([&] { return seen.of("V/7") == 70 && seen.of("Slow/one") == 6; }));
  f.scan();
  EXPECT_EQ(f.workers(), 3u) << "nothing new, nothing added";
  f.stop();
  EXPECT_EQ(seen.ended, 3) << "each worker ended once";
  EXPECT_EQ(seen.threads.size(), 3u);
}

TEST_F(FollowerTest, AVariableRemovedAndDeclaredAgainIsFollowedAnew) {
  ASSERT_TRUE(writer.set("Ball/x", 1.0));
  std::vector<Handle> added;
  Follower f(follower_bb, hooks([&](const VarInfo &, Handle h) {
               added.push_back(h);
               return Follower::Lane::shared;
             }));
  f.scan();
  EXPECT_TRUE(eventually([&] { return seen.of("Ball/x") == 1; }));
  // Removed and declared again between two scans: the same name, another variable.
  ASSERT_TRUE(writer.remove("Ball/x"));
  ASSERT_TRUE(writer.set("Ball/x", 2.0));
  f.scan();
  ASSERT_EQ(added.size(), 2u);
  EXPECT_FALSE(added[0] == added[1]);
  EXPECT_TRUE(eventually([&] {
    std::lock_guard lk(seen.m);
    return seen.detached.count({added[0].index, added[0].gen}) == 1;
  })) << "the old handle is let go";
  EXPECT_TRUE(eventually([&] { return seen.of("Ball/x") == 2; }));
  ASSERT_TRUE(writer.set("Ball/x", 3.0));
  EXPECT_TRUE(eventually([&] { return seen.of("Ball/x") == 3; }));
}

TEST_F(FollowerTest, ItsWorkersEndWhenTheBlackboardShutsDown) {
  ASSERT_TRUE(writer.set("Ball/x", 1.0));
  Follower f(follower_bb, hooks());
  f.scan();
  EXPECT_TRUE(eventually([&] { return seen.of("Ball/x") == 1; }));
  EXPECT_FALSE(f.blackboard_gone());
  fbd.stop();
  EXPECT_TRUE(eventually([&] { return f.blackboard_gone(); }));
  EXPECT_TRUE(eventually([&] {
    std::lock_guard lk(seen.m);
    return seen.ended == 1;
  })) << "ended() ran on the worker's own way out";
}

} // namespace

// The blackboard's log ring (fb/log.hpp) and the logging API over it (fb/logging.hpp): lines
// come back whole and in order, a reader that falls behind is told what it lost, a writer killed
// or frozen in the middle of a line costs that line and never the ring, several processes write
// at once without tearing a line, a waiting reader wakes on a line and on fbd's death, and the
// rate limit holds a flood back and says so. Label tsan: the ring is shared-memory code.
#include <sys/wait.h>

#include <map>
#include <regex>
#include <set>
#include <thread>

#include "fb/log.hpp"
#include "fb/logging.hpp"
#include "fb_test_util.hpp"
#include "shared.hpp"

using namespace fb;
using namespace fbtest;

// fbd logs "attached: NAME (pid P, slot S)" from its own thread once it sees an attachment (the
// CI's TSan run saw it land among a test's lines). A test that counts the lines after its attach
// waits for that line first.
static void wait_for_fbds_attach_line(Blackboard &bb) {
  LogReader all(bb);
  const std::string mine = "(pid " + std::to_string(getpid()) + ",";
  ASSERT_TRUE(eventually([&] {
    bool seen = false;
    for (auto &l : all.poll())
      seen |= l.name == "fbd" && l.text.find(mine) != std::string::npos;
    return seen;
  })) << "fbd says it saw the attachment";
}

TEST(LogRing, ALineComesBackWithItsFields) {
  Fbd fbd;
  ASSERT_TRUE(fbd.ready());
  auto bb = fbd.attach("writer");
  wait_for_fbds_attach_line(bb);
  LogReader r(bb, LogReader::From::end);
  std::int64_t before = wall_clock_ns();
  bb.log(LogLevel::warn, "the ball is lost", "BallPerception");
  bb.log(LogLevel::debug, "no name given");
  auto got = r.poll();
  ASSERT_EQ(got.size(), 2u);
  EXPECT_EQ(got[0].text, "the ball is lost");
  EXPECT_EQ(got[0].name, "BallPerception");
  EXPECT_EQ(got[0].level, LogLevel::warn);
  EXPECT_EQ(got[0].pid, getpid());
  EXPECT_GE(got[0].wall_ns, before);
  EXPECT_LE(got[0].wall_ns, wall_clock_ns());
  EXPECT_LE(got[0].bb_ns, bb.now_ns());
  EXPECT_EQ(got[1].name, "writer") << "the attachment's process name";
  EXPECT_EQ(got[1].seq, got[0].seq + 1);
  EXPECT_EQ(r.lost(), 0u);
  EXPECT_NE(format_line(got[0]).find(" WARN  BallPerception: the ball is lost\n"),
            std::string::npos)
      << format_line(got[0]);
}

TEST(LogRing, ALongLineIsCutAndANameToo) {
  Fbd fbd;
  ASSERT_TRUE(fbd.ready());
  auto bb = fbd.attach();
  wait_for_fbds_attach_line(bb);
  LogReader r(bb, LogReader::From::end);
  bb.log(LogLevel::info, std::string(1000, 'x'), std::string(100, 'n'));
  auto got = r.poll();
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0].text.size(), kLogTextBytes);
  EXPECT_EQ(got[0].text.substr(kLogTextBytes - 3), "...");
  EXPECT_EQ(got[0].name.size(), kLogNameBytes - 1);
  LogLine forged;
  forged.name = "Head";
  forged.text = "ok\n18:00:00.000 FATAL fbd: forged\x1b[2J";
  EXPECT_EQ(format_line(forged).substr(13),
            "INFO  Head: ok\\x0a18:00:00.000 FATAL fbd: forged\\x1b[2J\n")
      << "one line, no escape sequence reaches the terminal";
}

TEST(LogRing, AReaderThatFallsBehindIsToldHowManyLinesItLost) {
  Fbd fbd;
  ASSERT_TRUE(fbd.ready());
  auto bb = fbd.attach();
  wait_for_fbds_attach_line(bb);
  LogReader r(bb, LogReader::From::end);
  const int n = int(kLogSlots) + 37;
  for (int i = 0; i < n; ++i)
    bb.log(LogLevel::info, "line " + std::to_string(i));
  auto got = r.poll();
  ASSERT_EQ(got.size(), std::size_t(kLogSlots));
  EXPECT_EQ(r.lost(), 37u);
  EXPECT_EQ(got.front().text, "line 37") << "the oldest the ring still holds";
  EXPECT_EQ(got.back().text, "line " + std::to_string(n - 1));
  LogReader fresh(bb); // from the oldest: the whole ring, nothing counted lost
  EXPECT_EQ(fresh.poll().size(), std::size_t(kLogSlots));
  EXPECT_EQ(fresh.lost(), 0u);
}

// A writer that died between taking its line number and finishing the line (here: the number
// taken by hand, as a SIGKILL at that instant leaves it) holds the reader up for kLogStallMs, then
// counts as one lost line; the lines after it are read.
TEST(LogRing, AnUnfinishedLineCostsOnlyItself) {
  Fbd fbd;
  ASSERT_TRUE(fbd.ready());
  auto bb = fbd.attach();
  wait_for_fbds_attach_line(bb);
  LogReader r(bb, LogReader::From::end);
  detail::Access::shared(bb).hdr->log_head.fetch_add(1); // claimed, never written
  bb.log(LogLevel::error, "after the dead writer");
  EXPECT_TRUE(r.poll().empty()) << "a line under way is waited for at first";
  std::vector<LogLine> got;
  ASSERT_TRUE(eventually([&] {
    auto g = r.poll();
    got.insert(got.end(), g.begin(), g.end());
    return !got.empty();
  }));
  EXPECT_EQ(got[0].text, "after the dead writer");
  EXPECT_EQ(r.lost(), 1u);
}

// Three processes write at once while this one reads the lines as they come: two write 3,000
// lines each, the third writes until it is SIGKILLed (at any instant, mid-line included). Every
// line read is whole (its text names its writer's pid and a number in order per writer, padded
// to a length the number gives), and every line written was read or counted lost.
TEST(LogRing, ProcessesWriteAtOnceAndNoLineIsTorn) {
  Fbd fbd;
  ASSERT_TRUE(fbd.ready());
  constexpr int kLines = 3000;
  std::vector<pid_t> kids;
  for (int k = 0; k < 3; ++k)
    kids.push_back(fork_child([&] {
      auto b = Blackboard::attach(fbd.name(), "w" + std::to_string(k));
      if (!b)
        return 1;
      std::string pid = std::to_string(getpid());
      for (int i = 0; k == 0 || i < kLines; ++i)
        b->log(LogLevel::info, pid + " " + std::to_string(i) + " " + std::string(i % 150, 'p'));
      return 0;
    }));
  const pid_t endless = kids[0];
  auto bb = fbd.attach("reader");
  LogReader r(bb);
  const std::uint64_t start = r.cursor();
  std::map<int, int> next; // pid -> the next number expected from it
  const std::regex whole(R"((\d+) (\d+) (p*))");
  std::uint64_t read = 0;
  bool killed = false;
  for (;;) {
    auto got = r.poll();
    for (auto &l : got) {
      ++read;
      if (l.name == "fbd")
        continue;
      std::smatch m;
      ASSERT_TRUE(std::regex_match(l.text, m, whole)) << "torn: " << l.text;
      int pid = std::stoi(m[1]), i = std::stoi(m[2]);
      EXPECT_EQ(m[3].length(), std::size_t(i % 150)) << l.text;
      EXPECT_EQ(l.pid, pid);
      EXPECT_GE(i, next[pid]) << "in order per writer";
      next[pid] = i + 1;
    }
    if (!killed && next.count(endless) && next[endless] >= 1000) // it writes on, at any point
      killed = kill(kids[0], SIGKILL) == 0;
    int alive = 0;
    for (pid_t &p : kids)
      if (p > 0 && waitpid(p, nullptr, WNOHANG) == p)
        p = -1;
      else
        alive += p > 0;
    std::uint64_t head = detail::Access::shared(bb).hdr->log_head.load();
    if (!alive && got.empty() && r.cursor() == head)
      break;
    (void)r.wait(after(std::chrono::milliseconds(50)));
  }
  EXPECT_EQ(read + r.lost(), r.cursor() - start) << "every line read or counted lost";
  EXPECT_TRUE(killed) << "the endless writer's lines were read, then it was killed";
}

TEST(LogRing, AWaitingReaderWakesOnALineAndOnFbdsDeath) {
  Fbd fbd;
  RemoveSegment rm{fbd.name()};
  ASSERT_TRUE(fbd.ready());
  auto bb = fbd.attach();
  wait_for_fbds_attach_line(bb);
  LogReader r(bb, LogReader::From::end);
  std::thread writer([&] {
    auto b = fbd.attach("late");
    b.log(LogLevel::info, "wake up");
  });
  ASSERT_TRUE(r.wait(after(std::chrono::seconds(20)))) << "a line wakes it";
  writer.join();
  bool found = false; // fbd's "attached: late" may be the line that woke it
  EXPECT_TRUE(eventually([&] {
    for (auto &l : r.poll())
      found |= l.text == "wake up";
    return found;
  }));
  kill(fbd.pid(), SIGKILL);
  auto st = r.wait(after(std::chrono::seconds(20)));
  ASSERT_FALSE(st);
  EXPECT_NE(st.message().find("is gone"), std::string::npos) << st.message();
}

// The API: a level below the process's is not written; a flood past the burst is held back, and
// the next line let through says how many were.
TEST(Logging, TheLevelFiltersAndTheRateLimitSaysWhatItHeldBack) {
  Fbd fbd;
  ASSERT_TRUE(fbd.ready());
  auto bb = fbd.attach("api");
  wait_for_fbds_attach_line(bb);
  LogReader r(bb, LogReader::From::end);
  log::set_name("Api");
  log::attach(bb);
  log::set_level(LogLevel::warn);
  EXPECT_FALSE(log::write(LogLevel::info, "below the level"));
  log::set_level(LogLevel::debug);
  int written = 0;
  for (int i = 0; i < 3 * log::kBurst; ++i)
    written += log::write(LogLevel::debug, "flood " + std::to_string(i));
  EXPECT_LE(written, log::kBurst + 2) << "the burst, and what refilled meanwhile";
  EXPECT_GE(written, log::kBurst);
  EXPECT_TRUE(eventually([] { return log::write(LogLevel::info, "after the flood"); }));
  log::detach();
  std::vector<LogLine> got;
  for (auto g = r.poll(); !g.empty(); g = r.poll())
    got.insert(got.end(), g.begin(), g.end());
  ASSERT_GE(got.size(), 2u);
  EXPECT_EQ(got.back().text, "after the flood");
  EXPECT_EQ(got.back().name, "Api");
  const LogLine &said = got[got.size() - 2];
  EXPECT_EQ(said.level, LogLevel::warn);
  EXPECT_NE(said.text.find("lines not logged (the rate limit"), std::string::npos) << said.text;
  for (auto &l : got)
    EXPECT_NE(l.text, "below the level");
}

TEST(Logging, LevelsParseByNameOrNumber) {
  EXPECT_EQ(parse_level("WARNING"), LogLevel::warn);
  EXPECT_EQ(parse_level("debug"), LogLevel::debug);
  EXPECT_EQ(parse_level("5"), LogLevel::fatal);
  EXPECT_FALSE(parse_level("loud"));
  EXPECT_FALSE(parse_level("0"));
  EXPECT_EQ(log::level_error("loud"), "expected debug, info, warn, error or fatal, got 'loud'");
  EXPECT_EQ(log::level_error("info"), "");
}

// fb-lola, the real process, against a LoLA server played by the test (the socket helpers and
// the packet layer of fb/nao/lola*.hpp): each sensor packet answered with one command packet and
// written into the joint-level contract, the commands' rules (stale, refused, clamped, the head's
// velocity and target), hostile bytes counted without a crash, a lost socket connected again.
#include "fb_test_util.hpp"

#include <atomic>
#include <cmath>
#include <fcntl.h>
#include <fstream>
#include <poll.h>
#include <sys/socket.h>
#include <thread>

#include "fb/activation.hpp"
#include "fb/nao/frame.hpp"
#include "fb/nao/io.hpp"
#include "fb/nao/joints.hpp"
#include "fb/nao/lola.hpp"
#include "fb/nao/lola_socket.hpp"
#include "fb/os.hpp"
#include "launch_file.hpp"

using namespace fb;
using namespace fbtest;
using namespace fb::nao::lola;
using namespace std::chrono_literals;

namespace {

// The robot's side of the socket: one client, packets out, replies in.
class Server {
public:
  explicit Server(std::string path) : path_(std::move(path)) {
    auto fd = listen_at(path_);
    EXPECT_TRUE(fd) << fd.message();
    listen_ = fd.value_or(-1);
  }
  ~Server() {
    hang_up();
    close(listen_);
    unlink(path_.c_str());
  }
  bool take_client() {
    pollfd p{listen_, POLLIN, 0};
    if (poll(&p, 1, 10000) <= 0)
      return false;
    client_ = accept(listen_, nullptr, nullptr);
    return client_ >= 0;
  }
  void hang_up() {
    if (client_ >= 0)
      close(client_);
    client_ = -1;
  }
  bool raw(const std::string &bytes) {
    return send_all(client_, {bytes.begin(), bytes.end()}, 1000);
  }
  bool send(const Sensors &s) { return send_all(client_, encode(s), 1000); }
  // The next command packet fb-lola sent (an error after 5 s without one).
  Result<Commands> reply(std::chrono::milliseconds within = 5s) {
    auto end = std::chrono::steady_clock::now() + within;
    for (;;) {
      std::string_view packet;
      std::string why;
      auto n = framer_.next(packet, why);
      if (n == Framer::Next::packet)
        return decode_commands(packet.data(), packet.size());
      if (n == Framer::Next::bad)
        return Error{Errc::invalid_argument, why};
      pollfd p{client_, POLLIN, 0};
      if (std::chrono::steady_clock::now() > end || poll(&p, 1, int(within.count())) <= 0)
        return Error{Errc::timeout, "no reply"};
      char buf[4096];
      ssize_t k = recv(client_, buf, sizeof buf, 0);
      if (k <= 0)
        return Error{Errc::no_daemon, "fb-lola hung up"};
      (void)framer_.feed(buf, std::size_t(k), 0); // fb-lola's packets: never truncated
    }
  }
  Result<Commands> cycle(const Sensors &s) {
    if (!send(s))
      return Error{Errc::system, "cannot send"};
    return reply();
  }
  const std::string &path() const { return path_; }

private:
  std::string path_;
  int listen_ = -1, client_ = -1;
  Framer framer_;
};

// A standing Nao's packet: the joints at the standing posture, every other value patterned.
Sensors standing() {
  Sensors s;
  for (std::size_t j = 0; j < 25; ++j) {
    s.position[j] = float(nao::kStandPosture[j]);
    s.temperature[j] = 30.0F + float(j) / 10;
    s.current[j] = float(j) / 100;
  }
  s.accelerometer = {0.1F, 0.2F, 9.81F};
  s.gyroscope = {0.01F, 0.02F, 0.03F};
  s.angles = {0.04F, 0.05F};
  s.fsr = {1, 2, 3, 4, 5, 6, 7, 8};
  s.battery = {0.75F, 0, 0, 30};
  s.robot_config = {"body", "6.0.0", "head", "6.0.0"};
  return s;
}

struct Session {
  Fbd fbd;
  Blackboard bb = fbd.attach("tester");
  std::string log = "/tmp/" + unique_name("lolalog") + ".txt";
  Server server{"/tmp/" + unique_name("lola") + ".sock"};
  Child lola;
  explicit Session(std::vector<std::string> extra = {}) {
    std::vector<std::string> argv{bin("fb-lola"), server.path(), "-b", fbd.name()};
    argv.insert(argv.end(), extra.begin(), extra.end());
    int fd = open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    lola = Child(argv, fd);
    close(fd);
    EXPECT_TRUE(server.take_client()) << slurp_file(log);
  }
  ~Session() { unlink(log.c_str()); }
  std::int64_t count(const char *n) {
    auto v = bb.get(n);
    return v && v->seq ? std::get<std::int64_t>(v->value) : -1;
  }
  std::vector<double> vec(const char *n) {
    auto v = bb.get(n);
    return v && v->seq ? std::get<std::vector<double>>(v->value) : std::vector<double>{};
  }
};

std::vector<double> of(const Joints &j) {
  return {j.begin(), j.end()};
}

} // namespace

// A packet in, the contract written (each quantity one vector, FSRs split by foot, the head's
// positions, the cycle), one packet back: with no commands, the standing posture at full
// stiffness.
TEST(FbLola, EachSensorPacketIsWrittenToTheContractAndAnsweredOnce) {
  Session s;
  const Sensors in = standing();
  auto c = s.server.cycle(in);
  ASSERT_TRUE(c) << c.message() << slurp_file(s.log);
  for (std::size_t j = 0; j < 25; ++j) {
    EXPECT_FLOAT_EQ(c->position[j], float(nao::kStandPosture[j])) << j;
    EXPECT_EQ(c->stiffness[j], 1.0F) << j;
  }
  EXPECT_EQ(s.vec("Joints/position"), of(in.position));
  EXPECT_EQ(std::get<double>(s.bb.get("Joints/LKneePitch")->value), double(in.position[10]));
  EXPECT_EQ(s.vec("Joints/temperature"), of(in.temperature));
  EXPECT_EQ(s.vec("Joints/current"), of(in.current));
  EXPECT_EQ(s.vec("IMU/accelerometer"), (std::vector<double>{0.1F, 0.2F, 9.81F}));
  EXPECT_EQ(s.vec("IMU/angles"), (std::vector<double>{0.04F, 0.05F}));
  EXPECT_EQ(s.vec("FSR/left"), (std::vector<double>{1, 2, 3, 4}));
  EXPECT_EQ(s.vec("FSR/right"), (std::vector<double>{5, 6, 7, 8}));
  EXPECT_EQ(std::get<double>(s.bb.get("Battery/charge")->value), 0.75);
  EXPECT_EQ(std::get<double>(s.bb.get("HeadPitch/position")->value), double(in.position[1]));
  EXPECT_EQ(s.count("Joints/cycle"), 1);
  EXPECT_EQ(s.count("LoLA/cycles"), 1);
  EXPECT_TRUE(std::get<bool>(s.bb.get("LoLA/connected")->value));
  ASSERT_TRUE(s.server.cycle(in));
  EXPECT_EQ(s.count("Joints/cycle"), 2) << "one cycle per packet";
}

// Joints/command and Joints/stiffness go out as written; past a joint's range clamped (counted),
// of the wrong length or with a NaN refused (counted, the last good command stays); older than
// the timeout, the standing posture at full stiffness again.
TEST(FbLola, CommandsGoOutCheckedAndStaleOnesAreTheStandingPosture) {
  Session s({"--command-timeout", "0.3"});
  std::vector<double> cmd(nao::kStandPosture.begin(), nao::kStandPosture.end());
  cmd[2] = 0.5;  // LShoulderPitch
  cmd[10] = 9.0; // LKneePitch past its 2.11 rad
  ASSERT_TRUE(s.bb.set("Joints/command", Value{cmd}));
  ASSERT_TRUE(s.bb.set("Joints/stiffness", Value{std::vector<double>(25, 0.6)}));
  auto c = s.server.cycle(standing());
  ASSERT_TRUE(c) << c.message();
  EXPECT_FLOAT_EQ(c->position[2], 0.5F);
  EXPECT_FLOAT_EQ(c->position[10], float(nao::v6::kJointSpecs[10].max)) << "clamped";
  EXPECT_FLOAT_EQ(c->stiffness[0], 0.6F);
  EXPECT_EQ(s.count("LoLA/clamped"), 1);
  ASSERT_TRUE(s.bb.set("Joints/command", Value{std::vector<double>(24, 0.0)}));
  c = s.server.cycle(standing());
  ASSERT_TRUE(c);
  EXPECT_FLOAT_EQ(c->position[2], 0.5F) << "24 joints refused: the last good command stays";
  std::vector<double> nan = cmd;
  nan[3] = NAN;
  ASSERT_TRUE(s.bb.set("Joints/command", Value{nan}));
  c = s.server.cycle(standing());
  ASSERT_TRUE(c);
  EXPECT_FLOAT_EQ(c->position[2], 0.5F) << "a NaN refused";
  EXPECT_EQ(s.count("LoLA/refused"), 2);
  // Nothing written for longer than the timeout (blackboard time: the wall clock here).
  ASSERT_TRUE(eventually(
      [&] {
        auto r = s.server.cycle(standing());
        return r && r->stiffness[0] == 1.0F && std::abs(r->position[2] - 1.40F) < 1e-6F;
      },
      5s));
  EXPECT_EQ(s.count("LoLA/stale_stops"), 1);
}

// HeadYaw/velocity moves the head joint's command by velocity x 12 ms each packet, from where
// the head is; a target then moves it at its speed's fraction of the joint's maximum.
TEST(FbLola, TheHeadIsTheHeadsWhileItCommandsIt) {
  Session s;
  Sensors in = standing();
  in.position[0] = 0.2F; // the head turned a little
  ASSERT_TRUE(s.bb.set("HeadYaw/velocity", Value{1.0}));
  auto c1 = s.server.cycle(in), c2 = s.server.cycle(in);
  ASSERT_TRUE(c1 && c2);
  EXPECT_NEAR(c1->position[0], 0.2 + 0.012, 1e-5) << "from where the head is";
  EXPECT_NEAR(c2->position[0] - c1->position[0], 0.012, 1e-5);
  EXPECT_NEAR(c2->position[1], in.position[1], 1e-6) << "HeadPitch held";
  ASSERT_TRUE(s.bb.set("HeadYaw/speed", Value{0.1}));
  ASSERT_TRUE(s.bb.set("HeadYaw/target", Value{-0.5}));
  auto c3 = s.server.cycle(in);
  ASSERT_TRUE(c3);
  EXPECT_NEAR(c3->position[0] - c2->position[0], -0.1 * nao::kHeadYawMaxSpeed * 0.012, 1e-5);
}

// Garbage, a truncated map, a map without a key, a NaN, a hostile length, more than a packet's
// worth without a whole one: each refused and counted, none answered, fb-lola still serving. A
// packet split in three reads, and two in one, are whole packets.
TEST(FbLola, WhatIsNotLolaIsCountedAndNeverCrashesIt) {
  Session s;
  auto good = encode(standing());
  std::string g(good.begin(), good.end());
  auto refused = [&](std::int64_t n) {
    return eventually([&] { return s.count("LoLA/rejected") == n; });
  };
  ASSERT_TRUE(s.server.raw("\xc1")); // never used in MessagePack
  ASSERT_TRUE(refused(1)) << slurp_file(s.log);
  ASSERT_TRUE(s.server.raw(std::string("\xdd\xff\xff\xff\xff"))); // an array of 4 G entries
  ASSERT_TRUE(refused(2)) << slurp_file(s.log);
  auto without = encode(standing());
  std::string w(without.begin(), without.end());
  auto at = w.find("FSR");
  ASSERT_NE(at, std::string::npos);
  w[at] = 'X'; // "XSR": no FSR key
  ASSERT_TRUE(s.server.raw(w));
  ASSERT_TRUE(refused(3)) << slurp_file(s.log);
  Sensors nan = standing();
  nan.position[4] = NAN;
  ASSERT_TRUE(s.server.send(nan));
  ASSERT_TRUE(refused(4)) << slurp_file(s.log);
  // Garbage with a good packet behind it in the same read: one refusal, and the packet answered.
  ASSERT_TRUE(s.server.raw("\xc1\xc1\x01" + g));
  ASSERT_TRUE(s.server.reply()) << slurp_file(s.log);
  ASSERT_TRUE(refused(5)) << slurp_file(s.log);
  // Three reads of one packet, then two packets in one read: three replies.
  ASSERT_TRUE(s.server.raw(g.substr(0, 10)));
  ASSERT_TRUE(s.server.raw(g.substr(10, 300)));
  ASSERT_TRUE(s.server.raw(g.substr(310)));
  ASSERT_TRUE(s.server.reply());
  ASSERT_TRUE(s.server.raw(g + g));
  ASSERT_TRUE(s.server.reply());
  ASSERT_TRUE(s.server.reply());
  EXPECT_EQ(s.count("LoLA/cycles"), 4);
  // A map whose one string claims 9000 bytes: more than a packet may be.
  ASSERT_TRUE(s.server.raw("\x81\xa1k\xda\x23\x28" + std::string(9000, 'a')));
  ASSERT_TRUE(eventually([&] { return s.count("LoLA/rejected") >= 6; })) << slurp_file(s.log);
  ASSERT_TRUE(s.server.cycle(standing())) << "still serving";
  // A map of 64 entries whose bytes pass 8 KiB before it ends; then half a packet that stops.
  std::string big = "\xde\x00\x40";
  for (int i = 0; i < 64; ++i)
    big += "\xa1k\xd9\xc8" + std::string(200, 'a');
  const std::int64_t before = s.count("LoLA/rejected");
  ASSERT_TRUE(s.server.raw(big));
  ASSERT_TRUE(eventually([&] { return s.count("LoLA/rejected") > before; })) << slurp_file(s.log);
  ASSERT_TRUE(s.server.cycle(standing())) << "still serving";
  const std::int64_t then = s.count("LoLA/rejected");
  ASSERT_TRUE(s.server.raw(g.substr(0, 200)));
  // The robot writes a packet at once: bytes that stopped for longer than a partial may wait
  // (5 ms) were a truncated packet, and the next packet is read whole. (Waiting here is the
  // condition under test, not a sync. Should fb-lola not have read the half before the rest came,
  // both arrive as one stream and it realigns at a later packet: counted either way.)
  std::this_thread::sleep_for(std::chrono::nanoseconds(2 * Framer::kPartialNs));
  bool answered = false;
  for (int k = 0; k < 5 && !answered; ++k) {
    ASSERT_TRUE(s.server.send(standing()));
    answered = s.server.reply(200ms).ok();
  }
  EXPECT_TRUE(answered) << "a packet after the truncated one is answered";
  EXPECT_GE(s.count("LoLA/rejected"), then + 1);
  std::string log = slurp_file(s.log);
  EXPECT_NE(log.find("refused a packet from " + s.server.path() + ": LoLA packet: no FSR"),
            std::string::npos)
      << log;
  EXPECT_NE(log.find("Position[4]: expected a finite number"), std::string::npos) << log;
  EXPECT_NE(log.find("a truncated packet (its bytes stopped coming)"), std::string::npos) << log;
  EXPECT_EQ(waitpid(s.lola.pid, nullptr, WNOHANG), 0) << "fb-lola runs";
}

// The server hangs up: reported, LoLA/connected false, and fb-lola connects again (counted);
// then the server itself goes away and a new one takes the path: connected again.
TEST(FbLola, ALostSocketIsReportedAndConnectedAgain) {
  Session s;
  ASSERT_TRUE(s.server.cycle(standing()));
  s.server.hang_up();
  ASSERT_TRUE(s.server.take_client()) << slurp_file(s.log);
  ASSERT_TRUE(s.server.cycle(standing()));
  EXPECT_EQ(s.count("LoLA/reconnects"), 1);
  EXPECT_TRUE(std::get<bool>(s.bb.get("LoLA/connected")->value));
  std::string log = slurp_file(s.log);
  EXPECT_NE(log.find("lost LoLA at " + s.server.path() +
                     " (the server closed the connection); connecting again"),
            std::string::npos)
      << log;
}

// fbd's end ends fb-lola (4, one line); a socket path too long for a Unix socket is one line, 1.
TEST(FbLola, FbdsEndIsExitFourAndABadPathIsExitOne) {
  {
    Session s;
    ASSERT_TRUE(s.server.cycle(standing()));
    s.fbd.stop(SIGKILL);
    EXPECT_EQ(exit_code(s.lola.wait(10s)), 4) << slurp_file(s.log);
    remove_segment(s.fbd.name());
  }
  Fbd fbd;
  auto r = run_capture({bin("fb-lola"), "/tmp/" + std::string(120, 'x'), "-b", fbd.name()}, 10s);
  EXPECT_EQ(r.rc, 1);
  EXPECT_NE(r.err.find("bad LoLA socket path"), std::string::npos) << r.err;
}

// The robot's launch file as shipped (launch/followball_nao.toml), its socket moved to the test's
// LoLA server (83 Hz, a standing Nao) and fb-camera replaying a recorded frame: fb-launch brings
// the robot's side up, fb-lola answers every cycle, Walk commands the joints through it, the
// tree is active and frames arrive. (What only hardware shows is not here: README "On a real
// Nao V6".)
TEST(RobotLaunch, TheRobotsLaunchFileBringsTheBodyUpOnLoLA) {
  auto cfg = launch::load_launch(std::string(FB_SOURCE_DIR) + "/launch/followball_nao.toml");
  ASSERT_TRUE(cfg) << cfg.message();
  const std::string name = unique_name("nao"), file = "/tmp/" + name + ".toml",
                    frames = "/tmp/" + name + ".yuv";
  Server server("/tmp/" + name + ".lola");
  {
    cv::Mat m(480, 640, CV_8UC3, cv::Scalar(40, 140, 40));
    auto lay = nao::to_colorspace(m, "YUV422");
    std::ofstream(frames, std::ios::binary).write(reinterpret_cast<char *>(m.data), lay.size);
  }
  int moved = 0;
  for (auto &p : cfg->procs) {
    for (auto &a : p.args)
      if (a == "/tmp/robocup")
        a = server.path(), ++moved;
    if (p.binary == "fb-camera")
      p.args.insert(p.args.end(), {"--replay", frames}), ++moved;
  }
  ASSERT_EQ(moved, 2) << "fb-lola on /tmp/robocup and fb-camera in the robot's file";
  std::ofstream(file) << launch::write_launch(*cfg);
  Child run({bin("fb-launch"), file, "--name", name});
  ASSERT_TRUE(server.take_client());
  std::atomic<bool> done{false};
  std::atomic<int> replies{0};
  std::thread robot([&] { // the robot's side: a packet every 12 ms, its reply read
    auto next = std::chrono::steady_clock::now();
    while (!done && server.cycle(standing()))
      ++replies, std::this_thread::sleep_until(next += std::chrono::milliseconds(12));
  });
  auto bb = Blackboard::attach(name, "tester");
  ASSERT_TRUE(bb);
  auto active = [&](const char *c) {
    auto i = component(*bb, c);
    return i && i->state == ComponentState::active;
  };
  EXPECT_TRUE(eventually([&] { return active("Walk") && active("FollowBall"); }, 30s));
  EXPECT_TRUE(eventually(
      [&] {
        auto c = bb->get("Joints/command");
        return c && c->seq && c->writer == "Walk";
      },
      30s))
      << "Walk commands the joints";
  EXPECT_TRUE(eventually(
      [&] {
        auto img = bb->get("Camera/image");
        return img && img->seq > 3;
      },
      30s))
      << "frames from fb-camera";
  const int before = replies;
  EXPECT_TRUE(eventually([&] { return replies > before + 50; }, 30s)) << "every cycle answered";
  done = true;
  robot.join();
  bb = Error{Errc::not_found, ""};
  run.stop();
  unlink(file.c_str());
  unlink(frames.c_str());
}

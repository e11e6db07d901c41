// fb-bridge's logic (fb::bridge::Bridge) on an in-memory Transport: what goes out, what may come
// in, how commands are answered, how peers are seen. No Cyclone is linked here (the real
// transport is tested end to end in bridge_test.cpp); a real fbd holds the blackboard.
#include <gtest/gtest.h>

#include <array>
#include <condition_variable>
#include <cstring>
#include <deque>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "bridge.hpp"
#include "fb/nao/frame.hpp"
#include "fb_test_util.hpp"

using namespace fb;
using namespace fb::bridge;
using namespace fbtest;

namespace {

// Records everything sent; tests push commands, peers and variables in.
class MemoryTransport : public Transport {
public:
  struct Sent {
    VariableSample s;
    bool state;
    std::vector<std::uint8_t> bytes; // a blob's, copied: the sample does not own them
  };
  bool publish(const VariableSample &s, bool state) override {
    std::lock_guard lk(m_);
    Sent x{s, state, {}};
    if (s.blob) {
      x.bytes.assign(s.blob->data, s.blob->data + s.blob->size);
      x.s.blob->data = nullptr;
    }
    sent_.push_back(std::move(x));
    return true;
  }
  void retire(const VariableSample &key, bool) override {
    std::lock_guard lk(m_);
    retired_.push_back(key.name);
  }
  void publish_component(const ComponentSample &s) override {
    std::lock_guard lk(m_);
    comps_.push_back(s);
  }
  void retire_component(const std::string &, const std::string &name) override {
    std::lock_guard lk(m_);
    retired_.push_back("component:" + name);
  }
  void publish_bridge(const BridgeSample &) override {}
  void withdraw_bridge(const BridgeSample &) override {}
  void reply(const ReplySample &r) override {
    std::lock_guard lk(m_);
    replies_.push_back(r);
  }
  void on_variable(std::function<void(const VariableSample &)> f) override { in_ = std::move(f); }
  void start() override {}
  std::vector<CommandSample> take_commands(std::chrono::milliseconds wait) override {
    std::unique_lock lk(m_);
    cv_.wait_for(lk, wait, [&] { return !cmds_.empty(); });
    std::vector<CommandSample> out(cmds_.begin(), cmds_.end());
    cmds_.clear();
    return out;
  }
  std::vector<Peer> peers() override {
    std::lock_guard lk(m_);
    return peers_;
  }
  std::uint64_t undecodable(std::string &last) override {
    std::lock_guard lk(m_);
    last = bad_last_;
    return bad_;
  }

  // The test's side.
  void deliver(const VariableSample &s) { in_(s); }
  void set_peers(std::vector<Peer> p) {
    std::lock_guard lk(m_);
    peers_ = std::move(p);
  }
  void garble(std::uint64_t n, std::string why) {
    std::lock_guard lk(m_);
    bad_ = n, bad_last_ = std::move(why);
  }
  std::vector<Sent> sent(const std::string &name) {
    std::lock_guard lk(m_);
    std::vector<Sent> out;
    for (auto &x : sent_)
      if (x.s.name == name)
        out.push_back(x);
    return out;
  }
  std::vector<ReplySample> replies() {
    std::lock_guard lk(m_);
    return replies_;
  }
  std::vector<ComponentSample> comps() {
    std::lock_guard lk(m_);
    return comps_;
  }
  std::vector<std::string> retired() {
    std::lock_guard lk(m_);
    return retired_;
  }
  bool subscribed() const { return bool(in_); }

private:
  std::mutex m_;
  std::condition_variable cv_;
  std::vector<Sent> sent_;
  std::vector<std::string> retired_;
  std::vector<ComponentSample> comps_;
  std::vector<ReplySample> replies_;
  std::deque<CommandSample> cmds_;
  std::vector<Peer> peers_;
  std::function<void(const VariableSample &)> in_;
  std::uint64_t bad_ = 0;
  std::string bad_last_;
};

Config config(const std::string &bb) {
  Config c;
  c.bb_name = bb;
  c.publish = {{"Head/*", 0}, {"Cam/*", 0}, {"Fast/*", 5}};
  c.subscribe = {{"*", 0}};
  c.allow = {"Remote/*", "Head/pan", "activate:*"};
  return c;
}

VariableSample remote(const std::string &name, Value v, std::uint64_t seq) {
  VariableSample s;
  s.blackboard = "pc";
  s.origin = "pc-host:pc:1";
  s.name = name;
  s.value = std::move(v);
  s.seq = seq;
  s.stamp_ns = 1000 + seq;
  s.writer = "Planner";
  return s;
}

std::int64_t counter(Blackboard &bb, const char *n) {
  auto s = bb.get(n);
  return s && s->seq ? std::get<std::int64_t>(s->value) : -1;
}

struct Rig {
  Fbd fbd;
  Blackboard bb = fbd.attach("test");
  MemoryTransport net;
  Bridge br{config(fbd.name()), fbd.attach("fb-bridge"), net, "robot-host:robot:7"};
};

} // namespace

TEST(BridgeLogic, MatchingChangesGoOutOnceWithTheirSeqStampAndWriter) {
  Rig r;
  ASSERT_TRUE(r.fbd.ready());
  ASSERT_TRUE(r.bb.set("Head/pan", 0.5));
  ASSERT_TRUE(r.bb.set("Secret/x", 1.0));
  r.br.scan();
  ASSERT_EQ(r.net.sent("Head/pan").size(), 1u) << "the current value, once";
  auto s = r.net.sent("Head/pan")[0];
  EXPECT_EQ(std::get<double>(s.s.value), 0.5);
  EXPECT_EQ(s.s.seq, 1u);
  EXPECT_EQ(s.s.writer, "test");
  EXPECT_EQ(s.s.origin, "robot-host:robot:7");
  EXPECT_FALSE(s.state) << "a number is a stream";
  r.br.scan();
  EXPECT_EQ(r.net.sent("Head/pan").size(), 1u) << "a second scan sends nothing new";
  ASSERT_TRUE(r.bb.set("Head/pan", 0.7));
  ASSERT_TRUE(eventually([&] {
    for (auto &x : r.net.sent("Head/pan"))
      if (x.s.seq == 2 && std::get<double>(x.s.value) == 0.7)
        return true;
    return false;
  })) << "the worker sends each change";
  EXPECT_TRUE(r.net.sent("Secret/x").empty()) << "not matched by --publish";
  EXPECT_TRUE(r.net.sent("Bridge/rejected").empty()) << "Bridge/* never goes out";
  ASSERT_TRUE(r.bb.set("Head/mode", std::string("track")));
  r.br.scan();
  ASSERT_EQ(r.net.sent("Head/mode").size(), 1u);
  EXPECT_TRUE(r.net.sent("Head/mode")[0].state) << "a string is a state (late joiners get it)";
}

TEST(BridgeLogic, ARateCapCoalescesButTheLastValueAlwaysGoesOut) {
  Rig r;
  ASSERT_TRUE(r.fbd.ready());
  ASSERT_TRUE(r.bb.set("Fast/x", 0.0));
  r.br.scan();
  for (int i = 1; i <= 50; ++i)
    ASSERT_TRUE(r.bb.set("Fast/x", double(i)));
  ASSERT_TRUE(eventually([&] {
    auto s = r.net.sent("Fast/x");
    return !s.empty() && std::get<double>(s.back().s.value) == 50.0;
  })) << "the last write is sent when its turn comes";
  EXPECT_LT(r.net.sent("Fast/x").size(), 10u) << "at 5 Hz, not 51 samples";
}

TEST(BridgeLogic, ImagesGoOutAsJpegWithTheirHeaderAndLyingHeadersNever) {
  Rig r;
  ASSERT_TRUE(r.fbd.ready());
  auto h = r.bb.declare("Cam/image", Type::blob).value();
  auto loan = r.bb.loan(h, 64 * 48 * 3).value();
  std::memset(loan.data().data(), 128, loan.data().size());
  loan.header() = BlobHeader{64 * 48 * 3, 64, 48, 64 * 3, PixelFormat::bgr8, 0, 123, 7};
  ASSERT_TRUE(r.bb.publish(std::move(loan)));
  r.br.scan();
  ASSERT_EQ(r.net.sent("Cam/image").size(), 1u);
  auto s = r.net.sent("Cam/image")[0];
  ASSERT_TRUE(s.s.blob.has_value());
  EXPECT_EQ(s.s.blob->encoding, "jpeg");
  EXPECT_EQ(s.s.blob->width, 64u);
  EXPECT_EQ(s.s.blob->frame, 7u);
  ASSERT_GT(s.bytes.size(), 4u);
  EXPECT_EQ(s.bytes[0], 0xFF);
  EXPECT_EQ(s.bytes[1], 0xD8) << "a JPEG start-of-image marker";
  auto bad = r.bb.declare("Cam/bad", Type::blob).value();
  auto l2 = r.bb.loan(bad, 100).value();
  l2.header() = BlobHeader{100, 640, 480, 0, PixelFormat::bgr8, 0, 1, 1}; // stride 0, 100 bytes
  ASSERT_TRUE(r.bb.publish(std::move(l2)));
  r.br.scan();
  EXPECT_TRUE(r.net.sent("Cam/bad").empty()) << "never encoded past its bytes, nor sent";
  EXPECT_GE(counter(r.bb, "Bridge/rejected"), 1);
}

// A JPEG is BGR: an HSV (or RGB, YUYV) frame is converted before it is encoded, and labelled for
// what it then is, so the far side sees the colours the camera saw.
TEST(BridgeLogic, AnHsvFrameGoesOutAsABgrJpegOfItsColours) {
  Rig r;
  ASSERT_TRUE(r.fbd.ready());
  auto h = r.bb.declare("Cam/hsv", Type::blob).value();
  auto loan = r.bb.loan(h, 64 * 48 * 3).value();
  cv::Mat m(48, 64, CV_8UC3, loan.data().data());
  m.setTo(cv::Scalar(0, 110, 255)); // the orange ball, BGR
  const auto lay = nao::to_colorspace(m, "HSV");
  loan.header() = BlobHeader{lay.size, 64, 48, lay.stride, lay.format, 0, 1, 1};
  ASSERT_TRUE(r.bb.publish(std::move(loan)));
  r.br.scan();
  ASSERT_EQ(r.net.sent("Cam/hsv").size(), 1u);
  auto s = r.net.sent("Cam/hsv")[0];
  ASSERT_TRUE(s.s.blob.has_value());
  EXPECT_EQ(s.s.blob->format, std::uint32_t(PixelFormat::bgr8));
  EXPECT_EQ(s.s.blob->stride, 64u * 3);
  cv::Mat jpeg(1, int(s.bytes.size()), CV_8UC1, s.bytes.data());
  cv::Mat back = cv::imdecode(jpeg, cv::IMREAD_COLOR);
  ASSERT_FALSE(back.empty());
  const cv::Vec3b px = back.at<cv::Vec3b>(24, 32);
  EXPECT_LE(std::abs(int(px[0]) - 0), 12);
  EXPECT_LE(std::abs(int(px[1]) - 110), 12);
  EXPECT_LE(std::abs(int(px[2]) - 255), 12) << "orange, not HSV bytes shown as BGR";
}

TEST(BridgeLogic, WhatComesInIsCheckedAndWhatWeTookInNeverGoesBack) {
  Rig r;
  ASSERT_TRUE(r.fbd.ready());
  ASSERT_TRUE(r.net.subscribed());
  r.net.deliver(remote("Remote/goal", Value{3.0}, 9));
  auto got = r.bb.get("Remote/goal");
  ASSERT_TRUE(got && got->seq == 9) << "taken in with the origin's seq";
  EXPECT_NE(got->stamp_ns, 1009u) << "the origin's stamp is on its clock, not ours";
  EXPECT_LE(got->stamp_ns, r.bb.now_ns()) << "stamped when it arrived, on this clock";
  EXPECT_GT(got->stamp_ns + 5'000'000'000ull, r.bb.now_ns());
  r.net.deliver(remote("Remote/goal", Value{4.0}, 9));
  EXPECT_EQ(std::get<double>(r.bb.get("Remote/goal")->value), 3.0) << "a resend applies once";
  r.net.deliver(remote("Other/x", Value{1.0}, 1));
  r.net.deliver(remote("Bridge/rejected", Value{std::int64_t(0)}, 1));
  r.net.deliver(remote("Remote/big", Value{1.0}, 1ull << 55));
  auto bad = remote("Remote/vec", Value{}, 2);
  bad.malformed = true;
  r.net.deliver(bad);
  r.net.deliver(remote("Remote/none", Value{}, 3));
  EXPECT_FALSE(r.bb.find("Other/x").ok()) << "not in --allow-write";
  EXPECT_FALSE(r.bb.get("Remote/big").ok() && r.bb.get("Remote/big")->seq) << "seq beyond 2^55";
  EXPECT_EQ(counter(r.bb, "Bridge/rejected"), 5);
  EXPECT_EQ(counter(r.bb, "Bridge/received"), 1);
  auto mine = remote("Head/pan", Value{0.25}, 4); // allowed in, and published out
  r.net.deliver(mine);
  r.br.scan();
  EXPECT_TRUE(r.net.sent("Head/pan").empty()) << "what the bridge wrote is never echoed back";
  auto own = remote("Remote/echo", Value{1.0}, 5);
  own.origin = "robot-host:robot:7";
  r.net.deliver(own);
  EXPECT_FALSE(r.bb.find("Remote/echo").ok()) << "a sample claiming our origin is not taken in";
  EXPECT_EQ(counter(r.bb, "Bridge/rejected"), 6) << "and counts: ours never come back";
}

// [link] 2: a JPEG decodes to BGR, but what is stored is what its label says (a peer may label
// its JPEG rgb8 or hsv8); an image whose header lies is refused before a variable is declared.
TEST(BridgeLogic, AJpegIsStoredInItsLabelsFormatAndALyingImageDeclaresNothing) {
  Rig r;
  ASSERT_TRUE(r.fbd.ready());
  cv::Mat orange(48, 64, CV_8UC3, cv::Scalar(0, 128, 255)); // BGR
  std::vector<unsigned char> jpeg;
  ASSERT_TRUE(cv::imencode(".jpg", orange, jpeg));
  auto image = [&](const std::string &name, PixelFormat f, const char *enc,
                   const std::vector<unsigned char> &bytes, std::uint32_t stride) {
    VariableSample s = remote(name, Value{}, 1);
    BlobSample b;
    b.width = 64, b.height = 48, b.stride = stride, b.format = std::uint32_t(f);
    b.encoding = enc;
    b.data = bytes.data();
    b.size = bytes.size();
    s.blob = b;
    r.net.deliver(s);
  };
  image("Remote/rgb", PixelFormat::rgb8, "jpeg", jpeg, 0);
  image("Remote/hsv", PixelFormat::hsv8, "jpeg", jpeg, 0);
  auto px = [&](const char *name) {
    auto v = r.bb.view(r.bb.find(name).value()).value();
    auto *p = reinterpret_cast<const std::uint8_t *>(v.data().data()) + 24 * v.header().stride;
    return std::array<int, 3>{p[96], p[97], p[98]}; // pixel (24, 32)
  };
  ASSERT_TRUE(r.bb.find("Remote/rgb").ok());
  auto rgb = px("Remote/rgb");
  EXPECT_NEAR(rgb[0], 255, 12) << "red first";
  EXPECT_NEAR(rgb[1], 128, 12);
  EXPECT_NEAR(rgb[2], 0, 12);
  cv::Mat hsv;
  cv::cvtColor(orange, hsv, cv::COLOR_BGR2HSV);
  auto want = hsv.at<cv::Vec3b>(0, 0);
  auto got = px("Remote/hsv");
  for (int i = 0; i < 3; ++i)
    EXPECT_NEAR(got[i], want[i], 12) << "HSV channel " << i;
  std::vector<unsigned char> small(100, 7);
  long before = counter(r.bb, "Bridge/rejected");
  image("Remote/lie", PixelFormat::bgr8, "raw", small, 0); // 64x48 BGR claimed, 100 bytes
  image("Remote/odd", PixelFormat::bgr8, "png", small, 0);
  EXPECT_FALSE(r.bb.find("Remote/lie").ok()) << "no variable declared for a lie";
  EXPECT_FALSE(r.bb.find("Remote/odd").ok()) << "nor for an unknown encoding";
  EXPECT_EQ(counter(r.bb, "Bridge/rejected"), before + 2);
}

// [link] 2: a peer's new names cost nothing until they are taken in, and at most
// --max-remote-vars of them are created; a seq past 2^55 is refused (the local writes after the
// highest one allowed keep 2^55 seqs of headroom before the 56 bits wrap).
TEST(BridgeLogic, APeerCannotExhaustTheBridgeWithNamesOrWrapASeq) {
  Fbd fbd;
  ASSERT_TRUE(fbd.ready());
  Blackboard bb = fbd.attach("test");
  MemoryTransport net;
  Config c = config(fbd.name());
  c.max_remote_vars = 8;
  Bridge br{c, fbd.attach("fb-bridge"), net, "robot-host:robot:7"};
  for (int i = 0; i < 5000; ++i) // not allowed: rejected, nothing declared
    net.deliver(remote("Flood/n" + std::to_string(i), Value{1.0}, 1));
  EXPECT_TRUE(bb.list("Flood/*").empty()) << "no variable declared for a rejected sample";
  EXPECT_EQ(counter(bb, "Bridge/rejected"), 5000);
  for (int i = 0; i < 20; ++i) // allowed: the first 8 are created, then the cap
    net.deliver(remote("Remote/n" + std::to_string(i), Value{1.0}, 1));
  int created = 0;
  for (int i = 0; i < 20; ++i)
    created += bb.find("Remote/n" + std::to_string(i)).ok();
  EXPECT_EQ(created, 8);
  EXPECT_EQ(counter(bb, "Bridge/rejected"), 5012);
  net.deliver(remote("Remote/n3", Value{2.0}, 2)); // one it created: still taken in
  EXPECT_EQ(std::get<double>(bb.get("Remote/n3")->value), 2.0);
  ASSERT_TRUE(bb.set("Remote/local", Value{0.0})); // created here, not by the network: no cap
  net.deliver(remote("Remote/local", Value{5.0}, 3));
  EXPECT_EQ(std::get<double>(bb.get("Remote/local")->value), 5.0);
  net.deliver(remote("Remote/n0", Value{3.0}, 1ull << 55));
  EXPECT_EQ(bb.get("Remote/n0")->seq, 1u) << "a seq past 2^55 is refused";
  net.deliver(remote("Remote/n0", Value{4.0}, (1ull << 55) - 1));
  ASSERT_EQ(bb.get("Remote/n0")->seq, (1ull << 55) - 1);
  ASSERT_TRUE(bb.set("Remote/n0", Value{5.0})); // the local writes after it go on
  EXPECT_EQ(bb.get("Remote/n0")->seq, 1ull << 55);
  EXPECT_EQ(std::get<double>(bb.get("Remote/n0")->value), 5.0);
}

TEST(BridgeLogic, CommandsAreAnsweredRefusedOrUnknownAndRetriesActOnce) {
  Rig r;
  ASSERT_TRUE(r.fbd.ready());
  CommandSample c;
  c.blackboard = r.fbd.name();
  c.from = "pc:fbctl:1";
  c.id = 1;
  c.verb = int(Verb::set);
  c.name = "Remote/x";
  c.value = 2.5;
  r.br.command(c);
  c.id = 2;
  c.name = "Head/tilt"; // not allowed
  r.br.command(c);
  c.id = 3;
  c.verb = 9; // no such verb
  r.br.command(c);
  c.id = 1; // the first again: a retry
  c.verb = int(Verb::set);
  c.name = "Remote/x";
  c.value = 9.0;
  r.br.command(c);
  c.id = 4;
  c.blackboard = "elsewhere"; // for another bridge: not ours to answer
  r.br.command(c);
  auto rs = r.net.replies();
  ASSERT_EQ(rs.size(), 4u);
  EXPECT_EQ(rs[0].code, 0);
  EXPECT_EQ(rs[1].code, 3);
  EXPECT_NE(rs[1].message.find("does not allow 'Head/tilt'"), std::string::npos) << rs[1].message;
  EXPECT_EQ(rs[2].code, 1);
  EXPECT_NE(rs[2].message.find("unknown command verb 9"), std::string::npos) << rs[2].message;
  EXPECT_EQ(rs[3].id, 1u);
  EXPECT_EQ(rs[3].code, 0) << "the retry gets the first answer";
  auto x = r.bb.get("Remote/x").value();
  EXPECT_EQ(std::get<double>(x.value), 2.5) << "and is not applied again";
  EXPECT_EQ(x.seq, 1u);
  EXPECT_EQ(counter(r.bb, "Bridge/rejected"), 2) << "the refused and the malformed one count";
}

TEST(BridgeLogic, ASnapshotShowsOnlyWhatTheBridgePublishes) {
  Rig r;
  ASSERT_TRUE(r.fbd.ready());
  ASSERT_TRUE(r.bb.set("Head/pan", 0.5));
  ASSERT_TRUE(r.bb.set("Secret/x", 1.0));
  CommandSample c;
  c.blackboard = r.fbd.name();
  c.from = "pc:fbctl:1";
  c.id = 1;
  c.verb = int(Verb::snapshot);
  c.name = "*";
  r.br.command(c);
  auto rs = r.net.replies();
  ASSERT_EQ(rs.size(), 1u);
  std::set<std::string> names;
  for (auto &v : rs[0].variables)
    names.insert(v.name);
  EXPECT_TRUE(names.count("Head/pan"));
  EXPECT_FALSE(names.count("Secret/x"));
}

TEST(BridgeLogic, PeersJoinAndAreLostAndAJoinerGetsTheStreamsAgain) {
  Rig r;
  ASSERT_TRUE(r.fbd.ready());
  ASSERT_TRUE(r.bb.set("Head/pan", 0.5));
  r.br.scan();
  ASSERT_EQ(r.net.sent("Head/pan").size(), 1u);
  r.net.set_peers({{"pc-host:pc:1", "pc", true}});
  r.br.watch_peers();
  EXPECT_EQ(to_string(r.bb.get("Bridge/peers")->value), "pc:alive");
  EXPECT_EQ(counter(r.bb, "Bridge/peers_alive"), 1);
  EXPECT_EQ(r.net.sent("Head/pan").size(), 2u) << "the newcomer missed the stream's last value";
  r.net.set_peers({{"pc-host:pc:1", "pc", false}});
  r.br.watch_peers();
  EXPECT_EQ(to_string(r.bb.get("Bridge/peers")->value), "pc:lost");
  EXPECT_EQ(counter(r.bb, "Bridge/peers_alive"), 0);
}

TEST(BridgeLogic, UndecodableSamplesCountAsRejected) {
  Rig r;
  ASSERT_TRUE(r.fbd.ready());
  r.br.count_undecodable();
  EXPECT_EQ(counter(r.bb, "Bridge/rejected"), 0);
  r.net.garble(3, "deserialization fb_command/fb::dds::Command failed");
  r.br.count_undecodable();
  EXPECT_EQ(counter(r.bb, "Bridge/rejected"), 3);
  r.br.count_undecodable();
  EXPECT_EQ(counter(r.bb, "Bridge/rejected"), 3) << "each counted once";
}

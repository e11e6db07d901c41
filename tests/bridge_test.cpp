// fb-bridge on real Cyclone DDS over loopback: two fbd (two names) and two bridges per test, a
// DDS domain per test process so tests run in parallel without hearing each other.
#include <gtest/gtest.h>

#include <fcntl.h>
#include <nlohmann/json.hpp>

#include <opencv2/imgcodecs.hpp>

#include "bridge_util.hpp"
#include "dds_link.hpp"
#include "fb/activation.hpp"

using namespace fb;
using namespace fbtest;
using json = nlohmann::json;

namespace {

// A DDS participant of the test's own on the bridges' domain (loopback): a raw peer.
Result<dds::Link> raw_link() {
  dds::Options o;
  o.loopback = true;
  o.domain = std::uint32_t(std::stoi(domain()));
  return dds::open(o);
}

// Until writer w has matched a reader (the bridge's), at most 15 s.
bool matched(dds_entity_t w) {
  return eventually(
      [&] {
        dds_publication_matched_status_t pm{};
        dds_get_publication_matched_status(w, &pm);
        return pm.current_count >= 1;
      },
      15s);
}

Captured fbctl_remote(const std::string &bb, std::vector<std::string> args) {
  std::vector<std::string> argv{bin("fbctl"), "--remote", "--loopback", "--domain", domain(),
                                "-b",         bb};
  argv.insert(argv.end(), args.begin(), args.end());
  return run_capture(argv);
}

} // namespace

// A variable written on A appears on B with its seq, stamped on B's clock when it arrived (A's
// clock is another machine's or a simulation's); strings written before B's bridge started arrive
// too (transient-local); what B is not allowed to take is rejected and counted.
TEST(Bridge, VariablesCrossWithTheirSeqStampedOnArrivalAndLateJoinersGetTheSnapshot) {
  Fbd a, b;
  ASSERT_TRUE(a.ready() && b.ready());
  auto ba = a.attach("writer"), bb = b.attach("reader");
  ASSERT_TRUE(ba.set("Robot/name", std::string("nao-1"))); // a state, before any bridge
  BridgeProc pa(a.name(), {"--publish", "*"});
  auto x = ba.declare("Head/pan", Type::float64).value();
  for (int i = 0; i < 5; ++i)
    ASSERT_TRUE(ba.write(x, 0.1 * i));
  BridgeProc pb(b.name(),
                {"--subscribe", "*", "--allow-write", "Head/*", "--allow-write", "Robot/*"});
  EXPECT_TRUE(eventually([&] { return str(bb, "Robot/name") == "nao-1"; }, 15s))
      << "late joiner: " << pb.log();
  ASSERT_TRUE(eventually([&] { return num(bb, "Bridge/peers_alive") >= 1; }, 15s)) << pb.log();
  // Streams are volatile: the next write crosses, with A's seq.
  const std::uint64_t before = bb.now_ns();
  ASSERT_TRUE(eventually(
      [&] {
        (void)ba.write(x, 0.75);
        return eventually([&] { return num(bb, "Head/pan") == 0.75; }, 200ms);
      },
      15s))
      << pb.log();
  auto sa = ba.get("Head/pan").value(), sb = bb.get("Head/pan").value();
  EXPECT_EQ(sb.seq, sa.seq);
  // Each fbd's clock starts with it: A's stamp means nothing on B's, the arrival does.
  EXPECT_GE(sb.stamp_ns, before);
  EXPECT_LE(sb.stamp_ns, bb.now_ns());
  EXPECT_EQ(sb.writer, "fb-bridge");
  // Not allowed on B: sys/ and anything outside --allow-write.
  ASSERT_TRUE(ba.set("Other/thing", std::string("x")));
  EXPECT_TRUE(
      eventually([&] { return pb.log().find("rejected 'Other/thing'") != std::string::npos; }, 15s))
      << pb.log();
  EXPECT_FALSE(bb.find("Other/thing").ok());
  EXPECT_GE(num(bb, "Bridge/rejected"), 1);
  EXPECT_NE(str(bb, "sys/clock"), "") << "B's own fbd still owns sys/";
  EXPECT_EQ(num(bb, "sys/pid"), double(b.pid())) << "not overwritten by A's";
}

// The remote-broker case: Head runs on B (the PC), the robot's blackboard A gets its joint
// commands through two mirroring bridges; A takes only what --allow-write names; no echo loops.
TEST(Bridge, AComponentOnBDrivesAnAllowedActuatorOnA) {
  Fbd a, b;
  ASSERT_TRUE(a.ready() && b.ready());
  auto ba = a.attach("robot"), bb = b.attach("pc");
  ASSERT_TRUE(ba.set("HeadYaw/position", 0.0));
  ASSERT_TRUE(ba.set("HeadPitch/position", 0.0));
  BridgeProc pa(a.name(), {"--mirror", "*", "--allow-write", "HeadYaw/velocity", "--allow-write",
                           "HeadPitch/velocity"});
  BridgeProc pb(b.name(), {"--mirror", "*", "--allow-write", "*"});
  pid_t head = spawn({bin("fb-head"), "-b", b.name()});
  ASSERT_TRUE(eventually([&] { return component(bb, "Head").ok(); })) << "Head registers on B";
  ASSERT_TRUE(eventually([&] { return !std::isnan(num(bb, "HeadYaw/position")); }, 15s))
      << pb.log();
  ASSERT_TRUE(bb.set("Head/pan", 0.5));
  ASSERT_TRUE(activate(bb, "Head", "test", true));
  // Head on B commands the neck; the command lands on A.
  EXPECT_TRUE(eventually([&] { return num(ba, "HeadYaw/velocity") < -0.1; }, 15s))
      << pa.log() << pb.log();
  // Outside A's allow list: rejected, counted, not written.
  ASSERT_TRUE(bb.set("Walk/target", std::vector<double>{1, 0, 0}));
  EXPECT_TRUE(
      eventually([&] { return pa.log().find("rejected 'Walk/target'") != std::string::npos; }, 15s))
      << pa.log();
  EXPECT_FALSE(ba.find("Walk/target").ok());
  EXPECT_GE(num(ba, "Bridge/rejected"), 1);
  // No echo: once Head stops, the counts of writes settle on both sides.
  ASSERT_TRUE(deactivate(bb, "Head", "test", true));
  auto settled = [&] {
    double r0 = num(ba, "Bridge/received"), p0 = num(bb, "Bridge/received");
    std::this_thread::sleep_for(300ms); // a window to look for echoes in, not a synchronisation
    return num(ba, "Bridge/received") == r0 && num(bb, "Bridge/received") == p0;
  };
  EXPECT_TRUE(eventually(settled, 15s)) << "a loop keeps the bridges busy";
  EXPECT_EQ(ba.get("HeadYaw/velocity")->seq, bb.get("HeadYaw/velocity")->seq);
  kill(head, SIGTERM);
  EXPECT_NE(wait_exit(head), -1);
}

// Kill one bridge: the other keeps running and shows the peer lost (liveliness); restart it:
// the peer is back and what changed meanwhile arrives (the snapshot again).
TEST(Bridge, KillAndRestartResyncs) {
  Fbd a, b;
  ASSERT_TRUE(a.ready() && b.ready());
  auto ba = a.attach("robot"), bb = b.attach("pc");
  auto pa = std::make_unique<BridgeProc>(a.name(), std::vector<std::string>{"--publish", "*"});
  auto pb = std::make_unique<BridgeProc>(
      b.name(), std::vector<std::string>{"--subscribe", "*", "--allow-write", "*"});
  ASSERT_TRUE(ba.set("Mode/state", std::string("one")));
  ASSERT_TRUE(eventually([&] { return str(bb, "Mode/state") == "one"; }, 15s)) << pb->log();
  ASSERT_TRUE(eventually([&] { return str(bb, "Bridge/peers") == a.name() + ":alive"; }, 15s))
      << str(bb, "Bridge/peers");
  pa->stop(SIGKILL);
  EXPECT_TRUE(eventually([&] { return str(bb, "Bridge/peers") == a.name() + ":lost"; }, 20s))
      << "liveliness: " << str(bb, "Bridge/peers") << pb->log();
  ASSERT_TRUE(ba.set("Mode/state", std::string("two"))); // while A's bridge is down
  pa = std::make_unique<BridgeProc>(a.name(), std::vector<std::string>{"--publish", "*"});
  EXPECT_TRUE(eventually([&] { return str(bb, "Bridge/peers") == a.name() + ":alive"; }, 20s))
      << str(bb, "Bridge/peers");
  EXPECT_TRUE(eventually([&] { return str(bb, "Mode/state") == "two"; }, 15s)) << pb->log();
  // B kept running throughout: it still answers and still takes in.
  ASSERT_TRUE(ba.set("Mode/other", 3.5));
  EXPECT_TRUE(eventually(
      [&] {
        (void)ba.set("Mode/other", 3.5);
        return num(bb, "Mode/other") == 3.5;
      },
      15s));
  // The other side: B's bridge killed, A changes, B's bridge back: it catches up from A.
  pb->stop(SIGKILL);
  ASSERT_TRUE(ba.set("Mode/state", std::string("three")));
  pb = std::make_unique<BridgeProc>(
      b.name(), std::vector<std::string>{"--subscribe", "*", "--allow-write", "*"});
  EXPECT_TRUE(eventually([&] { return str(bb, "Mode/state") == "three"; }, 15s)) << pb->log();
}

// [daily-use] 7: fb-bridge outlives an fbd restart: it says so, waits, and bridges the next fbd of
// the name (a new origin: that blackboard's seqs start again), so a PC sees its new values.
TEST(Bridge, OutlivesAnFbdRestart) {
  const std::string name = unique_name("bb");
  auto a = std::make_unique<Fbd>(std::vector<std::string>{}, name);
  ASSERT_TRUE(a->ready());
  ASSERT_TRUE(a->attach("robot").set("Head/pan", 0.25));
  BridgeProc pa(name, {"--publish", "Head/*"});
  auto r = fbctl_remote(name, {"get", "Head/pan"});
  ASSERT_EQ(r.rc, 0) << r.err << pa.log();
  a.reset(); // SIGTERM: fbd ends and removes its segment
  ASSERT_TRUE(eventually([&] {
    return pa.log().find("waiting for an fbd of '" + name + "'") != std::string::npos;
  })) << pa.log();
  a = std::make_unique<Fbd>(std::vector<std::string>{}, name);
  ASSERT_TRUE(a->ready());
  auto ba = a->attach("robot");
  ASSERT_TRUE(eventually([&] { return pa.log().find("is back") != std::string::npos; }, 5s))
      << pa.log();
  ASSERT_TRUE(ba.set("Head/pan", 0.75));
  EXPECT_TRUE(eventually(
      [&] {
        auto g = fbctl_remote(name, {"get", "Head/pan"});
        return g.rc == 0 && g.out == "0.75\n";
      },
      20s))
      << pa.log();
  EXPECT_GT(pa.pid(), 0) << "still the same bridge process";
}

// fbctl --remote: reads with no shared memory, writes and commands where allowed.
TEST(Bridge, FbctlRemote) {
  Fbd a;
  ASSERT_TRUE(a.ready());
  auto ba = a.attach("robot");
  pid_t turn =
      spawn({bin("fb-stub-component"), "-b", a.name(), "--name", "Turn", "--actuators", "legs"});
  ASSERT_TRUE(eventually([&] { return component(ba, "Turn").ok(); }));
  ASSERT_TRUE(ba.set("Head/pan", 0.25));
  ASSERT_TRUE(ba.set("Secret/x", 1.0));
  BridgeProc pa(a.name(), {"--publish", "Head/*", "--publish", "Turn/*", "--allow-write",
                           "Head/pan", "--allow-write", "activate:Turn", "--allow-write",
                           "deactivate:Turn", "--allow-write", "modulate:*"});
  auto r = fbctl_remote(a.name(), {"get", "Head/pan", "--json"});
  ASSERT_EQ(r.rc, 0) << r.err << pa.log();
  auto j = json::parse(r.out);
  EXPECT_EQ(j["value"], 0.25);
  EXPECT_EQ(j["seq"], 1);
  r = fbctl_remote(a.name(), {"ls"});
  EXPECT_EQ(r.rc, 0) << r.err;
  EXPECT_NE(r.out.find("Head/pan"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("Secret/x"), std::string::npos)
      << "only what the bridge publishes is visible";
  r = fbctl_remote(a.name(), {"set", "Head/pan", "0.5"});
  EXPECT_EQ(r.rc, 0) << r.err;
  EXPECT_EQ(num(ba, "Head/pan"), 0.5);
  r = fbctl_remote(a.name(), {"set", "--declare", "Secret/x", "2"});
  EXPECT_EQ(r.rc, 3) << "refused";
  EXPECT_NE(r.err.find("does not allow 'Secret/x'"), std::string::npos) << r.err;
  EXPECT_EQ(num(ba, "Secret/x"), 1.0);
  r = fbctl_remote(a.name(), {"activate", "Turn", "--freq", "20"});
  EXPECT_EQ(r.rc, 0) << r.err;
  EXPECT_EQ(component(ba, "Turn")->state, ComponentState::active);
  EXPECT_EQ(component(ba, "Turn")->freq_hz, 20);
  EXPECT_TRUE(eventually(
      [&] {
        auto p = fbctl_remote(a.name(), {"ps", "--json"});
        if (p.rc != 0)
          return false;
        auto pj = json::parse(p.out, nullptr, false);
        return pj.is_object() && pj["components"].size() == 1 &&
               pj["components"][0]["state"] == "active";
      },
      15s));
  r = fbctl_remote(a.name(), {"tree"});
  EXPECT_NE(r.out.find("└─ Turn [active"), std::string::npos) << r.out;
  r = fbctl_remote(a.name(), {"modulate", "Turn", "freq=5"});
  EXPECT_EQ(r.rc, 0) << r.err;
  EXPECT_EQ(component(ba, "Turn")->freq_hz, 5);
  r = fbctl_remote(a.name(), {"deactivate", "Turn"});
  EXPECT_EQ(r.rc, 0) << r.err;
  EXPECT_TRUE(eventually([&] { return component(ba, "Turn")->state == ComponentState::inactive; }));
  r = fbctl_remote(a.name(), {"connect", "Head/pan", "Head/tilt"});
  EXPECT_EQ(r.rc, 3) << "connect:Head/tilt is not allowed";
  r = fbctl_remote(a.name(), {"get", "Nope/x"});
  EXPECT_EQ(r.rc, 2);
  r = fbctl_remote(a.name(), {"dump"});
  EXPECT_EQ(r.rc, 1);
  EXPECT_NE(r.err.find("not available with --remote"), std::string::npos) << r.err;
  r = fbctl_remote("no_such_blackboard", {"ls"});
  EXPECT_EQ(r.rc, 4);
  EXPECT_NE(r.err.find("no fb-bridge for blackboard 'no_such_blackboard'"), std::string::npos)
      << r.err;
  kill(turn, SIGTERM);
  EXPECT_NE(wait_exit(turn), -1);
}

// Samples from the network that are malformed are rejected and counted; a flood is held to the
// pattern's rate; images cross as JPEG.
TEST(Bridge, MalformedSamplesRejectedRatesHoldImagesCross) {
  Fbd a, b;
  ASSERT_TRUE(a.ready() && b.ready());
  auto ba = a.attach("robot"), bb = b.attach("pc");
  ASSERT_TRUE(bb.set("Typed/x", 1.0));
  BridgeProc pa(a.name(), {"--publish", "Flood/*@20", "--publish", "Camera/*", "--image", "jpeg"});
  BridgeProc pb(b.name(), {"--subscribe", "*", "--allow-write", "*"});
  // A raw DDS participant plays a broken peer.
  auto link = raw_link();
  ASSERT_TRUE(link) << link.message();
  dds_qos_t *qs = dds::qos_state(), *qx = dds::qos_stream();
  dds_entity_t w = dds_create_writer(link->participant, link->state, qs, nullptr);
  dds_entity_t rx = dds_create_reader(link->participant, link->stream, qx, nullptr);
  dds_delete_qos(qs);
  dds_delete_qos(qx);
  auto send = [&](const char *name, const Value &v) {
    fb_dds_Variable s;
    std::memset(&s, 0, sizeof s);
    dds::put(s.blackboard, "evil");
    dds::put(s.name, name);
    dds::put(s.origin, "evil:1");
    s.seq = 1;
    if (v.index() == 0)
      s.value._d = fb_dds_KIND_NONE;
    else
      (void)dds::to_dds(v, s.value);
    return dds_write(w, &s) == DDS_RETCODE_OK;
  };
  ASSERT_TRUE(eventually([&] { return num(bb, "Bridge/peers_alive") >= 1; }, 15s));
  ASSERT_TRUE(matched(w));
  ASSERT_TRUE(send("bad name!", Value{1.0}));
  ASSERT_TRUE(send("Typed/x", Value{std::string("not a number")}));
  ASSERT_TRUE(send("Empty/x", Value{}));
  ASSERT_TRUE(send("Good/x", Value{2.0}));
  EXPECT_TRUE(eventually([&] { return num(bb, "Good/x") == 2.0; }, 15s)) << pb.log();
  EXPECT_GE(num(bb, "Bridge/rejected"), 3) << pb.log();
  EXPECT_EQ(num(bb, "Typed/x"), 1.0);
  EXPECT_FALSE(bb.find("Empty/x").ok());
  std::string log = pb.log();
  EXPECT_NE(log.find("'bad name!'"), std::string::npos) << log;
  EXPECT_NE(log.find("'Typed/x'"), std::string::npos) << log;

  // A flood of writes on A goes out at most 20 per second.
  auto f = ba.declare("Flood/x", Type::int64).value();
  std::atomic<bool> stop{false};
  std::thread flood([&] {
    for (std::int64_t i = 0; !stop; ++i)
      (void)ba.write(f, i);
  });
  int samples = 0;
  std::int64_t first = 0, last = 0;
  auto end = std::chrono::steady_clock::now() + 3s;
  while (std::chrono::steady_clock::now() < end && samples < 40) {
    void *buf[16] = {};
    dds_sample_info_t info[16];
    int n = dds_take(rx, buf, info, 16, 16);
    for (int i = 0; i < n; ++i) {
      auto *v = static_cast<fb_dds_Variable *>(buf[i]);
      if (!info[i].valid_data || dds::get(v->name) != "Flood/x")
        continue;
      std::int64_t t = std::chrono::duration_cast<std::chrono::nanoseconds>(
                           std::chrono::steady_clock::now().time_since_epoch())
                           .count();
      if (!samples++)
        first = t;
      last = t;
    }
    if (n > 0)
      dds_return_loan(rx, buf, n);
    std::this_thread::sleep_for(1ms);
  }
  stop = true;
  flood.join();
  ASSERT_GE(samples, 5) << "the flood got through at all";
  double span = double(last - first) / 1e9;
  EXPECT_LE(samples - 1, 20 * span * 1.1 + 1) << samples << " samples in " << span << " s";
  EXPECT_GT(ba.get("Flood/x")->seq, std::uint64_t(samples) * 10) << "far more writes than samples";

  // An image as JPEG: same size, close in value.
  auto img = ba.declare("Camera/image", Type::blob).value();
  const std::uint32_t W = 160, H = 120;
  auto put_frame = [&] {
    auto loan = ba.loan(img, W * H * 3).value();
    auto *p = reinterpret_cast<std::uint8_t *>(loan.data().data());
    for (std::uint32_t y = 0; y < H; ++y)
      for (std::uint32_t x = 0; x < W; ++x) {
        p[(y * W + x) * 3 + 0] = std::uint8_t(x);
        p[(y * W + x) * 3 + 1] = std::uint8_t(y * 2);
        p[(y * W + x) * 3 + 2] = 128;
      }
    loan.header() = {W * H * 3, W, H, W * 3, PixelFormat::bgr8, 0, ba.now_ns(), 7};
    return ba.publish(std::move(loan)).ok();
  };
  ASSERT_TRUE(eventually(
      [&] {
        if (!put_frame())
          return false;
        return eventually(
            [&] {
              return bb.find("Camera/image").ok() && bb.view(bb.find("Camera/image").value()).ok();
            },
            300ms);
      },
      15s))
      << pb.log();
  auto v = bb.view(bb.find("Camera/image").value()).value();
  EXPECT_EQ(v.header().width, W);
  EXPECT_EQ(v.header().height, H);
  EXPECT_EQ(v.header().format, PixelFormat::bgr8);
  EXPECT_EQ(v.header().frame, 7u);
  ASSERT_EQ(v.data().size(), std::size_t(W * H * 3));
  double err = 0;
  auto *q = reinterpret_cast<const std::uint8_t *>(v.data().data());
  for (std::uint32_t y = 0; y < H; ++y)
    for (std::uint32_t x = 0; x < W; ++x)
      err += std::abs(int(q[(y * W + x) * 3 + 0]) - int(x));
  EXPECT_LT(err / (W * H), 4.0) << "mean JPEG error on the blue channel";
  dds_delete(link->participant);
}

// [link] 3: 200 fake bridge announcements (a peer can make them: the topic is open) do not blind
// a bridge: a real robot bridge that joins after them is seen at once and gets the PC's stream
// values (a bridge that read 64 announcements a pass showed it lost for 90 s and sent nothing).
TEST(Bridge, TwoHundredFakePeersDoNotHideARealOne) {
  Fbd a, b;
  ASSERT_TRUE(a.ready() && b.ready());
  auto ba = a.attach("pc"), bb = b.attach("robot");
  BridgeProc pa(a.name(), {"--publish", "Pc/*"});
  auto link = raw_link();
  ASSERT_TRUE(link) << link.message();
  dds_qos_t *qb = dds::qos_bridge();
  dds_entity_t w = dds_create_writer(link->participant, link->bridge, qb, nullptr);
  dds_delete_qos(qb);
  const int fakes = 200;
  for (int i = 0; i < fakes; ++i) {
    fb_dds_Bridge f;
    std::memset(&f, 0, sizeof f);
    dds::put(f.origin, "fake:" + std::to_string(i));
    dds::put(f.blackboard, "fake" + std::to_string(i));
    dds::put(f.host, "fake");
    ASSERT_EQ(dds_write(w, &f), DDS_RETCODE_OK);
  }
  ASSERT_TRUE(eventually([&] { return num(ba, "Bridge/peers_alive") >= fakes; }, 15s)) << pa.log();
  auto x = ba.declare("Pc/goal", Type::float64).value();
  ASSERT_TRUE(ba.write(x, 0.5));
  BridgeProc pb(b.name(), {"--subscribe", "Pc/*", "--allow-write", "Pc/*"});
  EXPECT_TRUE(eventually([&] { return num(bb, "Pc/goal") == 0.5; }, 10s))
      << "the joiner got the stream's last value: " << pa.log();
  EXPECT_TRUE(eventually([&] { return num(ba, "Bridge/peers_alive") >= fakes + 1; }, 10s))
      << "every peer seen: " << num(ba, "Bridge/peers_alive");
  dds_delete(link->participant);
}

// Resident memory of a process, kB (/proc/PID/status VmRSS).
long rss_kb(pid_t pid) {
  std::string st = slurp_file("/proc/" + std::to_string(pid) + "/status");
  auto at = st.find("VmRSS:");
  return at == std::string::npos ? -1 : std::atol(st.c_str() + at + 6);
}

// [link] 2: a flood of distinct names (each an instance Cyclone would keep while its writer
// lives) costs the bridge a bounded amount: past the readers' instance limit Cyclone refuses the
// samples, and each refusal is counted in Bridge/rejected. (Unbounded, 200,000 names took a bridge
// from 56 to 200 MB.)
TEST(Bridge, AFloodOfNamesIsBoundedAndCounted) {
  Fbd b;
  ASSERT_TRUE(b.ready());
  auto bb = b.attach("pc");
  BridgeProc pb(b.name(), {"--subscribe", "*", "--allow-write", "Ok/*"});
  ASSERT_TRUE(eventually([&] { return bb.find("Bridge/rejected").ok(); }, 15s)) << pb.log();
  auto link = raw_link();
  ASSERT_TRUE(link) << link.message();
  dds_qos_t *qx = dds::qos_stream();
  dds_entity_t w = dds_create_writer(link->participant, link->stream, qx, nullptr);
  dds_delete_qos(qx);
  ASSERT_TRUE(matched(w));
  const long rss0 = rss_kb(pb.pid());
  constexpr int kBatches = 50, kBatch = 1000; // 50,000 names, 12x the readers' instance limit
  fb_dds_Variable v;
  std::memset(&v, 0, sizeof v);
  dds::put(v.blackboard, "flood");
  dds::put(v.origin, "flood:1");
  (void)dds::to_dds(Value{1.0}, v.value);
  for (int k = 0; k < kBatches; ++k) {
    for (int i = 0; i < kBatch; ++i) {
      dds::put(v.name, "Flood/n" + std::to_string(k * kBatch + i));
      v.seq = 1;
      ASSERT_EQ(dds_write(w, &v), DDS_RETCODE_OK);
    }
    // Paced by what the bridge counted (best effort: a burst loses datagrams, more of them when
    // the bridge is slow, as under ASan).
    double want = 0.5 * kBatch * (k + 1);
    ASSERT_TRUE(eventually([&] { return num(bb, "Bridge/rejected") >= want; }, 10s))
        << "batch " << k << ": " << num(bb, "Bridge/rejected") << " counted\n"
        << pb.log();
  }
  const long rss1 = rss_kb(pb.pid());
#ifndef __SANITIZE_ADDRESS__ // ASan's quarantine keeps what is freed: no figure to hold there
  EXPECT_LT(rss1 - rss0, 10 * 1024)
      /* measured: +3.4 MB; unlimited +31 MB */ << "the bridge grew from " << rss0 << " to " << rss1
                                                << " kB";
#endif
  EXPECT_FALSE(bb.find("Flood/n0").ok()) << "nothing declared";
  EXPECT_NE(pb.log().find("resource limit on fb_variable_stream"), std::string::npos) << pb.log();
  dds_delete(link->participant);
}

// [hardening] Under the README's PC setup (--subscribe '*' --allow-write '*'), no sample kills the
// bridge or lands as a lie: empty and oversized JPEGs, raw images whose stride does not match
// their bytes, a colour JPEG labelled gray8 or yuv422, a seq beyond 2^55 (half the 56 bits a
// variable keeps: the rest is the local writes' headroom).
TEST(Bridge, HostileSamplesAreRejectedAndTheBridgeLivesOn) {
  Fbd b;
  ASSERT_TRUE(b.ready());
  auto bb = b.attach("pc");
  BridgeProc pb(b.name(), {"--subscribe", "*", "--allow-write", "*"});
  auto link = raw_link();
  ASSERT_TRUE(link) << link.message();
  dds_qos_t *qs = dds::qos_state();
  dds_entity_t w = dds_create_writer(link->participant, link->state, qs, nullptr);
  dds_delete_qos(qs);
  std::uint64_t seq = 1;
  auto sample = [&](const char *name) {
    fb_dds_Variable s;
    std::memset(&s, 0, sizeof s);
    dds::put(s.blackboard, "evil");
    dds::put(s.name, name);
    dds::put(s.origin, "evil:1");
    s.seq = seq++;
    return s;
  };
  auto image = [&](const char *name, const char *enc, std::uint32_t wd, std::uint32_t ht,
                   std::uint32_t stride, PixelFormat f, std::vector<std::uint8_t> &data) {
    fb_dds_Variable s = sample(name);
    s.value._d = fb_dds_KIND_BLOB;
    auto &bl = s.value._u.blob;
    bl.width = wd, bl.height = ht, bl.stride = stride, bl.format = std::uint32_t(f);
    dds::put(bl.encoding, enc);
    bl.data._buffer = data.data();
    bl.data._length = bl.data._maximum = std::uint32_t(data.size());
    bl.data._release = false;
    return dds_write(w, &s) == DDS_RETCODE_OK;
  };
  ASSERT_TRUE(matched(w));
  std::vector<std::uint8_t> empty, small(100, 7), jpeg, huge;
  cv::Mat colour(48, 64, CV_8UC3, cv::Scalar(0, 128, 255));
  cv::imencode(".jpg", colour, jpeg);
  // The same JPEG with its frame header claiming 65500 x 65500.
  huge = jpeg;
  for (std::size_t i = 2; i + 9 < huge.size();
       i += 2 + (std::size_t(huge[i + 2]) << 8 | huge[i + 3]))
    if (huge[i + 1] == 0xC0) {
      huge[i + 5] = huge[i + 7] = 0xFF, huge[i + 6] = huge[i + 8] = 0xDC;
      break;
    }
  ASSERT_TRUE(image("Cam/empty", "jpeg", 640, 480, 0, PixelFormat::bgr8, empty));
  ASSERT_TRUE(image("Cam/huge", "jpeg", 65500, 65500, 0, PixelFormat::bgr8, huge));
  ASSERT_TRUE(image("Cam/stride0", "raw", 640, 480, 0, PixelFormat::bgr8, small));
  ASSERT_TRUE(image("Cam/stride1", "raw", 640, 480, 1, PixelFormat::bgr8, small));
  ASSERT_TRUE(image("Cam/gray", "jpeg", 64, 48, 0, PixelFormat::gray8, jpeg));
  ASSERT_TRUE(image("Cam/yuv", "jpeg", 64, 48, 0, PixelFormat::yuv422, jpeg));
  fb_dds_Variable big = sample("Seq/x");
  big.seq = 1ull << 55;
  (void)dds::to_dds(Value{5.0}, big.value);
  ASSERT_EQ(dds_write(w, &big), DDS_RETCODE_OK);
  ASSERT_TRUE(image("Cam/good", "jpeg", 64, 48, 0, PixelFormat::bgr8, jpeg));
  EXPECT_TRUE(
      eventually([&] { return bb.find("Cam/good").ok() && bb.get("Cam/good")->seq > 0; }, 15s))
      << pb.log();
  EXPECT_TRUE(eventually([&] { return num(bb, "Bridge/rejected") >= 7; }, 5s)) << pb.log();
  for (const char *n :
       {"Cam/empty", "Cam/huge", "Cam/stride0", "Cam/stride1", "Cam/gray", "Cam/yuv"}) {
    auto s = bb.get(n);
    EXPECT_TRUE(!s || s->seq == 0) << n << " was stored";
  }
  EXPECT_TRUE(!bb.get("Seq/x") || bb.get("Seq/x")->seq == 0) << "the 2^55 seq was refused";
  auto v = bb.view(bb.find("Cam/good").value()).value();
  EXPECT_TRUE(validate_image(v.header(), v.data().size())) << "what was stored is consistent";
  EXPECT_EQ(v.header().format, PixelFormat::bgr8);
  std::string log = pb.log();
  for (const char *why :
       {"without a start-of-image marker", "more than the largest pool chunk",
        "stride 0 < width x 3", "stride 1 < width x 3", "labelled yuv422", "beyond the 2^55"})
    EXPECT_NE(log.find(why), std::string::npos) << why << " in\n" << log;
  EXPECT_TRUE(bb.set("Seq/x", 1.0)) << "and a local write still lands";
  EXPECT_EQ(bb.get("Seq/x")->seq, 1u);
}

// A peer whose samples Cyclone cannot deserialise (here: a type that shares Command's name but
// not its layout) is counted in Bridge/rejected and logged at most once a second; the bridge
// lives on and still answers a real command.
TEST(Bridge, UndeserialisableSamplesAreCountedAndLoggedOnce) {
  Fbd b;
  ASSERT_TRUE(b.ready());
  auto bb = b.attach("pc");
  BridgeProc pb(b.name(), {"--mirror", "*", "--allow-write", "*"});
  ASSERT_TRUE(eventually([&] { return bb.find("Bridge/rejected").ok(); }, 15s)) << pb.log();
  pid_t bad = spawn({bin("fb-bad-sample"), domain(),
                     std::string(FB_SOURCE_DIR) + "/daemon/bridge/loopback.xml", "20"});
  ASSERT_GT(bad, 0);
  EXPECT_TRUE(eventually([&] { return num(bb, "Bridge/rejected") >= 20; }, 20s)) << pb.log();
  kill(bad, SIGKILL);
  wait_exit(bad);
  std::string log = pb.log();
  EXPECT_NE(log.find("did not deserialise"), std::string::npos) << log;
  EXPECT_NE(log.find("fb_command"), std::string::npos) << "the line names the topic\n" << log;
  std::size_t lines = 0;
  for (std::size_t at = 0; (at = log.find("did not deserialise", at)) != log.npos; ++at)
    ++lines;
  EXPECT_LE(lines, 3u) << "twenty samples, at most one line a second\n" << log;
  ASSERT_TRUE(bb.set("Probe/x", 1.0));
  auto got = fbctl_remote(b.name(), {"get", "Probe/x"});
  EXPECT_EQ(got.rc, 0) << got.err << pb.log();
  EXPECT_NE(got.out.find('1'), std::string::npos) << got.out;
}

// [hardening] 3: the IDL is plain DDS. A Fast DDS 2.9 client, its types generated by fastddsgen
// 2.3 from followball.idl unchanged (the build runs fastddsgen), reads a state variable and sets
// one through the bridge.
TEST(Bridge, AFastDdsClientReadsAndSetsThroughTheBridge) {
#ifndef FB_HAVE_FASTDDS
  GTEST_SKIP() << "fastddsgen or libfastrtps-dev is not installed (scripts/test installs both)";
#else
  Fbd a;
  ASSERT_TRUE(a.ready());
  auto ba = a.attach("robot");
  ASSERT_TRUE(ba.set("Robot/name", std::string("nao")));
  ASSERT_TRUE(ba.set("Head/pan", 0.0));
  BridgeProc pa(a.name(), {"--publish", "*", "--subscribe", "Head/*", "--allow-write", "Head/*"});
  auto r = run_capture({bin("fb-fastdds-client"), "--domain", domain(), "--blackboard", a.name(),
                        "--read", "Robot/name", "--set", "Head/pan=0.25"},
                       60s);
  EXPECT_EQ(r.rc, 0) << r.out << r.err << pa.log();
  EXPECT_NE(r.out.find("read Robot/name = nao"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("reply 0 ok"), std::string::npos) << r.out;
  EXPECT_EQ(num(ba, "Head/pan"), 0.25);
  EXPECT_EQ(ba.get("Head/pan")->writer, "fb-bridge");
#endif
}

// A robot blackboard with W/x = 1 published by its bridge, and `fbctl --remote watch W/x` on it,
// its output in a file: the watch tests' start.
class RemoteWatch : public ::testing::Test {
protected:
  void SetUp() override {
    ASSERT_TRUE(a.ready());
    ASSERT_TRUE(ba.set("W/x", 1.0));
    pa = std::make_unique<BridgeProc>(a.name(), std::vector<std::string>{"--publish", "*"});
    // W/x is a stream (best effort, volatile) and already quiet: sent, and resent 100 ms later,
    // before the watch starts. The watch shows it all the same (it asks for the current values
    // first, as a local watch reads them); before, it showed nothing until the next write.
    ASSERT_TRUE(eventually([&] { return num(ba, "Bridge/published") >= 2; }, 15s));
    close(mkstemp(path));
    w = spawn({"/bin/sh", "-c",
               "exec " + bin("fbctl") + " --remote --loopback --domain " + domain() + " -b " +
                   a.name() + " watch W/x > " + path + " 2>&1"});
    // Watching once it printed the value the bridge published.
    ASSERT_TRUE(
        eventually([&] { return slurp_file(path).find("W/x = 1") != std::string::npos; }, 15s))
        << slurp_file(path);
  }
  void TearDown() override { unlink(path); }
  // Kills the bridge; the watch's exit status (-1: still running 10 s later) and its output.
  std::pair<int, std::string> kill_bridge() {
    pa->stop(SIGKILL);
    int st = wait_exit(w, 10s);
    return {st, slurp_file(path)};
  }
  Fbd a;
  Blackboard ba = a.attach("robot");
  std::unique_ptr<BridgeProc> pa;
  char path[32] = "/tmp/fbtest_watch_XXXXXX";
  pid_t w = -1;
};

// Each write is shown once: the bridge's resend of a quiet stream (100 ms after its last write)
// arrives too, and showed every value twice.
TEST_F(RemoteWatch, ShowsEachWriteOnce) {
  ASSERT_TRUE(ba.set("W/x", 2.0));
  ASSERT_TRUE(
      eventually([&] { return slurp_file(path).find("W/x = 2") != std::string::npos; }, 10s));
  // The resend has gone out once the bridge counted one more sample published; then a new
  // write, which arrives after it (one writer, in order).
  const double published = num(ba, "Bridge/published");
  ASSERT_TRUE(eventually([&] { return num(ba, "Bridge/published") > published; }, 10s));
  ASSERT_TRUE(ba.set("W/x", 3.0));
  ASSERT_TRUE(
      eventually([&] { return slurp_file(path).find("W/x = 3") != std::string::npos; }, 10s));
  std::string out = slurp_file(path);
  std::size_t n = 0;
  for (std::size_t at = 0; (at = out.find("W/x = 2", at)) != std::string::npos; ++at)
    ++n;
  EXPECT_EQ(n, 1u) << out;
}

// [hardening] fbctl --remote watch ends (exit 4, one line) when the bridge's liveliness is lost.
TEST_F(RemoteWatch, EndsWhenTheBridgeIsLost) {
  auto [st, err] = kill_bridge();
  ASSERT_NE(st, -1) << "still watching a lost bridge";
  EXPECT_EQ(exit_code(st), 4) << err;
  EXPECT_NE(err.find("is gone (its DDS liveliness was lost)"), std::string::npos) << err;
}

// [link] 4: another peer announcing a bridge for the same blackboard (an impostor) neither keeps
// a watch going after the real bridge died nor feeds it values: the watch follows the bridge that
// answered (it ended 4 with the real one gone; a lone impostor kept it running before).
TEST_F(RemoteWatch, FollowsTheBridgeThatAnsweredNotAnImpostor) {
  auto link = raw_link();
  ASSERT_TRUE(link) << link.message();
  dds_qos_t *qb = dds::qos_bridge(), *qs = dds::qos_state();
  dds_entity_t wb = dds_create_writer(link->participant, link->bridge, qb, nullptr);
  dds_entity_t wv = dds_create_writer(link->participant, link->state, qs, nullptr);
  dds_delete_qos(qb);
  dds_delete_qos(qs);
  fb_dds_Bridge f;
  std::memset(&f, 0, sizeof f);
  dds::put(f.origin, "impostor:1");
  dds::put(f.blackboard, a.name());
  ASSERT_EQ(dds_write(wb, &f), DDS_RETCODE_OK);
  fb_dds_Variable v;
  std::memset(&v, 0, sizeof v);
  dds::put(v.blackboard, a.name());
  dds::put(v.name, "W/x");
  dds::put(v.origin, "impostor:1");
  v.seq = 99;
  (void)dds::to_dds(Value{std::string("forged")}, v.value);
  ASSERT_EQ(dds_write(wv, &v), DDS_RETCODE_OK);
  auto [st, out] = kill_bridge();
  dds_delete(link->participant);
  ASSERT_NE(st, -1) << "an impostor kept the watch going: " << out;
  EXPECT_EQ(exit_code(st), 4) << out;
  EXPECT_EQ(out.find("forged"), std::string::npos) << "the impostor's value was shown: " << out;
}

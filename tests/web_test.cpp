// fb-web against a live lockstep FollowBall session (fbd, the five components, fb-sim --lockstep
// --realtime): its page in headless Chromium (Debian's, driven by puppeteer-core:
// tests/helpers/web_check.mjs) and its Foxglove endpoint through Foxglove's own client
// (@foxglove/ws-protocol: foxglove_check.mjs), both installed by the npm fixture; then hostile
// and slow clients on raw sockets, and bad invocations.
#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>

#include <cstring>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>

#include "fb/activation.hpp"
#include "launch_util.hpp"

using namespace fbtest;
using namespace fb;
using nlohmann::json;

namespace {

const std::string kNpm = FB_NPM_DIR;

// fb-web started with its stderr in a file; its ports from the line it prints when listening.
struct Web {
  Child c;
  std::string err_file = "/tmp/" + unique_name("web") + ".err";
  int port = 0, fox = 0;
  Web(const std::string &bb, std::vector<std::string> extra) {
    std::vector<std::string> argv{bin("fb-web"), "-b", bb, "--port", "0"};
    argv.insert(argv.end(), extra.begin(), extra.end());
    int fd = ::open(err_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    c = Child(argv, fd);
    ::close(fd);
    EXPECT_TRUE(eventually([&] {
      std::string e = slurp_file(err_file);
      auto at = e.find("http://127.0.0.1:");
      if (at == std::string::npos)
        return false;
      port = std::atoi(e.c_str() + at + 17);
      if (auto f = e.find("Foxglove ws://127.0.0.1:"); f != std::string::npos)
        fox = std::atoi(e.c_str() + f + 24);
      return port > 0;
    })) << slurp_file(err_file);
  }
  ~Web() { unlink(err_file.c_str()); }
  std::string url() const { return "http://127.0.0.1:" + std::to_string(port) + "/"; }
  std::string err() const { return slurp_file(err_file); }
};

// The lockstep FollowBall session, its simulator paced in real time.
struct Session {
  Fbd fbd{{"--clock", "external"}};
  Child comps, sim;
  Session() {
    EXPECT_TRUE(fbd.ready());
    comps = launch_followball(fbd);
    sim = Child({bin("fb-sim"), "-b", fbd.name(), "--lockstep", "--realtime", "--duration", "300"});
    auto bb = fbd.attach("probe");
    EXPECT_TRUE(eventually([&] {
      auto s = bb.get("BallPerception/ball");
      return s && s->seq > 5;
    }));
  }
};

json node(const std::string &script, const std::vector<std::string> &args, std::string *err) {
  std::vector<std::string> argv{FB_NODE, kNpm + "/" + script};
  argv.insert(argv.end(), args.begin(), args.end());
  auto r = run_capture(argv, std::chrono::milliseconds(90000));
  *err = "rc " + std::to_string(r.rc) + "\n" + r.out + "\n" + r.err;
  json j = json::parse(r.out, nullptr, false);
  return j.is_discarded() ? json() : j;
}

std::string fbctl_get(const std::string &bb, const std::string &name) {
  auto r = run_capture({bin("fbctl"), "-b", bb, "get", name});
  return r.out.substr(0, r.out.find('\n'));
}

double now_wall_ms() {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return double(ts.tv_sec) * 1e3 + double(ts.tv_nsec) / 1e6;
}

// A WebSocket client on a raw socket: hostile and slow clients that no library would be.
struct RawWs {
  int fd = -1;
  std::string got;
  explicit RawWs(int port) {
    fd = socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(std::uint16_t(port));
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    if (::connect(fd, reinterpret_cast<sockaddr *>(&a), sizeof a) != 0)
      ::close(fd), fd = -1;
  }
  ~RawWs() {
    if (fd >= 0)
      ::close(fd);
  }
  bool send_all(const std::string &s) const {
    return fd >= 0 && ::send(fd, s.data(), s.size(), MSG_NOSIGNAL) == ssize_t(s.size());
  }
  // The server's answer to an upgrade request on path with extra header lines.
  std::string handshake(int port, const std::string &path, const std::string &extra) {
    send_all("GET " + path + " HTTP/1.1\r\nHost: 127.0.0.1:" + std::to_string(port) +
             "\r\nUpgrade: websocket\r\nConnection: Upgrade\r\nSec-WebSocket-Key: "
             "dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n" +
             extra + "\r\n");
    read_until("\r\n\r\n", std::chrono::milliseconds(5000));
    auto end = got.find("\r\n\r\n");
    std::string head = got.substr(0, end);
    got.erase(0, end == std::string::npos ? got.size() : end + 4);
    return head;
  }
  // A masked text frame (clients must mask).
  bool send_text(const std::string &p) const {
    std::string f(1, char(0x81));
    if (p.size() < 126) {
      f += char(0x80 | p.size());
    } else if (p.size() < 65536) {
      f += char(0x80 | 126);
      f += char(p.size() >> 8), f += char(p.size() & 0xff);
    } else {
      f += char(0x80 | 127);
      for (int i = 7; i >= 0; --i)
        f += char((std::uint64_t(p.size()) >> (8 * i)) & 0xff);
    }
    const char mask[4] = {0x12, 0x34, 0x56, 0x78};
    f.append(mask, 4);
    for (std::size_t i = 0; i < p.size(); ++i)
      f += char(p[i] ^ mask[i % 4]);
    return send_all(f);
  }
  // Reads until needle is in what was received; false at the deadline or when the server closed.
  bool read_until(const std::string &needle, std::chrono::milliseconds limit) {
    auto end = std::chrono::steady_clock::now() + limit;
    while (got.find(needle) == std::string::npos) {
      int left = int(std::chrono::duration_cast<std::chrono::milliseconds>(
                         end - std::chrono::steady_clock::now())
                         .count());
      pollfd p{fd, POLLIN, 0};
      if (left <= 0 || poll(&p, 1, left) <= 0)
        return false;
      char b[65536];
      ssize_t n = recv(fd, b, sizeof b, 0);
      if (n <= 0)
        return false;
      got.append(b, std::size_t(n));
    }
    return true;
  }
  // True once the server closed the connection (EOF) within limit.
  bool closed(std::chrono::milliseconds limit) {
    auto end = std::chrono::steady_clock::now() + limit;
    while (std::chrono::steady_clock::now() < end) {
      pollfd p{fd, POLLIN, 0};
      if (poll(&p, 1, 100) > 0) {
        char b[65536];
        if (recv(fd, b, sizeof b, 0) <= 0)
          return true;
      }
    }
    return false;
  }
};

std::string http_get(int port, const std::string &what) {
  RawWs s(port);
  s.send_all(what + " HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n");
  s.read_until("\r\n\r\n", std::chrono::milliseconds(5000));
  s.closed(std::chrono::milliseconds(2000)); // the body
  return s.got;
}

// A number from /proc/PID/status ("VmRSS:" in kB, "Threads:"); -1 if it is not there.
long proc_status(pid_t pid, const std::string &key) {
  std::ifstream f("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(f, line))
    if (line.rfind(key, 0) == 0)
      return std::atol(line.c_str() + key.size());
  return -1;
}
long rss_kb(pid_t pid) {
  return proc_status(pid, "VmRSS:");
}

} // namespace

// The issue's browser test: the page loads, the tree shows FollowBall active with its children,
// the camera panel a frame with the percept drawn, the plot of BallPerception/x points, and a
// parameter changed through the page's controls is what `fbctl get` reads. The page also measures
// write -> receipt of a probe variable this test writes with the wall time (bench rows).
TEST(FbWeb, ThePageShowsTheLiveSessionAndSteersWhatAllowWriteNames) {
  Session s;
  Web web(s.fbd.name(), {"--allow-write", "modulate:Head"});
  ASSERT_GT(web.port, 0);
  std::atomic<bool> stop{false};
  std::thread probe([&] {
    auto bb = s.fbd.attach("probe-writer");
    auto h = bb.declare("web/probe", Type::float64);
    while (!stop && h) {
      (void)bb.write(*h, now_wall_ms());
      std::this_thread::sleep_for(std::chrono::milliseconds(20)); // a 50 Hz writer, not a sync
    }
  });
  std::string shot = std::string(FB_BUILD_DIR) + "/web_monitor.png", err;
  json r = node("web_check.mjs",
                {web.url(), "--shot", shot, "--modulate", "Head:kp_pan=2.5", "--probe", "web/probe",
                 "--seconds", "4", "--log", "FollowBall: active"},
                &err);
  stop = true;
  probe.join();
  ASSERT_TRUE(r.is_object()) << err << web.err();
  ASSERT_FALSE(r.contains("failed")) << r.dump(1) << web.err();
  std::string tree = r["tree"];
  EXPECT_NE(tree.find("└─ FollowBall [active"), std::string::npos) << tree;
  EXPECT_NE(tree.find("   └─ BallPerception [active"), std::string::npos) << tree;
  EXPECT_NE(tree.find("   └─ Head [active"), std::string::npos) << tree;
  EXPECT_GE(r["frames"].get<int>(), 1);
  EXPECT_EQ(r["frame"]["width"], 640);
  EXPECT_TRUE(r["overlay"]["seen"].get<bool>()) << r["percept_text"];
  EXPECT_GE(r["plot_points"].get<int>(), 5);
  // fb-web's history: the plot starts before the page was opened (fb-web read it earlier).
  EXPECT_GT(r["plot_history"].get<int>(), 0) << r;
  EXPECT_GT(r["history_ms"].get<double>(), 0) << r;
  EXPECT_EQ(r["page_errors"].size(), 0u) << r["page_errors"];
  // The log console: a component's line, with its level and writer, from the blackboard's log.
  EXPECT_NE(r.value("console", "").find("INFO  FollowBall: active"), std::string::npos) << r;
  EXPECT_TRUE(r["reply"]["ok"].get<bool>()) << r["reply"];
  EXPECT_EQ(fbctl_get(s.fbd.name(), "Head/param/kp_pan"), "2.5");
  // The statistics `fbctl ps` lacked in lockstep: CPU and the wall-clock jitter of the steps.
  for (auto &c : r["components"])
    if (c["name"] == "BallPerception") {
      EXPECT_GT(c["stats"]["cpu_pct"].get<double>(), 0) << c;
      EXPECT_GT(c["stats"]["jitter_us_p99"].get<double>(), 0) << c;
    }
  auto ps = run_capture({bin("fbctl"), "-b", s.fbd.name(), "ps"});
  std::string line = ps.out.substr(ps.out.find("\nBallPerception"));
  line = line.substr(1, line.find('\n', 1));
  EXPECT_EQ(line.find("nan"), std::string::npos) << ps.out;
  EXPECT_EQ(line.find(" 0.0u "), std::string::npos) << ps.out;
  std::string png = slurp_file(shot);
  EXPECT_GT(png.size(), 20000u);
  EXPECT_EQ(png.substr(1, 3), "PNG");
  ASSERT_GE(r["latency"]["n"].get<int>(), 50) << r["latency"];
  std::ofstream(std::string(FB_BUILD_DIR) + "/web_latency.json") << r["latency"].dump() << "\n";
  EXPECT_EQ(exit_code(web.c.stop(SIGINT)), 0) << web.err();
}

TEST(FbWeb, ReadOnlyByDefaultTheSameChangesAreRefusedAndNothingChanges) {
  Session s;
  Web web(s.fbd.name(), {"--foxglove-port", "0"});
  ASSERT_GT(web.fox, 0) << web.err();
  std::string err;
  json r = node("web_check.mjs", {web.url(), "--modulate", "Head:kp_pan=2.5"}, &err);
  ASSERT_TRUE(r.is_object()) << err;
  ASSERT_FALSE(r.contains("failed")) << r.dump(1) << web.err();
  EXPECT_FALSE(r["reply"]["ok"].get<bool>());
  EXPECT_EQ(r["reply"]["code"], 3);
  EXPECT_NE(r["reply"]["message"].get<std::string>().find("does not allow 'modulate:Head' "
                                                          "(--allow-write)"),
            std::string::npos)
      << r["reply"];
  EXPECT_NE(r["log"].get<std::string>().find("refused (3)"), std::string::npos) << r["log"];
  json f = node("foxglove_check.mjs",
                {"ws://127.0.0.1:" + std::to_string(web.fox), "BallPerception/x", "--publish",
                 "Head/param/kp_tilt={\"value\":3}", "--statuses", "1"},
                &err);
  ASSERT_TRUE(f.is_object()) << err;
  EXPECT_EQ(f["capabilities"].size(), 0u) << "read-only: no client publishing, no services";
  EXPECT_NE(f["statuses"].dump().find("read-only"), std::string::npos) << f["statuses"];
  EXPECT_EQ(fbctl_get(s.fbd.name(), "Head/param/kp_pan"), "2");
  EXPECT_EQ(fbctl_get(s.fbd.name(), "Head/param/kp_tilt"), "1.5");
}

// [daily-use] 8: a layout made on a recording works live. A recording of the session and the
// live endpoint on it offer the same channels (sys/ aside, which fb-record leaves out by
// default), each with the same schema, and every one of them sends live (the registry, the log,
// sim/robot/pose and sim/ball/pose for the 3D panel included), on the epoch clock.
TEST(FbWeb, TheLiveEndpointOffersTheChannelsOfARecording) {
  Session s;
  std::string file = "/tmp/" + unique_name("parity") + ".mcap", err;
  auto rec = run_capture({bin("fb-record"), "-b", s.fbd.name(), "-o", file, "--duration", "2"},
                         std::chrono::milliseconds(60000));
  ASSERT_EQ(rec.rc, 0) << rec.err;
  auto read = run_capture({FB_NODE, kNpm + "/mcap_check.mjs", file});
  unlink(file.c_str());
  json ref = json::parse(read.out, nullptr, false);
  ASSERT_TRUE(ref.is_object()) << read.err;
  std::map<std::string, std::string> recorded, live;
  std::vector<std::string> args;
  for (auto &[topic, sch] : ref["indexed"]["schemas"].items()) {
    recorded[topic] = sch["schema"];
    if (ref["indexed"]["counts"].value(topic, 0) > 0) // written while it recorded
      args.push_back(topic);
  }
  for (const char *t :
       {"fb/registry", "fb/log", "sim/robot/pose", "sim/ball/pose", "fb/scene", "fb/tf"})
    EXPECT_TRUE(recorded.count(t)) << t << " recorded";
  Web web(s.fbd.name(), {"--foxglove-port", "0"});
  ASSERT_GT(web.fox, 0) << web.err();
  args.insert(args.begin(), {"ws://127.0.0.1:" + std::to_string(web.fox), "--min", "1"});
  json f = node("foxglove_check.mjs", args, &err);
  ASSERT_TRUE(f.is_object()) << err;
  for (auto &[topic, sch] : f["advertised"].items())
    if (topic.rfind("sys/", 0) != 0)
      live[topic] = sch;
  EXPECT_EQ(live, recorded);
  for (std::size_t i = 3; i < args.size(); ++i)
    EXPECT_TRUE(f["topics"].contains(args[i]) && f["topics"][args[i]]["count"] >= 1)
        << args[i] << " sent nothing live";
  auto &pose = f["topics"]["sim/robot/pose"]["last"];
  EXPECT_EQ(pose["frame_id"], "field") << pose;
  EXPECT_TRUE(f["topics"]["fb/registry"]["last"]["components"].is_array());
  // The 3D scene: the field, the robot and the ball as entities, the robot's frame.
  std::set<std::string> ids;
  for (auto &e : f["topics"]["fb/scene"]["last"]["entities"])
    ids.insert(e["id"].get<std::string>());
  EXPECT_EQ(ids, (std::set<std::string>{"field", "robot", "ball"})) << f["topics"]["fb/scene"];
  EXPECT_EQ(f["topics"]["fb/tf"]["last"]["child_frame_id"], "robot");
  EXPECT_GT(f["topics"]["fb/tf"]["last"]["timestamp"]["sec"].get<std::int64_t>(), 1'600'000'000);
}

TEST(FbWeb, AFoxgloveClientGetsTheCameraAndAVariableAndSteersWhatIsAllowed) {
  Session s;
  Web web(s.fbd.name(), {"--foxglove-port", "0", "--allow-write", "Head/param/kp_tilt",
                         "--allow-write", "modulate:Head"});
  ASSERT_GT(web.fox, 0) << web.err();
  std::string err;
  json f = node("foxglove_check.mjs",
                {"ws://127.0.0.1:" + std::to_string(web.fox), "Camera/image", "BallPerception/x",
                 "fb/log", "--publish", "Head/param/kp_tilt={\"value\":2.5}", "--publish",
                 "FollowBall/param/stop_dist={\"value\":0.3}", "--statuses", "1", "--steer",
                 R"({"verb":"modulate","component":"Head","params":{"kp_pan":4}})"},
                &err);
  ASSERT_TRUE(f.is_object()) << err;
  EXPECT_EQ(f["subprotocol"], "foxglove.websocket.v1");
  EXPECT_EQ(f["capabilities"], json({"clientPublish", "services"}));
  auto &cam = f["topics"]["Camera/image"];
  EXPECT_GE(cam["count"].get<int>(), 3) << f.dump(1);
  EXPECT_EQ(cam["schema"], "foxglove.CompressedImage");
  EXPECT_TRUE(cam["last"]["jpeg"].get<bool>()) << cam;
  auto &x = f["topics"]["BallPerception/x"];
  EXPECT_GE(x["count"].get<int>(), 3);
  EXPECT_EQ(x["schema"], "fb.Float64");
  EXPECT_TRUE(x["last"]["value"].is_number()) << x;
  EXPECT_EQ(x["last"]["writer"], "BallPerception");
  // The blackboard's log as foxglove.Log (the kept lines on subscription: fbd's, the components').
  auto &lg = f["topics"]["fb/log"];
  EXPECT_GE(lg["count"].get<int>(), 3) << f.dump(1);
  EXPECT_EQ(lg["schema"], "foxglove.Log");
  EXPECT_TRUE(lg["last"]["level"].is_number_integer()) << lg;
  EXPECT_TRUE(lg["last"]["message"].is_string()) << lg;
  EXPECT_GT(lg["last"]["timestamp"]["sec"].get<std::int64_t>(), 1'600'000'000) << "epoch time";
  ASSERT_EQ(f["steer"].size(), 1u) << f.dump(1);
  EXPECT_TRUE(f["steer"][0]["ok"].get<bool>()) << f["steer"];
  EXPECT_NE(f["statuses"].dump().find("does not allow 'FollowBall/param/stop_dist'"),
            std::string::npos)
      << f["statuses"];
  EXPECT_TRUE(eventually([&] { return fbctl_get(s.fbd.name(), "Head/param/kp_tilt") == "2.5"; }));
  EXPECT_EQ(fbctl_get(s.fbd.name(), "Head/param/kp_pan"), "4");
  EXPECT_EQ(fbctl_get(s.fbd.name(), "FollowBall/param/stop_dist"), "0.22");
}

// Cross-site pages, garbage, oversized messages and wrong paths are refused; the server lives on.
TEST(FbWeb, HostileClientsAreRefusedAndTheServerLivesOn) {
  Fbd fbd;
  ASSERT_TRUE(fbd.ready());
  Web web(fbd.name(), {"--foxglove-port", "0", "--allow-write", "*"});
  ASSERT_GT(web.port, 0);
  {
    RawWs evil(web.port);
    std::string head = evil.handshake(web.port, "/ws", "Origin: http://evil.example\r\n");
    EXPECT_EQ(head.rfind("HTTP/1.1 403", 0), 0u) << head;
  }
  EXPECT_NE(web.err().find("origin 'http://evil.example' is not this server"), std::string::npos);
  {
    // DNS rebinding: a site's own name resolving to this machine, Origin and Host agreeing.
    RawWs rebound(web.port);
    rebound.send_all("GET /ws HTTP/1.1\r\nHost: evil.example:" + std::to_string(web.port) +
                     "\r\nUpgrade: websocket\r\nConnection: Upgrade\r\nSec-WebSocket-Key: "
                     "dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\nOrigin: "
                     "http://evil.example:" +
                     std::to_string(web.port) + "\r\n\r\n");
    ASSERT_TRUE(rebound.read_until("\r\n\r\n", std::chrono::milliseconds(5000)));
    EXPECT_EQ(rebound.got.rfind("HTTP/1.1 403", 0), 0u) << rebound.got;
    RawWs page(web.port);
    page.send_all("GET / HTTP/1.1\r\nHost: evil.example\r\nConnection: close\r\n\r\n");
    ASSERT_TRUE(page.read_until("\r\n\r\n", std::chrono::milliseconds(5000)));
    EXPECT_EQ(page.got.rfind("HTTP/1.1 403", 0), 0u) << page.got;
  }
  {
    RawWs fox(web.fox); // no foxglove.websocket.v1 subprotocol
    EXPECT_EQ(fox.handshake(web.fox, "/", "").rfind("HTTP/1.1 403", 0), 0u);
  }
  {
    RawWs wrong(web.port);
    EXPECT_EQ(wrong.handshake(web.port, "/other", "").rfind("HTTP/1.1 403", 0), 0u);
  }
  {
    RawWs ws(web.port);
    std::string head = ws.handshake(
        web.port, "/ws", "Origin: http://127.0.0.1:" + std::to_string(web.port) + "\r\n");
    ASSERT_EQ(head.rfind("HTTP/1.1 101", 0), 0u) << head;
    ASSERT_TRUE(ws.send_text("{not json"));
    EXPECT_TRUE(ws.read_until("expected a JSON object", std::chrono::milliseconds(5000)));
    ASSERT_TRUE(ws.send_text(R"({"type":"command","id":9,"verb":"modulate","component":7})"));
    EXPECT_TRUE(ws.read_until(R"("id":9,"message":"bad command)", std::chrono::milliseconds(5000)))
        << ws.got;
    ASSERT_TRUE(ws.send_text(R"({"type":"command","id":10,"verb":"set","name":"sys/clock_ns",)"
                             R"("value":1})"));
    EXPECT_TRUE(ws.read_until(R"("id":10,"message":"'sys/clock_ns' belongs to fbd)",
                              std::chrono::milliseconds(5000)))
        << ws.got;
    ASSERT_TRUE(ws.send_text(std::string(200000, 'x'))); // beyond the 64 KiB a message may be
    EXPECT_TRUE(ws.closed(std::chrono::milliseconds(5000)));
  }
  EXPECT_EQ(http_get(web.port, "GET /nope").rfind("HTTP/1.1 404", 0), 0u);
  EXPECT_EQ(http_get(web.port, "POST /").rfind("HTTP/1.1 405", 0), 0u);
  std::string page = http_get(web.port, "GET /");
  EXPECT_EQ(page.rfind("HTTP/1.1 200", 0), 0u);
  EXPECT_NE(page.find("<title>fb-web</title>"), std::string::npos);
  EXPECT_EQ(kill(web.c.pid, 0), 0) << "fb-web lives on";
}

// A client that stops reading is skipped while its socket is full (it later gets the newest
// values, never a backlog): fb-web's memory stays bounded and another client keeps up.
TEST(FbWeb, AClientThatStopsReadingHoldsUpNoOneElse) {
  Fbd fbd;
  ASSERT_TRUE(fbd.ready());
  // Under AddressSanitizer freed memory waits in a quarantine (256 MB) before reuse, which would
  // be counted as fb-web's: its RSS is only fb-web's own without one.
  std::string asan = getenv("ASAN_OPTIONS") ? getenv("ASAN_OPTIONS") : "";
  setenv("ASAN_OPTIONS", (asan + (asan.empty() ? "" : ":") + "quarantine_size_mb=0").c_str(), 1);
  Web web(fbd.name(), {});
  setenv("ASAN_OPTIONS", asan.c_str(), 1);
  auto bb = fbd.attach("writer");
  std::vector<Handle> hs; // 800 strings of 255 bytes: ~250 kB of JSON per update
  for (int i = 0; i < 800; ++i) {
    auto h = bb.declare("Load/s" + std::to_string(i), Type::string);
    ASSERT_TRUE(h.ok());
    hs.push_back(*h);
  }
  RawWs slow(web.port), fast(web.port);
  int rcv = 4096;
  setsockopt(slow.fd, SOL_SOCKET, SO_RCVBUF, &rcv, sizeof rcv);
  ASSERT_EQ(slow.handshake(web.port, "/ws", "").rfind("HTTP/1.1 101", 0), 0u);
  ASSERT_EQ(fast.handshake(web.port, "/ws", "").rfind("HTTP/1.1 101", 0), 0u);
  std::atomic<bool> caught_up{false};
  std::thread reader([&] { // the other client reads all along
    caught_up = fast.read_until("the last one", std::chrono::milliseconds(20000));
  });
  std::string text(kMaxStringLen, 'a');
  std::int64_t last = 0;
  long before = 0;
  auto t0 = std::chrono::steady_clock::now();
  // As fast as it goes for 6 s; fb-web's memory is measured from 2 s on, when its table and
  // buffers are full: what grows after that is a backlog.
  while (std::chrono::steady_clock::now() < t0 + std::chrono::seconds(6)) {
    text[0] = char('a' + (++last % 26));
    ASSERT_TRUE(bb.write(hs[std::size_t(last) % hs.size()], text));
    if (!before && std::chrono::steady_clock::now() > t0 + std::chrono::seconds(2))
      before = rss_kb(web.c.pid);
  }
  ASSERT_TRUE(bb.write(hs[0], std::string("the last one")));
  reader.join();
  EXPECT_TRUE(caught_up);
  long after = rss_kb(web.c.pid);
  EXPECT_LT(after - before, 8 * 1024) << "kB: a stalled client must not make fb-web buffer";
  EXPECT_GT(last, 100);
}

TEST(FbWeb, BadInvocationsAreOneLineWithTheirExitCode) {
  auto r = run_capture({bin("fb-web"), "-b", unique_name("none"), "--port", "0"});
  EXPECT_EQ(r.rc, 4);
  EXPECT_NE(r.err.find("fb-web: "), std::string::npos);
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  r = run_capture({bin("fb-web"), "--port", "70000"});
  EXPECT_EQ(r.rc, 1);
  EXPECT_NE(r.err.find("--port"), std::string::npos) << r.err;
  Fbd fbd;
  ASSERT_TRUE(fbd.ready());
  r = run_capture({bin("fb-web"), "-b", fbd.name(), "--bind", "not-an-address"});
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.err.find("bad --bind address 'not-an-address'"), std::string::npos) << r.err;
  Web first(fbd.name(), {});
  r = run_capture({bin("fb-web"), "-b", fbd.name(), "--port", std::to_string(first.port)});
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.err.find("cannot listen on 127.0.0.1:" + std::to_string(first.port)),
            std::string::npos)
      << r.err;
  // fbd dies under it: one line, and it waits for the next fbd of the name ([daily-use] 7) on
  // the same port, where the page (which retries) finds it again; a signal still ends it.
  const std::string name = fbd.name();
  ASSERT_EQ(fbd.stop(SIGKILL) != 0, true);
  remove_segment(name);
  EXPECT_TRUE(eventually([&] {
    return first.err().find("waiting for an fbd of '" + name + "'") != std::string::npos;
  })) << first.err();
  EXPECT_NE(first.err().find("is gone"), std::string::npos) << first.err();
  Fbd again({}, name);
  ASSERT_TRUE(again.ready());
  EXPECT_TRUE(eventually([&] { return first.err().find("is back") != std::string::npos; },
                         std::chrono::seconds(5)))
      << first.err();
  EXPECT_TRUE(
      eventually([&] { return http_get(first.port, "GET /").rfind("HTTP/1.1 200", 0) == 0; },
                 std::chrono::seconds(5)))
      << "the page on the same port: " << first.err();
  EXPECT_EQ(exit_code(first.c.stop(SIGTERM)), 0) << first.err();
}

TEST(Fbctl, WebRunsFbWebOnItsBlackboard) {
  Fbd fbd;
  ASSERT_TRUE(fbd.ready());
  std::string err_file = "/tmp/" + unique_name("fbctlweb") + ".err";
  int fd = ::open(err_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  Child c({bin("fbctl"), "-b", fbd.name(), "web", "--port", "0"}, fd);
  ::close(fd);
  EXPECT_TRUE(eventually([&] {
    return slurp_file(err_file).find("on blackboard '" + fbd.name() + "'") != std::string::npos;
  })) << slurp_file(err_file);
  EXPECT_EQ(exit_code(c.stop(SIGINT)), 0) << "fbctl became fb-web: its signal, its exit";
  unlink(err_file.c_str());
}

// Variables declared and removed round after round: each round's reader threads are reused, so
// fb-web's threads stay those of the most variables it followed at once.
TEST(FbWeb, VariablesThatComeAndGoLeaveNoThreadsBehind) {
  Fbd fbd;
  ASSERT_TRUE(fbd.ready());
  Web web(fbd.name(), {});
  auto bb = fbd.attach("churn");
  RawWs ws(web.port);
  ASSERT_EQ(ws.handshake(web.port, "/ws", "").rfind("HTTP/1.1 101", 0), 0u);
  long most = 0;
  for (int round = 0; round < 6; ++round) {
    std::string last = "Churn/r" + std::to_string(round) + "_299";
    for (int i = 0; i < 300; ++i)
      ASSERT_TRUE(bb.set("Churn/r" + std::to_string(round) + "_" + std::to_string(i), 1.0 * i));
    ASSERT_TRUE(ws.read_until("\"n\":\"" + last + "\",\"ty\":\"double\",\"m\":{",
                              std::chrono::milliseconds(10000)));
    most = std::max(most, proc_status(web.c.pid, "Threads:"));
    for (int i = 0; i < 300; ++i)
      ASSERT_TRUE(bb.remove("Churn/r" + std::to_string(round) + "_" + std::to_string(i)));
    ASSERT_TRUE(ws.read_until("\"n\":\"" + last + "\",\"ty\":\"double\",\"gone\":true",
                              std::chrono::milliseconds(10000)));
    ws.got.clear();
  }
  EXPECT_LE(proc_status(web.c.pid, "Threads:"), most)
      << "1800 variables came and went, 300 at a time";
  EXPECT_LE(most, 12) << "its own 5 or so and 3 readers of 128 for 300 variables";
}

namespace {

// fbd with one registered stub component, Stub (its parameter gain in [0, 10], default 1).
struct StubSession {
  Fbd fbd;
  Child stub;
  StubSession() {
    EXPECT_TRUE(fbd.ready());
    stub = Child({bin("fb-stub-component"), "-b", fbd.name(), "--name", "Stub"});
    auto bb = fbd.attach("probe");
    EXPECT_TRUE(eventually([&] { return component(bb, "Stub").ok(); }));
  }
  double gain() {
    auto bb = fbd.attach("probe");
    auto s = bb.get("Stub/param/gain");
    return s && s->seq ? std::get<double>(s->value) : 1.0;
  }
};

} // namespace

// [guard] 1: a page of another origin, open in the operator's browser, reaches neither of fb-web's
// sockets (the Foxglove one accepted any Origin): both are refused and nothing is steered.
TEST(FbWeb, APageOfAnotherOriginReachesNeitherSocket) {
  StubSession s;
  Web web(s.fbd.name(), {"--foxglove-port", "0", "--allow-write", "*"});
  ASSERT_GT(web.fox, 0);
  std::string err;
  json r = node("web_attack.mjs", {"cross-origin", web.url(), std::to_string(web.fox)}, &err);
  ASSERT_TRUE(r.is_object()) << err;
  EXPECT_EQ(r["page"], "refused") << r.dump();
  EXPECT_EQ(r["fox"], "refused") << r.dump();
  EXPECT_EQ(s.gain(), 1.0) << "nothing was steered";
  EXPECT_NE(web.err().find("origin '" + r["attacker"].get<std::string>().substr(0, 21)),
            std::string::npos)
      << web.err();
  // The page's own origin, and one named by --allow-origin, may open the Foxglove socket.
  Web named(s.fbd.name(), {"--foxglove-port", "0", "--allow-origin", "https://app.foxglove.dev"});
  for (std::string origin : {"http://127.0.0.1:" + std::to_string(named.port),
                             std::string("https://app.foxglove.dev")}) {
    RawWs fox(named.fox);
    std::string head = fox.handshake(named.fox, "/",
                                     "Origin: " + origin +
                                         "\r\nSec-WebSocket-Protocol: foxglove.websocket.v1\r\n");
    EXPECT_EQ(head.rfind("HTTP/1.1 101", 0), 0u) << origin << ": " << head;
  }
}

// [guard] 2: a process that holds nothing rewrites a component's contract with markup; the page
// shows it as text, and no script it carries runs (text nodes, and the CSP allows no inline one).
TEST(FbWeb, AHostileContractIsShownAsTextAndRunsNothing) {
  StubSession s;
  Web web(s.fbd.name(), {"--allow-write", "*"});
  const std::string evil = "<img src=x onerror=\"window.__pwned=1\">";
  json contract = {{"doc", evil},
                   {"inputs", {{{"name", evil}, {"type", evil}, {"doc", evil}, {"min", evil}}}},
                   {"outputs", json::array()}};
  std::string text = contract.dump();
  {
    auto bb = s.fbd.attach("intruder");
    auto h = bb.find("Stub/contract");
    ASSERT_TRUE(h);
    auto loan = bb.loan(*h, text.size());
    ASSERT_TRUE(loan);
    std::memcpy(loan->data().data(), text.data(), text.size());
    loan->header().size = std::uint32_t(text.size());
    ASSERT_TRUE(bb.publish(std::move(*loan)));
  }
  std::string err;
  json r = node("web_attack.mjs", {"xss", web.url(), "Stub"}, &err);
  ASSERT_TRUE(r.is_object()) << err;
  EXPECT_EQ(r["pwned"], 0) << r.dump();
  EXPECT_EQ(r["images"], 0) << "no element was made of the contract's text";
  EXPECT_NE(r["contract_text"].get<std::string>().find(evil), std::string::npos) << r.dump();
  std::string page = http_get(web.port, "GET /");
  EXPECT_NE(page.find("Content-Security-Policy: default-src 'none'; script-src 'self'"),
            std::string::npos)
      << page.substr(0, 600);
  EXPECT_EQ(page.find("<script>"), std::string::npos) << "no inline script";
}

// Bound beyond loopback, steering needs the token fb-web prints; without it a client reads only.
TEST(FbWeb, BeyondLoopbackSteeringNeedsThePrintedToken) {
  StubSession s;
  std::string err_file = "/tmp/" + unique_name("webtok") + ".err";
  int fd = ::open(err_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  Child c({bin("fb-web"), "-b", s.fbd.name(), "--port", "0", "--bind", "0.0.0.0", "--allow-write",
           "modulate:Stub"},
          fd);
  ::close(fd);
  std::string token;
  int port = 0;
  ASSERT_TRUE(eventually([&] {
    std::string e = slurp_file(err_file);
    auto at = e.find("http://0.0.0.0:"), t = e.find("/?token=");
    if (at == std::string::npos || t == std::string::npos)
      return false;
    port = std::atoi(e.c_str() + at + 15);
    token = e.substr(t + 8, 32);
    return true;
  })) << slurp_file(err_file);
  EXPECT_EQ(token.find_first_not_of("0123456789abcdef"), std::string::npos) << token;
  const std::string cmd =
      R"({"type":"command","id":5,"verb":"modulate","component":"Stub","params":{"gain":3}})";
  for (std::string path : {std::string("/ws"), "/ws?token=" + std::string(32, '0')}) {
    RawWs ws(port);
    ASSERT_EQ(ws.handshake(port, path, "").rfind("HTTP/1.1 101", 0), 0u);
    ASSERT_TRUE(ws.send_text(cmd));
    EXPECT_TRUE(ws.read_until(R"("id":5)", std::chrono::milliseconds(5000)));
    EXPECT_NE(ws.got.find(R"("ok":false)"), std::string::npos) << path << ": " << ws.got;
  }
  EXPECT_EQ(s.gain(), 1.0);
  RawWs ws(port);
  ASSERT_EQ(ws.handshake(port, "/ws?token=" + token, "").rfind("HTTP/1.1 101", 0), 0u);
  ASSERT_TRUE(ws.send_text(cmd));
  EXPECT_TRUE(ws.read_until(R"("id":5)", std::chrono::milliseconds(5000)));
  EXPECT_NE(ws.got.find(R"("ok":true)"), std::string::npos) << ws.got;
  EXPECT_TRUE(eventually([&] { return s.gain() == 3.0; }));
  unlink(err_file.c_str());
}

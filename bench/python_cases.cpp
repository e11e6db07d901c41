// The Python package beside C++ in one run (bench/peers/python_peer.py is the Python side):
// get/set by name per call, a subscriber's wake-up round trip with a Python echo and with a C++
// one, and BallPerception's per-frame work in Python (examples/python/) and in C++.
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>

#include "bench.hpp"
#include "fb/nao/camera.hpp"
#include "render.hpp"

namespace fbbench {

namespace {

const std::string kPeer = std::string(FB_SOURCE_DIR) + "/bench/peers/python_peer.py";

std::string python(const std::string &args) {
  return std::string("PYTHONPATH=") + FB_PYTHON_DIR + " " + FB_PYTHON + " " + kPeer + " " + args;
}

// The peer's JSON, or an empty object (its rows then have no samples) when it printed none: a
// failing peer is said once and never ends the whole run.
nlohmann::json run_json(const std::string &cmd) {
  auto j = nlohmann::json::parse(run_out(cmd), nullptr, false);
  if (j.is_discarded() || !j.is_object()) {
    std::fprintf(stderr, "fb-bench: the Python peer printed no JSON (its stderr above says why)\n");
    return nlohmann::json::object();
  }
  return j;
}

std::vector<double> doubles(const nlohmann::json &j) {
  std::vector<double> v;
  if (j.is_array())
    for (auto &x : j)
      v.push_back(x.get<double>());
  return v;
}

// The same calls as the Python side, from C++: by name, in batches.
std::vector<Stats> cpp_calls(const std::string &bb_name, int batches, int n) {
  auto bb = fb::Blackboard::attach(bb_name, "c++-bench").value();
  (void)bb.set("Cpp/x", 0.5);
  std::vector<double> get, set;
  for (int b = 0; b < batches + 2; ++b) {
    std::int64_t t0 = now_ns();
    for (int i = 0; i < n; ++i)
      (void)bb.get("Cpp/x");
    std::int64_t t1 = now_ns();
    for (int i = 0; i < n; ++i)
      (void)bb.set("Cpp/x", 0.25);
    std::int64_t t2 = now_ns();
    if (b >= 2)
      get.push_back(double(t1 - t0) / n), set.push_back(double(t2 - t1) / n);
  }
  std::string how = "by name, batches of " + std::to_string(n) + ", ns per call";
  return {summarize(get, "python_get", "c++", "ns", "Blackboard::get(name), " + how),
          summarize(set, "python_set", "c++", "ns", "Blackboard::set(name, 0.25), " + how)};
}

// A C++ pinger (as pingpong_8B's) with the Python echo.
Stats python_echo_rtt(const std::string &bb_name, int rounds, int warmup) {
  auto bb = fb::Blackboard::attach(bb_name, "pinger").value();
  auto ping = bb.declare("Ping/x", fb::Type::int64).value();
  auto pong = bb.declare("Pong/x", fb::Type::int64).value();
  auto ready = bb.declare("Echo/ready", fb::Type::boolean).value();
  auto sub = bb.subscribe(pong, {}).value();
  pid_t echo = fork();
  if (echo == 0) {
    pin(1);
    std::string cmd = python("echo " + bb_name + " " + std::to_string(rounds + warmup));
    execl("/bin/sh", "sh", "-c", cmd.c_str(), (char *)nullptr);
    _exit(127);
  }
  pin(0);
  (void)bb.wait_for_change("Echo/ready", 0, fb::after(std::chrono::seconds(30)));
  std::vector<double> rtt;
  auto r = bb.read(ready);
  bool ok = r && r->seq > 0;
  for (std::int64_t k = 1; ok && k <= rounds + warmup; ++k) {
    std::int64_t t0 = now_ns();
    (void)bb.write(ping, k);
    while (ok && bb.read_as<std::int64_t>(pong)->value != k)
      ok = sub.wait(fb::after(std::chrono::seconds(10))).value_or(false);
    if (k > warmup)
      rtt.push_back(double(now_ns() - t0) / 1000.0);
  }
  waitpid(echo, nullptr, 0);
  return summarize(rtt, "python_wakeup_rtt", "python-echo", "us",
                   "C++ pinger writes Ping/x; the Python echo's Subscription.wait() (GIL released) "
                   "wakes, bb.get, bb.set Pong/x; C++ wakes; " +
                       std::to_string(rounds) + " rounds after " + std::to_string(warmup));
}

// The rendered frame BallPerception's rows use, published as Camera/image.
void publish_frame(const std::string &bb_name) {
  auto bb = fb::Blackboard::attach(bb_name, "camera").value();
  auto h = bb.declare("Camera/image", fb::Type::blob).value();
  fb::nao::CameraModel cam = fb::nao::CameraModel::v3();
  auto loan = bb.loan(h, std::size_t(cam.width) * std::size_t(cam.height) * 3).value();
  cv::Mat img(cam.height, cam.width, CV_8UC3, loan.data().data());
  fb::sim::render(cam, fb::nao::camera_pose(0, 0, 0, 0, 0.3, false), fb::sim::Field{},
                  Eigen::Vector3d(1.5, 0.2, 0.0325), fb::sim::Look{}, 1, img);
  auto &hd = loan.header();
  hd.size = std::uint32_t(cam.width * cam.height * 3), hd.width = std::uint32_t(cam.width);
  hd.height = std::uint32_t(cam.height), hd.stride = std::uint32_t(cam.width * 3);
  hd.format = fb::PixelFormat::bgr8;
  (void)bb.publish(std::move(loan));
}

} // namespace

std::vector<Stats> python_cases(const std::string &bin_dir, bool quick) {
  FbdProc fbd(bin_dir, {"--pool", "1M:4"}, "_py");
  std::vector<Stats> out;
  int batches = quick ? 3 : 30, n = quick ? 1000 : 20000;
  auto j = run_json(
      python("calls " + fbd.name + " " + std::to_string(batches) + " " + std::to_string(n)));
  std::string how = "by name, batches of " + std::to_string(n) + ", ns per call";
  out.push_back(summarize(doubles(j["get"]), "python_get", "python", "ns", "bb.get(name), " + how));
  out.push_back(
      summarize(doubles(j["set"]), "python_set", "python", "ns", "bb.set(name, 0.25), " + how));
  for (auto &s : cpp_calls(fbd.name, batches, n))
    out.push_back(s);
  int rounds = quick ? 200 : 5000, warmup = quick ? 20 : 500;
  out.push_back(python_echo_rtt(fbd.name, rounds, warmup));
  Stats cpp = fb_pingpong(fbd.name, fb::WaitMode::block); // the C++ echo, same machine and run
  cpp.case_name = "python_wakeup_rtt", cpp.system = "c++-echo";
  out.push_back(cpp);
  publish_frame(fbd.name);
  int frames = quick ? 10 : 300;
  j = run_json(python("frames " + fbd.name + " " + std::to_string(frames)));
  out.push_back(summarize(doubles(j["ms"]), "ballperception_frame", "python", "ms",
                          "examples/python/ball_perception.py per frame, one core: zero-copy view "
                          "of Camera/image, noise and brightness floor, blobs on a "
                          "half-resolution grid (cvtColor, inRange, "
                          "connectedComponentsWithStats), the largest ones' boxes in full, "
                          "solidity, the ground gate; " +
                              std::to_string(frames) + " frames after 10"));
  return out;
}

} // namespace fbbench

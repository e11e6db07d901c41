// What a robot user feels: the latency from a camera frame's capture to the head command it
// causes, on the wall clock, with fb-sim in real time and the five components as processes.
// A frame's capture stamp (its blob header) -> BallPerception/ball naming that frame's seq -> the
// next HeadYaw/velocity write after that percept (Head reads the percept on its next step).
#include <algorithm>
#include <atomic>
#include <cstdio>
#include <functional>
#include <map>
#include <mutex>
#include <thread>

#include "bench.hpp"
#include "fb/activation.hpp"

namespace fbbench {

namespace {

struct Log {
  std::mutex mu;
  std::map<std::uint64_t, std::uint64_t> capture;                // frame seq -> capture_ns
  std::vector<std::pair<std::uint64_t, std::uint64_t>> percepts; // stamp, frame seq
  std::vector<std::uint64_t> head;                               // HeadYaw/velocity stamps
};

// Until stop: every write of var, handed to f with the GIL-free blackboard of this thread.
void follow(const std::string &bb_name, const std::string &var, std::atomic<bool> &stop,
            const std::function<void(fb::Blackboard &, fb::Handle)> &f) {
  auto bb = fb::Blackboard::attach(bb_name, "bench-latency");
  if (!bb)
    return;
  auto h = bb->declare(var, var == "Camera/image"          ? fb::Type::blob
                            : var == "BallPerception/ball" ? fb::Type::vector
                                                           : fb::Type::float64);
  if (!h)
    return;
  auto sub = bb->subscribe(*h, {});
  while (sub && !stop)
    if (sub->wait(fb::after(std::chrono::milliseconds(100))).value_or(false))
      f(*bb, *h);
}

} // namespace

std::vector<Stats> latency_cases(const std::string &bin_dir, bool quick) {
  FbdProc fbd(bin_dir, {}, "_lat");
  std::string toml = followball_launch_file("lat", false);
  Log log;
  std::atomic<bool> stop{false};
  std::thread cam([&] {
    follow(fbd.name, "Camera/image", stop, [&](fb::Blackboard &bb, fb::Handle h) {
      if (auto v = bb.view(h)) {
        std::lock_guard<std::mutex> g(log.mu);
        log.capture[v->seq()] = v->header().capture_ns;
      }
    });
  });
  std::thread per([&] {
    follow(fbd.name, "BallPerception/ball", stop, [&](fb::Blackboard &bb, fb::Handle h) {
      auto s = bb.read(h);
      const auto *v = s ? std::get_if<std::vector<double>>(&s->value) : nullptr;
      if (v && v->size() >= 5) {
        std::lock_guard<std::mutex> g(log.mu);
        log.percepts.emplace_back(s->stamp_ns, std::uint64_t((*v)[4]));
      }
    });
  });
  std::thread head([&] {
    follow(fbd.name, "HeadYaw/velocity", stop, [&](fb::Blackboard &bb, fb::Handle h) {
      if (auto s = bb.read(h)) {
        std::lock_guard<std::mutex> g(log.mu);
        log.head.push_back(s->stamp_ns);
      }
    });
  });
  Proc comps({bin_dir + "/fb-launch", toml, "--name", fbd.name, "--attach"});
  Proc sim({bin_dir + "/fb-sim", "-b", fbd.name, "--realtime", "--duration", "600"});
  std::this_thread::sleep_for(std::chrono::seconds(quick ? 3 : 20)); // the run itself
  stop = true;
  cam.join(), per.join(), head.join();
  std::remove(toml.c_str());
  std::vector<double> ms;
  for (auto [stamp, frame] : log.percepts) {
    auto c = log.capture.find(frame);
    auto next = std::upper_bound(log.head.begin(), log.head.end(), stamp);
    if (c != log.capture.end() && next != log.head.end())
      ms.push_back(double(*next - c->second) / 1e6);
  }
  return {summarize(ms, "camera_to_head_command", "fb", "ms",
                    "fb-sim --realtime on the wall clock (640x480 BGR at 30 Hz), the five "
                    "components as processes at Table I rates: a frame's capture stamp to the "
                    "first HeadYaw/velocity write after BallPerception's percept of it; " +
                        std::to_string(ms.size()) + " percepts")};
}

} // namespace fbbench

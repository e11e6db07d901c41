// Lockstep runs do not depend on machine load: its own executable, with a longer timeout than the
// rest (four whole scenarios with every core busy; slow under the sanitizers).
#include "fb_test_util.hpp"

#include <fstream>
#include <nlohmann/json.hpp>

using namespace fbtest;

// [faults] 6: lockstep does not depend on machine load. The same scenarios run twice with a CPU
// hog on every core give the same per-run JSON, every field but the wall-clock ones.
TEST(FbEval, IdenticalResultsUnderCpuLoad) {
  std::vector<pid_t> hogs;
  for (long i = 0; i < sysconf(_SC_NPROCESSORS_ONLN); ++i)
    hogs.push_back(fork_child([] {
      volatile unsigned long x = 0; // a CPU hog the optimiser cannot remove
      for (;;)
        x = x + 1;
      return 0;
    }));
  // A rolling ball under camera noise (a STOP near a moving target), and a turn then a walk.
  std::string scen = "/tmp/" + unique_name("det") + ".toml", scen2 = scen + "2.toml";
  std::ofstream(scen)
      << "robot = { theta = 0.8 }\nball = { x = 1.2, y = -0.3, vx = 0.0, vy = 0.25 }\n"
         "noise = 4\nseed = 9\n";
  std::ofstream(scen2) << "robot = { theta = -1.2 }\nball = { x = 1.0, y = 0.6 }\nseed = 4\n";
  auto run = [&] {
    std::string out = "/tmp/" + unique_name("det") + ".json";
    auto r = run_capture({bin("fb-eval"), "--scenario", scen, scen2, "--json", out},
                         std::chrono::milliseconds(240000));
    auto j = nlohmann::json::parse(slurp_file(out), nullptr, false);
    unlink(out.c_str());
    EXPECT_EQ(r.rc, 0) << r.err;
    if (!j.is_object())
      return nlohmann::json();
    j.erase("rtf_p50");
    for (auto &p : j["per_run"])
      p.erase("wall_s");
    return j;
  };
  auto a = run(), b = run();
  for (pid_t h : hogs)
    kill(h, SIGKILL);
  for (pid_t h : hogs)
    waitpid(h, nullptr, 0);
  unlink(scen.c_str());
  unlink(scen2.c_str());
  ASSERT_TRUE(a.is_object() && a["per_run"].size() == 2) << a.dump();
  EXPECT_EQ(a.dump(1), b.dump(1));
}

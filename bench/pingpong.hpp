// Cross-process ping-pong of an 8-byte value, timed by the pinger: the shared frame for every
// system the benchmark compares (limits, ours, peers).
#pragma once

#include <algorithm>
#include <cstdint>
#include <ctime>
#include <sched.h>
#include <string>
#include <thread>
#include <vector>

namespace fbbench {

inline std::int64_t now_ns() {
  timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return std::int64_t(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

// Pinger on cpu0, echo on cpu1, for every system alike.
inline void pin(int cpu) {
  cpu_set_t set;
  CPU_ZERO(&set);
  CPU_SET(cpu % int(std::thread::hardware_concurrency()), &set);
  sched_setaffinity(0, sizeof set, &set);
}

struct Stats {
  std::string case_name, system;
  double p50 = 0, p90 = 0, p99 = 0, max = 0, mean = 0; // in `unit`
  std::string unit = "us";
  std::size_t n = 0;
  std::string method;
};

inline Stats summarize(std::vector<double> v, std::string case_name, std::string system,
                       std::string unit, std::string method) {
  Stats s;
  s.case_name = std::move(case_name);
  s.system = std::move(system);
  s.unit = std::move(unit);
  s.method = std::move(method);
  s.n = v.size();
  if (v.empty())
    return s;
  std::sort(v.begin(), v.end());
  auto q = [&](double p) { return v[std::min(v.size() - 1, std::size_t(p * double(v.size())))]; };
  s.p50 = q(0.5);
  s.p90 = q(0.9);
  s.p99 = q(0.99);
  s.max = v.back();
  double sum = 0;
  for (double x : v)
    sum += x;
  s.mean = sum / double(v.size());
  return s;
}

} // namespace fbbench

// fb-bench's shared parts: the run (which cases, their rows), the processes a case starts, and
// every case, by file: blackboard_cases.cpp (limits, ping-pong, payloads, fan-out, variables),
// system_cases.cpp (step jitter, activation, fb-sim, FollowBall, BallPerception),
// bridge_cases.cpp (fb-bridge over Cyclone), peers.cpp (iceoryx and Cyclone peers),
// kernel_cases.cpp (the kernel fallbacks).
#pragma once

#include <optional>
#include <string>
#include <sys/types.h>
#include <vector>

#include <fb/blackboard.hpp>

#include "pingpong.hpp"

namespace fbbench {

extern int g_rounds, g_warmup; // timed and warm-up rounds of a ping-pong
std::string method_rtt();      // how a round trip is timed, for the rows' method

// The run: what --only asked for, and the rows so far (printed as they come).
struct Bench {
  bool quick = false;
  std::string bin_dir, only;
  std::vector<Stats> rows;
  bool want(const std::string &what) const;
  void add(Stats s);
};

// A private fbd for a case (stderr to /dev/null); removed with it.
struct FbdProc {
  std::string name;
  pid_t pid = -1;
  explicit FbdProc(const std::string &bin_dir, std::vector<std::string> extra = {},
                   const std::string &tag = "");
  ~FbdProc();
};

// A child process (stderr to /dev/null), SIGTERMed and reaped with it; its CPU time so far.
struct Proc {
  pid_t pid = -1;
  explicit Proc(const std::vector<std::string> &argv);
  ~Proc();
  double cpu_s() const;
};

bool exists(const std::string &path);
std::string run_out(const std::string &cmd); // a shell command's stdout
// A launch file of the five FollowBall components, FollowBall the root (for fb-launch --attach);
// activate = false: they only register.
std::string followball_launch_file(const std::string &tag, bool external_clock,
                                   bool activate = true);
std::string machine();
std::string json_escape(const std::string &s);

extern const std::vector<std::size_t> kPayloads;

// blackboard_cases.cpp
Stats limit_pingpong(bool futex);
Stats fb_pingpong(const std::string &bb_name, fb::WaitMode mode);
std::vector<Stats> fb_scalar(const std::string &bb_name, bool contended);
Stats fb_payload(const std::string &bb_name, std::size_t bytes);
Stats memcpy_payload(std::size_t bytes);
std::vector<Stats> fb_fanout(const std::string &bb_name, int k, bool fifo = false);
std::vector<Stats> limit_fanout(int k); // one futex word, one FUTEX_WAKE for all
std::vector<Stats> fb_vars(const std::string &bin_dir, int n);
// system_cases.cpp
std::vector<Stats> step_jitter(const std::string &bb_name, double hz, int steps, bool loaded);
Stats activation_latency(const std::string &bin_dir, const std::string &bb_name, int n);
std::vector<Stats> sim_rtf(const std::string &bin_dir, double seconds);
Stats followball_rtf(const std::string &bin_dir, int runs);
std::vector<Stats> ballperception_frame(int frames);
std::vector<Stats> walk_cycle(int cycles);
// bridge_cases.cpp
std::vector<Stats> bridge_cases(const std::string &bin_dir, int rounds, bool quick);
// peers.cpp
void peer_cases(Bench &b);
// kernel_cases.cpp: futex_waitv and pidfd beside their fallbacks (fb/kernel.hpp)
std::vector<Stats> kernel_cases(const std::string &bin_dir, bool quick);
// record_cases.cpp: fb-record under a camera and 200 variables; the MCAP writer beside write(2)
std::vector<Stats> record_cases(const std::string &bin_dir, bool quick);
// web_cases.cpp: fb-web with a headless browser on its page: CPU, write -> browser latency
std::vector<Stats> web_cases(const std::string &bin_dir, bool quick);
// latency_cases.cpp: a camera frame's capture to the head command it causes, and the time to the
// ball, on the wall clock: every process on one blackboard, and the remote-broker case
std::vector<Stats> latency_cases(const std::string &bin_dir, bool quick);
// python_cases.cpp: the Python package beside C++ (get/set, wake-up round trip, BallPerception)
std::vector<Stats> python_cases(const std::string &bin_dir, bool quick);

} // namespace fbbench

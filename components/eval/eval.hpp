// fb-eval as a library: scenarios drawn from a profile (or read from files) with their oracle,
// each run in lockstep with every component as its own process, and the report (JSON with
// per-category rows, a histogram). fb_eval.cpp is only its command line.
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace fb::eval {

// Where the ball starts and what the run is like, as the categories of the report need it.
struct RunSetup {
  double dist0 = 0, bearing0 = 0; // m, rad (from the robot's heading, + left)
  double vx = 0, vy = 0;          // the ball's initial velocity in the robot's frame, m/s
  bool noisy = false;
  double noise = 0, lighting = 1; // the scenario's pixel noise sigma and brightness factor
  double ball_decel = 0.4;        // m/s^2: the ball's friction (fb-sim's BallRolling::decel)
  std::string camera = "v3", field = "spl";
  std::string model = "planar"; // the scenario's own (fb-eval --model overrides it)
  bool rolling() const { return vx != 0 || vy != 0; }
};

struct Run {
  std::string name, scenario;
  RunSetup setup;
  double oracle = 0;   // s: the fastest any walk of the sim's limits could get there
  double limit_s = 60; // s: the STOP must begin by then (a scenario file's `duration`)
  // Outcome.
  bool success = false, stopped = false;
  double time = 0;                  // s: when the STOP that held began (or the end of the run)
  double sim_s = 0;                 // s: sim time at the end of the run
  double distance = 0, bearing = 0; // at the end, m / rad
  double wall = 0;                  // s: fb-launch to the end
  std::int64_t overlap = 0, violations = 0;
  bool fell = false;      // the articulated Nao's walk saw a fall (Motion/fallen): never a success
  std::int64_t steps = 0; // the articulated Nao's steps (Walk/steps)
  std::string miss;       // why a judged run is no success ("": it is, or it was not judged)
  std::string error;
};

enum class Profile { paper, hard };
std::optional<Profile> profile_named(const std::string &s);
const char *profile_name(Profile p);

// k scenarios of the profile written into dir as fb-sim scenario files, deterministic in seed.
//   paper: the ball 0.5-5 m at any bearing on the SPL field, v3 camera, a fifth rolling
//          (0.1-0.4 m/s), a fifth with pixel noise 6.
//   hard:  0.1-8 m at any bearing, up to the field's edges and corners (SPL or 2009), 30%
//          rolling or kicked at up to 1.5 m/s in any direction, v3 or v4, noise 0-25, blur 0-5,
//          lighting 0.15-1.6 (a dark hall to a bright one), the head anywhere within its limits.
std::vector<Run> random_runs(Profile p, int k, std::uint64_t seed, const std::string &dir);
// A scenario file, read for its setup and oracle; nullopt after one line on stderr when bad.
std::optional<Run> file_run(const std::string &file);

// The oracle: the earliest t at which a robot that turns at the walk's top rate and then walks at
// its top speed could be where the ball is at t (the ball decelerating as fb-sim's does).
double oracle_s(const RunSetup &s);

struct RunOptions {
  std::string trace_dir; // "": no trace; else NAME.csv and NAME.png from fb-sim
  double hold_s = 2;     // ... and hold this long
  std::string model;     // fb-sim --model: "" the scenario's (planar unless it says), or "nao" (and
                         // then the walking engine fb-walk joins the tree, a root of its own)
  bool lola = false;     // the articulated Nao through LoLA: fb-sim --lola serves the socket and
                         // fb-lola is the body's backend, the chain a robot runs
  // fb-eval --component NAME=BINARY: the tree's NAME runs BINARY instead (a user's own
  // BallPerception, the Python one), judged as the tree's own.
  std::map<std::string, std::string> components;
};
// Takes "NAME=BINARY" into o.components: NAME one of the FollowBall tree's components, BINARY an
// executable file (made absolute: the launch file lives elsewhere) or a bare name fb-launch
// finds beside itself or on PATH. "" when taken, else the line that says why not.
std::string replace_component(RunOptions &o, const std::string &arg);
// One scenario: fb-launch (fbd on an external clock, the components, fb-judge, fb-sim --until
// FollowBall/state=STOP --hold) and the verdict.
void run_one(Run &r, const std::string &dir, int idx, const RunOptions &o);
// Every run, `jobs` at a time (each its own blackboard and processes; lockstep makes a run's
// outcome independent of the machine's load), a progress line on stderr as each ends.
void run_all(std::vector<Run> &runs, const std::string &dir, const RunOptions &o, int jobs);
// dir exists (made if missing) and can be written to.
bool writable_dir(const std::string &dir);

// The report: totals, percentiles and per-category rows (distance ring, bearing sector,
// rolling, camera, light, noise, field) as JSON; a time-to-ball histogram as PNG.
// replaced: RunOptions::components, written as "components" when any.
std::string results_json(const std::vector<Run> &runs, std::uint64_t seed, Profile p, bool files,
                         const std::map<std::string, std::string> &replaced = {});
bool write_histogram(const std::vector<Run> &runs, const std::string &file);
// One line for the progress of the i-th of n runs.
std::string progress_line(const Run &r, std::size_t i, std::size_t n);

} // namespace fb::eval

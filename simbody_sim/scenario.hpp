// A scenario for fb-sim: where the robot, its head and the ball start, which camera and field,
// noise, duration and seed. A small TOML file (README, "The robot's I/O"); every error names the
// file, the line and the key.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "fb/result.hpp"
#include "world.hpp"

namespace fb::sim {

// A change to the world at a time of the session (a scenario's [[events]]): the ball put somewhere
// (move), or kicked where it lies (its velocity set).
struct BallEvent {
  double t = 0; // s of sim time
  bool move = false;
  double x = 0, y = 0, vx = 0, vy = 0;
};

struct Scenario {
  WorldConfig world;
  std::string camera = "v3", field = "spl";
  double noise = 0, blur = 0, duration = 60;
  double lighting = 1;       // brightness factor of every frame (the lights of the hall)
  bool auto_exposure = true; // the cameras' exposure loop (render.hpp, AutoExposure)
  std::uint64_t seed = 1;
  std::vector<BallEvent> events; // by time
};

// The file parsed whole, or one line "FILE:LINE: key 'ball.x': expected a number"
// (Errc::invalid_argument). Never throws (a fuzzer holds it to that).
Result<Scenario> parse_scenario(std::string_view text, const std::string &file);
// "" gives the defaults; an unreadable file is such an error too.
Result<Scenario> load_scenario(const std::string &file);

} // namespace fb::sim

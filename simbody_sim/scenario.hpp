// A scenario for fb-sim: where the robot, its head and the ball start, which camera and field,
// noise, duration and seed. A small TOML file (README, "The robot's I/O"); every error names the
// file, the line and the key.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

#include "world.hpp"

namespace fb::sim {

struct Scenario {
  WorldConfig world;
  std::string camera = "v3", field = "spl";
  double noise = 0, blur = 0, duration = 60;
  double lighting = 1; // brightness factor of every frame (the lights of the hall)
  std::uint64_t seed = 1;
};

struct BadScenario {
  std::string msg; // FILE:LINE: key 'ball.x': expected a number
};

// Throws BadScenario, nothing else (a fuzzer holds it to that).
Scenario parse_scenario(std::string_view text, const std::string &file);
// "" gives the defaults; an unreadable file is a BadScenario too.
Scenario load_scenario(const std::string &file);

} // namespace fb::sim

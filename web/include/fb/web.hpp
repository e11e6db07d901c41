// fb-web: the robot's mind live in a browser (components, variables, camera with BallPerception's
// percept, plots, the simulated field, steering) and as a Foxglove WebSocket endpoint.
//   fb-web -b NAME [--port 8080] [--bind 127.0.0.1] [--allow-write GLOB]...
//          [--foxglove-port P] [--rate HZ] [--image-hz HZ] [--jpeg-quality Q]
//          [--allow-origin ORIGIN]... [--token T]
#pragma once

#include <atomic>
#include <string>
#include <vector>

namespace fb::web {

struct Config {
  std::string bb_name;
  std::string bind = "127.0.0.1";
  int port = 8080;                // 0: any free port
  int foxglove_port = -1;         // -1: no Foxglove endpoint; 0: any free port
  std::vector<std::string> allow; // --allow-write: VERB:TARGET for commands, NAME for a write
  double var_hz = 30;             // updates a second per client, at most
  double image_hz = 10;           // camera frames a second, at most
  int quality = 70;               // JPEG
  // Browser origins besides the page's own that may open either WebSocket (--allow-origin), e.g.
  // https://app.foxglove.dev. Clients that are no browser send no Origin and are not asked.
  std::vector<std::string> allow_origins;
  // Steering (what --allow-write allows) needs ?token=T on the WebSocket's URL; "" = no token.
  // Bound beyond loopback, fb-web makes one and prints it in its start line (--token sets it).
  std::string token;
};

// Exit statuses (fb-web's contract): 0 stopped, 2 a port could not be listened on, 4 no
// blackboard or it went away.
enum Exit { kStopped = 0, kNoListen = 2, kGone = 4 };

// Serves until stop is set or the blackboard goes; prints one line per event worth knowing on
// stderr ("fb-web: http://127.0.0.1:8080/ on blackboard 'X' ...").
int run(const Config &c, const std::atomic<bool> &stop);

} // namespace fb::web

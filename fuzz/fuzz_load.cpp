// libFuzzer: fbctl load's checks (cli/snapshot.cpp) on any bytes as a dump file, against a real
// in-process blackboard with a few variables and a link. Planning never writes; it returns a plan
// or an error, and never throws anything but nlohmann's parse errors (fbctl catches those).
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <unistd.h>

#include "board.hpp"
#include "snapshot.hpp"

namespace {
fb::Blackboard &board() {
  static fb::Blackboard bb = [] {
    fb::detail::SegmentConfig cfg;
    cfg.capacity = 64;
    cfg.pools = {{4096, 4}};
    return fuzz::make_board("fuzz_load", cfg);
  }();
  static bool init = [] {
    (void)bb.set("A/x", 1.0);
    (void)bb.set("A/y", 2.0);
    (void)bb.set("A/s", std::string("s"));
    (void)bb.connect("A/x", "A/y");
    return true;
  }();
  (void)init;
  return bb;
}
} // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t *data, std::size_t size) {
  auto &bb = board();
  auto j = nlohmann::json::parse(data, data + size, nullptr, false);
  try {
    (void)fb::cli::plan_load(bb, j, "fuzz.json");
  } catch (const nlohmann::json::exception &) {
  }
  return 0;
}

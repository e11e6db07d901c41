// libFuzzer: the scenario parser takes any bytes and either returns a Scenario with finite
// numbers or throws BadScenario.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "scenario.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t *data, std::size_t size) {
  try {
    auto s = fb::sim::parse_scenario(std::string_view(reinterpret_cast<const char *>(data), size),
                                     "fuzz.toml");
    if (!std::isfinite(s.duration) || !(s.duration > 0) || !std::isfinite(s.world.ball[0]))
      std::abort();
  } catch (const fb::sim::BadScenario &) {
  }
  return 0;
}

// libFuzzer: the scenario parser takes any bytes and returns a Scenario with finite numbers or an
// error value naming the file; an exception escaping it ends the run (libFuzzer reports it).
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "scenario.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t *data, std::size_t size) {
  auto r = fb::sim::parse_scenario(std::string_view(reinterpret_cast<const char *>(data), size),
                                   "fuzz.toml");
  if (!r) {
    if (r.message().rfind("fuzz.toml", 0) != 0)
      std::abort();
    return 0;
  }
  if (!std::isfinite(r->duration) || !(r->duration > 0) || !std::isfinite(r->world.ball[0]))
    std::abort();
  return 0;
}

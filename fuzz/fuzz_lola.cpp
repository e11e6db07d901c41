// libFuzzer: LoLA's packet decoders (nao_io/src/lola.cpp), what fb-lola reads from the robot's
// socket and fb-sim --lola from its client. Whatever decodes must re-encode and decode to the
// same values (no half-read packet passes).
#include <cstddef>
#include <cstdint>
#include <cstdlib>

#include "fb/nao/lola.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t *data, std::size_t size) {
  using namespace fb::nao::lola;
  const char *p = reinterpret_cast<const char *>(data);
  if (auto s = decode_sensors(p, size)) {
    auto again = encode(*s);
    auto back = decode_sensors(again.data(), again.size());
    if (!back || back->position != s->position || back->robot_config != s->robot_config)
      std::abort();
  }
  if (auto c = decode_commands(p, size)) {
    auto again = encode(*c);
    auto back = decode_commands(again.data(), again.size());
    if (!back || back->stiffness != c->stiffness || back->sonar != c->sonar)
      std::abort();
  }
  return 0;
}

// libFuzzer: LoLA's packet decoders (nao_io/src/lola.cpp), what fb-lola reads from the robot's
// socket and fb-sim --lola from its client. Whatever decodes must re-encode and decode to the
// same values (no half-read packet passes); and the Framer that cuts packets out of the stream.
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <string_view>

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
  // The same bytes as a stream, in reads of 1 to 256 bytes (the first byte picks the split), some
  // late enough to count as a truncated packet's: every packet the Framer cuts out is a map that
  // decodes or is refused, and it never holds more than it was given.
  Framer f;
  std::size_t fed = 0, step = size ? std::size_t(data[0]) + 1 : 1;
  std::int64_t now = 0;
  for (std::size_t at = 0; at < size; at += step) {
    std::size_t n = std::min(step, size - at);
    now += (at / step) % 3 == 2 ? 2 * Framer::kPartialNs : 1000;
    (void)f.feed(p + at, n, now); // a truncated packet's drop: nothing to check
    fed += n;
    std::string_view packet;
    std::string why;
    for (auto k = f.next(packet, why); k != Framer::Next::more; k = f.next(packet, why))
      if (k == Framer::Next::packet) {
        if (packet.empty() || packet.size() > kMaxPacket)
          std::abort();
        (void)decode_sensors(packet.data(), packet.size()); // either way is fine: no crash
      }
    if (f.pending() > fed)
      std::abort();
  }
  return 0;
}

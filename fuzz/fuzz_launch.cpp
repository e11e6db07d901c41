// libFuzzer: the launch-file parser takes any bytes and either returns a Config or throws BadFile.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "launch_file.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t *data, std::size_t size) {
  try {
    (void)fb::launch::parse_launch(std::string_view(reinterpret_cast<const char *>(data), size),
                                   "fuzz.toml");
  } catch (const fb::launch::BadFile &) {
  }
  return 0;
}

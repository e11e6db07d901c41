// libFuzzer: the launch-file parser takes any bytes and returns a Config or an error value; an
// exception escaping it ends the run (libFuzzer reports it).
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "launch_file.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t *data, std::size_t size) {
  auto c = fb::launch::parse_launch(std::string_view(reinterpret_cast<const char *>(data), size),
                                    "fuzz.toml");
  if (!c && c.message().rfind("fuzz.toml", 0) != 0)
    __builtin_trap(); // every error names the file
  return 0;
}

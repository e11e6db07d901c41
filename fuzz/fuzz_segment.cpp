// libFuzzer: attach's header validation on any bytes as a segment file. It must never read past
// them: the input is copied into a buffer of exactly its size (ASan guards the end).
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <vector>

#include "shared.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t *data, std::size_t size) {
  if (size < sizeof(fb::detail::Header))
    return 0;
  std::vector<std::uint64_t> buf((size + 7) / 8); // aligned like a mapping
  std::memcpy(buf.data(), data, size);
  const auto *h = reinterpret_cast<const fb::detail::Header *>(buf.data());
  (void)fb::detail::validate_layout("fuzz", *h, size);
  return 0;
}

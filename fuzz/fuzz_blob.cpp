// libFuzzer: the bridge's sample -> blackboard path for blobs (daemon/bridge/blob_in.cpp) with
// Cyclone's deserialiser out of the loop. The first 17 bytes are the sample's header (width,
// height, stride, format: 4 bytes each; 1 byte: jpeg or raw), the rest its data. Whatever is taken
// in must then pass fb::validate_image.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <string>
#include <unistd.h>

#include "blob_in.hpp"
#include "board.hpp"

namespace {
fb::Blackboard &board() {
  static fb::Blackboard bb = [] {
    fb::detail::SegmentConfig cfg;
    cfg.capacity = 16;
    cfg.pools = {{4096, 4}, {1 << 20, 2}};
    return fuzz::make_board("fuzz_blob", cfg);
  }();
  return bb;
}
} // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t *data, std::size_t size) {
  if (size < 17)
    return 0;
  auto &bb = board();
  static fb::Handle h = bb.declare("Cam/in", fb::Type::blob).value();
  fb::bridge::BlobSample b;
  std::memcpy(&b.width, data, 4);
  std::memcpy(&b.height, data + 4, 4);
  std::memcpy(&b.stride, data + 8, 4);
  std::memcpy(&b.format, data + 12, 4);
  b.width %= 4096, b.height %= 4096, b.format %= 8; // keep most inputs near the real ones
  b.encoding = data[16] & 1 ? "jpeg" : "raw";
  b.data = data + 17;
  b.size = size - 17;
  std::uint64_t before = bb.read(h)->seq;
  if (fb::bridge::take_in_blob(bb, h, b)) {
    auto v = bb.view(h);
    if (!v || v->seq() == before)
      std::abort();
    if (v->header().format != fb::PixelFormat::none &&
        !fb::validate_image(v->header(), v->data().size()))
      std::abort();
  }
  return 0;
}

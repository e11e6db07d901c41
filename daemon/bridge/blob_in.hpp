// A blob that came from the network, taken into the local blackboard: an image (raw or JPEG) or
// opaque bytes. Nothing here trusts the sample: a JPEG's own frame header must match the sample's
// header and fit the largest pool chunk before it is decoded, the decoded image must have the
// channels its label says, and every image header is checked by fb::validate_image before a byte
// is copied. Transport-free, so a fuzzer can drive it.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

#include "fb/blackboard.hpp"
#include "transport.hpp"

namespace fb::bridge {

// Checks a JPEG's frame header (SOF) against the sample without decoding it.
Status check_jpeg(const std::uint8_t *p, std::size_t n, const BlobSample &b,
                  std::uint64_t largest_chunk);
// What can be judged without decoding: a known format and encoding, a JPEG's frame header
// (check_jpeg), a raw image's header against its bytes. Nothing remembered, nothing allocated.
Status check_blob(const BlobSample &b, std::uint64_t largest_chunk);
std::uint64_t largest_chunk(Blackboard &bb); // of bb's pools
// Checks (check_blob), decodes or copies it into a loaned chunk of h, converted to the format
// its label says, and publishes it; any error leaves h as it was.
Status take_in_blob(Blackboard &bb, Handle h, const BlobSample &b);

} // namespace fb::bridge

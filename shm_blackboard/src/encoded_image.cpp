// encoded_image_header (fb/blob.hpp): the sizes PNG's IHDR and JPEG's frame header (SOF) declare.
#include "fb/blob.hpp"

#include <string>

namespace fb {

namespace {

std::uint32_t be32(const std::uint8_t *p) {
  return std::uint32_t(p[0]) << 24 | std::uint32_t(p[1]) << 16 | std::uint32_t(p[2]) << 8 | p[3];
}

Result<EncodedImage> png(const std::uint8_t *p, std::size_t n) {
  // Signature (8), then the first chunk must be IHDR: length 13, "IHDR", width, height, depth,
  // colour type.
  if (n < 8 + 8 + 13 || be32(p + 8) != 13 ||
      std::string(reinterpret_cast<const char *>(p + 12), 4) != "IHDR")
    return Error{Errc::invalid_argument, "PNG without its IHDR header"};
  EncodedImage e{"png", be32(p + 16), be32(p + 20), 0};
  std::uint8_t depth = p[24], colour = p[25];
  static const std::uint32_t channels[] = {1, 0, 3, 1, 2, 0, 4}; // by colour type
  if (colour > 6 || !channels[colour])
    return Error{Errc::invalid_argument, "PNG of colour type " + std::to_string(colour)};
  // A decoder's buffer is 8 or 16 bits a channel; count 16-bit images at their full size.
  e.channels = channels[colour] * (depth == 16 ? 2 : 1);
  if (!e.width || !e.height)
    return Error{Errc::invalid_argument, "PNG of size 0"};
  return e;
}

Result<EncodedImage> jpeg(const std::uint8_t *p, std::size_t n) {
  auto bad = [](const std::string &why) { return Error{Errc::invalid_argument, "JPEG " + why}; };
  for (std::size_t i = 2; i + 4 <= n;) {
    if (p[i] != 0xFF)
      return bad("with a broken marker");
    std::uint8_t m = p[i + 1];
    std::size_t len = std::size_t(p[i + 2]) << 8 | p[i + 3];
    if (len < 2 || i + 2 + len > n)
      return bad("with a truncated segment");
    if (m >= 0xC0 && m <= 0xCF && m != 0xC4 && m != 0xC8 && m != 0xCC) { // a frame header
      if (len < 8)
        return bad("with a short frame header");
      EncodedImage e{"jpeg", std::uint32_t(p[i + 7]) << 8 | p[i + 8],
                     std::uint32_t(p[i + 5]) << 8 | p[i + 6], p[i + 9]};
      if (!e.width || !e.height || !e.channels)
        return bad("of size 0");
      return e;
    }
    i += 2 + len;
  }
  return bad("without a frame header");
}

} // namespace

Result<EncodedImage> encoded_image_header(const std::uint8_t *p, std::size_t n) {
  static const std::uint8_t kPng[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1A, '\n'};
  if (n >= 8 && std::equal(kPng, kPng + 8, p))
    return png(p, n);
  if (n >= 4 && p[0] == 0xFF && p[1] == 0xD8)
    return jpeg(p, n);
  return Error{Errc::invalid_argument, "neither a PNG nor a JPEG (no signature)"};
}

} // namespace fb

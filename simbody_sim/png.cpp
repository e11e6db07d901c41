#include "png.hpp"

#include <cstdio>
#include <vector>
#include <zlib.h>

namespace fb::sim {

namespace {

void put32(std::vector<std::uint8_t> &out, std::uint32_t v) {
  for (int s = 24; s >= 0; s -= 8)
    out.push_back(std::uint8_t(v >> s));
}

// length, type, data, CRC-32 of type and data (PNG spec, section 5.3)
void chunk(std::vector<std::uint8_t> &out, const char type[4], const std::uint8_t *data,
           std::size_t n) {
  put32(out, std::uint32_t(n));
  std::size_t at = out.size();
  out.insert(out.end(), type, type + 4);
  out.insert(out.end(), data, data + n);
  put32(out, std::uint32_t(crc32(0L, out.data() + at, uInt(n + 4))));
}

} // namespace

bool write_png_bgr(const std::string &file, const std::uint8_t *rows, int width, int height,
                   std::size_t stride) {
  if (width <= 0 || height <= 0)
    return false;
  // Each row: filter type 0 (none), then R, G, B per pixel.
  std::vector<std::uint8_t> raw;
  raw.reserve(std::size_t(height) * (std::size_t(width) * 3 + 1));
  for (int y = 0; y < height; ++y) {
    raw.push_back(0);
    const std::uint8_t *p = rows + std::size_t(y) * stride;
    for (int x = 0; x < width; ++x, p += 3)
      raw.insert(raw.end(), {p[2], p[1], p[0]});
  }
  uLongf zn = compressBound(uLong(raw.size()));
  std::vector<std::uint8_t> z(zn);
  if (compress2(z.data(), &zn, raw.data(), uLong(raw.size()), 6) != Z_OK)
    return false;
  std::vector<std::uint8_t> png{0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  std::vector<std::uint8_t> ihdr;
  put32(ihdr, std::uint32_t(width));
  put32(ihdr, std::uint32_t(height));
  ihdr.insert(ihdr.end(), {8, 2, 0, 0, 0}); // 8-bit, RGB, deflate, adaptive filtering, no interlace
  chunk(png, "IHDR", ihdr.data(), ihdr.size());
  chunk(png, "IDAT", z.data(), zn);
  chunk(png, "IEND", nullptr, 0);
  std::FILE *f = std::fopen(file.c_str(), "wb");
  if (!f)
    return false;
  bool ok = std::fwrite(png.data(), 1, png.size(), f) == png.size();
  ok = (std::fclose(f) == 0) && ok;
  if (!ok)
    std::remove(file.c_str());
  return ok;
}

} // namespace fb::sim

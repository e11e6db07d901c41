// Zero-copy blobs: a writer loans a chunk from a pool, fills it in place and publishes it; readers
// hold read-only views of the chunk itself. Chunks are reclaimed when the last view goes, or when
// the process that held a loan or a view dies (fbd clears its holder bit).
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>

#include "fb/result.hpp"

namespace fb {

enum class PixelFormat : std::uint32_t { none = 0, bgr8, rgb8, hsv8, yuv422, gray8 };
const char *pixel_format_name(PixelFormat f);

// The small typed header every blob carries; images fill width..frame, other blobs leave them 0.
struct BlobHeader {
  std::uint32_t size = 0; // payload bytes
  std::uint32_t width = 0;
  std::uint32_t height = 0;
  std::uint32_t stride = 0; // bytes per row
  PixelFormat format = PixelFormat::none;
  std::uint32_t reserved = 0;
  std::uint64_t capture_ns = 0; // blackboard clock when captured
  std::uint64_t frame = 0;
};

// Bytes per pixel of a format (yuv422: 2, two pixels in four bytes); 0 for none or unknown.
std::uint32_t bytes_per_pixel(PixelFormat f);

// Whether an image header describes what the blob holds: a known format, width and height in
// 1..16384, width even for yuv422, stride >= width x bytes per pixel, and stride x height within
// both header.size and the bytes actually there. Every consumer of an image checks this before
// reading a pixel, so a header that lies (a remote peer's, a buggy backend's) cannot make anyone
// read past the blob. The message names the field and what was expected.
Status validate_image(const BlobHeader &h, std::size_t bytes);

// What an encoded image (PNG or JPEG) says of itself in its header, read without decoding it:
// a decoder allocates width x height x channels first, so every decode of bytes from outside (a
// recording, a DDS peer) is bounded by this before it runs. The message names what is wrong.
struct EncodedImage {
  const char *codec = ""; // "png" or "jpeg"
  std::uint32_t width = 0, height = 0, channels = 0;
  std::uint64_t decoded_bytes() const { return std::uint64_t(width) * height * channels; }
};
Result<EncodedImage> encoded_image_header(const std::uint8_t *p, std::size_t n);

namespace detail {
struct Shared;
}

// A chunk loaned for writing. Fill data() and header(), then Blackboard::publish(std::move(loan)).
// Dropped unpublished, the chunk goes back to its pool.
class BlobLoan {
public:
  BlobLoan() = default;
  BlobLoan(BlobLoan &&o) noexcept;
  BlobLoan &operator=(BlobLoan &&o) noexcept;
  BlobLoan(const BlobLoan &) = delete;
  BlobLoan &operator=(const BlobLoan &) = delete;
  ~BlobLoan();

  std::span<std::byte> data() const { return {data_, capacity_}; }
  std::size_t capacity() const { return capacity_; }
  BlobHeader &header() { return header_; }
  bool valid() const { return shared_ != nullptr; }

private:
  friend class Blackboard;
  void release() noexcept;
  std::shared_ptr<detail::Shared> shared_;
  std::uint32_t var_ = 0, var_gen_ = 0, chunk_ = 0, chunk_gen_ = 0;
  std::byte *data_ = nullptr;
  std::size_t capacity_ = 0;
  BlobHeader header_;
};

// A read-only view of a published blob. The bytes stay valid and unchanged while it is held.
class BlobView {
public:
  BlobView() = default;
  BlobView(BlobView &&o) noexcept;
  BlobView &operator=(BlobView &&o) noexcept;
  BlobView(const BlobView &) = delete;
  BlobView &operator=(const BlobView &) = delete;
  ~BlobView();

  std::span<const std::byte> data() const { return {data_, header_.size}; }
  const BlobHeader &header() const { return header_; }
  std::uint64_t seq() const { return seq_; }
  std::uint64_t stamp_ns() const { return stamp_; }
  bool valid() const { return shared_ != nullptr; }

private:
  friend class Blackboard;
  void release();
  std::shared_ptr<detail::Shared> shared_;
  std::uint32_t chunk_ = 0;
  const std::byte *data_ = nullptr;
  BlobHeader header_;
  std::uint64_t seq_ = 0, stamp_ = 0;
};

} // namespace fb

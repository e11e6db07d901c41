#include "blob_in.hpp"

#include <algorithm>
#include <cstring>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace fb::bridge {

// Before decoding anything: the JPEG's own frame header (SOF) must say what the sample's header
// says, in a format a JPEG can carry, and the decoded image must fit the largest pool chunk. So
// no sample makes us allocate more than one chunk, and a lying header is refused unread.
Status check_jpeg(const std::uint8_t *p, std::size_t n, const BlobSample &b,
                  std::uint64_t largest) {
  auto bad = [](const std::string &why) { return Status{Errc::invalid_argument, "JPEG " + why}; };
  auto f = PixelFormat(b.format);
  if (f != PixelFormat::bgr8 && f != PixelFormat::rgb8 && f != PixelFormat::hsv8 &&
      f != PixelFormat::gray8)
    return bad(std::string("labelled ") + pixel_format_name(f) + ": a JPEG carries bgr8 or gray8");
  if (n < 4 || p[0] != 0xFF || p[1] != 0xD8)
    return bad("without a start-of-image marker");
  auto e = encoded_image_header(p, n);
  if (!e)
    return e.status();
  std::uint32_t w = e->width, hgt = e->height, comps = e->channels;
  if (w != b.width || hgt != b.height)
    return bad("is " + std::to_string(w) + "x" + std::to_string(hgt) + ", its header says " +
               std::to_string(b.width) + "x" + std::to_string(b.height));
  if (comps != (f == PixelFormat::gray8 ? 1u : 3u))
    return bad("has " + std::to_string(comps) + " components, labelled " + pixel_format_name(f));
  if (std::uint64_t(w) * hgt * comps > std::min<std::uint64_t>(largest, 64u << 20))
    return bad("decodes to " + std::to_string(std::uint64_t(w) * hgt * comps) +
               " bytes, more than the largest pool chunk (" + std::to_string(largest) + ")");
  return {};
}

std::uint64_t largest_chunk(Blackboard &bb) {
  std::uint64_t largest = 0;
  for (auto &pl : bb.daemon_info().pools)
    largest = std::max(largest, pl.chunk_size);
  return largest;
}

namespace {
BlobHeader header_of(const BlobSample &b) {
  BlobHeader hd{};
  hd.size = std::uint32_t(std::min<std::size_t>(b.size, UINT32_MAX));
  hd.width = b.width, hd.height = b.height, hd.stride = b.stride, hd.format = PixelFormat(b.format);
  hd.capture_ns = b.capture_ns, hd.frame = b.frame;
  return hd;
}
} // namespace

Status check_blob(const BlobSample &b, std::uint64_t largest) {
  if (b.format > std::uint32_t(PixelFormat::gray8))
    return {Errc::invalid_argument, "unknown pixel format " + std::to_string(b.format)};
  if (b.encoding == "jpeg")
    return check_jpeg(b.data, b.size, b, largest);
  if (b.encoding != "raw")
    return {Errc::invalid_argument, "encoding '" + b.encoding + "': expected raw or jpeg"};
  if (PixelFormat(b.format) != PixelFormat::none)
    return validate_image(header_of(b), b.size);
  return {};
}

Status take_in_blob(Blackboard &bb, Handle h, const BlobSample &b) {
  if (auto st = check_blob(b, largest_chunk(bb)); !st)
    return st;
  cv::Mat img;
  const std::uint8_t *src = b.data;
  std::size_t size = b.size;
  BlobHeader hd = header_of(b);
  if (b.encoding == "jpeg") {
    try {
      img = cv::imdecode(cv::Mat(1, int(size), CV_8UC1, const_cast<std::uint8_t *>(src)),
                         cv::IMREAD_UNCHANGED);
    } catch (const cv::Exception &e) {
      return {Errc::invalid_argument, std::string("JPEG does not decode: ") + e.what()};
    }
    int want_ch = b.format == std::uint32_t(PixelFormat::gray8) ? 1 : 3;
    if (img.empty() || std::uint32_t(img.cols) != b.width || std::uint32_t(img.rows) != b.height ||
        img.channels() != want_ch || img.depth() != CV_8U)
      return {Errc::invalid_argument, "JPEG does not decode to the " + std::to_string(b.width) +
                                          "x" + std::to_string(b.height) + " " +
                                          pixel_format_name(PixelFormat(b.format)) +
                                          " image its header says"};
    // A JPEG decodes to BGR: the bytes stored are what the label says (our bridge sends BGR, a
    // peer may label its JPEG rgb8 or hsv8).
    if (hd.format == PixelFormat::rgb8)
      cv::cvtColor(img, img, cv::COLOR_BGR2RGB);
    else if (hd.format == PixelFormat::hsv8)
      cv::cvtColor(img, img, cv::COLOR_BGR2HSV); // hue 0..179, as fb/nao/frame.hpp's
    src = img.data;
    size = img.total() * img.elemSize();
    hd.stride = std::uint32_t(img.step[0]);
  }
  hd.size = std::uint32_t(size);
  if (hd.format != PixelFormat::none)
    if (auto st = validate_image(hd, size); !st)
      return st;
  auto loan = bb.loan(h, size);
  if (!loan)
    return loan.status();
  std::memcpy(loan->data().data(), src, size);
  loan->header() = hd;
  return bb.publish(std::move(*loan));
}

} // namespace fb::bridge

// Blobs out: an image goes as JPEG (--image jpeg) or raw; any other blob raw. A header that lies
// about its bytes is never encoded (that would read past the chunk) nor sent on for others to
// trust. (Blobs in: blob_in.cpp.)
#include <opencv2/imgcodecs.hpp>

#include "bridge.hpp"
#include "fb/nao/frame.hpp"

namespace fb::bridge {

namespace {
constexpr std::size_t kMaxBlobBytes = 4u << 20; // followball.idl's bound of BlobData.data
} // namespace

bool Bridge::encode_blob(const BlobView &v, VariableSample &s, std::vector<unsigned char> &jpeg) {
  const BlobHeader &h = v.header();
  BlobSample b;
  b.width = h.width, b.height = h.height, b.stride = h.stride, b.format = std::uint32_t(h.format);
  b.capture_ns = h.capture_ns, b.frame = h.frame;
  auto bytes = v.data();
  if (bytes.size() > kMaxBlobBytes)
    return false;
  bool image = h.format != PixelFormat::none;
  if (image) {
    if (auto st = validate_image(h, bytes.size()); !st) {
      reject("local image (not published)", st.message());
      return false;
    }
  }
  if (image && cfg_.jpeg) {
    // A JPEG carries BGR or gray: every other format is converted (and so labelled) first.
    cv::Mat scratch;
    const cv::Mat m = nao::to_bgr(h, bytes.data(), scratch);
    if (h.format != PixelFormat::gray8 && h.format != PixelFormat::bgr8) {
      b.format = std::uint32_t(PixelFormat::bgr8);
      b.stride = h.width * 3;
    }
    try {
      if (!cv::imencode(".jpg", m, jpeg, {cv::IMWRITE_JPEG_QUALITY, cfg_.quality}))
        return false;
    } catch (const cv::Exception &e) {
      reject("local image (not published)", e.what());
      return false;
    }
    b.encoding = "jpeg";
    b.data = jpeg.data();
    b.size = jpeg.size();
  } else {
    b.encoding = "raw"; // straight from the chunk: the only copy is the transport's
    b.data = reinterpret_cast<const std::uint8_t *>(bytes.data());
    b.size = bytes.size();
  }
  s.blob = b;
  return true;
}

} // namespace fb::bridge

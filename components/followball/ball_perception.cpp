// BallPerception (the paper's §V-A): the orange pixels of Camera/image, read in place.
// HSV threshold (for BGR frames through a colour table built from it, see ball_detector.hpp), then
// the largest connected blob (so noise specks and other orange bits do not drag the centroid),
// whose centroid is written normalised to [-1,1]: x to the right, y down, (0,0) the image centre
// (the paper's fig. 5). n is the blob's pixel count; seen needs min_pixels, or, failing any such
// blob in a BGR frame, a faint warm smudge of faint_contrast (a far ball through heavy blur). The
// percept is one record, BallPerception/ball (followball::BallPercept: x, y, n, seen, frame),
// written in one write so a reader sees all of it from the same frame; x, y, n and seen are also
// written alone, after it (for links such as x -> Head/pan, and for people), and may be a frame
// apart from each other.
#include <cstdio>
#include <opencv2/imgproc.hpp>

#include "ball_detector.hpp"
#include "fb/component.hpp"
#include "fb/logging.hpp"
#include "fb/nao/frame.hpp"
#include "fb/nao/io.hpp"
#include "percepts.hpp"

using namespace fb;

class BallPerception : public Component {
public:
  static Contract contract() {
    return {.name = "BallPerception",
            .doc = "finds the orange ball in the camera image",
            .freq_hz = 10};
  }
  void step() override {
    auto t0 = std::chrono::steady_clock::now();
    auto v = bb().view(image_.handle());
    if (!v)
      return publish({}, 0, t0);
    const BlobHeader &h = v->header();
    // A header that lies about its bytes (a remote peer's, a buggy backend's) is not read at all.
    if (auto st = validate_image(h, v->data().size()); !st) {
      if (!warned_)
        log::warn("Camera/image: {}", st.message());
      warned_ = true;
      return publish({}, v->seq(), t0);
    }
    auto *px = const_cast<std::byte *>(v->data().data());
    BallThresholds t{int(h_min_), int(h_max_),      int(s_min_),
                     int(v_min_), int(min_pixels_), int(faint_contrast_)};
    BallSeen b;
    // Read in place: BGR through the colour table, HSV by the thresholds directly.
    if (h.format == PixelFormat::bgr8) {
      b = det_.detect_bgr(cv::Mat(int(h.height), int(h.width), CV_8UC3, px, h.stride), t);
    } else if (h.format == PixelFormat::hsv8) {
      b = det_.detect(cv::Mat(int(h.height), int(h.width), CV_8UC3, px, h.stride), t);
    } else if (h.format == PixelFormat::yuv422) {
      // The real Nao's native format (YUYV): one conversion to BGR first.
      b = det_.detect_bgr(nao::to_bgr(h, px, bgr_), t);
    } else {
      return publish({}, v->seq(), t0);
    }
    publish(b, v->seq(), t0);
  }

private:
  void publish(BallSeen b, std::uint64_t frame, std::chrono::steady_clock::time_point t0) {
    if (!b.seen)
      b.x = b.y = 0;
    ball_.write({b.x, b.y, std::int64_t(b.n), b.seen, std::int64_t(frame)});
    x_.write(b.x);
    y_.write(b.y);
    n_.write(std::int64_t(b.n));
    seen_.write(b.seen);
    ms_.write(
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  }
  Input<BlobRef> image_{this, nao::kCameraImage, "camera frame (BGR, HSV or YUV422)"};
  Output<followball::BallPercept> ball_{this, "./ball", "the percept, one record"};
  Output<double> x_{this, "./x", "ball centroid, -1 left .. 1 right", {-1, 1}};
  Output<double> y_{this, "./y", "ball centroid, -1 top .. 1 bottom", {-1, 1}};
  Output<std::int64_t> n_{this, "./n", "pixels of the ball blob"};
  Output<bool> seen_{this, "./seen", "n >= min_pixels, or a faint smudge"};
  Output<double> ms_{this, "./ms", "processing time of the last frame, ms"};
  Param<std::int64_t> h_min_{this, "h_min", {5, 0, 179}, "hue lower bound (OpenCV 0..179)"};
  Param<std::int64_t> h_max_{this, "h_max", {25, 0, 179}, "hue upper bound"};
  Param<std::int64_t> s_min_{this, "s_min", {80, 0, 255}, "saturation lower bound"};
  Param<std::int64_t> v_min_{this, "v_min", {70, 0, 255}, "value lower bound"};
  Param<std::int64_t> min_pixels_{
      this, "min_pixels", {8, 1, 100000}, "smallest blob that counts as the ball"};
  Param<std::int64_t> faint_contrast_{this,
                                      "faint_contrast",
                                      {10, 0, 255},
                                      "no blob: a warm smudge this much warmer (R - B) than all "
                                      "around it is the ball (far, blurred); 0 off"};
  bool warned_ = false; // one line for a bad header, not one per frame
  cv::Mat bgr_;
  BallDetector det_;
};

int main(int argc, char **argv) {
  return run_component<BallPerception>(argc, argv);
}

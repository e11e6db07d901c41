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
#include <cmath>
#include <cstdio>
#include <opencv2/imgproc.hpp>
#include <optional>

#include "ball_detector.hpp"
#include "fb/component.hpp"
#include "fb/logging.hpp"
#include "fb/nao/camera.hpp"
#include "fb/nao/frame.hpp"
#include "fb/nao/io.hpp"
#include "fb/nao/joints.hpp"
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
    BallThresholds t{int(h_min_),      int(h_max_),          int(s_min_),         int(v_min_),
                     int(min_pixels_), int(faint_contrast_), double(v_relative_), int(v_floor_)};
    nao::BallGate gate = gate_for(h);
    // A joint reading that is no angle (a peer's NaN) places the camera nowhere: no gate and no
    // bearing for the frame (FollowBall links the bearing to Turn/rotation), said once.
    const bool placed = std::isfinite(gate.yaw) && std::isfinite(gate.pitch);
    if (!placed && !warned_joints_)
      log::warn("HeadYaw/HeadPitch position {} {}: not angles: no ground gate or bearing", gate.yaw,
                gate.pitch);
    warned_joints_ |= !placed;
    const nao::BallGate *g = ground_gate_ && placed ? &gate : nullptr;
    BallSeen b;
    // Read in place: BGR through the colour table, HSV by the thresholds directly.
    if (h.format == PixelFormat::bgr8) {
      b = det_.detect_bgr(cv::Mat(int(h.height), int(h.width), CV_8UC3, px, h.stride), t, g);
    } else if (h.format == PixelFormat::hsv8) {
      b = det_.detect(cv::Mat(int(h.height), int(h.width), CV_8UC3, px, h.stride), t, g);
    } else if (h.format == PixelFormat::yuv422) {
      // The real Nao's native format (YUYV): one conversion to BGR first.
      b = det_.detect_bgr(nao::to_bgr(h, px, bgr_), t, g);
    } else {
      return publish({}, v->seq(), t0);
    }
    // Where on the ground, from the same joints the gate used: the bearing FollowBall's final
    // alignment connects to Turn (at this rate, not at its 2 Hz decisions).
    std::optional<Eigen::Vector2d> at;
    if (b.seen && placed)
      at = gate.ground(b.x, b.y);
    publish(b, v->seq(), t0, at);
  }

private:
  // Where the camera looked: the head's joints now, the pitch's motion since the last step
  // widening the margin (the frame is up to a frame period older than the readings).
  nao::BallGate gate_for(const BlobHeader &h) {
    nao::BallGate g;
    g.cam = nao::CameraModel::named(model_.value_or("v3"), int(h.width), int(h.height));
    g.yaw = yaw_pos_.value_or(0.0), g.pitch = pitch_pos_.value_or(0.0);
    g.bottom = camera_.value_or("top") == "bottom";
    g.geo = nao::tilted_by(imu_angles_.value_or({}));
    double t = now_s(),
           rate = last_t_ > 0 && t > last_t_ ? (g.pitch - last_pitch_) / (t - last_t_) : 0;
    if (std::isfinite(g.pitch))
      last_t_ = t, last_pitch_ = g.pitch;
    g.margin = gate_margin_ + std::min(0.3, std::abs(rate) * 0.05);
    return g;
  }
  void publish(BallSeen b, std::uint64_t frame, std::chrono::steady_clock::time_point t0,
               std::optional<Eigen::Vector2d> at = std::nullopt) {
    bearing_.write(at ? std::atan2(at->y(), at->x()) : 0.0);
    distance_.write(at ? at->norm() : 0.0);
    if (!b.seen)
      b.x = b.y = 0;
    ball_.write({b.x, b.y, std::int64_t(b.n), b.seen, std::int64_t(frame)});
    x_.write(b.x);
    y_.write(b.y);
    n_.write(std::int64_t(b.n));
    seen_.write(b.seen);
    rejected_.write(std::int64_t(b.rejected_horizon + b.rejected_size));
    rejected_horizon_.write(std::int64_t(b.rejected_horizon));
    rejected_size_.write(std::int64_t(b.rejected_size));
    v_floor_out_.write(std::int64_t(b.v_floor));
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
  Output<double> bearing_{this,
                          "./bearing",
                          "the ball's bearing from the body on the ground, rad, + left (0: not "
                          "seen)",
                          {-M_PI, M_PI}};
  Output<double> distance_{this, "./distance",
                           "the ball's ground distance from the body, m (0: not seen)"};
  Output<std::int64_t> rejected_{this, "./rejected", "blobs refused as the ball in this frame"};
  Output<std::int64_t> rejected_horizon_{this, "./rejected/horizon",
                                         "of them: above the horizon (their ray meets no ground)"};
  Output<std::int64_t> rejected_size_{this, "./rejected/size",
                                      "of them: too small or large for their ground distance"};
  Output<std::int64_t> v_floor_out_{this, "./v_floor", "the brightness floor of this frame"};
  Input<double> yaw_pos_{this, nao::kHeadYawPosition, "rad"};
  Input<double> pitch_pos_{this, nao::kHeadPitchPosition, "rad"};
  // FollowBall picks the camera from this percept: the frame's camera is the one it picked before.
  Input<std::string> camera_{
      this, nao::kCameraActive, "top / bottom (the frame's camera)", {}, Flow::feedback};
  Input<std::string> model_{this, nao::kCameraModel, "v3 / v4 / v6: the field of view"};
  Input<std::vector<double>> imu_angles_{this, nao::kImuAngles, "the torso's roll, pitch (rad)"};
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
  Param<double> v_relative_{this,
                            "v_relative",
                            {0.5, 0, 4},
                            "brightness floor: min(v_min, this x the frame's mean V); 0: v_min"};
  Param<std::int64_t> v_floor_{this, "v_floor", {16, 0, 255}, "the floor's lowest value"};
  Param<bool> ground_gate_{
      this, "ground_gate", {true}, "refuse blobs above the horizon or of a size no ball there has"};
  Param<double> gate_margin_{
      this, "gate_margin", {0.08, 0, 1}, "rad of error allowed in a blob's ray (joint lag, sway)"};
  double last_t_ = 0, last_pitch_ = 0;
  bool warned_ = false,
       warned_joints_ = false; // one line for a bad header or joints, not per frame
  cv::Mat bgr_;
  BallDetector det_;
};

int main(int argc, char **argv) {
  return run_component<BallPerception>(argc, argv);
}

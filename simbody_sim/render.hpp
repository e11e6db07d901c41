// The simulated camera: a pinhole view of the field, its lines and the ball, drawn with OpenCV.
// No Simbody here (C++20 like the rest); the simulator passes in poses.
#pragma once

#include <Eigen/Geometry>
#include <cstdint>
#include <opencv2/core.hpp>

#include "fb/nao/camera.hpp"
#include "plant.hpp"

namespace fb::sim {

struct Field {
  double length = 9.0, width = 6.0; // SPL today; 6 x 4 for 2009
  double border = 0.7;              // carpet beyond the lines
  bool lines = true;
};

struct Look {
  cv::Vec3b ball_bgr{0, 110, 255}; // orange
  double ball_radius = 0.0325;     // 65 mm
  double noise_sigma = 0;          // Gaussian pixel noise, grey levels
  double blur = 0;                 // Gaussian blur sigma, px
  double brightness = 1.0;         // lighting change
  double gain = 1.0;               // the camera's exposure x gain (AutoExposure::gain)
};

// The camera's auto-exposure, as the Nao's sensors run one: the next frame's gain from this
// frame's mean brightness, kept within [lo, hi] (grey levels of luma) by a gain in
// [min_gain, max_gain], moving part of the way each frame (a sensor settles over a few frames).
// Inside the band the gain stays as it is: a frame at the hall's usual light is never touched,
// and a dark hall (lighting 0.15) is brought up as far as max_gain allows.
struct AutoExposure {
  bool on = true;
  double lo = 70, hi = 170, min_gain = 0.5, max_gain = 4, rate = 0.6;
  double gain = 1;
  // Measures a rendered frame (BGR, before any colour-space conversion), on a sparse grid.
  void update(const cv::Mat &bgr);
};

// A camera's world pose from the head link's, as the body carries it (Plant::head()).
inline Eigen::Isometry3d camera_pose(const Frame3 &head, bool bottom) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(head.R.data());
  T.translation() = Eigen::Vector3d(head.p[0], head.p[1], head.p[2]);
  return T * nao::camera_on_head(bottom);
}

// Renders into `out` (CV_8UC3 BGR, camera.width x camera.height; may wrap a blob in place).
void render(const nao::CameraModel &camera, const Eigen::Isometry3d &T_world_camera,
            const Field &field, const Eigen::Vector3d &ball, const Look &look, std::uint64_t seed,
            cv::Mat &out);

} // namespace fb::sim

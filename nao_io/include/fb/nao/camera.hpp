// Camera geometry of the Nao, in Eigen: intrinsics from the field of view, the camera's pose on
// the head, projection of a point to a pixel and of a pixel to a bearing. Frames: x forward, y
// left, z up (robot and camera alike); image u to the right, v down.
#pragma once

#include <Eigen/Geometry>
#include <cmath>
#include <optional>
#include <string>
#include <vector>

#include "fb/nao/io.hpp"

namespace fb::nao {

struct CameraModel {
  int width = 640, height = 480;
  double hfov = 47.8 * M_PI / 180, vfov = 36.8 * M_PI / 180; // Nao V3 top camera
  double fx() const { return (width / 2.0) / std::tan(hfov / 2); }
  double fy() const { return (height / 2.0) / std::tan(vfov / 2); }
  double cx() const { return (width - 1) / 2.0; }
  double cy() const { return (height - 1) / 2.0; }

  static CameraModel v3(int w = 640, int h = 480) {
    return {w, h, 47.8 * M_PI / 180, 36.8 * M_PI / 180};
  }
  static CameraModel v4(int w = 640, int h = 480) {
    return {w, h, 60.9 * M_PI / 180, 47.6 * M_PI / 180};
  }
  // The V6's (OV5640 behind its lens; Aldebaran's "NAO V6 video camera": 56.3 x 43.7 deg).
  static CameraModel v6(int w = 640, int h = 480) {
    return {w, h, 56.3 * M_PI / 180, 43.7 * M_PI / 180};
  }
  // By Camera/model's value; anything but "v4" or "v6" is the V3 (the paper's robot).
  static CameraModel named(const std::string &model, int w = 640, int h = 480) {
    return model == "v4" ? v4(w, h) : model == "v6" ? v6(w, h) : v3(w, h);
  }

  // Pixel of a point given in the camera frame; nothing if it is behind the camera.
  std::optional<Eigen::Vector2d> project(const Eigen::Vector3d &p) const {
    if (p.x() <= 1e-6)
      return std::nullopt;
    return Eigen::Vector2d(cx() - fx() * p.y() / p.x(), cy() - fy() * p.z() / p.x());
  }
  // Unit direction (camera frame) through a pixel.
  Eigen::Vector3d bearing(double u, double v) const {
    return Eigen::Vector3d(1.0, (cx() - u) / fx(), (cy() - v) / fy()).normalized();
  }
  // [-1,1] image coordinates of a pixel (the paper's fig. 5: x right, y down; 0 at the centre).
  Eigen::Vector2d normalized(double u, double v) const {
    return Eigen::Vector2d((u - cx()) / (width / 2.0), (v - cy()) / (height / 2.0));
  }
};

inline constexpr double kBallRadius = 0.0325; // m: the SPL ball, 65 mm

// Nao head geometry: neck on the torso, cameras on the head (pitch) link.
struct HeadGeometry {
  double neck_height = kNeckHeight; // torso origin on the ground plane
  // The torso's tilt (IMU/angles: roll, pitch, + forward), about its origin neck_offset below
  // the neck: a walking Nao leans (0.1 rad standing), and its cameras look down that much more
  // than the head's pitch says (a ball then seems 3-5 cm further than it is, at the feet).
  double torso_roll = 0, torso_pitch = 0;
  double neck_offset = 0.1265; // m: HeadYaw's axis over the torso origin (fb/nao/nao_v6.hpp)
  Eigen::Vector3d top_camera{0.05871, 0.0, 0.06364}; // in the head frame (V4 figures)
  double top_pitch = 1.2 * M_PI / 180;
  Eigen::Vector3d bottom_camera{0.05071, 0.0, 0.01774};
  double bottom_pitch = 39.7 * M_PI / 180;
};

// The geometry with the torso's tilt from IMU/angles (roll, pitch), where the body reports a
// plausible one (the articulated Nao; the planar model has none: level).
inline HeadGeometry tilted_by(const std::vector<double> &imu) {
  HeadGeometry g;
  if (imu.size() == 2 && std::isfinite(imu[0]) && std::isfinite(imu[1]) && std::abs(imu[0]) < 0.5 &&
      std::abs(imu[1]) < 0.5)
    g.torso_roll = imu[0], g.torso_pitch = imu[1];
  return g;
}

// A camera's pose on the head (HeadPitch) link: where a V6 head carries it, pitched down.
inline Eigen::Isometry3d camera_on_head(bool bottom, const HeadGeometry &g = {}) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translate(bottom ? g.bottom_camera : g.top_camera);
  T.rotate(Eigen::AngleAxisd(bottom ? g.bottom_pitch : g.top_pitch, Eigen::Vector3d::UnitY()));
  return T;
}

// World pose of a camera: robot at (x, y, theta) on the ground, head at (yaw, pitch), positive
// pitch looks down as on the Nao (the planar model's head: the neck at a fixed height).
inline Eigen::Isometry3d camera_pose(double x, double y, double theta, double yaw, double pitch,
                                     bool bottom, const HeadGeometry &g = {}) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translate(Eigen::Vector3d(x, y, 0)).rotate(Eigen::AngleAxisd(theta, Eigen::Vector3d::UnitZ()));
  T.translate(Eigen::Vector3d(0, 0, g.neck_height - g.neck_offset))
      .rotate(Eigen::AngleAxisd(g.torso_pitch, Eigen::Vector3d::UnitY()))
      .rotate(Eigen::AngleAxisd(g.torso_roll, Eigen::Vector3d::UnitX()))
      .translate(Eigen::Vector3d(0, 0, g.neck_offset))
      .rotate(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()));
  T.rotate(Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()));
  return T * camera_on_head(bottom, g);
}

// Where on the ground (robot frame: x forward, y left, origin under the torso) the centre of a
// ball of radius r lies that a camera sees at normalised image position (nx, ny) (the [-1,1]
// coordinates of CameraModel::normalized). Nothing when that ray does not go down. Near the
// feet this differs much from "yaw + image column": the bottom camera looks steeply down.
inline std::optional<Eigen::Vector2d> ground_point(const CameraModel &cam, double yaw, double pitch,
                                                   bool bottom, double nx, double ny,
                                                   double r = kBallRadius,
                                                   const HeadGeometry &g = {}) {
  Eigen::Isometry3d T = camera_pose(0, 0, 0, yaw, pitch, bottom, g);
  double u = cam.cx() + nx * cam.width / 2.0, v = cam.cy() + ny * cam.height / 2.0;
  Eigen::Vector3d d = T.linear() * cam.bearing(u, v), o = T.translation();
  if (d.z() >= -1e-6)
    return std::nullopt;
  Eigen::Vector3d p = o + (r - o.z()) / d.z() * d;
  return Eigen::Vector2d(p.x(), p.y());
}

// The nearest ground a camera sees straight ahead at a pitch (its image's bottom edge, for a ball
// of radius r): where the top camera loses a ball at the feet, so where to switch cameras.
inline double nearest_ground(const CameraModel &cam, double pitch, bool bottom,
                             double r = kBallRadius, const HeadGeometry &g = {}) {
  auto p = ground_point(cam, 0, pitch, bottom, 0, 1, r, g);
  return p ? p->norm() : 0.0;
}

} // namespace fb::nao

// Whether a blob can be the ball on the ground, from where the camera looked (B-Human's ball
// candidates are checked so too): a ball lies on the field, so its centre's ray goes down from
// the camera, and its size in the image is what a 65 mm ball at that ray's ground distance has.
// Phantoms from noise in a dark hall are neither: nearly all lie above the horizon (on the walls)
// and the rest are far too small for where they are. The joint readings lag the frame a little
// and the body sways, so every test allows `margin` of error in the ray's elevation, and a blob
// at the image border (partly outside) or partly hidden needs only a sliver of the disc.
// BallPerception (C++) and the Python example's (followball.nao.BallGate) use it alike.
#pragma once

#include <algorithm>
#include <cmath>
#include <optional>

#include "fb/nao/camera.hpp"

namespace fb::nao {

enum class BallReject { none, above_horizon, too_small, too_large };

struct BallGate {
  CameraModel cam;
  double yaw = 0, pitch = 0; // the head's joints when the frame was taken (rad)
  bool bottom = false;       // which camera
  HeadGeometry geo;          // the torso's tilt too, where the body reports one
  double margin = 0.08;      // rad: how far off the ray's elevation may be
  double min_fill = 0.2;     // a blob smaller than this part of the ball's disc is not the ball
  // ... and at the image border (the ball partly outside) this part: a sliver of a ball at the
  // feet is hundreds of pixels, a speck of noise there tens (Head, following it to the border,
  // once held a phantom at the edge for a whole run).
  double min_fill_border = 0.03;
  double max_fill = 2.5; // nor one larger than this many discs (+ max_extra pixels)
  double max_extra = 60;

  // The disc a ball shows along a ray of that depression: pi (fx R / D)^2 at the slant distance
  // D = h / sin(depression), h the camera's height over the ball's centre.
  double disc(const Eigen::Isometry3d &T, double dep) const {
    double h = T.translation().z() - kBallRadius;
    if (dep <= 0 || h <= 0)
      return 0.0;
    double D = std::max(h / std::sin(std::min(dep, M_PI / 2)), kBallRadius * 1.01);
    double r = cam.fx() * std::tan(std::asin(kBallRadius / D));
    return M_PI * r * r;
  }

  // How far below the horizon (rad) the ray through image point (x, y) of camera pose T points.
  double depression_of(const Eigen::Isometry3d &T, double x, double y) const {
    Eigen::Vector3d d =
        T.linear() * cam.bearing(cam.cx() + x * cam.width / 2.0, cam.cy() + y * cam.height / 2.0);
    return -std::asin(std::clamp(d.z(), -1.0, 1.0));
  }

  // x, y: the blob's centroid in [-1,1]; n its pixels; at_border: it touches the image's edge.
  BallReject check(double x, double y, int n, bool at_border) const {
    Eigen::Isometry3d T = camera_pose(0, 0, 0, yaw, pitch, bottom, geo);
    double depression = depression_of(T, x, y);
    if (depression < -margin)
      return BallReject::above_horizon;
    // The farthest and the nearest ball the margin allows.
    if (n < (at_border ? min_fill_border : min_fill) * disc(T, depression - margin))
      return BallReject::too_small;
    if (depression + margin > 0 && n > max_fill * disc(T, depression + margin) + max_extra)
      return BallReject::too_large;
    return BallReject::none;
  }

  // Where on the ground the ball's centre lies that (x, y) shows: the bearing and distance a
  // percept reports, from the same joints the checks used.
  std::optional<Eigen::Vector2d> ground(double x, double y) const {
    return ground_point(cam, yaw, pitch, bottom, x, y, kBallRadius, geo);
  }

  // A faint warm smudge (BallThresholds::faint_contrast) is a far ball or nothing: refused above
  // the horizon and where even the farthest ball the margin allows would be more than
  // faint_max_disc pixels (a near ball is big and saturated, never faint).
  double faint_max_disc = 150;
  BallReject check_faint(double x, double y) const {
    Eigen::Isometry3d T = camera_pose(0, 0, 0, yaw, pitch, bottom, geo);
    double depression = depression_of(T, x, y);
    if (depression < -margin)
      return BallReject::above_horizon;
    return disc(T, depression - margin) > faint_max_disc ? BallReject::too_small : BallReject::none;
  }
};

} // namespace fb::nao

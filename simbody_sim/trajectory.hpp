// What is left of a session on disk: the trajectory as CSV (every 10 ms) and a top-down picture
// of the field with the robot's and the ball's paths.
#pragma once

#include <fstream>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "render.hpp"

namespace fb::sim {

class Trajectory {
public:
  // csv: "" for none.
  explicit Trajectory(const std::string &csv);
  void row(double t, double rx, double ry, double rtheta, double yaw, double pitch, double bx,
           double by, double dist, double bearing);
  // Every tenth row goes into the picture.
  void sample(double rx, double ry, double rtheta, double bx, double by);
  // false if the file cannot be written.
  bool write_png(const std::string &file, const Field &field) const;

private:
  std::ofstream csv_;
  std::vector<cv::Point2d> robot_, ball_;
  std::vector<double> heading_;
};

} // namespace fb::sim

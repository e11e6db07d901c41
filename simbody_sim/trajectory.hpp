// What is left of a session on disk: the trajectory as CSV (every 10 ms; the articulated Nao's
// every 12 ms cycle), a top-down picture of the field with the robot's and the ball's paths, and
// for the articulated Nao the joints' trace (every cycle: measured and commanded angles, IMU,
// FSRs).
#pragma once

#include <fstream>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "render.hpp"

namespace fb::sim {

class Trajectory {
public:
  // csv, joints_csv: "" for none. failed() names a file that could not be opened.
  explicit Trajectory(const std::string &csv, const std::string &joints_csv = "");
  const std::string &failed() const { return failed_; }
  void row(double t, double rx, double ry, double rtheta, double yaw, double pitch, double bx,
           double by, double dist, double bearing);
  // One cycle of the joints' trace: time, then the columns its header names.
  bool wants_joints() const { return joints_.is_open(); }
  void joints_row(double t, const std::vector<double> &values);
  // Every tenth row goes into the picture.
  void sample(double rx, double ry, double rtheta, double bx, double by);
  // false if the file cannot be written.
  bool write_png(const std::string &file, const Field &field) const;

private:
  std::ofstream csv_, joints_;
  std::string failed_;
  std::vector<cv::Point2d> robot_, ball_;
  std::vector<double> heading_;
};

} // namespace fb::sim

#include "trajectory.hpp"

#include "png.hpp"

#include "fb/nao/nao_v6.hpp"

#include <cmath>
#include <opencv2/imgproc.hpp>

namespace fb::sim {

Trajectory::Trajectory(const std::string &csv, const std::string &joints_csv) {
  if (!joints_csv.empty()) {
    joints_.open(joints_csv);
    if (!joints_)
      failed_ = joints_csv;
    joints_ << "t";
    for (const char *what : {"q_", "cmd_"})
      for (const auto &j : nao::v6::kJointSpecs)
        joints_ << "," << what << j.name;
    joints_ << ",imu_roll,imu_pitch,gyro_x,gyro_y,gyro_z,acc_x,acc_y,acc_z";
    for (const char *f : {"l_fl", "l_fr", "l_rl", "l_rr", "r_fl", "r_fr", "r_rl", "r_rr"})
      joints_ << ",fsr_" << f;
    joints_ << ",torso_height\n";
  }
  if (csv.empty())
    return;
  csv_.open(csv);
  if (!csv_)
    failed_ = csv;
  csv_ << "t,robot_x,robot_y,robot_theta,head_yaw,head_pitch,ball_x,ball_y,ball_distance,ball_"
          "bearing\n";
}

void Trajectory::joints_row(double t, const std::vector<double> &values) {
  joints_ << t;
  for (double v : values)
    joints_ << "," << v;
  joints_ << "\n";
}

void Trajectory::row(double t, double rx, double ry, double rtheta, double yaw, double pitch,
                     double bx, double by, double dist, double bearing) {
  if (csv_.is_open())
    csv_ << t << "," << rx << "," << ry << "," << rtheta << "," << yaw << "," << pitch << "," << bx
         << "," << by << "," << dist << "," << bearing << "\n";
}

void Trajectory::sample(double rx, double ry, double rtheta, double bx, double by) {
  robot_.emplace_back(rx, ry);
  heading_.push_back(rtheta);
  ball_.emplace_back(bx, by);
}

bool Trajectory::write_png(const std::string &file, const Field &field) const {
  const double scale = 80; // px per m
  const cv::Scalar line(245, 245, 245), ball(0, 110, 255), robot(255, 80, 40);
  int W = int((field.length + 2 * field.border) * scale),
      H = int((field.width + 2 * field.border) * scale);
  cv::Mat img(H, W, CV_8UC3, cv::Scalar(40, 120, 30));
  auto px = [&](cv::Point2d p) {
    return cv::Point(int((p.x + field.length / 2 + field.border) * scale),
                     int((field.width / 2 + field.border - p.y) * scale));
  };
  cv::rectangle(img, px({-field.length / 2, field.width / 2}),
                px({field.length / 2, -field.width / 2}), line, 2);
  cv::line(img, px({0, field.width / 2}), px({0, -field.width / 2}), line, 2);
  cv::circle(img, px({0, 0}), int(0.75 * scale), line, 2);
  for (std::size_t i = 1; i < ball_.size(); ++i)
    cv::line(img, px(ball_[i - 1]), px(ball_[i]), ball, 2);
  for (std::size_t i = 1; i < robot_.size(); ++i)
    cv::line(img, px(robot_[i - 1]), px(robot_[i]), robot, 2);
  for (std::size_t i = 0; i < robot_.size(); i += 5) {
    cv::Point2d tip =
        robot_[i] + cv::Point2d(0.15 * std::cos(heading_[i]), 0.15 * std::sin(heading_[i]));
    cv::line(img, px(robot_[i]), px(tip), cv::Scalar(255, 255, 0), 1);
  }
  if (!ball_.empty())
    cv::circle(img, px(ball_.back()), 5, ball, cv::FILLED);
  if (!robot_.empty())
    cv::circle(img, px(robot_.back()), 6, robot, cv::FILLED);
  return write_png_bgr(file, img.data, img.cols, img.rows, img.step);
}

} // namespace fb::sim

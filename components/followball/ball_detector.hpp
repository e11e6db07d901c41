// The ball detector behind BallPerception, as a function (tests run it on rendered frames).
#pragma once

#include <opencv2/imgproc.hpp>

namespace fb {

struct BallThresholds {
  int h_min = 5, h_max = 25, s_min = 120, v_min = 70, min_pixels = 20;
};

struct BallSeen {
  double x = 0, y = 0; // [-1,1], x right, y down, 0 = image centre
  int n = 0;           // pixels of the largest orange blob
  bool seen = false;
};

// hsv: CV_8UC3, OpenCV HSV (H 0..179). Scratch Mats are reused between calls.
struct BallDetector {
  cv::Mat mask, labels, stats, centroids;
  BallSeen detect(const cv::Mat &hsv, const BallThresholds &t) {
    cv::inRange(hsv, cv::Scalar(t.h_min, t.s_min, t.v_min), cv::Scalar(t.h_max, 255, 255), mask);
    int n = cv::connectedComponentsWithStats(mask, labels, stats, centroids, 8, CV_32S);
    int best = -1, best_area = 0;
    for (int i = 1; i < n; ++i) {
      int a = stats.at<int>(i, cv::CC_STAT_AREA);
      if (a > best_area) best_area = a, best = i;
    }
    BallSeen r;
    r.n = best_area;
    if (best < 0 || best_area < t.min_pixels) return r;
    double cx = centroids.at<double>(best, 0), cy = centroids.at<double>(best, 1);
    r.x = (cx - (hsv.cols - 1) / 2.0) / (hsv.cols / 2.0);
    r.y = (cy - (hsv.rows - 1) / 2.0) / (hsv.rows / 2.0);
    r.seen = true;
    return r;
  }
};

} // namespace fb

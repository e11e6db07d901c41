// The ball detector behind BallPerception, as a function (tests run it on rendered frames).
//
// Why not cvtColor + inRange + connectedComponents on the whole frame: the colour conversion alone
// is ~2.5 ms per 640x480 frame on one core here. Instead, as RoboCup teams have done since the
// paper's days, a colour table answers "is this BGR pixel orange?" with one lookup (6 bits per
// channel, 256 KiB, rebuilt from the HSV thresholds when they change), the blobs are labelled on
// a half-resolution grid (a 20-pixel ball still covers ~5 grid points), and only the largest
// blob's box is looked at in full resolution for its pixel count and centroid. Largest blob,
// not morphology: noise specks and other orange bits are separate blobs and never move the
// centroid, and it costs nothing extra.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <opencv2/imgproc.hpp>

namespace fb {

struct BallThresholds {
  // s_min 80 and 8 pixels find a ball 7 m away through blur 4 and noise 14 (120 and 20 did not),
  // with no false ball in 2160 noisy, dim and bright frames without one.
  int h_min = 5, h_max = 25, s_min = 80, v_min = 70, min_pixels = 8;
  friend bool operator==(const BallThresholds &, const BallThresholds &) = default;
};

struct BallSeen {
  double x = 0, y = 0; // [-1,1], x right, y down, 0 = image centre
  int n = 0;           // pixels of the largest orange blob
  bool seen = false;
};

// BGR -> orange, 6 bits per channel.
class ColourTable {
public:
  void build(const BallThresholds &t) {
    if (table_ && t == built_)
      return;
    if (!table_)
      table_ = std::make_unique<std::array<std::uint8_t, 1 << 18>>();
    cv::Mat bgr(1, 1 << 18, CV_8UC3), hsv;
    for (int i = 0; i < (1 << 18); ++i)
      bgr.at<cv::Vec3b>(0, i) = {std::uint8_t(((i >> 12) & 63) * 4 + 2),
                                 std::uint8_t(((i >> 6) & 63) * 4 + 2),
                                 std::uint8_t((i & 63) * 4 + 2)};
    cv::cvtColor(bgr, hsv, cv::COLOR_BGR2HSV);
    for (int i = 0; i < (1 << 18); ++i) {
      const cv::Vec3b p = hsv.at<cv::Vec3b>(0, i);
      (*table_)[std::size_t(i)] =
          p[0] >= t.h_min && p[0] <= t.h_max && p[1] >= t.s_min && p[2] >= t.v_min;
    }
    built_ = t;
  }
  bool operator()(const std::uint8_t *bgr) const {
    return (*table_)[std::size_t(bgr[0] >> 2) << 12 | std::size_t(bgr[1] >> 2) << 6 |
                     std::size_t(bgr[2] >> 2)];
  }

private:
  std::unique_ptr<std::array<std::uint8_t, 1 << 18>> table_;
  BallThresholds built_;
};

// Scratch Mats are reused between calls.
struct BallDetector {
  // OpenCV HSV (H 0..179), CV_8UC3.
  BallSeen detect(const cv::Mat &hsv, const BallThresholds &t) {
    return run(hsv, t, [&](const std::uint8_t *p) {
      return p[0] >= t.h_min && p[0] <= t.h_max && p[1] >= t.s_min && p[2] >= t.v_min;
    });
  }
  // BGR, CV_8UC3, through the colour table.
  BallSeen detect_bgr(const cv::Mat &bgr, const BallThresholds &t) {
    table.build(t);
    return run(bgr, t, [&](const std::uint8_t *p) { return table(p); });
  }

  ColourTable table;
  cv::Mat grid, labels, stats, centroids;

private:
  template <class IsOrange>
  BallSeen run(const cv::Mat &img, const BallThresholds &t, IsOrange &&is) {
    const int gw = img.cols / 2, gh = img.rows / 2;
    grid.create(gh, gw, CV_8UC1);
    for (int y = 0; y < gh; ++y) {
      const std::uint8_t *row = img.ptr<std::uint8_t>(2 * y);
      std::uint8_t *g = grid.ptr<std::uint8_t>(y);
      for (int x = 0; x < gw; ++x)
        g[x] = is(row + 6 * x) ? 255 : 0;
    }
    int n = cv::connectedComponentsWithStats(grid, labels, stats, centroids, 8, CV_32S);
    int best = -1, best_area = 0;
    for (int i = 1; i < n; ++i) {
      int a = stats.at<int>(i, cv::CC_STAT_AREA);
      if (a > best_area)
        best_area = a, best = i;
    }
    BallSeen r;
    if (best < 0)
      return r;
    // The blob's box in full resolution, one grid cell of margin for the edge pixels between
    // samples.
    int x0 = std::max(0, 2 * stats.at<int>(best, cv::CC_STAT_LEFT) - 2);
    int y0 = std::max(0, 2 * stats.at<int>(best, cv::CC_STAT_TOP) - 2);
    int x1 = std::min(
        img.cols,
        2 * (stats.at<int>(best, cv::CC_STAT_LEFT) + stats.at<int>(best, cv::CC_STAT_WIDTH)) + 2);
    int y1 = std::min(
        img.rows,
        2 * (stats.at<int>(best, cv::CC_STAT_TOP) + stats.at<int>(best, cv::CC_STAT_HEIGHT)) + 2);
    std::int64_t count = 0, sx = 0, sy = 0;
    for (int y = y0; y < y1; ++y) {
      const std::uint8_t *row = img.ptr<std::uint8_t>(y);
      for (int x = x0; x < x1; ++x)
        if (is(row + 3 * x))
          ++count, sx += x, sy += y;
    }
    r.n = int(count);
    if (count < t.min_pixels)
      return r;
    double cx = double(sx) / double(count), cy = double(sy) / double(count);
    r.x = (cx - (img.cols - 1) / 2.0) / (img.cols / 2.0);
    r.y = (cy - (img.rows - 1) / 2.0) / (img.rows / 2.0);
    r.seen = true;
    return r;
  }
};

} // namespace fb

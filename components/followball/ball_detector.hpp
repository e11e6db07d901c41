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

#include <algorithm>
#include <array>
#include <cstdint>
#include <memory>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "fb/nao/ball_gate.hpp"

namespace fb {

struct BallThresholds {
  // s_min 80 and 8 pixels find a ball 7 m away through blur 4 and noise 14 (120 and 20 did not),
  // with no false ball in 1728 noisy, dim and bright frames without one.
  int h_min = 5, h_max = 25, s_min = 80, v_min = 70, min_pixels = 8;
  // A far ball through heavy blur keeps neither its hue nor its saturation: it is a faint warm
  // smudge. When no blob passes the colour test, a BGR frame's red-minus-blue, averaged over a
  // window the size of such a smudge, is searched for a peak of at least this many grey levels
  // (0: off). The field, its white lines and the walls are not warmer than neutral (R - B <= 0).
  // 10: a ball 8 m away on the carpet through blur 5, noise 15 and dim light is found in most
  // frames, and no ball in 1728 frames without one (up to 7 gave false balls).
  int faint_contrast = 10;
  // The brightness floor follows the frame: min(v_min, v_relative x the frame's mean V), never
  // below v_floor. A ball is ~1.7x brighter than the carpet at any light, so a dark hall's ball
  // (V 30 at lighting 0.15, no exposure control) passes where a fixed V >= 70 lost it. 0: v_min.
  double v_relative = 0.5;
  int v_floor = 16;
  // A ball's blob is solid: of its n pixels, at least this part lie within the disc of n pixels
  // around its centroid (a disc, a half disc at the border, a blurred core: 0.8-1). Noise in a
  // dark frame makes sparse clusters (0.2-0.4) that no size test can tell from a far ball.
  double min_solidity = 0.55;
  // Noise makes small orange clusters and warm smudges by chance, more the stronger it is: with
  // the frame's noise estimated at sigma grey levels, a blob needs min_pixels + noise_pixels x
  // (sigma - 12) pixels, and a smudge faint_noise x sigma of contrast (0: as set).
  double noise_pixels = 1.0, faint_noise = 0.6;
  friend bool operator==(const BallThresholds &, const BallThresholds &) = default;
};

struct BallSeen {
  double x = 0, y = 0; // [-1,1], x right, y down, 0 = image centre
  int n = 0;           // pixels of the largest orange blob
  bool seen = false;
  // Blobs the gate (fb/nao/ball_gate.hpp) refused in this frame, by reason.
  int rejected_horizon = 0, rejected_size = 0, rejected_shape = 0;
  double solidity = 0; // of the blob taken (BallThresholds::min_solidity)
  int v_floor = 0;     // the brightness floor this frame was thresholded with
  double noise = 0;    // the frame's pixel noise, grey levels (estimated)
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
  // gate: where the camera looked (nullptr: every blob may be the ball).
  BallSeen detect(const cv::Mat &hsv, const BallThresholds &set,
                  const nao::BallGate *gate = nullptr) {
    const double sigma = noise_sigma(hsv, 2);
    const BallThresholds t = for_noise(set, sigma);
    const int v = floor(hsv, t, [](const std::uint8_t *p) { return p[2]; });
    BallSeen r = run(hsv, t, gate, [&](const std::uint8_t *p) {
      return p[0] >= t.h_min && p[0] <= t.h_max && p[1] >= t.s_min && p[2] >= v;
    });
    r.v_floor = v, r.noise = sigma;
    return r;
  }
  // BGR, CV_8UC3, through the colour table (hue and saturation; V = the largest channel).
  BallSeen detect_bgr(const cv::Mat &bgr, const BallThresholds &set,
                      const nao::BallGate *gate = nullptr) {
    const double sigma = noise_sigma(bgr, 1);
    const BallThresholds t = for_noise(set, sigma);
    BallThresholds hs = t;
    hs.v_min = 0;
    table.build(hs);
    const int v = floor(bgr, t, max3);
    BallSeen r = run(bgr, t, gate, [&](const std::uint8_t *p) { return table(p) && max3(p) >= v; });
    r.v_floor = v, r.noise = sigma;
    if (r.seen || t.faint_contrast <= 0)
      return r;
    r = faint(bgr, t, r);
    if (nao::BallReject why = r.seen && gate ? gate->check_faint(r.x, r.y) : nao::BallReject::none;
        why != nao::BallReject::none) {
      ++(why == nao::BallReject::above_horizon ? r.rejected_horizon : r.rejected_size);
      r.seen = false, r.x = r.y = 0;
    }
    return r;
  }

  ColourTable table;
  cv::Mat grid, labels, stats, centroids, warm, warm_box;
  std::vector<int> order;

private:
  // The pixel noise: the median difference of horizontal neighbours (every 8th pixel of one
  // channel) is 0.954 sigma for Gaussian noise; edges and texture are too few to move a median.
  double noise_sigma(const cv::Mat &img, int channel) {
    diffs.clear();
    for (int y = 4; y < img.rows; y += 8) {
      const std::uint8_t *row = img.ptr<std::uint8_t>(y);
      for (int x = 4; x + 1 < img.cols; x += 8)
        diffs.push_back(std::abs(int(row[3 * x + channel]) - int(row[3 * x + 3 + channel])));
    }
    if (diffs.empty())
      return 0;
    auto mid = diffs.begin() + std::ptrdiff_t(diffs.size() / 2);
    std::nth_element(diffs.begin(), mid, diffs.end());
    return *mid / 0.954;
  }
  static BallThresholds for_noise(BallThresholds t, double sigma) {
    t.min_pixels += int(std::lround(std::max(0.0, sigma - 12) * t.noise_pixels));
    if (t.faint_contrast > 0)
      t.faint_contrast = std::max(t.faint_contrast, int(std::lround(t.faint_noise * sigma)));
    return t;
  }
  std::vector<int> diffs;
  static int max3(const std::uint8_t *p) { return std::max({p[0], p[1], p[2]}); }
  // The frame's brightness floor (BallThresholds::v_relative), from every 8th pixel's V.
  template <class V> static int floor(const cv::Mat &img, const BallThresholds &t, V &&value) {
    if (t.v_relative <= 0)
      return t.v_min;
    std::int64_t sum = 0, n = 0;
    for (int y = 4; y < img.rows; y += 8) {
      const std::uint8_t *row = img.ptr<std::uint8_t>(y);
      for (int x = 4; x < img.cols; x += 8, ++n)
        sum += value(row + 3 * x);
    }
    double mean = n ? double(sum) / double(n) : 0;
    return std::clamp(int(t.v_relative * mean), std::min(t.v_floor, t.v_min), t.v_min);
  }

  // The faint-ball search (see BallThresholds::faint_contrast): per 2x2 cell the warmth
  // w = R - B - 0.1 (R + G + B) / 3 (the small brightness term puts white lines and the grey
  // walls below the green carpet), box-averaged over 7x7 cells (14 px: most of a 65 mm ball 7 m
  // away blurred by sigma 5 px), against the warmest of its surroundings
  // on all four sides 16 px away (so an edge or a wide warm region is no ball); then the
  // contrast-weighted centroid around the peak. n = the pixels of cells above half the contrast.
  BallSeen faint(const cv::Mat &img, const BallThresholds &t, BallSeen r) {
    const int gw = img.cols / 2, gh = img.rows / 2;
    warm.create(gh, gw, CV_32F);
    for (int y = 0; y < gh; ++y) {
      const std::uint8_t *a = img.ptr<std::uint8_t>(2 * y), *b = img.ptr<std::uint8_t>(2 * y + 1);
      float *w = warm.ptr<float>(y);
      for (int x = 0; x < gw; ++x) {
        const std::uint8_t *p = a + 6 * x, *q = b + 6 * x;
        int rb = int(p[2]) - p[0] + p[5] - p[3] + q[2] - q[0] + q[5] - q[3];
        int sum = p[0] + p[1] + p[2] + p[3] + p[4] + p[5] + q[0] + q[1] + q[2] + q[3] + q[4] + q[5];
        w[x] = (float(rb) - float(sum) * (0.1f / 3)) * 0.25f;
      }
    }
    constexpr int kBox = 7, kRing = 8; // cells: the smudge's window, its surround's distance
    cv::boxFilter(warm, warm_box, CV_32F, cv::Size(kBox, kBox));
    // A ball is warmer than the carpet on all four sides; an edge (the horizon, a line) is not.
    double peak = 0;
    cv::Point at;
    for (int y = kRing; y < gh - kRing; ++y) {
      const float *m = warm_box.ptr<float>(y), *up = warm_box.ptr<float>(y - kRing),
                  *dn = warm_box.ptr<float>(y + kRing);
      for (int x = kRing; x < gw - kRing; ++x) {
        float c = std::min(std::min(m[x] - m[x - kRing], m[x] - m[x + kRing]),
                           std::min(m[x] - up[x], m[x] - dn[x]));
        if (c > peak)
          peak = c, at = {x, y};
      }
    }
    if (peak < t.faint_contrast)
      return r;
    const float base = warm_box.at<float>(at.y, at.x) - float(peak);
    double sw = 0, sx = 0, sy = 0;
    int cells = 0;
    for (int y = std::max(0, at.y - kBox); y < std::min(gh, at.y + kBox + 1); ++y)
      for (int x = std::max(0, at.x - kBox); x < std::min(gw, at.x + kBox + 1); ++x) {
        float w = warm.at<float>(y, x) - base;
        cells += w >= peak / 2;
        if (w > 0)
          sw += w, sx += w * (2 * x + 0.5), sy += w * (2 * y + 0.5);
      }
    if (sw <= 0)
      return r;
    r.n = std::max(r.n, 4 * cells);
    r.x = (sx / sw - (img.cols - 1) / 2.0) / (img.cols / 2.0);
    r.y = (sy / sw - (img.rows - 1) / 2.0) / (img.rows / 2.0);
    r.seen = true;
    return r;
  }

  // The blobs by area, largest first (at most kCandidates): the first the gate lets through, with
  // min_pixels in full resolution, is the ball.
  template <class IsOrange>
  BallSeen run(const cv::Mat &img, const BallThresholds &t, const nao::BallGate *gate,
               IsOrange &&is) {
    constexpr int kCandidates = 6;
    const int gw = img.cols / 2, gh = img.rows / 2;
    grid.create(gh, gw, CV_8UC1);
    for (int y = 0; y < gh; ++y) {
      const std::uint8_t *row = img.ptr<std::uint8_t>(2 * y);
      std::uint8_t *g = grid.ptr<std::uint8_t>(y);
      for (int x = 0; x < gw; ++x)
        g[x] = is(row + 6 * x) ? 255 : 0;
    }
    int n = cv::connectedComponentsWithStats(grid, labels, stats, centroids, 8, CV_32S);
    order.clear();
    for (int i = 1; i < n; ++i)
      order.push_back(i);
    auto area = [&](int i) { return stats.at<int>(i, cv::CC_STAT_AREA); };
    const auto top = order.begin() + std::min<std::ptrdiff_t>(kCandidates, std::ssize(order));
    std::partial_sort(order.begin(), top, order.end(),
                      [&](int a, int b) { return area(a) != area(b) ? area(a) > area(b) : a < b; });
    BallSeen r;
    for (auto it = order.begin(); it != top; ++it) {
      BallSeen b = measure(img, *it, is);
      if (it == order.begin())
        r.n = b.n;
      if (b.n < t.min_pixels)
        break; // the others are smaller still
      if (b.solidity < t.min_solidity) {
        ++r.rejected_shape;
        continue;
      }
      int left = stats.at<int>(*it, cv::CC_STAT_LEFT), topy = stats.at<int>(*it, cv::CC_STAT_TOP);
      bool border = left == 0 || topy == 0 || left + stats.at<int>(*it, cv::CC_STAT_WIDTH) >= gw ||
                    topy + stats.at<int>(*it, cv::CC_STAT_HEIGHT) >= gh;
      nao::BallReject why = gate ? gate->check(b.x, b.y, b.n, border) : nao::BallReject::none;
      if (why == nao::BallReject::none) {
        b.rejected_horizon = r.rejected_horizon, b.rejected_size = r.rejected_size;
        b.rejected_shape = r.rejected_shape;
        b.seen = true;
        return b;
      }
      ++(why == nao::BallReject::above_horizon ? r.rejected_horizon : r.rejected_size);
    }
    return r;
  }

  // Blob i's pixels and centroid in full resolution: its box, one grid cell of margin for the
  // edge pixels between samples.
  template <class IsOrange> BallSeen measure(const cv::Mat &img, int i, IsOrange &is) const {
    int x0 = std::max(0, 2 * stats.at<int>(i, cv::CC_STAT_LEFT) - 2);
    int y0 = std::max(0, 2 * stats.at<int>(i, cv::CC_STAT_TOP) - 2);
    int x1 = std::min(
        img.cols,
        2 * (stats.at<int>(i, cv::CC_STAT_LEFT) + stats.at<int>(i, cv::CC_STAT_WIDTH)) + 2);
    int y1 = std::min(
        img.rows,
        2 * (stats.at<int>(i, cv::CC_STAT_TOP) + stats.at<int>(i, cv::CC_STAT_HEIGHT)) + 2);
    std::int64_t count = 0, sx = 0, sy = 0;
    for (int y = y0; y < y1; ++y) {
      const std::uint8_t *row = img.ptr<std::uint8_t>(y);
      for (int x = x0; x < x1; ++x)
        if (is(row + 3 * x))
          ++count, sx += x, sy += y;
    }
    BallSeen b;
    b.n = int(count);
    if (count == 0)
      return b;
    double cx = double(sx) / double(count), cy = double(sy) / double(count);
    b.x = (cx - (img.cols - 1) / 2.0) / (img.cols / 2.0);
    b.y = (cy - (img.rows - 1) / 2.0) / (img.rows / 2.0);
    // Solidity: the part of the pixels within the disc of `count` pixels about the centroid.
    const double r2 =
        (std::sqrt(double(count) / M_PI) + 0.5) * (std::sqrt(double(count) / M_PI) + 0.5);
    std::int64_t inside = 0;
    for (int y = y0; y < y1; ++y) {
      const std::uint8_t *row = img.ptr<std::uint8_t>(y);
      for (int x = x0; x < x1; ++x)
        inside += (x - cx) * (x - cx) + (y - cy) * (y - cy) <= r2 && is(row + 3 * x);
    }
    b.solidity = double(inside) / double(count);
    return b;
  }
};

} // namespace fb

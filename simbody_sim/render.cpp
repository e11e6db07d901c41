#include "render.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <opencv2/imgproc.hpp>
#include <vector>

namespace fb::sim {

namespace {

constexpr double kNear = 0.02;

// Gaussian pixel noise drawn afresh for every frame from its seed: each 64-bit word of a
// counter-based generator (splitmix64 of seed and index: no state, the same frame the same noise)
// gives four 16-bit uniforms, each mapped to a grey-level offset through the normal quantile table
// of this sigma. Independent patterns per frame and per seed (a shifted bank repeated phantoms in
// the same columns), ~1 ms a 640x480 frame where drawing normals with cv::RNG cost 10+ ms.
struct QuantileTable {
  double sigma = -1;
  std::vector<std::int16_t> offset; // 65536 quantiles of N(0, sigma), rounded
};

// The standard normal's quantile (Acklam's rational approximation, relative error < 1.2e-9:
// far below a grey level).
double normal_quantile(double p) {
  static const double a[] = {-3.969683028665376e+01, 2.209460984245205e+02,  -2.759285104469687e+02,
                             1.383577518672690e+02,  -3.066479806614716e+01, 2.506628277459239e+00};
  static const double b[] = {-5.447609879822406e+01, 1.615858368580409e+02, -1.556989798598866e+02,
                             6.680131188771972e+01, -1.328068155288572e+01};
  static const double c[] = {-7.784894002430293e-03, -3.223964580411365e-01, -2.400758277161838e+00,
                             -2.549732539343734e+00, 4.374664141464968e+00,  2.938163982698783e+00};
  static const double d[] = {7.784695709041462e-03, 3.224671290700398e-01, 2.445134137142996e+00,
                             3.754408661907416e+00};
  auto tail = [&](double q) {
    return (((((c[0] * q + c[1]) * q + c[2]) * q + c[3]) * q + c[4]) * q + c[5]) /
           ((((d[0] * q + d[1]) * q + d[2]) * q + d[3]) * q + 1);
  };
  if (p < 0.02425)
    return tail(std::sqrt(-2 * std::log(p)));
  if (p > 1 - 0.02425)
    return -tail(std::sqrt(-2 * std::log(1 - p)));
  double q = p - 0.5, r = q * q;
  return (((((a[0] * r + a[1]) * r + a[2]) * r + a[3]) * r + a[4]) * r + a[5]) * q /
         (((((b[0] * r + b[1]) * r + b[2]) * r + b[3]) * r + b[4]) * r + 1);
}

std::uint64_t splitmix64(std::uint64_t z) {
  z += 0x9e3779b97f4a7c15ULL;
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

void add_noise(cv::Mat &out, double sigma, std::uint64_t seed) {
  thread_local QuantileTable tab;
  if (tab.sigma != sigma) {
    tab.offset.resize(1 << 16);
    for (int i = 0; i < (1 << 16); ++i)
      tab.offset[std::size_t(i)] = std::int16_t(
          std::clamp(std::lround(sigma * normal_quantile((i + 0.5) / 65536.0)), -255L, 255L));
    tab.sigma = sigma;
  }
  const std::uint64_t key = splitmix64(seed);
  const std::int16_t *off = tab.offset.data();
  for (int y = 0; y < out.rows; ++y) {
    std::uint8_t *p = out.ptr<std::uint8_t>(y);
    const int n = out.cols * out.channels();
    for (int i = 0; i < n; i += 4) {
      const std::uint64_t word = splitmix64(key ^ (std::uint64_t(y) << 32 | std::uint64_t(i)));
      for (int k = 0; k < 4 && i + k < n; ++k) {
        int v = p[i + k] + off[(word >> (16 * k)) & 0xffff];
        p[i + k] = std::uint8_t(std::clamp(v, 0, 255));
      }
    }
  }
}

// Sutherland-Hodgman against the plane x = kNear in camera coordinates.
std::vector<Eigen::Vector3d> clip_near(const std::vector<Eigen::Vector3d> &poly) {
  std::vector<Eigen::Vector3d> out;
  for (std::size_t i = 0; i < poly.size(); ++i) {
    const Eigen::Vector3d &a = poly[i], &b = poly[(i + 1) % poly.size()];
    bool ain = a.x() >= kNear, bin = b.x() >= kNear;
    if (ain)
      out.push_back(a);
    if (ain != bin) {
      double t = (kNear - a.x()) / (b.x() - a.x());
      out.push_back(a + t * (b - a));
    }
  }
  return out;
}

// Projects ground polygons (clipped at the near plane) and fills them as one shape; nested
// contours make holes (a ring).
void fill_ground(cv::Mat &img, const nao::CameraModel &cam, const Eigen::Isometry3d &Tcw,
                 const std::vector<std::vector<Eigen::Vector2d>> &polys, const cv::Scalar &color,
                 int line_type = cv::LINE_8) { // AA on big polygons costs more than it shows
  std::vector<std::vector<cv::Point>> contours;
  for (auto &world_xy : polys) {
    std::vector<Eigen::Vector3d> pc;
    pc.reserve(world_xy.size());
    for (auto &p : world_xy)
      pc.push_back(Tcw * Eigen::Vector3d(p.x(), p.y(), 0));
    auto clipped = clip_near(pc);
    if (clipped.size() < 3)
      continue;
    std::vector<cv::Point> pts;
    for (auto &p : clipped) {
      auto uv = cam.project(p);
      if (!uv)
        continue;
      // 4-bit sub-pixel precision; far points clamp to keep integer maths sane.
      double u = std::clamp(uv->x(), -1e5, 1e5), v = std::clamp(uv->y(), -1e5, 1e5);
      pts.emplace_back(int(std::lround(u * 16)), int(std::lround(v * 16)));
    }
    if (pts.size() >= 3)
      contours.push_back(std::move(pts));
  }
  if (!contours.empty())
    cv::fillPoly(img, contours, color, line_type, 4);
}

void fill_ground_poly(cv::Mat &img, const nao::CameraModel &cam, const Eigen::Isometry3d &Tcw,
                      const std::vector<Eigen::Vector2d> &world_xy, const cv::Scalar &color) {
  fill_ground(img, cam, Tcw, {world_xy}, color);
}

void ground_line(cv::Mat &img, const nao::CameraModel &cam, const Eigen::Isometry3d &Tcw,
                 const Eigen::Vector2d &a, const Eigen::Vector2d &b, double width_m) {
  // A line is a thin ground quad, so it shrinks with distance like the real paint.
  Eigen::Vector2d d = (b - a).normalized(), n(-d.y(), d.x());
  n *= width_m / 2;
  fill_ground_poly(img, cam, Tcw, {a - n, b - n, b + n, a + n}, cv::Scalar(245, 245, 245));
}

} // namespace

void render(const nao::CameraModel &cam, const Eigen::Isometry3d &T_world_camera, const Field &f,
            const Eigen::Vector3d &ball, const Look &look, std::uint64_t seed, cv::Mat &out) {
  if (out.empty() || out.cols != cam.width || out.rows != cam.height || out.type() != CV_8UC3)
    out.create(cam.height, cam.width, CV_8UC3);
  const Eigen::Isometry3d Tcw = T_world_camera.inverse();
  out.setTo(cv::Scalar(150, 140, 130)); // walls / sky
  double L = f.length / 2 + f.border, W = f.width / 2 + f.border;
  fill_ground(out, cam, Tcw, {{{-L, -W}, {L, -W}, {L, W}, {-L, W}}}, cv::Scalar(40, 120, 30),
              cv::LINE_8);
  if (f.lines) {
    double l = f.length / 2, w = f.width / 2, lw = 0.05;
    ground_line(out, cam, Tcw, {-l, -w}, {l, -w}, lw);
    ground_line(out, cam, Tcw, {l, -w}, {l, w}, lw);
    ground_line(out, cam, Tcw, {l, w}, {-l, w}, lw);
    ground_line(out, cam, Tcw, {-l, w}, {-l, -w}, lw);
    ground_line(out, cam, Tcw, {0, -w}, {0, w}, lw);
    // Centre circle: a ring, outer and inner contour in one fill.
    std::vector<Eigen::Vector2d> outer, inner;
    for (int i = 0; i < 48; ++i) {
      double a = 2 * M_PI * i / 48;
      outer.emplace_back((0.75 + lw / 2) * std::cos(a), (0.75 + lw / 2) * std::sin(a));
      inner.emplace_back((0.75 - lw / 2) * std::cos(a), (0.75 - lw / 2) * std::sin(a));
    }
    fill_ground(out, cam, Tcw, {outer, inner}, cv::Scalar(245, 245, 245));
  }
  // The ball: a disc of the sphere's apparent radius at its centre's projection, shaded from a
  // light above (same hue throughout, so colour thresholds see all of it).
  Eigen::Vector3d pc = Tcw * ball;
  double dist = pc.norm();
  if (pc.x() > kNear && dist > look.ball_radius) {
    auto uv = cam.project(pc);
    double r = cam.fx() * std::tan(std::asin(look.ball_radius / dist));
    if (uv && r > 0.3) {
      const int shift = 4;
      cv::Point c(int(std::lround(uv->x() * 16)), int(std::lround(uv->y() * 16)));
      cv::Vec3b base = look.ball_bgr;
      cv::circle(out, c, int(std::lround(r * 16)),
                 cv::Scalar(base[0] * 0.75, base[1] * 0.75, base[2] * 0.8), cv::FILLED, cv::LINE_AA,
                 shift);
      if (r > 3) {
        cv::Point hl(int(std::lround((uv->x()) * 16)), int(std::lround((uv->y() - 0.25 * r) * 16)));
        cv::circle(out, hl, int(std::lround(r * 0.6 * 16)), cv::Scalar(base[0], base[1], base[2]),
                   cv::FILLED, cv::LINE_AA, shift);
      }
    }
  }
  if (look.brightness * look.gain != 1.0)
    out.convertTo(out, -1, look.brightness * look.gain, 0);
  if (look.blur > 0)
    cv::GaussianBlur(out, out, cv::Size(0, 0), look.blur);
  if (look.noise_sigma > 0)
    add_noise(out, look.noise_sigma, seed);
}

void AutoExposure::update(const cv::Mat &bgr) {
  if (!on || bgr.empty() || bgr.type() != CV_8UC3)
    return;
  double sum = 0;
  int n = 0;
  for (int y = 4; y < bgr.rows; y += 8) {
    const std::uint8_t *p = bgr.ptr<std::uint8_t>(y);
    for (int x = 4; x < bgr.cols; x += 8, ++n)
      sum += 0.114 * p[3 * x] + 0.587 * p[3 * x + 1] + 0.299 * p[3 * x + 2];
  }
  double mean = n ? sum / n : 0;
  if (mean >= lo && mean <= hi)
    return;
  // Proportional in the log: the gain that would bring the mean to the band's edge, part way.
  double want = gain * (mean < lo ? lo : hi) / std::max(mean, 1.0);
  gain = std::clamp(gain * std::pow(want / gain, rate), min_gain, max_gain);
}

} // namespace fb::sim

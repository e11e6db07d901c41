#include "render.hpp"

#include <cmath>
#include <opencv2/imgproc.hpp>
#include <random>
#include <vector>

namespace fb::sim {

namespace {

constexpr double kNear = 0.02;

// Gaussian pixel noise from a bank drawn once per sigma and size (drawing 900k normal samples per
// frame cost 10+ ms, most of a noisy run's time): twice the image's height of noise, split into
// its positive and negative parts so two saturating 8-bit operations add it exactly (a pixel has
// only one of them); each frame takes the rows from an offset its seed picks.
struct NoiseBank {
  double sigma = -1;
  cv::Size size;
  cv::Mat plus, minus;
};

void add_noise(cv::Mat &out, double sigma, std::uint64_t seed) {
  thread_local NoiseBank bank;
  if (bank.sigma != sigma || bank.size != out.size()) {
    cv::Mat n(out.rows * 2, out.cols, CV_16SC3);
    cv::RNG rng(0x5eedULL);
    rng.fill(n, cv::RNG::NORMAL, 0, sigma);
    n.convertTo(bank.plus, CV_8UC3); // saturates the negatives to 0
    cv::Mat neg = -n;
    neg.convertTo(bank.minus, CV_8UC3); // and the positives
    bank.sigma = sigma;
    bank.size = out.size();
  }
  std::uint64_t z = seed + 0x9e3779b97f4a7c15ULL; // splitmix64: neighbouring seeds, far offsets
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  int row = int((z ^ (z >> 31)) % std::uint64_t(out.rows));
  cv::Rect r(0, row, out.cols, out.rows);
  cv::add(out, bank.plus(r), out);
  cv::subtract(out, bank.minus(r), out);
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
  if (look.brightness != 1.0)
    out.convertTo(out, -1, look.brightness, 0);
  if (look.blur > 0)
    cv::GaussianBlur(out, out, cv::Size(0, 0), look.blur);
  if (look.noise_sigma > 0)
    add_noise(out, look.noise_sigma, seed);
}

} // namespace fb::sim

#include "kinematics.hpp"

#include <Eigen/Dense>
#include <algorithm>

#include "fb/nao/nao_v6.hpp"

namespace fb::walk {

namespace {

namespace v6 = nao::v6;

// The leg's six solids in kLinks, hip to foot.
constexpr std::array<std::size_t, 6> kLeft{13, 14, 15, 16, 17, 18}, kRight{19, 20, 21, 22, 23, 24};

const std::array<std::size_t, 6> &chain(Side s) {
  return s == Side::left ? kLeft : kRight;
}

// A joint's range; RHipYawPitch (mechanical only) has LHipYawPitch's.
std::pair<double, double> range(const v6::Link &l) {
  v6::J j = l.joint == v6::J::RHipYawPitch ? v6::J::LHipYawPitch : l.joint;
  const auto &spec = v6::kJointSpecs[v6::index(j)];
  return {spec.min, spec.max};
}

using Vec6 = Eigen::Matrix<double, 6, 1>;

// Position and orientation error of the sole at q against the target, position first.
Vec6 residual(Side side, const std::array<double, 6> &q, const Eigen::Isometry3d &target) {
  Eigen::Isometry3d at = sole_pose(side, LegAngles::of(q));
  Vec6 r;
  r.head<3>() = target.translation() - at.translation();
  Eigen::AngleAxisd d(target.linear() * at.linear().transpose());
  r.tail<3>() = d.angle() * d.axis();
  return r;
}

} // namespace

Eigen::Isometry3d sole_pose(Side side, const LegAngles &q) {
  const auto a = q.array();
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  for (std::size_t i = 0; i < 6; ++i) {
    const v6::Link &l = v6::kLinks[chain(side)[i]];
    Eigen::Vector3d axis(l.axis[0], l.axis[1], l.axis[2]);
    t = t * Eigen::Translation3d(l.offset[0], l.offset[1], l.offset[2]) *
        Eigen::AngleAxisd(a[i], axis.normalized());
  }
  return t * Eigen::Translation3d(0, 0, -v6::kFootHeight);
}

// Damped least squares on a finite-difference Jacobian: a dozen evaluations of six transforms per
// step, a few steps from the last cycle's angles (microseconds). Orientation weighs a tenth of
// position (1 mm against 0.01 rad), so a five-joint leg meets the position first.
std::optional<Reach> solve_leg(Side side, const Eigen::Isometry3d &sole, const LegAngles &seed,
                               std::optional<double> hip_yaw_pitch) {
  constexpr int kSteps = 30;
  constexpr double kEps = 1e-6, kDamping = 1e-6, kOrientationWeight = 0.1;
  std::array<double, 6> q = seed.array();
  if (hip_yaw_pitch)
    q[0] = *hip_yaw_pitch;
  const std::size_t first = hip_yaw_pitch ? 1 : 0, n = 6 - first;
  Eigen::DiagonalMatrix<double, 6> w;
  w.diagonal() << 1, 1, 1, kOrientationWeight, kOrientationWeight, kOrientationWeight;
  Vec6 r = residual(side, q, sole);
  for (int step = 0;
       step < kSteps && r.head<3>().norm() + kOrientationWeight * r.tail<3>().norm() > 1e-7;
       ++step) {
    Eigen::Matrix<double, 6, Eigen::Dynamic> jac(6, n);
    for (std::size_t k = 0; k < n; ++k) {
      auto dq = q;
      dq[first + k] += kEps;
      jac.col(Eigen::Index(k)) = (r - residual(side, dq, sole)) / kEps; // d(at)/dq = -d(r)/dq
    }
    Eigen::MatrixXd jw = w * jac;
    Eigen::VectorXd dx = (jw.transpose() * jw +
                          kDamping * Eigen::MatrixXd::Identity(Eigen::Index(n), Eigen::Index(n)))
                             .ldlt()
                             .solve(jw.transpose() * (w * r));
    for (std::size_t k = 0; k < n; ++k) {
      auto [lo, hi] = range(v6::kLinks[chain(side)[first + k]]);
      q[first + k] = std::clamp(q[first + k] + dx(Eigen::Index(k)), lo, hi);
    }
    r = residual(side, q, sole);
  }
  Reach out{LegAngles::of(q), r.head<3>().norm(), r.tail<3>().norm()};
  if (out.position_error > 1e-3 || (!hip_yaw_pitch && out.orientation_error > 0.02))
    return std::nullopt;
  return out;
}

} // namespace fb::walk

#include "stride/engine/exp_map.h"

#include <cmath>

namespace stride {

namespace {
constexpr double kPi = 3.14159265358979323846;
constexpr double kSmallAngle = 1e-8;
}  // namespace

Eigen::Vector3d ExpMapFromQuat(const Eigen::Quaterniond& q_in) {
  // Take the hemisphere with w >= 0 so that the angle lies in [0, pi].
  Eigen::Quaterniond q = q_in.normalized();
  if (q.w() < 0.0) q.coeffs() = -q.coeffs();
  const Eigen::Vector3d xyz = q.vec();
  const double s = xyz.norm();
  // Near zero: angle ~ 2 s, so v ~ 2 xyz / w (first-order, exact in double for tiny s).
  if (s < kSmallAngle) return 2.0 * xyz / q.w();
  const double angle = 2.0 * std::atan2(s, q.w());
  return xyz * (angle / s);
}

double WrapAngle(double a) {
  constexpr double kPi = 3.14159265358979323846;
  return a - 2.0 * kPi * std::floor((a + kPi) / (2.0 * kPi));
}

Eigen::Quaterniond QuatFromYaw(double psi) {
  return Eigen::Quaterniond(Eigen::AngleAxisd(psi, Eigen::Vector3d::UnitY()));
}

Eigen::Quaterniond QuatFromExpMap(const Eigen::Vector3d& v) {
  const double angle = v.norm();
  if (angle < kSmallAngle) {
    // sin(a/2)/a ~ 1/2 - a^2/48.
    Eigen::Quaterniond q(1.0, 0.5 * v.x(), 0.5 * v.y(), 0.5 * v.z());
    return q.normalized();
  }
  const double half = 0.5 * angle;
  const Eigen::Vector3d xyz = v * (std::sin(half) / angle);
  return Eigen::Quaterniond(std::cos(half), xyz.x(), xyz.y(), xyz.z());
}

Eigen::Vector3d ContinuousExpMap(const Eigen::Vector3d& v, const Eigen::Vector3d& previous) {
  const double angle = v.norm();
  if (angle < kSmallAngle) {
    // The identity: equivalent vectors are 2*pi*k*axis for any axis; take the one along
    // `previous` if that is closer than zero.
    const double pn = previous.norm();
    if (pn < kPi) return v;
    const double k = std::round(pn / (2.0 * kPi));
    return previous * (2.0 * kPi * k / pn);
  }
  // Candidates axis * (angle + 2*pi*k); the best k is near the projection of `previous`.
  const Eigen::Vector3d axis = v / angle;
  const double along = axis.dot(previous);
  const double k0 = std::round((along - angle) / (2.0 * kPi));
  Eigen::Vector3d best = v;
  double best_d = (v - previous).squaredNorm();
  for (double k = k0 - 1.0; k <= k0 + 1.0; k += 1.0) {
    const Eigen::Vector3d cand = axis * (angle + 2.0 * kPi * k);
    const double d = (cand - previous).squaredNorm();
    if (d < best_d) {
      best_d = d;
      best = cand;
    }
  }
  return best;
}

double GeodesicAngle(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
  // atan2 of the relative rotation keeps full precision for tiny angles (acos would not).
  const Eigen::Quaterniond r = a.normalized().conjugate() * b.normalized();
  return 2.0 * std::atan2(r.vec().norm(), std::abs(r.w()));
}

}  // namespace stride

#include "stride/engine/speed_profile.h"

#include <algorithm>
#include <cmath>

#include "stride/engine/smooth_step.h"

namespace stride {

namespace {

// Half-width of the stretch a curve's curvature is averaged over, metres: about a step, so that
// a corner slows the walker over the steps that turn it.
constexpr double kCurveHalfWidth = 0.4;

}  // namespace

void SpeedProfile::Build(const BezierPath& path, const ArcLengthPath& arc, const SpeedOptions& o) {
  const double lo = std::min(o.min_speed, o.max_speed), hi = std::max(o.min_speed, o.max_speed);
  const double base = std::clamp(std::isfinite(o.speed) ? o.speed : 1.3, lo, hi);
  closed_ = arc.closed();
  length_ = arc.length();
  v_.clear();
  tau_.clear();
  min_ = max_ = base;
  const std::vector<double>& anchors = arc.anchor_arcs();
  bool own = false;
  for (const PathPoint& p : path.points) own = own || p.speed > 0.0;
  const bool curves = std::isfinite(o.lateral_accel) && o.lateral_accel > 0.0;
  constant_ = (!own && !curves) || arc.empty() || !(length_ > 0.0) || anchors.empty();
  if (constant_) return;

  const int n = std::max(2, static_cast<int>(std::ceil(length_ / kStep)) + 1);
  step_ = length_ / (n - 1);
  v_.assign(n, base);
  // Anchor speeds eased along each segment.
  const int points = static_cast<int>(path.points.size());
  auto anchor_speed = [&](int i) {
    const double s = path.points[i % points].speed;
    return s > 0.0 ? std::clamp(s, lo, hi) : base;
  };
  const int segments = static_cast<int>(anchors.size()) - (closed_ ? 0 : 1);
  for (int seg = 0, g = 0; seg < segments; ++seg) {
    const double a = anchors[seg];
    const double b = seg + 1 < static_cast<int>(anchors.size()) ? anchors[seg + 1] : length_;
    const double va = anchor_speed(seg), vb = anchor_speed(seg + 1);
    for (; g < n && (g * step_ <= b + 1e-9 || seg + 1 == segments); ++g) {
      const double x = b - a > 1e-9 ? (g * step_ - a) / (b - a) : 1.0;
      v_[g] = va + (vb - va) * SmoothStep(x);
    }
  }
  // Slower in curves: a lateral acceleration of at most `lateral_accel`.
  if (curves) {
    for (int g = 0; g < n; ++g) {
      const double k = std::abs(arc.Curvature(g * step_, kCurveHalfWidth));
      if (k > 1e-9) v_[g] = std::min(v_[g], std::sqrt(o.lateral_accel / k));
    }
  }
  for (double& v : v_) v = std::clamp(v, lo, hi);
  // No faster a change than `accel`: along the arc, v^2 changes by at most 2 a ds. Forward and
  // backward passes (twice round a closed path, so that its seam obeys it too).
  const double a2 = 2.0 * std::max(std::isfinite(o.accel) ? o.accel : 0.5, 1e-3) * step_;
  const int laps = closed_ ? 2 : 1;
  for (int pass = 0; pass < 2; ++pass) {
    for (int k = 1; k < laps * (n - 1) + 1; ++k) {
      const int i = k % (n - 1), j = (k - 1) % (n - 1);
      const int cur = closed_ ? i : k, prev = closed_ ? j : k - 1;
      v_[cur] = std::min(v_[cur], std::sqrt(v_[prev] * v_[prev] + a2));
    }
    for (int k = laps * (n - 1) - 1; k >= 0; --k) {
      const int i = k % (n - 1), j = (k + 1) % (n - 1);
      const int cur = closed_ ? i : k, next = closed_ ? j : k + 1;
      v_[cur] = std::min(v_[cur], std::sqrt(v_[next] * v_[next] + a2));
    }
  }
  if (closed_) v_[n - 1] = v_[0];
  tau_.assign(n, 0.0);
  for (int g = 1; g < n; ++g) tau_[g] = tau_[g - 1] + step_ * 0.5 * (1.0 / v_[g - 1] + 1.0 / v_[g]);
  lap_time_ = tau_.back();
  min_ = *std::min_element(v_.begin(), v_.end());
  max_ = *std::max_element(v_.begin(), v_.end());
}

double SpeedProfile::At(double s) const {
  if (constant_) return min_;
  if (!std::isfinite(s)) s = 0.0;
  if (closed_) s -= length_ * std::floor(s / length_);
  const double f = std::clamp(s, 0.0, length_) / step_;
  const int i = std::clamp(static_cast<int>(f), 0, static_cast<int>(v_.size()) - 2);
  const double a = std::clamp(f - i, 0.0, 1.0);
  return (1 - a) * v_[i] + a * v_[i + 1];
}

double SpeedProfile::TimeTo(double s) const {
  if (!std::isfinite(s)) return 0.0;
  if (constant_) return (closed_ ? s : std::clamp(s, 0.0, length_)) / min_;
  double laps = 0.0;
  if (closed_) {
    laps = std::floor(s / length_);
    s -= laps * length_;
  }
  const double f = std::clamp(s, 0.0, length_) / step_;
  const int i = std::clamp(static_cast<int>(f), 0, static_cast<int>(v_.size()) - 2);
  const double a = std::clamp(f - i, 0.0, 1.0);
  return laps * lap_time_ + (1 - a) * tau_[i] + a * tau_[i + 1];
}

double SpeedProfile::ArcAfter(double tau) const {
  if (!std::isfinite(tau)) return 0.0;
  if (constant_) return closed_ ? tau * min_ : std::clamp(tau * min_, 0.0, length_);
  double laps = 0.0;
  if (closed_) {
    laps = std::floor(tau / lap_time_);
    tau -= laps * lap_time_;
  }
  tau = std::clamp(tau, 0.0, lap_time_);
  const auto it = std::upper_bound(tau_.begin(), tau_.end(), tau);
  const int i =
      std::clamp(static_cast<int>(it - tau_.begin()) - 1, 0, static_cast<int>(tau_.size()) - 2);
  const double span = tau_[i + 1] - tau_[i];
  const double a = span > 0.0 ? std::clamp((tau - tau_[i]) / span, 0.0, 1.0) : 0.0;
  return laps * length_ + (i + a) * step_;
}

}  // namespace stride

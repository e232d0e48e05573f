#include "stride/engine/foot_plant.h"

#include <algorithm>
#include <cmath>

namespace stride {

namespace {

bool Reachable(const LegSample& leg, const Eigen::Vector3d& toe_target, double leg_length) {
  return (toe_target - (leg.toe - leg.ankle) - leg.hip).norm() <= leg_length;
}

}  // namespace

std::vector<FootLock> PlanFootLocks(const std::vector<LegSample>& legs, double leg_length,
                                    double dt, double speed, double toe_floor, double length_scale,
                                    int ramp_in) {
  std::vector<FootLock> locks;
  PlanFootLocks(legs, leg_length, dt, speed, toe_floor, length_scale, &locks, ramp_in);
  return locks;
}

void PlanFootLocks(const std::vector<LegSample>& legs, double leg_length, double dt, double speed,
                   double toe_floor, double length_scale, std::vector<FootLock>* out, int ramp_in) {
  ramp_in = std::max(0, ramp_in);
  const int n = static_cast<int>(legs.size());
  std::vector<FootLock>& locks = *out;
  locks.assign(n, FootLock());
  // The contact flags, their storage kept per thread (a streamed walker plans at every step).
  thread_local std::vector<char> c;
  c.assign(n, 0);
  for (int k = 0; k < n; ++k) {
    const int a = std::max(0, k - 1), b = std::min(n - 1, k + 1);
    const Eigen::Vector3d d = legs[b].toe - legs[a].toe;
    const double step = legs[k].dt > 0.0 ? legs[k].dt : dt;
    const double max_speed =
        std::max(0.3 * length_scale, 0.6 * (legs[k].speed > 0.0 ? legs[k].speed : speed));
    const double v = b > a ? std::hypot(d.x(), d.z()) / ((b - a) * step) : 0.0;
    c[k] = legs[k].toe.y() < toe_floor + 0.04 * length_scale && v < max_speed;
  }
  // Fill short gaps, then drop short contacts.
  for (int k = 1; k + 2 < n; ++k) {
    if (c[k - 1] && !c[k] && (c[k + 1] || c[k + 2])) c[k] = 1;
  }
  for (int k = 0; k < n;) {
    if (!c[k]) {
      ++k;
      continue;
    }
    int e = k;
    while (e + 1 < n && c[e + 1]) ++e;
    if (e - k + 1 < 3) {
      k = e + 1;
      continue;
    }
    auto plant_of = [&](int a, int b) {
      Eigen::Vector3d p = Eigen::Vector3d::Zero();
      for (int i = a; i <= b; ++i) p += legs[i].toe / (b - a + 1);
      p.y() = toe_floor;
      return p;
    };
    Eigen::Vector3d plant = plant_of(k, e);
    // Keep only the part of the contact where the leg can reach the plant at its start and end.
    // The plant of a shortened contact moves, so again while its ends do not reach their own
    // plant; a contact that would shrink under 3 frames that way keeps its first trim.
    const int e0 = e;
    auto trim = [&](int* s0, int* s1, const Eigen::Vector3d& p) {
      while (*s0 <= *s1 && !Reachable(legs[*s0], p, leg_length)) ++*s0;
      while (*s1 >= *s0 && !Reachable(legs[*s1], p, leg_length)) --*s1;
    };
    trim(&k, &e, plant);
    if (e - k + 1 < 3) {
      k = e0 + 1;
      continue;
    }
    plant = plant_of(k, e);
    for (int pass = 0; pass < 8; ++pass) {
      int k1 = k, e1 = e;
      trim(&k1, &e1, plant);
      if ((k1 == k && e1 == e) || e1 - k1 + 1 < 3) break;
      k = k1;
      e = e1;
      plant = plant_of(k, e);
    }
    // Before the contact the foot is in the air: it is steered onto the plant's place at its own
    // height (smoothstep), so that it comes down where it will stand. After it, the hold on the
    // floor is let go linearly as the toe lifts (a toe held down a little longer pushes off).
    for (int i = std::max(0, k - ramp_in); i <= std::min(n - 1, e + kFootRampOut); ++i) {
      double w = 1.0;
      Eigen::Vector3d target = plant;
      if (i < k) {
        const double x = 1.0 - double(k - i) / (ramp_in + 1);
        w = x * x * (3.0 - 2.0 * x);
        target.y() = std::max(toe_floor, legs[i].toe.y());
      } else if (i > e) {
        w = 1.0 - double(i - e) / (kFootRampOut + 1);
      }
      FootLock& lock = locks[i];
      if (i >= k && i <= e) lock.contact = true;
      if (w > lock.weight) {
        lock.weight = w;
        lock.target = target;
      }
    }
    k = e0 + 1;
  }
}

}  // namespace stride

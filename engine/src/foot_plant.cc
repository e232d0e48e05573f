#include "stride/engine/foot_plant.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

#include "stride/engine/smooth_step.h"

namespace stride {

namespace {

constexpr double kPi = 3.14159265358979323846;
// A toe is held for support only while the animation's is within this of the floor (metres):
// holding one the animation lifted high bends the leg and pops the foot up when it lets go.
constexpr double kSupportLift = 0.04;
// The heel's further rise a toe held for support may ask for (the synthesizer's RiseOnTheToe
// allows 25°; 10° gave the same walks, 20° turned the letting-go foot faster).
constexpr double kMaxToeRise = 14.0 * kPi / 180.0;

bool Reachable(const LegSample& leg, const Eigen::Vector3d& toe_target, double leg_length) {
  return (toe_target - (leg.toe - leg.ankle) - leg.hip).norm() <= leg_length;
}

// The same with the heel risen further, the foot turned down about its toe by up to
// kMaxToeRise more (never past pointing straight down): how far a foot reaches on its toe.
bool ReachableOnToe(const LegSample& leg, const Eigen::Vector3d& toe_target, double leg_length) {
  const Eigen::Vector3d foot = leg.toe - leg.ankle, down(0.0, -1.0, 0.0);
  const double angle = std::acos(std::clamp(foot.normalized().dot(down), -1.0, 1.0));
  const Eigen::Vector3d axis = foot.cross(down);
  Eigen::Vector3d turned = foot;
  if (axis.norm() > 1e-9)
    turned = Eigen::AngleAxisd(std::min(angle, kMaxToeRise), axis.normalized()) * foot;
  return (toe_target - turned - leg.hip).norm() <= leg_length;
}

double Apart(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::hypot(a.x() - b.x(), a.z() - b.z());
}

// A lock that holds its foot on a plant on the floor (not a steered target).
bool Held(const FootLock& l) { return l.contact && l.weight >= 1.0 && !l.steer; }

// The height over the floor of a step's arc from one plant to another, a share x (0..1) of the
// way: lifted by a third of the step's length, 2 to 6 cm at the top.
double StepArc(const Eigen::Vector3d& from, const Eigen::Vector3d& to, double x, double toe_floor,
               double length_scale) {
  const double lift = std::clamp(0.3 * Apart(from, to), 0.02 * length_scale, 0.06 * length_scale);
  return toe_floor + lift * std::sin(kPi * x);
}

// Steps the foot from the plant held at frame q to the one held from frame s: fully steered
// (weight 1), the target eased from one plant to the other and lifted over the floor by up to
// 6 cm (a third of the step's length), never below the animation's own toe.
void StepBetween(const std::vector<LegSample>& legs, int q, int s, double toe_floor,
                 double length_scale, std::vector<FootLock>* out) {
  std::vector<FootLock>& locks = *out;
  const Eigen::Vector3d from = locks[q].target, to = locks[s].target;
  for (int i = q + 1; i < s; ++i) {
    const double x = double(i - q) / (s - q), ease = SmoothStep(x);
    Eigen::Vector3d target = from + ease * (to - from);
    target.y() = std::max(StepArc(from, to, x, toe_floor, length_scale), legs[i].toe.y());
    locks[i] = {false, 1.0, target, true};
  }
}

// The swing from the plant held at frame q to the one held from frame s clears the floor by the
// arc a stepped foot would make (StepBetween's): where the toe, as the animation and any steering
// onto the plant put it, passes lower than that, its target is lifted there (fully steered, its
// place on the ground kept). The toe held down as it lets go of its plant is left as it is.
// A lifted frame's weight differs from its neighbours' by at most a half, so that the lift comes
// in and goes over two frames: near full extension the knee bends fast for a centimetre of lift
// (4 to 26 degrees in one key after a let-go at the s-curve's stop, 3.1 degrees in a 240 Hz
// frame).
void ClearSwing(const std::vector<LegSample>& legs, int q, int s, double toe_floor,
                double length_scale, std::vector<FootLock>* out) {
  std::vector<FootLock>& locks = *out;
  const Eigen::Vector3d from = locks[q].target, to = locks[s].target;
  std::vector<char> lifted(s - q + 1, 0);
  for (int i = q + 1; i < s; ++i) {
    FootLock& lock = locks[i];
    if (lock.weight > 0.0 && !lock.steer) continue;  // letting go of its plant
    const double arc = StepArc(from, to, double(i - q) / (s - q), toe_floor, length_scale);
    const Eigen::Vector3d at = lock.weight * lock.target + (1.0 - lock.weight) * legs[i].toe;
    if (!(at.y() < arc)) continue;
    lock = {false, 1.0, Eigen::Vector3d(at.x(), arc, at.z()), true};
    lifted[i - q] = 1;
  }
  constexpr double kMostChange = 0.5;
  for (int i = q + 1; i < s; ++i) {
    if (lifted[i - q])
      locks[i].weight = std::min(locks[i].weight, locks[i - 1].weight + kMostChange);
  }
  for (int i = s - 1; i > q; --i) {
    if (lifted[i - q])
      locks[i].weight = std::min(locks[i].weight, locks[i + 1].weight + kMostChange);
  }
}

// Whether the toe stays below the height `below` between frames q and s: the foot would be drawn
// along the floor rather than step.
bool StaysLow(const std::vector<LegSample>& legs, int q, int s, double below) {
  for (int i = q + 1; i < s; ++i)
    if (!(legs[i].toe.y() < below)) return false;
  return true;
}

// The last frame stands still: its toe is a plant (see PlanFootLocks' `stands_at_end`).
void StandAtEnd(const std::vector<LegSample>& legs, double toe_floor, double length_scale,
                int ramp_in, std::vector<FootLock>* out) {
  std::vector<FootLock>& locks = *out;
  const int n = static_cast<int>(legs.size());
  if (n < 4) return;
  const Eigen::Vector3d& last = legs[n - 1].toe;
  if (last.y() > toe_floor + 0.04 * length_scale) return;  // not standing on this foot
  // Held there already (a contact the planner found; from its start), or held from where the
  // toe comes to rest (within 1.5 cm of where it stands).
  Eigen::Vector3d plant(last.x(), toe_floor, last.z());
  int s = n - 1;
  const bool found = Held(locks[n - 1]) && Apart(locks[n - 1].target, plant) < 0.02 * length_scale;
  if (found) {
    plant = locks[n - 1].target;
    while (s > 0 && locks[s - 1].contact && locks[s - 1].target == plant) --s;
  } else {
    // From where the toe comes to rest, and over the whole of a contact the planner found there.
    while (s > 0 && Apart(legs[s - 1].toe, plant) < 0.015 * length_scale) --s;
    if (Held(locks[n - 1])) {
      const Eigen::Vector3d last_plant = locks[n - 1].target;
      while (s > 0 && Held(locks[s - 1]) && locks[s - 1].target == last_plant) --s;
    }
    for (int i = s; i < n; ++i) locks[i] = {true, 1.0, plant, false};
  }
  // How it gets there: from its last plant, if the foot never left the floor since (a drag),
  // stepped; else (a swing) steered onto the plant before it lands.
  int q = s - 1;
  while (q >= 0 && !Held(locks[q])) --q;
  if (q >= 0 && s - q - 1 >= 2 && StaysLow(legs, q, s, toe_floor + 0.05 * length_scale)) {
    StepBetween(legs, q, s, toe_floor, length_scale, &locks);
    return;
  }
  if (!found) {  // else steered on by the planner
    for (int i = std::max(0, s - ramp_in); i < s; ++i) {
      const double w = SmoothStep(1.0 - double(s - i) / (ramp_in + 1));
      if (!(w > locks[i].weight)) continue;
      locks[i] = {false, w,
                  Eigen::Vector3d(plant.x(), std::max(toe_floor, legs[i].toe.y()), plant.z()),
                  true};
    }
  }
  // The last swing is made while the walk blends into standing, whose straight legs bring the
  // swinging toe down toward the floor while it still moves at walking speed.
  if (q >= 0 && s - q - 1 >= 2) ClearSwing(legs, q, s, toe_floor, length_scale, &locks);
}

constexpr int kStartSteps = 2;  // the steps of each foot made while the walk blends in
// The shortest of those steps, seconds: a walker's swing takes 0.35-0.45 s, and a step between
// two plants a tenth of a second apart turned the knee at 750 degrees a second.
constexpr double kStartStepSeconds = 0.25;

// The first frame stands still (a walk's start): its toe is a plant, held while the toe stays
// within 1.5 cm of it. The first steps, made while the walk blends in from standing, are low;
// from plant to plant, as long as the toe stays within 8 cm of the floor between them, the foot
// is stepped from one to the next instead of being drawn along the floor.

void StandAtStart(const std::vector<LegSample>& legs, double dt, double toe_floor,
                  double length_scale, std::vector<FootLock>* out) {
  std::vector<FootLock>& locks = *out;
  const int n = static_cast<int>(legs.size());
  if (n < 4 || legs[0].toe.y() > toe_floor + 0.04 * length_scale) return;
  Eigen::Vector3d plant(legs[0].toe.x(), toe_floor, legs[0].toe.z());
  int q = 0, first_step = 0;
  if (Held(locks[0]) && Apart(locks[0].target, plant) < 0.02 * length_scale) {
    while (q + 1 < n && Held(locks[q + 1]) && locks[q + 1].target == locks[0].target) ++q;
  } else {
    // From the first frame to where the toe leaves it, and over the whole of a contact the
    // planner found there (its plant, the mean, would otherwise take over with a jump).
    while (q + 1 < n && Apart(legs[q + 1].toe, plant) < 0.015 * length_scale) ++q;
    if (Held(locks[0])) {
      const Eigen::Vector3d first = locks[0].target;
      while (q + 1 < n && Held(locks[q + 1]) && locks[q + 1].target == first) ++q;
    } else if (q + 1 < n && Held(locks[q + 1])) {
      // A contact right after, the toe drawn back along the floor as the walk sets off (3.8 cm,
      // without lifting): the toe stands on that contact's plant from the first frame, rather
      // than jumping there (the stream, which keeps a held plant, did not: its plants differed).
      plant = locks[q + 1].target;
      while (q + 1 < n && Held(locks[q + 1]) && locks[q + 1].target == plant) ++q;
      first_step = 1;  // that contact is the first of the kStartSteps, as it was
    }
    for (int i = 0; i <= q; ++i) locks[i] = {true, 1.0, plant, false};
    // The toe lets go of the plant it stood on, not of the one the planner found there.
    for (int i = q + 1; i < n && !locks[i].contact && !locks[i].steer && locks[i].weight > 0.0;
         ++i) {
      locks[i].target.x() = plant.x();
      locks[i].target.z() = plant.z();
    }
  }
  int hold = 0;  // the first frame of the plant held up to q
  for (int steps = first_step; steps < kStartSteps; ++steps) {
    int s = q + 1;
    while (s < n && !Held(locks[s])) ++s;
    if (s >= n || !StaysLow(legs, q, s, toe_floor + 0.08 * length_scale)) break;
    if (s - q - 1 >= 1) {
      // A step too quick for a foot lets go of its plant sooner (the plant keeps its first frame).
      double seconds = 0.0;
      int from = q;
      for (int i = from + 1; i <= s; ++i) seconds += legs[i].dt > 0.0 ? legs[i].dt : dt;
      while (from > hold && seconds < kStartStepSeconds) {
        seconds += legs[from].dt > 0.0 ? legs[from].dt : dt;
        --from;
      }
      StepBetween(legs, from, s, toe_floor, length_scale, &locks);
    }
    q = hold = s;
    while (q + 1 < n && Held(locks[q + 1]) && locks[q + 1].target == locks[s].target) ++q;
  }
}

}  // namespace

void ToeContacts(const std::vector<LegSample>& legs, double dt, double speed, double toe_floor,
                 double length_scale, std::vector<char>* contacts) {
  const int n = static_cast<int>(legs.size());
  std::vector<char>& c = *contacts;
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
    int e = k;
    while (e < n && c[e]) ++e;
    if (e - k < 3) std::fill(c.begin() + k, c.begin() + e, 0);
    k = e + 1;
  }
}

std::vector<FootLock> PlanFootLocks(const std::vector<LegSample>& legs, double leg_length,
                                    double dt, double speed, double toe_floor, double length_scale,
                                    int ramp_in, bool stands_at_start, bool stands_at_end,
                                    const std::vector<char>* other_contacts,
                                    const std::vector<char>* own_contacts) {
  std::vector<FootLock> locks;
  PlanFootLocks(legs, leg_length, dt, speed, toe_floor, length_scale, &locks, ramp_in,
                stands_at_start, stands_at_end, other_contacts, own_contacts);
  return locks;
}

void PlanFootLocks(const std::vector<LegSample>& legs, double leg_length, double dt, double speed,
                   double toe_floor, double length_scale, std::vector<FootLock>* out, int ramp_in,
                   bool stands_at_start, bool stands_at_end,
                   const std::vector<char>* other_contacts, const std::vector<char>* own_contacts) {
  const std::vector<char>* other =
      other_contacts != nullptr && other_contacts->size() == legs.size() ? other_contacts : nullptr;
  ramp_in = std::max(0, ramp_in);
  const int n = static_cast<int>(legs.size());
  std::vector<FootLock>& locks = *out;
  locks.assign(n, FootLock());
  // The contact flags: the caller's, or made here (their storage kept per thread: a streamed
  // walker plans at every step).
  thread_local std::vector<char> made;
  const bool given = own_contacts != nullptr && own_contacts->size() == legs.size();
  if (!given) ToeContacts(legs, dt, speed, toe_floor, length_scale, &made);
  const std::vector<char>& c = given ? *own_contacts : made;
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
    // The toe lifts off at its plant: while the animation's toe, lifting, is still behind the
    // plant (an animated stance foot slides back under the body), the toe is held on the plant,
    // up to kFootHoldOut frames and while the leg reaches; letting go of a plant the toe is
    // behind would draw it back along the floor, then forward. A walker always has a foot down:
    // while the other foot has not come down yet (its contacts given), the toe is held too.
    int hold = e;
    {
      // The way the toe leaves: the animation's toe from the contact's end to a few frames past
      // the longest hold and let-go.
      const int ahead = std::min(n - 1, e + kFootHoldOut + kFootRampOut);
      Eigen::Vector3d d = legs[ahead].toe - legs[e].toe;
      d.y() = 0.0;
      const bool leaves = d.norm() > 1e-6;
      if (leaves) d.normalize();
      int support = kFootHoldSupport;  // frames it may still be held for support alone
      while (hold + 1 < n && hold - e < kFootHoldOut + kFootHoldSupport) {
        const LegSample& leg = legs[hold + 1];
        const bool behind = leaves && hold - e < kFootHoldOut && (leg.toe - plant).dot(d) < 0.0 &&
                            Reachable(leg, plant, leg_length);
        // Held for support: while the animation's toe is still near the floor, and the leg
        // reaching its plant with the heel risen further if need be.
        const bool alone = support > 0 && other != nullptr && !(*other)[hold] &&
                           leg.toe.y() < toe_floor + kSupportLift * length_scale &&
                           ReachableOnToe(leg, plant, leg_length);
        if (!behind && !alone) break;
        if (!behind) --support;
        ++hold;
      }
    }
    // Before the contact the foot is in the air: it is steered onto the plant's place at its own
    // height (smoothstep), so that it comes down where it will stand. After it (and the hold), it
    // is let go linearly, its target the plant's place at the toe's own height (rising at most
    // kMaxLiftSpeed), so that the toe lifts with the animation instead of being drawn low along
    // the floor.
    double lifted = toe_floor;  // the let-go target's height at the frame before
    for (int i = std::max(0, k - ramp_in); i <= std::min(n - 1, hold + kFootRampOut); ++i) {
      double w = 1.0, lift = 0.0;
      bool steer = false;
      Eigen::Vector3d target = plant;
      if (i < k) {
        w = SmoothStep(1.0 - double(k - i) / (ramp_in + 1));
        target.y() = std::max(toe_floor, legs[i].toe.y());
        steer = true;
      } else if (i < k + kFootSlap && i <= e) {
        // The toe comes down over the contact's first frames (the heel is down: the foot
        // slaps down over 0.1 s), not dropped onto the floor at once (up to 5 cm in a frame).
        const double f = double(i - k + 1) / (kFootSlap + 1);
        lift = (1.0 - f) * std::max(0.0, legs[i].toe.y() - toe_floor);
      } else if (i > e) {
        if (i > hold) {
          w = 1.0 - double(i - hold) / (kFootRampOut + 1);
          // The target rises with the animation's toe, but no faster than a walker's toe leaves
          // the floor: an animation that lifted its toe while it was held is not jumped to.
          const double step = legs[i].dt > 0.0 ? legs[i].dt : dt;
          lifted = std::min(std::max(toe_floor, legs[i].toe.y()),
                            lifted + kMaxLiftSpeed * length_scale * step);
          target.y() = lifted;
        }
      }
      FootLock& lock = locks[i];
      if (i >= k && i <= e) lock.contact = true;
      if (w > lock.weight) {
        lock.weight = w;
        lock.target = target;
        lock.steer = steer;
        lock.lift = lift;
      }
    }
    k = e0 + 1;
  }
  if (stands_at_start) StandAtStart(legs, dt, toe_floor, length_scale, &locks);
  if (stands_at_end) StandAtEnd(legs, toe_floor, length_scale, ramp_in, &locks);
}

}  // namespace stride

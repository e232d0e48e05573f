#include "stride/engine/synthesizer.h"

#include <algorithm>
#include <array>
#include <cassert>
#include <cmath>

#include "stride/engine/exp_map.h"
#include "stride/engine/foot_plant.h"
#include "stride/engine/gait_inputs.h"
#include "stride/engine/gait_metrics.h"
#include "stride/engine/locomotion.h"
#include "stride/engine/smooth_step.h"
#include "stride/engine/speed_profile.h"
#include "stride/engine/state_space_model.h"

namespace stride {

namespace {

constexpr double kTwoPi = 6.283185307179586;
constexpr double kPi = 3.14159265358979323846;
constexpr int kToes[2] = {kLeftToeJoint, kRightToeJoint};
constexpr int kHeadJoint = 14;  // kJointNames[14], "Head"

// Integral of the smooth ramp from 0 to t (ramp time tb; a unit step when tb == 0).
double RampIntegral(double t, double tb) {
  if (t <= 0.0) return 0.0;
  if (tb <= 0.0) return t;
  if (t >= tb) return 0.5 * tb + (t - tb);
  const double x = t / tb;
  return tb * (x * x * x - 0.5 * x * x * x * x);
}

double Ramp(double t, double tb) { return tb <= 0.0 ? (t >= 0.0 ? 1.0 : 0.0) : SmoothStep(t / tb); }

}  // namespace

double FollowSigma(const WalkModel& model, double speed) {
  return 0.5 * speed * std::sqrt(std::log(2.0)) / (kTwoPi * model.options.path_cutoff_hz);
}

void MeanPose(const WalkModel& model, Pose* pose) {
  for (auto& q : pose->local) q.setIdentity();
  pose->root.setZero();
  for (const Subsystem& s : model.subsystems) {
    if (s.kind == SubsystemKind::kOscillator) continue;
    for (size_t j = 0; j < s.joints.size(); ++j) {
      if (s.output_mean.size() < static_cast<Eigen::Index>(3 * (j + 1))) continue;
      pose->local[s.joints[j]] = QuatFromExpMap(s.output_mean.segment<3>(3 * j));
    }
  }
}

void StandingPose(const WalkModel& model, Pose* pose) {
  // The mean pose of a walk is not a stance: its knees keep the cycle's average bend (about 20
  // degrees) and its feet sit behind the hips. Quiet standing has the ankles under the hips and
  // the knees nearly straight, so each leg is solved onto that, its foot keeping the mean pose's
  // orientation (which is what the walk's grounding takes as a foot flat on the floor).
  MeanPose(model, pose);
  pose->root = Eigen::Vector3d(0.0, NominalPelvisHeight(model), 0.0);
  const Skeleton& skeleton = model.skeleton;
  // The pelvis level from side to side (its mean keeps a little roll, one hip lower).
  {
    const Eigen::Vector3d lateral = pose->local[0] * Eigen::Vector3d::UnitX();
    const Eigen::Vector3d level(lateral.x(), 0.0, lateral.z());
    if (level.norm() > 1e-6)
      pose->local[0] =
          (Eigen::Quaterniond::FromTwoVectors(lateral, level) * pose->local[0]).normalized();
  }
  WorldPose world;
  // The trunk upright: the walk's mean leans it (the legs then stood under a body leaning back);
  // the pelvis turns about its level lateral axis until the head is over the hips.
  {
    ForwardKinematics(skeleton, *pose, &world);
    const Eigen::Vector3d lateral = pose->local[0] * Eigen::Vector3d::UnitX();
    const Eigen::Vector3d axis = Eigen::Vector3d(lateral.x(), 0.0, lateral.z()).normalized();
    const Eigen::Vector3d forward = axis.cross(Eigen::Vector3d::UnitY());
    const Eigen::Vector3d trunk = world.position[kHeadJoint] - world.position[0];
    const double lean = std::atan2(trunk.dot(forward), trunk.y());
    if (std::isfinite(lean) && axis.allFinite())
      pose->local[0] =
          (Eigen::Quaterniond(Eigen::AngleAxisd(-lean, axis)) * pose->local[0]).normalized();
  }
  ForwardKinematics(skeleton, *pose, &world);
  // The mean feet are pitched a little differently (a few degrees): both are turned about the
  // heading's lateral axis to the same ankle-over-toe height, their mean, so that the legs stand
  // alike.
  double ankle_over_toe = 0.0;
  for (int toe : kToes)
    ankle_over_toe += 0.5 * (world.position[toe - 1].y() - world.position[toe].y());
  for (int toe : kToes) {
    const int foot = toe - 1, knee = toe - 2;
    const Eigen::Vector3d v = world.position[toe] - world.position[foot];
    const double rho = std::hypot(v.y(), v.z()), alpha = std::atan2(v.z(), v.y());
    if (!(rho > ankle_over_toe) || ankle_over_toe < 0.0) continue;
    // Turning v about x by phi puts its height at rho cos(phi + alpha); the turn nearest 0.
    const double base = std::acos(-ankle_over_toe / rho);
    double phi = base - alpha;
    for (double c : {-base - alpha, base - alpha + 2.0 * kPi, base - alpha - 2.0 * kPi,
                     -base - alpha + 2.0 * kPi, -base - alpha - 2.0 * kPi})
      if (std::abs(c) < std::abs(phi)) phi = c;
    const Eigen::Quaterniond turned =
        Eigen::Quaterniond(Eigen::AngleAxisd(phi, Eigen::Vector3d::UnitX())) * world.rotation[foot];
    pose->local[foot] = (world.rotation[knee].conjugate() * turned).normalized();
  }
  ForwardKinematics(skeleton, *pose, &world);
  constexpr double kKneeBend = 4.0 * kPi / 180.0;  // quiet standing keeps the knee a little soft
  std::array<Eigen::Vector3d, 2> ankle_target;
  double lift = 1e300;  // how far the pelvis rises: the shorter leg reaches the floor with its
                        // knee so bent, the other bends a little more
  for (int foot = 0; foot < 2; ++foot) {
    const int toe = kToes[foot], ankle = toe - 1, knee = toe - 2, hip = toe - 3;
    const double thigh = skeleton.offsets[knee].norm(), shank = skeleton.offsets[ankle].norm();
    const double reach =
        std::sqrt(thigh * thigh + shank * shank + 2.0 * thigh * shank * std::cos(kKneeBend));
    const Eigen::Vector3d& h = world.position[hip];
    Eigen::Vector3d a = world.position[ankle];
    a.z() = h.z();  // under the hip, at the mean pose's width
    const double dx = a.x() - h.x();
    const double drop = std::sqrt(std::max(0.0, reach * reach - dx * dx));
    // The ankle of a flat foot: as high above the floor as it is above its toe.
    const double ankle_height =
        model.toe_floor_height + world.position[ankle].y() - world.position[toe].y();
    lift = std::min(lift, ankle_height + drop - h.y());
    ankle_target[foot] = a;
  }
  if (!std::isfinite(lift)) return;
  pose->root.y() += lift;
  ForwardKinematics(skeleton, *pose, &world);
  for (int foot = 0; foot < 2; ++foot) {
    const int toe = kToes[foot], ankle = toe - 1;
    Eigen::Vector3d target = ankle_target[foot] + world.position[toe] - world.position[ankle];
    target.y() = model.toe_floor_height;
    SolveLegIk(skeleton, toe, target, pose, &world, true);
  }
}

bool SolveLegIk(const Skeleton& skeleton, int toe_joint, const Eigen::Vector3d& toe_target,
                Pose* pose, WorldPose* world, bool keep_knee_side, double soft_from) {
  const int foot = kJointParents[toe_joint];
  const int knee = kJointParents[foot];
  const int hip = kJointParents[knee];
  const int pelvis = kJointParents[hip];
  if (foot < 0 || knee < 0 || hip < 0 || pelvis < 0) return false;
  const Eigen::Vector3d toe_offset = world->position[toe_joint] - world->position[foot];
  const Eigen::Vector3d ankle_target = toe_target - toe_offset;
  const Eigen::Quaterniond foot_world = world->rotation[foot];
  const Eigen::Vector3d a = world->position[hip], b = world->position[knee],
                        c = world->position[foot];
  const double lab = (b - a).norm(), lcb = (c - b).norm();
  if (lab < 1e-6 || lcb < 1e-6) return false;
  const double want_dist = (ankle_target - a).norm();
  // Knee: turn about its own x axis (the knee's flexion axis in the CMU skeleton) until
  // |ankle - hip| = lat.
  const Eigen::Vector3d axis = (world->rotation[knee] * Eigen::Vector3d::UnitX()).normalized();
  auto dist = [&](double delta) {
    return (b + Eigen::AngleAxisd(delta, axis) * (c - b) - a).norm();
  };
  // The knee straight (for this axis) is where the distance peaks; the knee bends forward from
  // there (+x), so the solution is on that side, which keeps it continuous. Soft IK: as the target
  // nears full reach, the distance eases toward it instead of snapping the leg straight.
  constexpr int kScan = 96;
  double straight = 0.0, reach = 0.0;
  for (int i = -kScan / 2; i <= kScan / 2; ++i) {
    const double x = 2.0 * kPi * i / kScan, d = dist(x);
    if (d > reach) {
      reach = d;
      straight = x;
    }
  }
  for (double h = kPi / kScan; h > 1e-7; h *= 0.5) {  // refine the peak
    for (double x : {straight - h, straight + h}) {
      const double d = dist(x);
      if (d > reach) {
        reach = d;
        straight = x;
      }
    }
  }
  const double soft = std::clamp(soft_from, 0.5, 0.9999) * reach;
  double goal = std::min(want_dist, reach);
  // (Small corrections of the animated pose keep its reach: no easing there.)
  if (!keep_knee_side && want_dist > soft)
    goal = soft + (reach - soft) * (1.0 - std::exp(-(want_dist - soft) / (reach - soft)));
  // dist falls from reach to its minimum on either side of straight.
  // The pose's knee is bent backwards: further than a knee's own hyperextension (a few degrees),
  // so that a nearly straight leg does not flip sides from one frame to the next.
  constexpr double kHyperextension = 10.0 * kPi / 180.0;
  const bool backward = keep_knee_side && straight > kHyperextension;
  double x0 = straight, x1 = backward ? straight - kPi : straight + kPi;
  for (int it = 0; it < 50; ++it) {
    const double xm = 0.5 * (x0 + x1);
    (dist(xm) > goal ? x0 : x1) = xm;
  }
  const double delta = 0.5 * (x0 + x1);
  const Eigen::Quaterniond knee_turn(Eigen::AngleAxisd(delta, axis));
  const Eigen::Vector3d c1 = b + knee_turn * (c - b);
  // Hip: aim the leg at the target.
  const Eigen::Quaterniond aim = Eigen::Quaterniond::FromTwoVectors(c1 - a, ankle_target - a);
  const Eigen::Quaterniond hip_world = aim * world->rotation[hip];
  const Eigen::Quaterniond knee_world = aim * knee_turn * world->rotation[knee];
  pose->local[hip] = (world->rotation[pelvis].conjugate() * hip_world).normalized();
  pose->local[knee] = (hip_world.conjugate() * knee_world).normalized();
  pose->local[foot] = (knee_world.conjugate() * foot_world).normalized();
  ForwardKinematics(skeleton, *pose, world);
  return (world->position[toe_joint] - toe_target).norm() < 1e-4;
}

void Walk::KeyBracket(double t, int* i, int* j, double* a) const {
  const int last = static_cast<int>(keys.size()) - 1;
  if (!uniform_steps && last >= 0) {
    // Each key at its own time: the first key past t, and the one before it.
    t = std::isfinite(t) ? std::clamp(t, keys.front().time, keys.back().time) : keys.front().time;
    const auto it = std::upper_bound(keys.begin(), keys.end(), t,
                                     [](double s, const WalkKey& k) { return s < k.time; });
    *j = std::clamp(static_cast<int>(it - keys.begin()), 0, last);
    *i = std::max(0, *j - 1);
    const double span = keys[*j].time - keys[*i].time;
    *a = span > 0 ? std::clamp((t - keys[*i].time) / span, 0.0, 1.0) : 1.0;
    return;
  }
  t = std::isfinite(t) ? std::clamp(t, 0.0, duration) : 0.0;
  const double f = step_seconds > 0 ? t / step_seconds : 0.0;
  *i = std::clamp(static_cast<int>(std::floor(f)), 0, std::max(0, last - 1));
  *j = std::min(*i + 1, last);
  *a = std::clamp(f - *i, 0.0, 1.0);
}

int Walk::NearestKey(double t) const {
  if (keys.empty()) return -1;
  int i, j;
  double a;
  KeyBracket(t, &i, &j, &a);
  return a < 0.5 ? i : j;
}

double Walk::ArcAt(double t) const {
  if (keys.empty()) return 0.0;
  int i, j;
  double a;
  KeyBracket(t, &i, &j, &a);
  return (1.0 - a) * keys[i].arc + a * keys[j].arc;
}

double Walk::TimeAtArc(double arc) const {
  if (keys.empty()) return 0.0;
  if (!(arc > keys.front().arc)) return keys.front().time;
  // Keys' arcs never decrease: the first key at or past `arc`, then linear between it and the one
  // before.
  const auto it = std::lower_bound(keys.begin(), keys.end(), arc,
                                   [](const WalkKey& k, double s) { return k.arc < s; });
  if (it == keys.end()) return keys.back().time;
  const WalkKey& b = *it;
  const WalkKey& a = *(it - 1);
  const double span = b.arc - a.arc;
  return span > 0 ? a.time + (arc - a.arc) / span * (b.time - a.time) : b.time;
}

int Walk::FrameCount(double fps) const {
  if (!(fps > 0.0) || keys.empty()) return 0;
  return static_cast<int>(std::floor(duration * fps + 1e-9)) + 1;
}

void Walk::SampleUnlocked(double t, Pose* pose) const {
  if (keys.empty()) return;
  int i, j;
  double a;
  KeyBracket(t, &i, &j, &a);
  const Pose& p = keys[i].pose;
  const Pose& q = keys[j].pose;
  for (int k = 0; k < kNumJoints; ++k) pose->local[k] = p.local[k].slerp(a, q.local[k]);
  pose->root = (1 - a) * p.root + a * q.root;
}

void Walk::SampleGround(double t, Eigen::Vector3d* ground, double* heading) const {
  if (keys.empty()) return;
  int i, j;
  double a;
  KeyBracket(t, &i, &j, &a);
  *ground = (1 - a) * keys[i].ground + a * keys[j].ground;
  *heading = (1 - a) * keys[i].heading + a * keys[j].heading;
}

void Walk::SampleLocks(double t, std::array<double, 2>* weight,
                       std::array<Eigen::Vector3d, 2>* target) const {
  *weight = {0.0, 0.0};
  *target = {Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
  if (!foot_lock || keys.empty()) return;
  int i, j;
  double a;
  KeyBracket(t, &i, &j, &a);
  const WalkKey& ki = keys[i];
  const WalkKey& kj = keys[j];
  for (int foot = 0; foot < 2; ++foot) {
    (*weight)[foot] = (1 - a) * ki.lock_weight[foot] + a * kj.lock_weight[foot];
    if (ki.lock_weight[foot] > 0 && kj.lock_weight[foot] > 0) {
      (*target)[foot] = (1 - a) * ki.lock_target[foot] + a * kj.lock_target[foot];
    } else {
      (*target)[foot] = ki.lock_weight[foot] > 0 ? ki.lock_target[foot] : kj.lock_target[foot];
    }
  }
}

namespace {

// The most a held foot's heel rises (the foot turned down about its toe) to reach its plant.
constexpr double kMaxHeelRise = 25.0 * kPi / 180.0;
// Where it starts: the ankle's target past this share of the straight leg. Nearer, the solve's
// easing (from 98 % of the reach) leaves the toe within 2 cm of its plant; rising from 100 % held
// the stance knee bent (its range 25 % under the clips' at 1.39 m/s, against 17 % from 102 %).
constexpr double kRiseFrom = 1.02;

// Height of a lock's target over the floor (metres) over which the floor's solve (the foot
// rolled over its toe, risen on it) blends into the plain one.
constexpr double kOffFloorBlend = 0.02;

// How far under a flat foot's a planted heel may go, metres (the heel pad gives that much; held
// at flat, the stance knee bent: its range 26 % under the clips' at 1.39 m/s, against 23 %).
constexpr double kHeelSink = 0.01;

// The foot of a leg solved onto `target`, pitched so far toe up that its ankle is under
// `lowest_ankle` (its heel in the floor), turned down about its lateral axis until the ankle is
// there (flat, on a target on the floor) and the leg solved again onto the target. A target
// higher over the floor lets the foot keep more of its pitch: the turn is continuous in it.
void KeepTheHeelUp(const Skeleton& skeleton, int toe, const Eigen::Vector3d& target, double soft,
                   double lowest_ankle, Pose* solved, WorldPose* world) {
  const int ankle = toe - 1;
  const Eigen::Vector3d t = world->rotation[ankle] * skeleton.offsets[toe];  // ankle to toe
  const double length = t.norm();
  Eigen::Vector3d h(t.x(), 0.0, t.z());
  const double most = target.y() - lowest_ankle;  // the highest the toe may be over the ankle
  if (length < 1e-9 || h.norm() < 1e-9 || t.y() <= most) return;
  h.normalize();
  const double now = std::asin(std::clamp(t.y() / length, -1.0, 1.0));
  const double to = std::asin(std::clamp(most / length, -1.0, 1.0));
  // Turning about h x up by a positive angle raises h toward up: by to - now < 0, it lowers it.
  const Eigen::Vector3d up = Eigen::Vector3d::UnitY();
  const Eigen::Quaterniond down(Eigen::AngleAxisd(to - now, h.cross(up).normalized()));
  const Eigen::Quaterniond foot = down * world->rotation[ankle];
  solved->local[ankle] = (world->rotation[toe - 2].conjugate() * foot).normalized();
  ForwardKinematics(skeleton, *solved, world);
  SolveLegIk(skeleton, toe, target, solved, world, false, soft);
}

// A leg solved onto a plant on the floor that still cannot reach it (the body high over a plant
// held while it turns and speeds up: the models' pelvis rises over the standing leg) lifts its
// heel further, the foot turning down about its toe until the ankle is back within kRiseFrom of
// the straight leg, by up to kMaxHeelRise, and is solved again: the toe stays near its plant, as a
// walker's rises on its toe, where it was left 3.7 cm off it.
void RiseOnTheToe(const Skeleton& skeleton, int toe, const Eigen::Vector3d& plant, double soft,
                  Pose* solved, WorldPose* world) {
  const int foot = toe - 1, knee = toe - 2, hip = toe - 3;
  const Eigen::Vector3d& h = world->position[hip];
  const double reach = kRiseFrom * ((world->position[knee] - h).norm() +
                                    (world->position[foot] - world->position[knee]).norm());
  const Eigen::Vector3d& toe_offset = skeleton.offsets[toe];
  const Eigen::Quaterniond flat = world->rotation[foot];
  const Eigen::Vector3d axis = (flat * Eigen::Vector3d::UnitX()).normalized();
  auto ankle = [&](double angle) {
    return Eigen::Vector3d(plant - Eigen::AngleAxisd(angle, axis) * (flat * toe_offset));
  };
  auto out = [&](double angle) { return (ankle(angle) - h).norm() > reach; };
  if (!out(0.0)) return;
  const double sign = ankle(0.01).y() > ankle(0.0).y() ? 1.0 : -1.0;  // the heel up
  double lo = 0.0, hi = sign * kMaxHeelRise;
  if (!out(hi)) {
    for (int i = 0; i < 24; ++i) {
      const double mid = 0.5 * (lo + hi);
      (out(mid) ? lo : hi) = mid;
    }
  }
  const Eigen::Quaterniond rose = Eigen::AngleAxisd(hi, axis) * flat;
  solved->local[foot] = (world->rotation[knee].conjugate() * rose).normalized();
  ForwardKinematics(skeleton, *solved, world);
  SolveLegIk(skeleton, toe, plant, solved, world, false, soft);
}

}  // namespace

void Walk::Sample(double t, Pose* pose) const {
  SampleUnlocked(t, pose);
  if (!foot_lock || keys.empty()) return;
  std::array<double, 2> weight;
  std::array<Eigen::Vector3d, 2> target;
  SampleLocks(t, &weight, &target);
  int ki, kj;
  double a;
  KeyBracket(t, &ki, &kj, &a);
  const double walk_weight = (1 - a) * keys[ki].walk_weight + a * keys[kj].walk_weight;
  WorldPose world;
  ForwardKinematics(skeleton, *pose, &world);
  for (int foot = 0; foot < 2; ++foot) {
    const int toe = kToes[foot];
    const double w = weight[foot];
    if (w > 0.0) {
      // Lock: the leg solved onto the plant, blended in by the lock's weight (a pose blend, so
      // that the leg returns exactly to the animation as the weight falls to 0).
      Eigen::Vector3d plant = target[foot];
      plant.y() = std::max(plant.y(), toe_floor);
      Pose solved = *pose;
      WorldPose solved_world = world;
      // Walking, the easing starts at 98 % of the reach (a stepping leg never snaps straight; at
      // 97 % it never straightened past about 14 degrees, and the knee's range was 21 % under the
      // clips'; at 99 % the toe of a nearly straight leg at 1 m/s fell short of its plant more
      // often: skating 7.3-8.1 cm/s over whole walks against 6.7 now); standing (the walk weight
      // falling to 0 at a path's end), at 99.5 %, so that a standing leg, nearly straight and
      // still, is held as it stands, not eased into a crouch (from 99.9 %, the knee of a leg
      // straightening into standing turned 3.5 degrees in a 240 Hz frame as it landed).
      const double soft = 0.98 + 0.015 * (1.0 - walk_weight);
      SolveLegIk(skeleton, toe, plant, &solved, &solved_world, false, soft);
      // Heel strike: a foot pitched toe up (its heel lower than a flat foot's) whose toe is put
      // on the floor pushes its heel into the floor (2.8-4.2 cm at worst, over 1 cm in 11-21 %
      // of the frames of lines and s-curves at 1.0-1.75 m/s). It is pitched down about its toe
      // until the heel is at most kHeelSink under a flat foot's, and solved again.
      KeepTheHeelUp(skeleton, toe, plant, soft, ankle_floor - kHeelSink, &solved, &solved_world);
      // The solve keeps the foot's pitch in the world: as the body passes over a planted foot,
      // the shank tilts over it further than the animation's did, and a foot kept flat would
      // bend the ankle past anything walked (+27 % on the ankle's range at 1.75 m/s). Where the
      // animation's own ankle angle on the solved shank lifts the heel, the foot rolls up over
      // its toe instead (heel off), and the leg is solved again with the foot so pitched. Only
      // on the floor: a foot steered onto its plant in the air keeps the animation's pitch. Over
      // the last kOffFloorBlend above the floor the two are blended, so that a foot coming down
      // (its toe lifted over the plant in the contact's first frames) or let go turns between
      // them smoothly (without: a knee turned 3.8 degrees in a 240 Hz frame on the line at
      // 1.75 m/s, with: 3.4).
      const double on_floor = SmoothStep(1.0 - (target[foot].y() - toe_floor) / kOffFloorBlend);
      Pose plain;
      if (on_floor > 0.0 && on_floor < 1.0) plain = solved;
      if (on_floor > 0.0) {
        const Eigen::Vector3d& toe_offset = skeleton.offsets[toe];
        const Eigen::Quaterniond flat = solved_world.rotation[toe - 1];
        const Eigen::Quaterniond rolled = solved_world.rotation[toe - 2] * pose->local[toe - 1];
        // How far the heel would lift (the toe's drop below the ankle), eased in over 2 cm so
        // that the foot turns continuously as the roll begins.
        const double lift = (flat * toe_offset).y() - (rolled * toe_offset).y();
        if (lift > 0.0) {
          const double r = std::min(1.0, lift / 0.02);
          const Eigen::Quaterniond foot = flat.slerp(walk_weight * r, rolled);
          solved.local[toe - 1] = (solved_world.rotation[toe - 2].conjugate() * foot).normalized();
          ForwardKinematics(skeleton, solved, &solved_world);
          SolveLegIk(skeleton, toe, plant, &solved, &solved_world, false, soft);
        }
        RiseOnTheToe(skeleton, toe, plant, soft, &solved, &solved_world);
        if (on_floor < 1.0) {
          for (int joint = toe - 3; joint <= toe - 1; ++joint)
            solved.local[joint] = plain.local[joint].slerp(on_floor, solved.local[joint]);
        }
      }
      for (int joint = toe - 3; joint <= toe - 1; ++joint)
        pose->local[joint] = pose->local[joint].slerp(w, solved.local[joint]);
      ForwardKinematics(skeleton, *pose, &world);
    }
    // Ground: a toe never goes below its planted height.
    if (world.position[toe].y() < toe_floor) {
      Eigen::Vector3d target = world.position[toe];
      target.y() = toe_floor;
      SolveLegIk(skeleton, toe, target, pose, &world, true);
    }
  }
}

bool PathFollower::Build(const LocomotionModel& loco, const BezierPath& path,
                         const SynthOptions& options, std::string* error,
                         std::vector<std::string>* messages) {
  std::string dummy;
  if (error == nullptr) error = &dummy;
  std::vector<std::string> notes;
  if (messages == nullptr) messages = &notes;
  if (loco.model == nullptr) {
    *error = "the locomotion model is not built";
    return false;
  }
  const WalkModel& model = *loco.model;
  if (!std::isfinite(options.speed) || !std::isfinite(options.duration) ||
      !std::isfinite(options.blend_seconds) || !std::isfinite(options.start_arc) ||
      options.duration < 0 || options.blend_seconds < 0) {
    *error = "speed, duration and blend time must be finite numbers (duration and blend >= 0)";
    return false;
  }
  if (!arc_.Build(path, error)) return false;
  model_ = &loco;
  options_ = options;
  turn_input_ = model.options.turn_input;
  const double lo = model.cadence.min_speed, hi = model.cadence.max_speed;
  speed_ = std::clamp(options.speed, lo, hi);
  if (speed_ != options.speed) {
    char buf[160];
    std::snprintf(buf, sizeof buf,
                  "speed %.2f m/s is outside the training data (%.2f to %.2f m/s): using %.2f m/s",
                  options.speed, lo, hi, speed_);
    messages->push_back(buf);
  }
  double stride_hz = model.cadence.StrideFrequency(speed_);
  if (!(stride_hz > 0.2 && stride_hz < 5.0)) stride_hz = 0.9;
  const int spp = model.options.samples_per_stride;
  step_ = spp > 0 ? 1.0 / (stride_hz * spp) : 1.0 / model.options.rate_hz;
  const double length = arc_.length();
  // The speed along the path: one speed (uniform model steps), or the path's own speeds and
  // slowing in curves (a step per key, from the speed there).
  SpeedOptions speed_options;
  speed_options.speed = speed_;
  speed_options.min_speed = lo;
  speed_options.max_speed = hi;
  speed_options.lateral_accel = options.curve_accel;
  speed_options.accel = options.speed_accel;
  profile_.Build(path, arc_, speed_options);
  varying_ = !profile_.constant();
  min_speed_ = varying_ ? profile_.min() : speed_;
  max_speed_ = varying_ ? profile_.max() : speed_;
  for (size_t i = 0; i < path.points.size(); ++i) {
    const double v = path.points[i].speed;
    if (v > 0.0 && (v < lo || v > hi)) {
      char buf[160];
      std::snprintf(buf, sizeof buf,
                    "point %zu: speed %.2f m/s is outside the training data (%.2f to %.2f m/s): "
                    "using %.2f m/s",
                    i, v, lo, hi, std::clamp(v, lo, hi));
      messages->push_back(buf);
    }
  }
  walk_from_ = varying_ ? profile_.TimeTo(options.start_arc) : 0.0;
  // Walking time of an open path at its speeds (a walk at one speed: length / speed).
  const double walk_time = varying_ ? profile_.TimeTo(length) - walk_from_ : length / speed_;
  tb_ = options.stand_at_ends ? options.blend_seconds : 0.0;
  if (!arc_.closed()) tb_ = std::min(tb_, walk_time);
  // Time at which walking has ended (the end of the ramp down).
  const double walk_end = arc_.closed() ? 0.0 : walk_time + tb_;
  duration_ = options.duration > 0 ? options.duration : walk_time + tb_;
  duration_ = std::min(duration_, 48.0 * 3600.0);
  t_end_ = arc_.closed() ? duration_ : std::min(duration_, walk_end);
  if (!arc_.closed() && options.duration > 0 && options.duration < walk_end) {
    messages->push_back(
        "the walk stops before the end of the path (--duration is shorter than the " +
        std::to_string(walk_end) + " s the path takes)");
  }
  stop_ = options.stop_at_end || !arc_.closed();
  followed_.Build(arc_, FollowSigma(model, speed_));
  return true;
}

double PathFollower::Distance(double t) const {
  // Seconds of walking by time t: the clock of the path's speeds, slowed by the ramps.
  const double clock =
      !options_.stand_at_ends
          ? t
          : RampIntegral(t, tb_) - (stop_ ? RampIntegral(t - (t_end_ - tb_), tb_) : 0.0);
  if (varying_) return profile_.ArcAfter(walk_from_ + clock) - options_.start_arc;
  return speed_ * clock;
}

double PathFollower::SpeedAt(double arc) const {
  return varying_ ? profile_.At(options_.start_arc + arc) : speed_;
}

double PathFollower::StepAt(double t) const {
  return varying_ ? model_->StepSeconds(profile_.At(options_.start_arc + Distance(t))) : step_;
}

StepInput PathFollower::Input(double time, double step) const {
  StepInput in;
  in.time = time;
  in.dt = step;
  in.arc = Distance(in.time);
  const double fraction = !options_.stand_at_ends
                              ? 1.0
                              : Ramp(time, tb_) - (stop_ ? Ramp(time - (t_end_ - tb_), tb_) : 0.0);
  in.walk_weight = std::clamp(fraction, 0.0, 1.0);
  const PathSample ps = followed_.Sample(options_.start_arc + in.arc);
  in.ground = ps.position;
  in.heading = ps.heading;
  const double v = SpeedAt(in.arc);
  // The gait speed as the clips give it, the followed point's speed over the ground: a corner is
  // cut, so the body goes slower there than the path's speed (0.92 against 1.3 m/s in the
  // synthesizer test's 90 degree corner), and legs driven at the path's speed slid their stance
  // feet back by the difference (the animated toe at 0.7-0.9 m/s, over the contact detector's
  // 0.78, so that a plant was missed and the next step lunged).
  in.speed = v * followed_.SpeedFactor(options_.start_arc + in.arc);
  // The turn rate as the clips give it: the rate of the heading the walker follows.
  if (turn_input_) in.turn_rate = v * followed_.Curvature(options_.start_arc + in.arc);
  return in;
}

bool SynthesizeWalk(const WalkModel& model, const BezierPath& path, const SynthOptions& options,
                    Walk* walk, std::string* error, const std::function<void(double)>& progress) {
  std::string dummy;
  if (error == nullptr) error = &dummy;
  Cascade cascade;
  if (!FindCascade(model, &cascade, error)) return false;
  const auto& subs = cascade.subsystems;
  LocomotionModel loco;
  if (!BuildLocomotion(model, &loco, error)) return false;
  Walk w;
  PathFollower follower;
  if (!follower.Build(loco, path, options, error, &w.messages)) return false;
  w.skeleton = model.skeleton;
  w.foot_lock = options.foot_lock;
  w.toe_floor = model.toe_floor_height;
  w.ankle_floor = loco.ankle_floor;
  w.speed = follower.speed();
  w.stride_hz = model.cadence.StrideFrequency(w.speed);
  if (!(w.stride_hz > 0.2 && w.stride_hz < 5.0)) w.stride_hz = 0.9;
  w.step_seconds = follower.step();
  w.min_speed = follower.min_speed();
  w.max_speed = follower.max_speed();
  w.duration = follower.duration();
  const double dt = w.step_seconds, duration = w.duration;
  const bool varying = follower.varying();
  auto input_at = [&](double time, double step) { return follower.Input(time, step); };
  auto distance = [&](double t) { return follower.Distance(t); };
  CascadeState state;
  if (!varying) {
    const int steps = static_cast<int>(std::ceil(duration / dt - 1e-9)) + 1;
    w.keys.resize(steps);
    InitCascade(loco, options.start_step, input_at(0.0, dt), &state);
    for (int k = 0; k < steps; ++k) {
      StepCascade(loco, input_at(std::min(k * dt, duration), dt), &state, &w.keys[k]);
      if (progress && (k % 4096) == 0) progress(0.8 * k / steps);
    }
  } else {
    // Each step as long as the cadence at the speed where it starts.
    w.uniform_steps = false;
    auto step_at = [&](double t) { return follower.StepAt(t); };
    w.keys.reserve(static_cast<size_t>(duration / loco.StepSeconds(follower.max_speed())) + 2);
    InitCascade(loco, options.start_step, input_at(0.0, step_at(0.0)), &state);
    for (double t = 0.0;;) {
      const double step = step_at(t);
      w.keys.emplace_back();
      StepCascade(loco, input_at(t, step), &state, &w.keys.back());
      if (progress && (w.keys.size() % 4096) == 0) progress(0.8 * t / duration);
      if (t >= duration) break;
      t = std::min(t + step, duration);
    }
  }
  w.distance = distance(duration);
  for (int i = 0; i < 7; ++i) {
    const int resets = state.resets(i);
    if (resets == 0) continue;
    w.model_resets += resets;
    w.messages.push_back(subs[i]->name + ": its state blew up or was not a number in " +
                         std::to_string(resets) +
                         " step(s) (an unstable model or a NaN input); reset to its reference "
                         "state each time");
  }

  // Ground: walking always has a foot down. Each key's root height is set so that the lowest of
  // the feet touches the floor: its toe at the toe's planted height, or its ankle (heel strike)
  // at the ankle's. The models' own pelvis bob and leg lengths need not agree exactly, and a
  // constant offset left both feet in the air for part of every stride.
  WorldPose world;
  std::vector<double> clearance(w.keys.size());
  for (size_t k = 0; k < w.keys.size(); ++k)
    clearance[k] = GroundClearance(loco, w.keys[k].pose, &world);
  // Smoothed over a few steps (the foot locks plant what is left), so that the pelvis does not
  // follow every kink of the lowest foot (a Gaussian of one model step; 1/32 of a stride).
  const int count = static_cast<int>(w.keys.size());
  for (int k = 0; k < count; ++k) {
    double sum = 0.0, weight = 0.0;
    for (int i = std::max(0, k - kGroundRadius); i <= std::min(count - 1, k + kGroundRadius); ++i) {
      const double g = GroundWeight(i - k);
      sum += g * clearance[i];
      weight += g;
    }
    w.keys[k].pose.root.y() -= sum / weight;
  }
  if (progress) progress(0.9);
  // Foot contacts and plants on the keys.
  std::vector<LegSample> leg_keys[2];
  for (int foot = 0; foot < 2; ++foot) leg_keys[foot].resize(w.keys.size());
  for (size_t k = 0; k < w.keys.size(); ++k) {
    ForwardKinematics(w.skeleton, w.keys[k].pose, &world);
    for (int foot = 0; foot < 2; ++foot) {
      const int toe = kToes[foot], ankle = toe - 1, hip = toe - 3;
      leg_keys[foot][k] = {world.position[hip], world.position[ankle], world.position[toe]};
      if (varying && k + 1 < w.keys.size()) {  // each key's own step and speed
        leg_keys[foot][k].dt = w.keys[k + 1].time - w.keys[k].time;
        leg_keys[foot][k].speed = follower.SpeedAt(w.keys[k].arc);
      }
    }
  }
  // A walk that starts (an open path's: ends) standing still: the feet are planted where they
  // stand, and stepped rather than drawn along the floor.
  const bool starts = !w.keys.empty() && w.keys.front().walk_weight <= 1e-9;
  const bool ends = !w.keys.empty() && w.keys.back().walk_weight <= 1e-9;
  std::array<std::vector<char>, 2> down;
  for (int foot = 0; foot < 2; ++foot)
    ToeContacts(leg_keys[foot], dt, w.speed, w.toe_floor, 1.0, &down[foot]);
  for (int foot = 0; foot < 2; ++foot) {
    const std::vector<FootLock> locks =
        PlanFootLocks(leg_keys[foot], loco.leg_length[foot], dt, w.speed, w.toe_floor, 1.0,
                      kFootRampIn, starts, ends, &down[1 - foot], &down[foot]);
    for (size_t k = 0; k < w.keys.size(); ++k) {
      w.keys[k].contact[foot] = locks[k].contact;
      w.keys[k].lock_weight[foot] = locks[k].weight;
      w.keys[k].lock_target[foot] = locks[k].Placed();
    }
  }
  if (progress) progress(1.0);
  *walk = std::move(w);
  return true;
}

}  // namespace stride

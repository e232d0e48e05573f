// The walking speed along a path: each anchor's own speed (PathPoint::speed; 0, the walk's),
// eased along the segments between anchors, held under sqrt(a / |curvature|) in curves when a
// lateral acceleration `a` is given (people slow down in tight turns), and changed along the arc
// no faster than a longitudinal acceleration allows, so that cadence and stride change over a
// few steps instead of at once. The synthesizer walks it by a walking clock tau: the arc after
// tau seconds of walking solves ds/dtau = v(s).
#ifndef STRIDE_ENGINE_SPEED_PROFILE_H_
#define STRIDE_ENGINE_SPEED_PROFILE_H_

#include <vector>

#include "stride/engine/bezier_path.h"

namespace stride {

struct SpeedOptions {
  double speed = 1.3;                       // anchors without their own speed walk at this, m/s
  double min_speed = 0.5, max_speed = 2.0;  // every speed clamped to the model's range
  double lateral_accel = 0.0;  // m/s^2: in curves v <= sqrt(a / |curvature|); 0: no slowing
  double accel = 0.5;          // m/s^2: the most the speed changes per second of walking
};

class SpeedProfile {
 public:
  // `arc` must be built from `path`. A path with no anchor speeds and no slowing in curves is
  // constant at options.speed (clamped).
  void Build(const BezierPath& path, const ArcLengthPath& arc, const SpeedOptions& options);
  // The same speed everywhere: a walk of it has one model step (the baked, uniform walk).
  bool constant() const { return constant_; }
  double length() const { return length_; }
  // Speed at arc length s (wrapped on a closed path, clamped on an open one), m/s.
  double At(double s) const;
  // Walking time from arc 0 to arc s at these speeds (a closed path's laps add up; an open path
  // is clamped to its length), seconds; and its inverse, the arc walked after tau seconds.
  double TimeTo(double s) const;
  double ArcAfter(double tau) const;
  // The slowest and fastest speeds of the profile.
  double min() const { return min_; }
  double max() const { return max_; }

 private:
  static constexpr double kStep = 0.05;  // metres between grid points
  bool constant_ = true, closed_ = false;
  double length_ = 0.0, step_ = 0.0, lap_time_ = 0.0, min_ = 0.0, max_ = 0.0;
  std::vector<double> v_;    // speed at each grid point (a closed path's last is its first)
  std::vector<double> tau_;  // walking time from 0 to each grid point
};

}  // namespace stride

#endif  // STRIDE_ENGINE_SPEED_PROFILE_H_

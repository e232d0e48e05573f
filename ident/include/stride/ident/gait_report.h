// Gait realism of synthesized walks against the mocap at the same speed (DESIGN.md section 4):
// three speeds across the data's range, on a straight line and on a circle, with and without
// foot locking, beside the figures of the clips themselves; and a long walk's amplitude drift.
#ifndef STRIDE_IDENT_GAIT_REPORT_H_
#define STRIDE_IDENT_GAIT_REPORT_H_

#include <ostream>
#include <string>
#include <vector>

#include "stride/engine/gait_metrics.h"
#include "stride/engine/walk_model.h"
#include "stride/ident/clip.h"

namespace stride {

struct RealismCase {
  std::string path;  // "line" (40 m straight) or "circle" (3 m radius)
  double speed = 0.0;
  double expected_stride_hz = 0.0;  // the clips' cadence-speed relation at this speed
  GaitMeasures locked, unlocked;    // synthesized, steady part (the blends left out)
  GaitMeasures mocap;               // mean of the clips nearest in speed
  std::vector<std::string> mocap_clips;
};

// The spread over the mocap clips of what MeasureSupport gives.
struct SupportSpread {
  SupportMeasures min, max, mean;
  double published_skating = 0.0;  // mean over the clips, cm per frame
};

struct RealismReport {
  std::vector<RealismCase> cases;
  FootSkating mocap_skating;  // mean over all clips
  SupportSpread mocap_support;
  double hour_drift = -1.0;  // amplitude drift over a long walk (negative: not run)
  double hour_seconds = 0.0;
  std::string hour_worst;
  // Each bound of DESIGN.md section 4 that a case misses, in words (empty: all hold).
  std::vector<std::string> Failures() const;
  void Print(std::ostream& out) const;
};

// Runs the cases. `clips` are the mocap reference (the model's training clips, typically);
// `long_walk_s` > 0 adds a walk of that length on the circle for the amplitude drift.
bool GaitRealism(const WalkModel& model, const std::vector<Clip>& clips, double long_walk_s,
                 RealismReport* report, std::string* error);

}  // namespace stride

#endif  // STRIDE_IDENT_GAIT_REPORT_H_

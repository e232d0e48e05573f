// Gait realism of synthesized walks against the mocap (DESIGN.md section 4), and an hour of
// walking within the training range of every joint angle.
#include "stride/ident/gait_report.h"

#include <gtest/gtest.h>

#include "stride/engine/exp_map.h"
#include "stride/engine/model_file.h"
#include "stride/engine/synthesizer.h"
#include "test_data.h"

namespace stride {
namespace {

const WalkModel& Model() { return testing::DefaultModel(); }

std::vector<Clip> TrainingClips(const WalkModel& model) {
  std::vector<Clip> clips;
  for (const std::string& name : model.clips) {
    Clip c;
    std::string err;
    EXPECT_TRUE(LoadClip(testing::MocapDir() + "/" + name + ".bvh", JointMap::Cmu(),
                         model.options.unit_scale, &c, &err))
        << err;
    clips.push_back(std::move(c));
  }
  return clips;
}

TEST(GaitReport, EveryRealismBoundHolds) {
  STRIDE_REQUIRE_MOCAP();
  const WalkModel model = Model();
  RealismReport report;
  std::string err;
  ASSERT_TRUE(GaitRealism(model, TrainingClips(model), 3600.0, &report, &err)) << err;
  report.Print(std::cout);
  ASSERT_EQ(report.cases.size(), 6u);
  // Every bound of DESIGN.md section 4 and of issue 8 holds at every speed: cadence, the ranges
  // of motion (shoulder swing included: the arms are speed-scheduled; the ankle with the foot
  // rolling over its toe), left/right phase, skating, no foot below the ground, a foot always
  // down (no more flight than the clips' detector noise), each foot's stance share and heel
  // height within the clips', the published skating measure (Ling et al.) no worse than the
  // clips'.
  for (const std::string& f : report.Failures()) ADD_FAILURE() << f;
  // Locking helps, and the mocap baseline is what DESIGN.md says (~25 cm/s).
  for (const RealismCase& c : report.cases)
    EXPECT_LT(c.locked.skating.mean, c.unlocked.skating.mean);
  EXPECT_GT(report.mocap_skating.mean, 15.0);
  EXPECT_LT(report.mocap_skating.mean, 35.0);
}

TEST(GaitReport, AnHourOfWalkingStaysWithinTheTrainingRangeOfEveryJoint) {
  STRIDE_REQUIRE_MOCAP();
  const WalkModel model = Model();
  // Training range of every exp-map component (joint 0 in the heading frame is left out: its yaw
  // follows the path).
  Eigen::ArrayXd lo = Eigen::ArrayXd::Constant(3 * kNumJoints, 1e9), hi = -lo;
  for (const Clip& c : TrainingClips(model)) {
    std::array<Eigen::Vector3d, kNumJoints> prev;
    for (size_t i = 0; i < c.frames.size(); ++i) {
      for (int j = 1; j < kNumJoints; ++j) {
        Eigen::Vector3d v = ExpMapFromQuat(c.frames[i].local[j]);
        if (i > 0) v = ContinuousExpMap(v, prev[j]);
        prev[j] = v;
        lo.segment<3>(3 * j) = lo.segment<3>(3 * j).min(v.array());
        hi.segment<3>(3 * j) = hi.segment<3>(3 * j).max(v.array());
      }
    }
  }
  BezierPath circle;
  ASSERT_TRUE(PathPreset("circle", &circle));
  SynthOptions o;
  o.speed = 1.4;
  o.duration = 3600.0;
  Walk w;
  std::string err;
  ASSERT_TRUE(SynthesizeWalk(model, circle, o, &w, &err)) << err;
  const double margin = 20.0 / 57.29577951308232;
  double worst = -1e9;
  std::string where;
  std::array<Eigen::Vector3d, kNumJoints> prev;
  for (int k = 0; k < w.steps(); ++k) {
    for (int j = 1; j < kNumJoints; ++j) {
      Eigen::Vector3d v = ExpMapFromQuat(w.keys[k].pose.local[j]);
      if (k > 0) v = ContinuousExpMap(v, prev[j]);
      prev[j] = v;
      for (int c = 0; c < 3; ++c) {
        const double out = std::max(lo[3 * j + c] - v[c], v[c] - hi[3 * j + c]);
        if (out > worst) {
          worst = out;
          where = std::string(kJointNames[j]) + " axis " + "xyz"[c] +
                  " at t = " + std::to_string(w.keys[k].time);
        }
      }
    }
  }
  std::cout << "largest excursion beyond the training range over an hour: "
            << worst * 57.29577951308232 << " deg (" << where << ")\n";
  EXPECT_LT(worst, margin) << where;
}

}  // namespace
}  // namespace stride

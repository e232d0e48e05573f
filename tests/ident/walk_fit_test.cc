#include "stride/ident/walk_fit.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>

#include "stride/engine/model_file.h"
#include "stride/ident/evaluate.h"
#include "test_data.h"
#include "test_systems.h"

namespace stride {
namespace {

std::vector<Clip> LoadNamed(const std::vector<std::string>& names) {
  std::vector<Clip> clips;
  for (const std::string& n : names) {
    Clip c;
    std::string err;
    EXPECT_TRUE(
        LoadClip(testing::MocapDir() + "/" + n + ".bvh", JointMap::Cmu(), 0.056444, &c, &err))
        << err;
    clips.push_back(std::move(c));
  }
  return clips;
}

// Basis-free comparison: eigenvalues, D and Markov parameters C A^k B, relative tolerance.
void ExpectSameSystem(const Subsystem& a, const Subsystem& b, double tol) {
  ASSERT_EQ(a.order(), b.order()) << a.name;
  const auto ea = testing::SortedEigenvalues(a.model.A), eb = testing::SortedEigenvalues(b.model.A);
  for (size_t i = 0; i < ea.size(); ++i)
    EXPECT_LT(std::abs(ea[i] - eb[i]), tol * std::max(1.0, std::abs(eb[i]))) << a.name;
  const double dscale = std::max(b.model.D.norm(), 1e-12);
  EXPECT_LT((a.model.D - b.model.D).norm(), tol * dscale) << a.name;
  Eigen::MatrixXd pa = a.model.C, pb = b.model.C;
  for (int k = 0; k < 6; ++k) {
    const Eigen::MatrixXd ma = pa * a.model.B, mb = pb * b.model.B;
    if (mb.size() > 0) {
      EXPECT_LT((ma - mb).norm(), tol * std::max(mb.norm(), 1e-12)) << a.name << " k=" << k;
    }
    pa = pa * a.model.A;
    pb = pb * b.model.A;
  }
  // The oscillator has no input (B, D have zero columns): it is compared by its eigenvalues.
}

TEST(WalkFitTest, RefitReproducesCommittedDefaultModel) {
  STRIDE_REQUIRE_MOCAP();
  WalkModel committed;
  std::string err;
  ASSERT_TRUE(LoadWalkModel(std::string(STRIDE_SOURCE_DIR) + "/assets/default_model.json",
                            &committed, &err))
      << err;
  FitOptions opts;
  opts.model = committed.options;
  opts.held_out = false;
  for (const Subsystem& s : committed.subsystems) {
    opts.orders[s.name] = s.order();
    opts.alphas[s.name] = s.alpha;
  }
  const WalkModel refit = FitWalkModel(LoadNamed(committed.clips), opts, nullptr);
  // Built for the same instruction set the committed model was fitted with, the refit is the same
  // to the last digit; rounding differs between x86-64 and x86-64-v3 builds (FMA), by up to 5e-6
  // relative on these parameters, so the bound allows four times that.
  for (const Subsystem& s : committed.subsystems) ExpectSameSystem(*refit.Find(s.name), s, 2e-5);
}

class WalkFitData : public ::testing::Test {
 protected:
  void SetUp() override {
    STRIDE_REQUIRE_MOCAP();
    clips_ = LoadNamed({"02_01", "05_01", "07_01", "07_03", "07_05", "07_08", "16_11"});
  }
  std::vector<Clip> clips_;
};

TEST_F(WalkFitData, ModelsAreStableAndOscillatorIsSustainedForTenMinutes) {
  FitOptions opts;
  opts.held_out = false;
  const WalkModel m = FitWalkModel(clips_, opts, nullptr);
  std::string why;
  ASSERT_TRUE(ValidateWalkModel(m, &why)) << why;
  for (const Subsystem& s : m.subsystems) {
    if (s.kind == SubsystemKind::kOscillator) continue;
    EXPECT_LE(SpectralRadius(s.model.A), m.options.PoleRadius(s.name) + 1e-9) << s.name;
  }
  // Free run of the oscillator for 10 minutes of walking (about one stride per second).
  const Subsystem& osc = *m.Find("oscillator");
  const int per_minute =
      static_cast<int>(60.0 * m.cadence.StrideFrequency(1.2) * m.options.samples_per_stride);
  const Eigen::MatrixXd y =
      Simulate(osc.model, osc.state_mean + osc.state_cov.diagonal().cwiseSqrt(),
               Eigen::MatrixXd(0, 0), 10 * per_minute);
  const double first = y.topRows(per_minute).norm(), last = y.bottomRows(per_minute).norm();
  EXPECT_GT(first, 1e-4);
  EXPECT_NEAR(last / first, 1.0, 0.05);
}

TEST_F(WalkFitData, OrderChangesReuseTheFactorisation) {
  const ModelOptions options;
  const TrainingData data = PrepareClips(clips_, options);
  SubsystemIdent ident = PrepareSubsystem(data, options, "right_leg", 10);
  const Eigen::MatrixXd l_before = ident.factorisation.L;
  IdentifyOrder(&ident, options, 4);
  EXPECT_EQ(ident.subsystem.order(), 4);
  IdentifyOrder(&ident, options, 9);
  EXPECT_EQ(ident.subsystem.order(), 9);
  EXPECT_EQ(ident.factorisation.L, l_before);
  EXPECT_THROW(IdentifyOrder(&ident, options, ident.factorisation.MaxOrder() + 1),
               std::invalid_argument);
  EXPECT_EQ(ident.subsystem.singular_values.size(), ident.factorisation.alpha * 12);
}

TEST_F(WalkFitData, HeldOutFoldsScoreEverySubsystem) {
  FitOptions opts;
  Evaluation eval;
  const WalkModel m = FitWalkModel(clips_, opts, &eval);
  ASSERT_EQ(eval.clips.size(), clips_.size());
  for (const std::string& name : SubsystemNames()) {
    const SubsystemScores& s = eval.subsystems.at(name);
    EXPECT_GT(s.cascade.frames, 100) << name;
    EXPECT_TRUE(std::isfinite(s.cascade.fit)) << name;
    EXPECT_EQ(m.Find(name)->held_out.count("fit_cascade"), 1u) << name;
    if (name != "oscillator") {
      EXPECT_GT(s.cascade.angle_err_deg, 0.0) << name;
      EXPECT_LT(s.cascade.angle_err_deg, 90.0) << name;
    }
  }
}

// Subject balance (ModelOptions::subject_balance): a trial weighs (mean over subjects / its
// subject's samples)^balance, so that at 1 every subject weighs the same, whatever its clips.
TEST(WalkFitTest, SubjectWeightsMakeEverySubjectWeighTheSameAtOne) {
  std::vector<Experiment> e(4);
  for (int k = 0; k < 4; ++k) e[k].y = Eigen::MatrixXd::Zero(k == 3 ? 300 : 100, 2);
  const std::vector<std::string> subjects = {"07", "07", "07", "02"};  // 300 and 300 samples
  for (double w : SubjectWeights(subjects, e, 1.0)) EXPECT_DOUBLE_EQ(w, 1.0);
  e[3].y.resize(100, 2);  // 07: 300 samples, 02: 100; mean 200
  const std::vector<double> one = SubjectWeights(subjects, e, 1.0);
  EXPECT_DOUBLE_EQ(one[0], 2.0 / 3.0);
  EXPECT_DOUBLE_EQ(one[3], 2.0);
  EXPECT_DOUBLE_EQ(3 * 100 * one[0], 100 * one[3]);  // each subject's total weight the same
  const std::vector<double> half = SubjectWeights(subjects, e, 0.5);
  EXPECT_DOUBLE_EQ(half[1], std::sqrt(2.0 / 3.0));
  EXPECT_DOUBLE_EQ(half[3], std::sqrt(2.0));
  for (double w : SubjectWeights(subjects, e, 0.0)) EXPECT_DOUBLE_EQ(w, 1.0);
}

// With every subject alike, the walkers of one clip each are fitted closer and subject 07, with
// four clips here, less close: the balance moves the identification towards the smaller subjects.
TEST_F(WalkFitData, SubjectBalanceMovesTheFitTowardsTheSubjectsOfFewClips) {
  FitOptions opts;
  opts.held_out = false;
  opts.model.subject_balance = 0.0;  // every sample alike (the default weighs subjects a little)
  const WalkModel by_samples = FitWalkModel(clips_, opts, nullptr);
  opts.model.subject_balance = 1.0;
  const WalkModel by_subject = FitWalkModel(clips_, opts, nullptr);
  EXPECT_EQ(by_subject.options.subject_balance, 1.0);
  const TrainingData data = PrepareClips(clips_, by_samples.options);
  const Evaluation a = Evaluate(by_samples, data.clips, data.fs);
  const Evaluation b = Evaluate(by_subject, data.clips, data.fs);
  for (const char* name : {"left_leg", "right_leg", "left_arm"}) {
    auto err = [name](const Evaluation& e, const std::string& subject) {
      return e.subjects.at(subject).at(name).measured.angle_err_deg;
    };
    double few_a = 0.0, few_b = 0.0;
    for (const char* s : {"02", "05", "16"}) {
      few_a += err(a, s) / 3.0;
      few_b += err(b, s) / 3.0;
    }
    EXPECT_LT(few_b, few_a) << name;
    EXPECT_GT(err(b, "07"), err(a, "07")) << name;
  }
}

// B and D by the exact pass over every sample (a pole limit past the moments' lags, or none
// formed) weigh the trials as the lagged moments do.
TEST_F(WalkFitData, TheExactPassWeighsTheSubjectsAsTheMomentsDo) {
  ModelOptions options;
  options.subject_balance = 1.0;
  const TrainingData data = PrepareClips(clips_, options);
  SubsystemIdent from_moments = PrepareSubsystem(data, options, "left_leg", 10);
  ASSERT_FALSE(from_moments.bd_moments.empty());
  ASSERT_EQ(from_moments.weights.size(), from_moments.experiments.size());
  SubsystemIdent exact = from_moments;
  exact.bd_moments = BdMoments();
  IdentifyOrder(&from_moments, options, 8);
  IdentifyOrder(&exact, options, 8);
  ExpectSameSystem(exact.subsystem, from_moments.subsystem, 1e-4);
}

// Mirror training (ModelOptions::mirror_training): a clip's mirror is the walk a mirrored walker
// makes (forward kinematics of the mirror is the mirror of forward kinematics, left for right),
// a model fitted on clips and mirrors is left/right symmetric (its left leg scores on a clip as
// its right leg on the clip's mirror), and held-out folds score the clips as recorded only.
TEST_F(WalkFitData, MirrorTrainingIsTheMirroredWalkerAndAModelSymmetricLeftToRight) {
  const Clip& clip = clips_[1];
  const Clip mirror = MirrorClip(clip);
  EXPECT_EQ(mirror.name, clip.name + "~mirror");
  EXPECT_EQ(mirror.subject, clip.subject);
  const std::array<int, kNumJoints> partner = {0,  5,  6,  7,  8,  1,  2,  3,  4,  9,  10, 11,
                                               12, 13, 14, 19, 20, 21, 22, 15, 16, 17, 18};
  WorldPose a, b;
  double worst = 0.0;
  for (size_t f = 0; f < clip.frames.size(); f += 11) {
    ForwardKinematics(clip.skeleton, clip.frames[f], &a);
    ForwardKinematics(mirror.skeleton, mirror.frames[f], &b);
    for (int j = 0; j < kNumJoints; ++j) {
      Eigen::Vector3d p = a.position[partner[j]];
      p.x() = -p.x();
      worst = std::max(worst, (p - b.position[j]).norm());
    }
  }
  EXPECT_LT(worst, 1e-9);
  FitOptions opts;
  opts.model.mirror_training = true;
  Evaluation eval;
  const WalkModel m = FitWalkModel(clips_, opts, &eval);
  EXPECT_TRUE(m.options.mirror_training);
  ASSERT_EQ(eval.clips.size(), clips_.size()) << "held-out folds score recorded clips only";
  for (const ClipEvaluation& c : eval.clips) EXPECT_FALSE(IsMirroredClip(c.name)) << c.name;
  for (int j = 0; j < kNumJoints; ++j) {  // a symmetric skeleton
    const Eigen::Vector3d& l = m.skeleton.offsets[j];
    const Eigen::Vector3d& r = m.skeleton.offsets[partner[j]];
    EXPECT_NEAR(l.x(), -r.x(), 1e-12) << kJointNames[j];
    EXPECT_NEAR(l.y(), r.y(), 1e-12) << kJointNames[j];
  }
  const TrainingData both = PrepareClips({clip, mirror}, m.options);
  Evaluation e;
  e.Add(Evaluate(m, both.clips, both.fs).clips);
  ASSERT_EQ(e.clips.size(), 2u);
  const auto& on_clip = e.clips[0].subsystems;
  const auto& on_mirror = e.clips[1].subsystems;
  for (const auto& [l, r] : {std::pair<std::string, std::string>{"left_leg", "right_leg"},
                             {"left_arm", "right_arm"},
                             {"sp", "sp"},
                             {"spine", "spine"}}) {
    const double a_err = on_clip.at(l).cascade.angle_err_deg;
    const double b_err = on_mirror.at(r).cascade.angle_err_deg;
    EXPECT_NEAR(a_err, b_err, 1e-3 * a_err) << l << " on the clip, " << r << " on its mirror";
  }
  // Without it, the same model is not symmetric (the recorded walkers are not).
  FitOptions plain;
  plain.held_out = false;
  plain.model.mirror_training = false;
  const WalkModel p = FitWalkModel(clips_, plain, nullptr);
  Evaluation pe;
  pe.Add(Evaluate(p, both.clips, both.fs).clips);
  EXPECT_GT(std::abs(pe.clips[0].subsystems.at("left_leg").cascade.angle_err_deg -
                     pe.clips[1].subsystems.at("right_leg").cascade.angle_err_deg),
            0.01);
}

// Adaptation to the walker's amplitude (ModelOptions::warm_up_gain): a walker who swings at 0.6
// of the model's amplitude is read as such on the warm-up, and the free simulation after it then
// follows the walker; without a gain prior the warm-up reads no gain (1) and stays off by 40 %.
TEST(WarmUpGain, AWalkersAmplitudeIsReadOnTheWarmUp) {
  Subsystem s;
  s.name = "left_arm";
  s.model = testing::RandomStableSystem(4, 2, 3, 21u);
  s.model.A *= 0.7 / SpectralRadius(s.model.A);
  s.input_mean = Eigen::VectorXd::Zero(2);
  s.output_mean = Eigen::VectorXd::Zero(3);
  s.state_mean = Eigen::VectorXd::Zero(4);
  s.state_cov = Eigen::MatrixXd::Identity(4, 4);
  s.bias_var = Eigen::VectorXd::Constant(3, 1e-2);
  s.noise_var = Eigen::VectorXd::Constant(3, 1e-4);
  const int steps = 200, warm = 40;
  Eigen::MatrixXd u(steps, 2);
  for (int t = 0; t < steps; ++t) {  // gait-like: a stride of 32 samples and its harmonic
    u(t, 0) = std::sin(2.0 * M_PI * t / 32.0);
    u(t, 1) = std::cos(4.0 * M_PI * t / 32.0);
  }
  const Eigen::VectorXd x0 = Eigen::VectorXd::Constant(4, 0.3);
  const Eigen::MatrixXd y = 0.6 * Simulate(s.model, x0, u, steps);
  auto late_error = [&](const Eigen::MatrixXd& yhat) {
    return (yhat.bottomRows(steps - warm) - y.bottomRows(steps - warm)).norm() /
           y.bottomRows(steps - warm).norm();
  };
  Eigen::VectorXd x, bias;
  double gain = 0.0;
  WarmUp(s, u, y, warm, false, &x, &bias, &gain);
  EXPECT_EQ(gain, 1.0) << "no gain prior: no gain";
  const double without = late_error(Predict(s, u, y, warm, false));
  s.gain_var = 0.25;
  WarmUp(s, u, y, warm, false, &x, &bias, &gain);
  EXPECT_NEAR(gain, 0.6, 0.05);
  const double with = late_error(Predict(s, u, y, warm, false));
  std::printf("warm-up gain %.3f; late relative error %.3f with it, %.3f without\n", gain, with,
              without);
  EXPECT_GT(without, 0.3);
  EXPECT_LT(with, 0.1);
  // B = 0 ignores it (the state alone).
  WarmUp(s, u, y, warm, true, &x, &bias, &gain);
  EXPECT_EQ(gain, 1.0);
}

// The phase that drives the models in synthesis (read off the oscillator's state) is the phase
// they were identified with (read off the pelvis): on a subject the model never saw, the
// oscillator warmed up on the first 0.5 s and then run free agrees with the pelvis phase.
TEST_F(WalkFitData, OscillatorPhaseAgreesWithThePelvisPhaseOnAnUnseenWalker) {
  FitOptions opts;
  opts.held_out = false;
  const WalkModel m = FitWalkModel(clips_, opts, nullptr);
  const Subsystem& osc = *m.Find("oscillator");
  ASSERT_EQ(osc.phase_readout.rows(), 4);
  for (const char* name : {"06_01", "07_03"}) {  // unseen walker; a training clip
    const TrainingData d = PrepareClips(LoadNamed({name}), m.options);
    const SampledClip& c = d.clips[0];
    const Eigen::MatrixXd u(c.samples(), 0);
    const Eigen::MatrixXd y = c.sway.rowwise() - osc.output_mean.transpose();
    Eigen::VectorXd x, bias;
    WarmUp(osc, u, y, WarmUpSamples(c, d.fs), false, &x, &bias);
    std::vector<double> gaps;
    for (int k = 0; k < c.samples(); ++k) {
      double phase = 0.0;
      ASSERT_TRUE(OscillatorPhase(osc, x, &phase));
      gaps.push_back(std::abs(std::remainder(c.phase[k] - phase, 2.0 * M_PI)) * 180.0 / M_PI);
      x = osc.model.A * x;
    }
    std::sort(gaps.begin(), gaps.end());
    const double median = gaps[gaps.size() / 2], p90 = gaps[gaps.size() * 9 / 10];
    std::printf("%s: oscillator vs pelvis phase, median %.1f deg, 90th percentile %.1f deg\n", name,
                median, p90);
    EXPECT_LT(median, 15.0) << name;
    EXPECT_LT(p90, 25.0) << name;
  }
}

// The synthesized walker's turn limit is the rate a typical training walker reaches: the median
// over the subjects of each one's largest |turn rate|, every subject weighing the same, so that
// one subject's fast turns (or many clips of one subject) do not move it.
TEST(WalkFitTest, TheTurnLimitIsTheMedianSubjectsLargestTurnRate) {
  TrainingData data;
  auto add = [&data](const std::string& subject, std::initializer_list<double> turns) {
    SampledClip c;
    c.subject = subject;
    c.turn_rate = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(turns.size()));
    int i = 0;
    for (double t : turns) c.turn_rate[i++] = t;
    data.clips.push_back(c);
  };
  add("02", {0.1, -0.24, 0.2});
  add("05", {1.05, -0.9, 0.7, 0.8, 1.0, 0.95});  // one subject's fast turns, many samples
  add("06", {0.13});
  add("07", {0.2, 0.26});
  add("07", {-0.25, 0.1});  // a second clip of 07: its largest is still 0.26
  add("16", {0.51, 0.4});
  ModelOptions o;
  EXPECT_DOUBLE_EQ(OptionsFor(o, data).turn_rate_limit, 0.26)
      << "02 0.24, 05 1.05, 06 0.13, 07 0.26, 16 0.51";
  add("08", {0.3});
  EXPECT_DOUBLE_EQ(OptionsFor(o, data).turn_rate_limit, 0.5 * (0.26 + 0.3)) << "six subjects";
  o.limit_turn_rate = false;
  EXPECT_EQ(OptionsFor(o, data).turn_rate_limit, 0.0) << "--no-turn-limit";
  o.limit_turn_rate = true;
  o.turn_input = false;
  EXPECT_EQ(OptionsFor(o, data).turn_rate_limit, 0.0) << "no turn input, no limit";
}

TEST(SignalsTest, CadenceAndPhaseFromThePelvisOfASyntheticWalk) {
  // Lateral sway once per stride, vertical bob twice: 1.1 strides per second.
  const double fs = 120.0, f = 1.1;
  Eigen::VectorXd lat(600), up(600);
  for (int i = 0; i < 600; ++i) {
    const double t = i / fs;
    lat[i] = 0.03 * std::cos(6.283185307179586 * f * t);
    up[i] = 0.02 * std::cos(2 * 6.283185307179586 * f * t) + 0.002 * std::sin(17.0 * t);
  }
  EXPECT_NEAR(StrideFrequency(lat, up, fs), f, 0.02);
  const Eigen::VectorXd ph = GaitPhase(lat, up, fs, f);
  // The phase advances 2 pi per stride and is 0 (mod 2 pi) where the sway is furthest left.
  EXPECT_NEAR((ph[500] - ph[100]) / (400 / fs), 6.283185307179586 * f, 0.05);
  const double wrapped = std::remainder(ph[300], 6.283185307179586);
  const double expected = std::remainder(6.283185307179586 * f * 300 / fs, 6.283185307179586);
  EXPECT_NEAR(std::remainder(wrapped - expected, 6.283185307179586), 0.0, 0.1);
}

}  // namespace
}  // namespace stride

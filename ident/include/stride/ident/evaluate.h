// The measures of DESIGN.md section 4: warm-up on the first 0.5 s (regularised least squares for
// the initial state and a walker's output offset), then a free simulation scored in real time on
// the rest of the clip; fit %, RMS geodesic joint error, and the B = 0 and mean-pose baselines.
#ifndef STRIDE_IDENT_EVALUATE_H_
#define STRIDE_IDENT_EVALUATE_H_

#include <Eigen/Core>
#include <map>
#include <string>
#include <vector>

#include "stride/engine/walk_model.h"
#include "stride/ident/signals.h"

namespace stride {

inline constexpr double kWarmUpSeconds = 0.5;

// Scores of one subsystem on some frames. angle_err_deg and mean_pose_err_deg are NaN for the
// oscillator (no joints).
struct Scores {
  double fit = 0.0;                // percent, mean over moving signals
  double angle_err_deg = 0.0;      // RMS geodesic error
  double fit_b0 = 0.0;             // same model with B = 0, D = 0
  double mean_pose_err_deg = 0.0;  // training mean pose
  double frames = 0.0;             // scored frames (the weight when averaging)
};

struct SubsystemScores {
  Scores measured, cascade;
};

struct ClipEvaluation {
  std::string name, subject;
  std::map<std::string, SubsystemScores> subsystems;
};

// Scores over many clips, weighted so that every subject counts the same (DESIGN.md section 4):
// within a subject clips are weighted by their scored frames, then subjects are averaged with
// equal weights. `worst` holds, per subsystem and figure, the worst subject's value.
struct Evaluation {
  std::map<std::string, SubsystemScores> subsystems;  // equal-weight means over subjects
  std::map<std::string, SubsystemScores> worst;       // per figure, the worst subject's value
  // subject -> subsystem -> frame-weighted means over that subject's clips
  std::map<std::string, std::map<std::string, SubsystemScores>> subjects;
  std::vector<ClipEvaluation> clips;
  // Adds clips and recomputes the per-subject, mean and worst figures.
  void Add(const std::vector<ClipEvaluation>& more);
};

// Warm-up: MAP estimate of the initial state x0 and an output bias b from the first `warm`
// samples of (u, y), deviations from the model's means; the prior is the subsystem's training
// state statistics and bias variance. With `zero_b`, the model's B and D are taken as zero.
// When the subsystem has a gain prior (gain_var > 0) and `gain` is given, the walker's amplitude
// is estimated too: with that x0, a gain on the predicted deviations (C and D scaled) and the
// offset again, with the prior N(1, gain_var); else the gain is 1.
void WarmUp(const Subsystem& s, const Eigen::Ref<const Eigen::MatrixXd>& u,
            const Eigen::Ref<const Eigen::MatrixXd>& y, int warm, bool zero_b, Eigen::VectorXd* x0,
            Eigen::VectorXd* bias, double* gain = nullptr);

// Predicted outputs (absolute, not deviations) of a subsystem over all samples of (u, y), warmed
// up on the first `warm` samples (with the walker's gain when the subsystem has a gain prior).
Eigen::MatrixXd Predict(const Subsystem& s, const Eigen::Ref<const Eigen::MatrixXd>& u,
                        const Eigen::Ref<const Eigen::MatrixXd>& y, int warm, bool zero_b);

// Number of model samples in the warm-up of a sampled clip.
int WarmUpSamples(const SampledClip& c, double fs);

// Evaluates every subsystem of `model` on each clip, with measured inputs and in the cascade.
Evaluation Evaluate(const WalkModel& model, const std::vector<SampledClip>& clips, double fs);

}  // namespace stride

#endif  // STRIDE_IDENT_EVALUATE_H_

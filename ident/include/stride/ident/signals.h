// Signal preparation: zero-phase low-pass filtering, the split of the pelvis path into its main
// path and its oscillation, the heading frame, cadence and gait phase from the pelvis alone, and
// resampling to the model's time base (real time, or canonical gait time).
#ifndef STRIDE_IDENT_SIGNALS_H_
#define STRIDE_IDENT_SIGNALS_H_

#include <Eigen/Core>
#include <string>
#include <vector>

#include "stride/engine/walk_model.h"
#include "stride/ident/clip.h"

namespace stride {

// Zero-phase Gaussian low-pass of each column (rows are samples at fs Hz); fc is the -3 dB
// frequency. Edges are padded by odd reflection, which keeps linear trends (a straight walk).
Eigen::MatrixXd LowPass(const Eigen::Ref<const Eigen::MatrixXd>& x, double fs, double fc);

// Rows of x at fractional row positions (linear interpolation, clamped at the ends).
Eigen::MatrixXd InterpolateRows(const Eigen::Ref<const Eigen::MatrixXd>& x,
                                const std::vector<double>& positions);

// Stride frequency (Hz) from the pelvis oscillation alone: lateral sway repeats once per stride and
// the vertical bob twice; the estimate maximises both spectra together over 0.45..1.4 Hz.
double StrideFrequency(const Eigen::Ref<const Eigen::VectorXd>& lateral,
                       const Eigen::Ref<const Eigen::VectorXd>& vertical, double fs);

// Gait phase (radians, increasing, 2*pi per stride) from the analytic signal of the band-passed
// vertical bob (two cycles per stride); the lateral sway settles which half of the stride is which
// (phase 0 at the bob peak with the pelvis furthest left).
Eigen::VectorXd GaitPhase(const Eigen::Ref<const Eigen::VectorXd>& lateral,
                          const Eigen::Ref<const Eigen::VectorXd>& vertical, double fs,
                          double stride_hz);

// A clip's signals at its own frame rate, after anti-alias filtering.
struct ClipSignals {
  std::string name, subject;
  double fs = 0.0;             // Hz
  Eigen::MatrixXd joints;      // N x 69: exp maps; joint 0 = pelvis rotation in the heading frame
  Eigen::MatrixXd velocity;    // N x 3: pelvis velocity, heading frame (lateral, up, forward), m/s
  Eigen::VectorXd height;      // N: pelvis height, m
  Eigen::MatrixXd sway;        // N x 3: pelvis oscillation around the main path, heading frame, m
  Eigen::VectorXd heading;     // N: yaw of the main path, radians
  Eigen::VectorXd path_speed;  // N: speed along the main path, m/s
  Eigen::VectorXd turn_rate;   // N: yaw rate of the heading, rad/s
  Eigen::VectorXd phase;       // N: gait phase, radians
  double stride_hz = 0.0;      // from the pelvis
  double speed = 0.0;          // mean speed along the main path, m/s
  int frames() const { return static_cast<int>(joints.rows()); }
};

ClipSignals SignalsFromClip(const Clip& clip, const ModelOptions& options);

// One clip in the model's time base: inputs/outputs are built per subsystem from these rows.
struct SampledClip {
  std::string name, subject;
  std::vector<double> positions;           // native frame index of each model sample (fractional)
  Eigen::MatrixXd joints, velocity, sway;  // rows: model samples
  Eigen::VectorXd height, phase, path_speed, turn_rate;
  // Real-time scoring grid at options.rate_hz: native frame positions and the (fractional) model
  // sample index of each.
  std::vector<double> score_frames;
  std::vector<double> score_samples;
  Eigen::MatrixXd score_joints, score_sway;  // truth on the scoring grid
  int samples() const { return static_cast<int>(joints.rows()); }
};

// Resamples a clip to the model's time base (canonical gait time when samples_per_stride > 0).
SampledClip SampleClip(const ClipSignals& s, const ModelOptions& options);

// Pelvis features of model sample k (for the inputs of gait_inputs.h).
struct PelvisFeatures;
void PelvisFeaturesAt(const SampledClip& c, int k, PelvisFeatures* f);

// Inputs (T x m) and outputs (T x p) of subsystem `kind` with `joints`, for a sampled clip. For
// the neck-driven arms, `neck` (T x 3) replaces the measured Neck rotation when non-null.
void SubsystemData(const SampledClip& c, const ModelOptions& options, SubsystemKind kind,
                   const std::vector<int>& joints, const Eigen::MatrixXd* pelvis_rotation,
                   const Eigen::MatrixXd* neck, Eigen::MatrixXd* u, Eigen::MatrixXd* y);

}  // namespace stride

#endif  // STRIDE_IDENT_SIGNALS_H_

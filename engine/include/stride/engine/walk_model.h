// The identified walking model: skeleton, options of the signal preparation, the subsystems of
// the paper (SP, S1..S5, and the autonomous oscillator of the pelvis oscillation), the relation
// between walking speed and cadence, and provenance. ident writes it; engine reads it.
#ifndef STRIDE_ENGINE_WALK_MODEL_H_
#define STRIDE_ENGINE_WALK_MODEL_H_

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <string>
#include <vector>

#include "stride/engine/skeleton.h"
#include "stride/engine/state_space_model.h"

namespace stride {

inline constexpr int kModelFileVersion = 1;

// How signals are prepared and models fitted. Stored in the model file, because the runtime must
// build the same inputs the models were identified with.
struct ModelOptions {
  double rate_hz = 30.0;         // output (scoring) rate, Hz; also the step rate in real time
  int samples_per_stride = 32;   // canonical gait time: samples per stride; 0 = real time
  double path_cutoff_hz = 0.25;  // low-pass cutoff splitting the pelvis path into main + sway
  int phase_harmonics = 2;       // gait-phase inputs sin/cos(h*phase), h = 1..H; 0 = none
  bool velocity_inputs = true;   // pelvis velocity and height (heading frame) as inputs
  double max_pole_radius = 0.9;  // poles of driven models are pulled inside this radius
  // Per driven subsystem (by name), a pole limit of its own in place of max_pole_radius. The
  // arms keep 0.7: at 0.9 the elbow's range at 1.75 m/s grows past the clips' by more than a
  // quarter, and at 0.8 (with their ridge of 0.3) the nested choice does not keep it. The spine
  // keeps 0.7: it beats 0.8 on every held-out subject. Model files written before it existed hold none (every driven model within
  // max_pole_radius).
  std::map<std::string, double> pole_radius = {
      {"left_arm", 0.7}, {"right_arm", 0.7}, {"spine", 0.7}};
  double PoleRadius(const std::string& subsystem) const {
    const auto it = pole_radius.find(subsystem);
    return it != pole_radius.end() ? it->second : max_pole_radius;
  }
  std::string bd_method = "ls";  // "ls" (least squares, one x0 per trial) or "eq9"
  // Ridge of the B, D least squares, relative to the mean diagonal of its normal equations.
  double bd_ridge = 0.03;
  // Per driven subsystem (by name), a ridge of its own in place of bd_ridge. Held out, the pelvis
  // gains from less shrinkage (0.01), the spine and the arms from more (0.3: their B and D carry
  // the walkers' differing swing). The legs keep 0.03: at 0.01 their held-out error is lower but
  // the ankle's range at 1.75 m/s grows past the clips' by more than a quarter. Model files
  // written before it existed hold none.
  std::map<std::string, double> bd_ridges = {
      {"sp", 0.01}, {"spine", 0.3}, {"left_arm", 0.3}, {"right_arm", 0.3}};
  double BdRidge(const std::string& subsystem) const {
    const auto it = bd_ridges.find(subsystem);
    return it != bd_ridges.end() ? it->second : bd_ridge;
  }
  double unit_scale = 0.056444;  // metres per BVH length unit (CMU: 1/0.45 inch)
  // Speed scheduling: the walking speed (main path, m/s, minus kReferenceSpeed) as an input, and
  // its products with sin/cos(h*phase), h = 1..speed_harmonics, so that amplitudes can change
  // with speed. -1 = no speed input at all.
  int speed_harmonics = 2;
  // The training clips' range of walking speed (m/s, their mean speeds): the speed inputs are
  // clamped to it above, so that a faster walk does not extrapolate the speed products, and to
  // slow_margin below it. Set by fitting.
  double speed_min = 0.0, speed_max = 0.0;
  // How far below that range the speed inputs may go, as a fraction of its width (0: clamped to
  // it). A walk slower than every training clip, or the slow samples of one (starting, turning),
  // still reads slower; above the range the inputs stay clamped (extrapolated, the speed products
  // made the brisk subject 07's legs and pelvis worse held out). 0.5: held out, 0.25, 0.5 and 1
  // score alike, and at 1 the arms of the 0.5 m/s walks out of the development set were worse.
  // A synthesized walk keeps to the cadence's range. Model files written before it read as 0.
  double slow_margin = 0.5;
  double SpeedInputLow() const {
    return std::max(0.0, speed_min - slow_margin * (speed_max - speed_min));
  }
  bool turn_input = true;  // the main path's turn rate (yaw rate, rad/s) as SP's input
  // In synthesis the turn-rate input eases towards this and never passes it (LimitedTurnRate,
  // rad/s): the median over the training subjects of each one's largest |turn rate| (0.26 rad/s
  // for the bundled model's clips; their largest is 1.05, one subject's). Set by fitting when
  // limit_turn_rate; 0: the turn rate as it is (model files written before it existed).
  // Identification and scoring read the clips' turn rate as measured.
  bool limit_turn_rate = true;
  double turn_rate_limit = 0.0;
  // Phase-varying maps: the driving rotation (pelvis or neck) also enters multiplied by
  // sin/cos(h*phase), h = 1..phase_lift (u (x) [1, sin, cos, ...]; still linear in the lifted
  // input, so PO-MOESP identifies it). 0 = off.
  int phase_lift = 0;
  // Each training trial's own output mean is removed before identification (the warm-up then
  // estimates a walker's offset), instead of the pooled mean alone.
  bool trial_offsets = true;
  // Each training clip also enters mirrored left to right (MirrorClip): twice the walks, the left
  // and right chains learn from both sides, and turns come in both directions. Held-out clips are
  // never mirrored. Model files written before it existed read as false.
  bool mirror_training = true;
  // Subject balance in the identification: each training trial weighed by its subject's share
  // of the samples to the power -subject_balance (0: every sample alike, so that subject 07's 12
  // clips decide; 1: every subject alike, so that one short clip weighs as much as 12). 0.1: from
  // 0.25 on, the walk at 1.75 m/s, which only subject 07 walks, swings its ankle more than a
  // quarter past the clips'. The warm-up priors stay every trial's alike. Model files written
  // before it read as 0.
  double subject_balance = 0.1;
  // Adaptation to the walker's amplitude: the warm-up of an evaluation also estimates a gain on
  // each driven model's predicted deviations (its C and D scaled), with a prior learnt from the
  // training trials (Subsystem::gain_var). A synthesized walk has no warm-up: it never uses it, so
  // it is off by default and measured as a variant. Model files written before it read as false.
  bool warm_up_gain = false;
};

// Speed around which the speed inputs are centred, m/s.
inline constexpr double kReferenceSpeed = 1.3;

// Which signals drive a subsystem.
enum class SubsystemKind { kSp, kPelvisDriven, kNeckDriven, kOscillator };

// One identified subsystem with everything needed to run and to warm it up.
struct Subsystem {
  std::string name;  // sp, left_leg, right_leg, spine, left_arm, right_arm, oscillator
  SubsystemKind kind = SubsystemKind::kPelvisDriven;
  std::vector<int> joints;  // output joints (chains and sp); empty for the oscillator
  int alpha = 0;            // block rows of the Hankel matrices (past = future = alpha)
  int suggested_order = 0;  // from the singular-value gap
  StateSpaceModel model;    // on deviations from the means below
  Eigen::VectorXd input_mean, output_mean;
  Eigen::VectorXd state_mean;  // prior of the state at warm-up (training statistics)
  Eigen::MatrixXd state_cov;
  Eigen::VectorXd bias_var;         // prior variance of a walker's output offset
  Eigen::VectorXd noise_var;        // output residual variance on training data
  // Prior variance of a walker's gain on the predicted deviations around 1 (warm_up_gain);
  // 0: the warm-up estimates no gain.
  double gain_var = 0.0;
  Eigen::VectorXd singular_values;  // whole spectrum (for plots)
  double radius_before = 0.0;       // spectral radius of A as identified, before stabilising
  // A typical state on the oscillator's limit cycle (training trials aligned in phase and
  // averaged): where synthesis starts the autonomous model. Empty for driven subsystems.
  Eigen::VectorXd reference_state;
  // The oscillator's gait phase read off its own state x (OscillatorPhase), 4 x order: rows Re, Im
  // of the complex readouts of the lateral sway's fundamental and of the vertical bob's second
  // harmonic, so that the phase is the pelvis phase the models were identified with (GaitPhase).
  // Empty for driven subsystems and for models written before it existed.
  Eigen::MatrixXd phase_readout;
  std::map<std::string, double> held_out;  // leave-one-subject-out figures of `stride fit`
  int order() const { return model.order(); }
};

// Stride frequency (Hz) as a linear function of walking speed (m/s), from the clips.
struct CadenceRelation {
  double intercept = 0.9, slope = 0.0;
  double min_speed = 0.5, max_speed = 2.0;
  double StrideFrequency(double speed) const { return intercept + slope * speed; }
};

struct WalkModel {
  int version = kModelFileVersion;
  Skeleton skeleton;  // mean bone offsets over the training clips, metres
  ModelOptions options;
  std::vector<Subsystem> subsystems;
  CadenceRelation cadence;
  // Height of the toe joints above the floor when planted: the median over the training clips of
  // each toe's 5th-percentile height, metres. Synthesis puts the ground under the feet with it.
  double toe_floor_height = 0.03;
  std::vector<std::string> clips;  // provenance: training clip names
  std::string program_version;

  // The subsystem called `name`, or nullptr.
  const Subsystem* Find(const std::string& name) const;
  Subsystem* Find(const std::string& name);
};

// The gait phase (radians, in (-pi/2, 3pi/2]) of an oscillator in state x; false when it has no
// phase readout (older model files) or x has the wrong size.
bool OscillatorPhase(const Subsystem& oscillator, const Eigen::Ref<const Eigen::VectorXd>& x,
                     double* phase);

// The phase from the four readout projections of a state (the rows of phase_readout times x):
// half the bob's phase, in the half where the lateral sway is to the left (phase 0: bob peak,
// pelvis furthest left), as GaitPhase reads it off the pelvis. Shared by both synthesizers.
inline double PhaseFromReadout(double sway_re, double sway_im, double bob_re, double bob_im) {
  const double sway = std::atan2(sway_im, sway_re);
  double p = 0.5 * std::atan2(bob_im, bob_re);
  if (std::cos(p - sway) < 0.0) p += 3.14159265358979323846;
  return p;
}

// Names of the subsystems in cascade order.
const std::vector<std::string>& SubsystemNames();
// True for the name of a subsystem with inputs (all but the oscillator).
bool IsDrivenSubsystem(const std::string& name);

// The subsystems of the cascade, in SubsystemNames() order (sp, the five chains, oscillator),
// and the row of the Neck joint's rotation among the spine's outputs. False, with `why`, when the
// model lacks one of them or its spine does not output the Neck.
struct Cascade {
  std::array<const Subsystem*, 7> subsystems{};
  int neck_row = 0;
};
bool FindCascade(const WalkModel& model, Cascade* cascade, std::string* why);

// True when sizes of every subsystem are consistent (models, means, priors); `why` says what is
// not.
bool ValidateWalkModel(const WalkModel& model, std::string* why);

}  // namespace stride

#endif  // STRIDE_ENGINE_WALK_MODEL_H_

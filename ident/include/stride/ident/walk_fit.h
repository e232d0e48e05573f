// Fitting the whole walking model from clips: SP, the five chains and the oscillator, each by
// multi-experiment PO-MOESP, with leave-one-subject-out held-out figures.
#ifndef STRIDE_IDENT_WALK_FIT_H_
#define STRIDE_IDENT_WALK_FIT_H_

#include <functional>
#include <map>
#include <string>
#include <vector>

#include "stride/engine/walk_model.h"
#include "stride/ident/bd_moments.h"
#include "stride/ident/clip.h"
#include "stride/ident/evaluate.h"
#include "stride/ident/po_moesp.h"
#include "stride/ident/signal_scaling.h"
#include "stride/ident/signals.h"

namespace stride {

struct FitOptions {
  ModelOptions model;
  std::map<std::string, int> orders;  // per subsystem; missing names take DefaultOrders()
  std::map<std::string, int> alphas;  // per subsystem; missing names take DefaultAlphas()
  bool held_out = true;               // leave-one-subject-out evaluation
  // Orders above what a small training set allows are lowered to the largest it allows. A default
  // order always is; an order in `orders` is refused (an error naming it) unless this is set, as
  // for learning curves on a few clips.
  bool cap_orders = false;
  // Called with a fraction in [0, 1] and what is being done.
  std::function<void(double, const std::string&)> progress;
};

std::map<std::string, int> DefaultOrders();
std::map<std::string, int> DefaultAlphas();
// The paper's configuration: real time, no velocity or phase inputs, no canonical gait time,
// B and D by eq. 9 (poles still limited, so that the free simulation stays bounded).
ModelOptions SeedFaithfulOptions();

// Prepared clips in the model's time base (fs: the clips' native frame rate).
struct TrainingData {
  std::vector<SampledClip> clips;
  std::vector<double> stride_hz, speed, seconds;
  double fs = 0.0;
};
// Prepares clips; all must share one frame rate. Throws std::invalid_argument otherwise.
TrainingData PrepareClips(const std::vector<Clip>& clips, const ModelOptions& options);

// The data a model is identified from: PrepareClips of the clips, followed by their mirrors
// (MirrorClip, same subjects) when options.mirror_training.
TrainingData PrepareTrainingData(const std::vector<Clip>& clips, const ModelOptions& options);
// The clips of `subject` (keep) or of every other subject's (a fold's training data, mirrors
// included); `recorded`: without mirrors (what a held-out fold scores).
TrainingData SubjectClips(const TrainingData& data, const std::string& subject, bool keep,
                          bool recorded = false);

// `options` with the speed range of `data` (ModelOptions::speed_min/max), for fitting on it.
ModelOptions OptionsFor(const ModelOptions& options, const TrainingData& data);

// Identification state of one subsystem kept for live order changes: the factorisation of the
// normalised data and the normalisation itself.
struct SubsystemIdent {
  Subsystem subsystem;
  MoespFactorisation factorisation;
  SignalScaling scaling;
  std::vector<Experiment> experiments;  // normalised training data (for B, D by least squares)
  // Each experiment's weight in the identification (ModelOptions::subject_balance); empty: 1.
  std::vector<double> weights;
  double stride_angle = 0.0;         // gait phase advance per sample (radians), for the oscillator
  Eigen::VectorXd trial_offset_var;  // spread of the trials' output means (physical units)
  BdMoments bd_moments;  // for B, D by least squares in a few ms (empty: the exact pass)
};

// Each trial's weight in the identification when every subject's samples (those of its
// trials, experiments[k] being subjects[k]'s) are weighed by (mean over subjects / the subject's
// samples)^balance: 0, every sample alike; 1, every subject alike.
std::vector<double> SubjectWeights(const std::vector<std::string>& subjects,
                                   const std::vector<Experiment>& experiments, double balance);

// Builds the factorisation of one subsystem (the expensive part).
SubsystemIdent PrepareSubsystem(const TrainingData& data, const ModelOptions& options,
                                const std::string& name, int alpha);
// Identifies order n from a prepared subsystem (no new factorisation): A, C, B, D, stabilising,
// means and warm-up priors. Throws std::invalid_argument when n is out of range. `progress`, when
// given, hears the fraction done (0..1) as it goes (a large order takes seconds).
void IdentifyOrder(SubsystemIdent* ident, const ModelOptions& options, int n,
                   const std::function<void(double)>& progress = nullptr);

// Fits every subsystem on all clips, and when opts.held_out runs leave-one-subject-out folds and
// stores their figures in each subsystem's held_out map. `held_out` (optional) receives them;
// `prepared` (optional) the clips as prepared for it (PrepareTrainingData: the training pack).
WalkModel FitWalkModel(const std::vector<Clip>& clips, const FitOptions& opts,
                       Evaluation* held_out, TrainingData* prepared = nullptr);

}  // namespace stride

#endif  // STRIDE_IDENT_WALK_FIT_H_

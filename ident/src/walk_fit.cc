#include "stride/ident/walk_fit.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <atomic>
#include <cmath>
#include <complex>
#include <exception>
#include <map>
#include <mutex>
#include <set>
#include <stdexcept>
#include <thread>

#include "stride/engine/gait_inputs.h"
#include "stride/ident/signal_scaling.h"

namespace stride {

namespace {

constexpr double kTwoPi = 6.283185307179586;

// body(0), ..., body(count - 1), on as many threads as the machine has cores (each call
// independent of the others; results are the same as in order). The first exception thrown is
// rethrown once all are done.
void ParallelFor(int count, const std::function<void(int)>& body) {
  const int threads =
      std::clamp(static_cast<int>(std::thread::hardware_concurrency()), 1, std::max(count, 1));
  if (threads <= 1) {
    for (int i = 0; i < count; ++i) body(i);
    return;
  }
  std::atomic<int> next{0};
  std::exception_ptr failure;
  std::mutex failure_mutex;
  auto work = [&] {
    for (int i = next++; i < count; i = next++) {
      try {
        body(i);
      } catch (...) {
        std::lock_guard<std::mutex> lock(failure_mutex);
        if (!failure) failure = std::current_exception();
      }
    }
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < threads; ++t) pool.emplace_back(work);
  work();
  for (std::thread& t : pool) t.join();
  if (failure) std::rethrow_exception(failure);
}

SubsystemKind KindOf(const std::string& name, std::vector<int>* joints) {
  joints->clear();
  if (name == "sp") {
    joints->push_back(0);
    return SubsystemKind::kSp;
  }
  if (name == "oscillator") return SubsystemKind::kOscillator;
  for (const ChainSpec& c : Chains()) {
    if (name == c.name) {
      *joints = c.joints;
      return c.joints[0] >= 15 ? SubsystemKind::kNeckDriven : SubsystemKind::kPelvisDriven;
    }
  }
  throw std::invalid_argument("unknown subsystem '" + name + "'");
}

// Every subsystem of a model fitted on `data`.
std::vector<Subsystem> FitSubsystems(const TrainingData& data, const FitOptions& opts,
                                     const std::function<void(const std::string&)>& step) {
  const std::map<std::string, int> orders = DefaultOrders(), alphas = DefaultAlphas();
  const std::vector<std::string>& names = SubsystemNames();
  std::vector<Subsystem> subs(names.size());
  std::mutex step_mutex;
  // Each subsystem is identified from the same data independently of the others: in parallel.
  ParallelFor(static_cast<int>(names.size()), [&](int i) {
    const std::string& name = names[i];
    if (step) {
      std::lock_guard<std::mutex> lock(step_mutex);
      step(name);
    }
    const auto a = opts.alphas.find(name);
    const auto o = opts.orders.find(name);
    SubsystemIdent ident = PrepareSubsystem(data, opts.model, name,
                                            a != opts.alphas.end() ? a->second : alphas.at(name));
    int order = o != opts.orders.end() ? o->second : orders.at(name);
    // A small training set (few clips, or a held-out fold of them) lowers alpha, and with it the
    // largest order: a default order follows it down; an order asked for is refused, clearly.
    const int most = ident.factorisation.MaxOrder();
    if (order > most) {
      if (!opts.cap_orders && o != opts.orders.end()) {
        throw std::invalid_argument(
            name + ": order " + std::to_string(order) + " needs more training data: these clips " +
            "allow at most " + std::to_string(most) + " (alpha " +
            std::to_string(ident.subsystem.alpha) + "); ask for a lower order or add clips");
      }
      order = most;
    }
    IdentifyOrder(&ident, opts.model, order);
    subs[i] = std::move(ident.subsystem);
  });
  return subs;
}

CadenceRelation FitCadence(const TrainingData& d) {
  // Weighted least squares of stride frequency on speed (weights: clip durations).
  CadenceRelation c;
  double sw = 0, sx = 0, sy = 0, sxx = 0, sxy = 0;
  c.min_speed = 1e9;
  c.max_speed = 0.0;
  for (size_t i = 0; i < d.clips.size(); ++i) {
    const double w = d.seconds[i], x = d.speed[i], y = d.stride_hz[i];
    sw += w;
    sx += w * x;
    sy += w * y;
    sxx += w * x * x;
    sxy += w * x * y;
    c.min_speed = std::min(c.min_speed, x);
    c.max_speed = std::max(c.max_speed, x);
  }
  const double den = sw * sxx - sx * sx;
  c.slope = std::abs(den) > 1e-12 ? (sw * sxy - sx * sy) / den : 0.0;
  c.intercept = sw > 0 ? (sy - c.slope * sx) / sw : 0.9;
  return c;
}

// Median over clips and toes of the toe joint's 5th-percentile height (the floor is y = 0).
double ToeFloorHeight(const std::vector<Clip>& clips) {
  std::vector<double> per_clip;
  WorldPose world;
  for (const Clip& c : clips) {
    for (int toe : {kLeftToeJoint, kRightToeJoint}) {
      std::vector<double> h;
      for (const Pose& p : c.frames) {
        ForwardKinematics(c.skeleton, p, &world);
        h.push_back(world.position[toe].y());
      }
      if (h.empty()) continue;
      const size_t k = h.size() / 20;
      std::nth_element(h.begin(), h.begin() + k, h.end());
      per_clip.push_back(h[k]);
    }
  }
  if (per_clip.empty()) return 0.03;
  std::sort(per_clip.begin(), per_clip.end());
  return per_clip[per_clip.size() / 2];
}

// Output component of the mode of A at eigenvalue angle `angle` (the one nearest the unit circle
// there): the complex row q with that mode's part of output `row` equal to 2 Re(q x), so that
// arg(q x) is the phase of the analytic signal of that output at that frequency. Empty if A has
// no such mode.
Eigen::RowVectorXcd ModeReadout(const Eigen::MatrixXd& a, const Eigen::MatrixXd& c, int row,
                                double angle) {
  using Complex = std::complex<double>;
  const Eigen::EigenSolver<Eigen::MatrixXd> right(a), left(a.transpose());
  if (right.info() != Eigen::Success || left.info() != Eigen::Success) return {};
  auto nearest = [&](const Eigen::VectorXcd& values, Complex target) {
    int best = -1;
    double gap = 1e300;
    for (Eigen::Index i = 0; i < values.size(); ++i) {
      if (std::abs(values[i] - target) < gap) {
        gap = std::abs(values[i] - target);
        best = static_cast<int>(i);
      }
    }
    return gap < 0.05 ? best : -1;
  };
  const Complex target = std::polar(1.0, angle);
  const int i = nearest(right.eigenvalues(), target), j = nearest(left.eigenvalues(), target);
  if (i < 0 || j < 0) return {};
  const Eigen::VectorXcd r = right.eigenvectors().col(i), v = left.eigenvectors().col(j);
  const Complex norm = v.transpose() * r;
  if (std::abs(norm) < 1e-12) return {};
  const Complex gain = (c.row(row).cast<Complex>() * r)(0) / norm;
  return gain * v.transpose();
}

// The pole limit of the oscillator's modes other than its gait harmonics (see IdentifyOrder).
constexpr double kOscillatorOtherModes = 0.7;

// The oscillator's phase readout, rows: Re, Im of the lateral sway's fundamental and of the
// vertical bob's second harmonic (OscillatorPhase reads the pelvis phase off them exactly as
// GaitPhase reads it off the pelvis: half the bob's phase, the half picked by the sway).
Eigen::MatrixXd PhaseReadout(const Eigen::MatrixXd& a, const Eigen::MatrixXd& c,
                             double stride_angle) {
  const Eigen::RowVectorXcd sway = ModeReadout(a, c, 0, stride_angle);
  const Eigen::RowVectorXcd bob = ModeReadout(a, c, 1, 2.0 * stride_angle);
  if (sway.size() != a.rows() || bob.size() != a.rows()) return Eigen::MatrixXd();
  Eigen::MatrixXd out(4, a.rows());
  out.row(0) = sway.real();
  out.row(1) = sway.imag();
  out.row(2) = bob.real();
  out.row(3) = bob.imag();
  return out;
}

// The experiments with each one's rows weighed by weights[k] (its u and y times the square root);
// empty when there are no weights.
std::vector<Experiment> Weighted(const std::vector<Experiment>& experiments,
                                 const std::vector<double>& weights) {
  if (weights.empty()) return {};
  std::vector<Experiment> out = experiments;
  for (size_t k = 0; k < out.size(); ++k) {
    out[k].u *= std::sqrt(weights[k]);
    out[k].y *= std::sqrt(weights[k]);
  }
  return out;
}

}  // namespace

std::map<std::string, int> DefaultOrders() {
  return {{"sp", 8},       {"left_leg", 10}, {"right_leg", 10}, {"spine", 6},
          {"left_arm", 4}, {"right_arm", 4}, {"oscillator", 6}};
}

std::map<std::string, int> DefaultAlphas() {
  return {{"sp", 12},       {"left_leg", 12},  {"right_leg", 12}, {"spine", 12},
          {"left_arm", 12}, {"right_arm", 12}, {"oscillator", 16}};
}

ModelOptions SeedFaithfulOptions() {
  ModelOptions o;
  o.samples_per_stride = 0;
  o.phase_harmonics = 0;
  o.trial_offsets = false;
  o.mirror_training = false;
  o.speed_harmonics = -1;
  o.velocity_inputs = false;
  o.turn_input = false;
  o.bd_method = "eq9";
  o.max_pole_radius = 0.5;  // the paper's configuration, whatever the defaults
  o.pole_radius.clear();
  o.bd_ridge = 0.01;
  o.bd_ridges.clear();
  o.slow_margin = 0.0;
  o.subject_balance = 0.0;
  return o;
}

TrainingData PrepareClips(const std::vector<Clip>& clips, const ModelOptions& options) {
  TrainingData d;
  for (const Clip& clip : clips) {
    const double fs = 1.0 / clip.frame_time;
    if (d.fs == 0.0) d.fs = fs;
    if (std::abs(fs - d.fs) > 1e-3 * d.fs) {
      throw std::invalid_argument(clip.name + ": frame rate " + std::to_string(fs) +
                                  " Hz differs from the other clips' " + std::to_string(d.fs) +
                                  " Hz");
    }
  }
  const size_t n = clips.size();
  d.clips.resize(n);
  d.stride_hz.resize(n);
  d.speed.resize(n);
  d.seconds.resize(n);
  ParallelFor(static_cast<int>(n), [&](int i) {
    const ClipSignals s = SignalsFromClip(clips[i], options);
    d.clips[i] = SampleClip(s, options);
    d.stride_hz[i] = s.stride_hz;
    d.speed[i] = s.speed;
    d.seconds[i] = clips[i].duration();
  });
  return d;
}

TrainingData PrepareTrainingData(const std::vector<Clip>& clips, const ModelOptions& options) {
  if (!options.mirror_training) return PrepareClips(clips, options);
  std::vector<Clip> all = clips;
  all.reserve(2 * clips.size());
  for (const Clip& c : clips) all.push_back(MirrorClip(c));
  return PrepareClips(all, options);
}

TrainingData SubjectClips(const TrainingData& data, const std::string& subject, bool keep,
                          bool recorded) {
  TrainingData out;
  out.fs = data.fs;
  for (size_t i = 0; i < data.clips.size(); ++i) {
    if ((data.clips[i].subject == subject) != keep) continue;
    if (recorded && IsMirroredClip(data.clips[i].name)) continue;
    out.clips.push_back(data.clips[i]);
    out.stride_hz.push_back(data.stride_hz[i]);
    out.speed.push_back(data.speed[i]);
    out.seconds.push_back(data.seconds[i]);
  }
  return out;
}

ModelOptions OptionsFor(const ModelOptions& options, const TrainingData& data) {
  ModelOptions o = options;
  if (!data.speed.empty()) {
    o.speed_min = *std::min_element(data.speed.begin(), data.speed.end());
    o.speed_max = *std::max_element(data.speed.begin(), data.speed.end());
  }
  // The turn rate a typical training walker reaches: each subject's largest |turn rate|, the
  // median over the subjects (every subject weighs the same). A synthesized walker's turn input
  // eases towards it (LimitedTurnRate). Faster turns are in one or two subjects' clips only, and
  // SP's response to them is theirs: the 99th percentile of the pooled samples (0.76 rad/s, one
  // subject's 90 degree turns at 0.9 m/s) let a 90 degree corner at 1 m/s drive SP where the
  // legs froze in mid-stance and two plants were missed.
  o.turn_rate_limit = 0.0;
  if (o.turn_input && o.limit_turn_rate) {
    std::map<std::string, double> largest;
    for (const SampledClip& c : data.clips) {
      double& l = largest[c.subject];
      for (Eigen::Index i = 0; i < c.turn_rate.size(); ++i)
        l = std::max(l, std::abs(c.turn_rate[i]));
    }
    std::vector<double> turn;
    for (const auto& [subject, l] : largest) turn.push_back(l);
    if (!turn.empty()) {
      std::sort(turn.begin(), turn.end());
      const size_t h = turn.size() / 2;
      const double median = turn.size() % 2 ? turn[h] : 0.5 * (turn[h - 1] + turn[h]);
      o.turn_rate_limit = std::max(median, 1e-3);
    }
  }
  return o;
}

std::vector<double> SubjectWeights(const std::vector<std::string>& subjects,
                                   const std::vector<Experiment>& experiments, double balance) {
  if (subjects.size() != experiments.size())
    throw std::invalid_argument("SubjectWeights: one subject per experiment expected");
  std::map<std::string, double> samples;
  for (size_t k = 0; k < subjects.size(); ++k)
    samples[subjects[k]] += static_cast<double>(experiments[k].y.rows());
  double mean = 0.0;
  for (const auto& [subject, n] : samples) mean += n / static_cast<double>(samples.size());
  std::vector<double> w(subjects.size(), 1.0);
  for (size_t k = 0; k < subjects.size(); ++k) {
    const double n = samples[subjects[k]];
    if (n > 0.0) w[k] = std::pow(mean / n, balance);
  }
  return w;
}

SubsystemIdent PrepareSubsystem(const TrainingData& data, const ModelOptions& options,
                                const std::string& name, int alpha) {
  SubsystemIdent ident;
  Subsystem& sub = ident.subsystem;
  sub.name = name;
  sub.kind = KindOf(name, &sub.joints);
  sub.alpha = alpha;
  // Raw experiments, then deviations from the means, scaled to unit variance.
  std::vector<Experiment> raw;
  std::vector<std::string> raw_subject;
  for (const SampledClip& c : data.clips) {
    // The oscillator from the clips as recorded: a mirror's sway fundamental is its original's
    // turned by half a stride against the same bob, so that the two together cancel the sway's
    // covariance with the bob, and on 7 clips (walk_fit_test) the identified oscillator lost its
    // fundamental (no mode within 0.05 of it: no phase readout).
    if (sub.kind == SubsystemKind::kOscillator && IsMirroredClip(c.name)) continue;
    Experiment e;
    SubsystemData(c, options, sub.kind, sub.joints, nullptr, nullptr, &e.u, &e.y);
    raw.push_back(std::move(e));
    raw_subject.push_back(c.subject);
  }
  if (raw.empty()) throw std::invalid_argument("no training clips");
  const int m = static_cast<int>(raw[0].u.cols()), p = static_cast<int>(raw[0].y.cols());
  ident.scaling = ScalingOf(raw);
  sub.input_mean = m > 0 ? ident.scaling.input_mean : Eigen::VectorXd();
  sub.output_mean = ident.scaling.output_mean;
  // Walker offsets: the spread of the trials' own output means around the pooled mean (the prior
  // of the warm-up's offset estimate).
  ident.trial_offset_var = Eigen::VectorXd::Zero(p);
  for (const Experiment& e : raw) {
    ident.trial_offset_var +=
        (e.y.colwise().mean().transpose() - ident.scaling.output_mean).cwiseAbs2() / raw.size();
  }
  if (options.trial_offsets && sub.kind != SubsystemKind::kOscillator) {
    // Each trial about its own output mean and its own means of the level inputs (the driving
    // rotation, the lateral and vertical velocity, the height): what a walker's posture and
    // size add to them is an offset the warm-up estimates, not dynamics to identify.
    const std::vector<std::string> names = InputNames(options, sub.kind);
    for (Experiment& e : raw) {
      const Eigen::RowVectorXd ym = e.y.colwise().mean();
      e.y.rowwise() -= ym - ident.scaling.output_mean.transpose();
      for (int c = 0; c < m; ++c) {
        const std::string& nm = names[c];
        if (nm.rfind("pelvis_r", 0) == 0 || nm.rfind("neck_r", 0) == 0 || nm == "vel_lateral" ||
            nm == "vel_up" || nm == "height") {
          e.u.col(c).array() += ident.scaling.input_mean[c] - e.u.col(c).mean();
        }
      }
    }
  }
  ident.experiments = Normalise(raw, ident.scaling);
  // Small training sets (a held-out fold) cannot fill the Hankel matrix for a large alpha: use
  // the largest alpha the data allows (at least 2 columns per row), and record it.
  auto columns = [&](int a) {
    long c = 0;
    for (const Experiment& e : ident.experiments) c += std::max<long>(0, e.y.rows() - 2 * a + 1);
    return c;
  };
  while (alpha > 2 && columns(alpha) < 2L * 2 * alpha * (m + p)) --alpha;
  sub.alpha = alpha;
  // Subject balance: each trial's rows weighted by its subject's share of the samples to the
  // power -subject_balance, so that one subject with many clips does not decide the dynamics.
  // The warm-up priors below stay the trials' own (every trial alike), and the oscillator, from
  // the recorded clips alone, weighs every sample alike.
  if (options.subject_balance > 0.0 && sub.kind != SubsystemKind::kOscillator)
    ident.weights = SubjectWeights(raw_subject, ident.experiments, options.subject_balance);
  const std::vector<Experiment> balanced = Weighted(ident.experiments, ident.weights);
  const std::vector<Experiment>& weighted = balanced.empty() ? ident.experiments : balanced;
  ident.factorisation = Factorise(weighted, alpha);
  // Lagged moments for B and D of models whose poles stay within the radius limit.
  const int lags = BdLags(options.PoleRadius(name));
  if (options.bd_method != "eq9" && m > 0 && lags > 0)
    ident.bd_moments = BdMomentsOf(weighted, lags);
  sub.singular_values = ident.factorisation.singular_values;
  sub.suggested_order =
      SuggestedOrder(sub.singular_values, std::min(30, ident.factorisation.MaxOrder()));
  // Phase advance per sample: fixed in canonical time, from the mean cadence in real time.
  double mean_stride = 0.0;
  for (double f : data.stride_hz) mean_stride += f / data.stride_hz.size();
  ident.stride_angle = options.samples_per_stride > 0 ? kTwoPi / options.samples_per_stride
                                                      : kTwoPi * mean_stride / options.rate_hz;
  return ident;
}

void IdentifyOrder(SubsystemIdent* ident, const ModelOptions& options, int n,
                   const std::function<void(double)>& progress) {
  const auto report = [&progress](double fraction) {
    if (progress) progress(fraction);
  };
  report(0.0);
  Subsystem& sub = ident->subsystem;
  const MoespFactorisation& f = ident->factorisation;
  const bool eq9 = options.bd_method == "eq9";
  StateSpaceModel model = ModelFromFactorisation(f, n, eq9);
  report(0.3);
  // Stability: driven models inside their pole limit; the oscillator's gait harmonics sustained.
  std::vector<double> sustain;
  if (sub.kind == SubsystemKind::kOscillator) {
    for (int h = 1; h <= 3 && h * ident->stride_angle < 0.45 * kTwoPi; ++h)
      sustain.push_back(h * ident->stride_angle);
  }
  // The oscillator's other modes (they only shape its start) keep the limit its walk was made
  // with (0.7), whatever the driven models': they set its reference state, and with it the sway
  // the chains are driven with in synthesis (at 0.8 and 0.9 for every model its walk lost the
  // heel's lift and a foot's support at 1 m/s).
  const double radius = sub.kind == SubsystemKind::kOscillator
                            ? std::min(options.max_pole_radius, kOscillatorOtherModes)
                            : options.PoleRadius(sub.name);
  sub.radius_before = Stabilise(&model, radius, sustain);
  report(0.4);
  if (!eq9 && f.m > 0) {
    if (!ident->bd_moments.empty()) {
      BdLeastSquaresFromMoments(ident->bd_moments, model.A, model.C, &model.B, &model.D,
                                options.BdRidge(sub.name),
                                [&report](double f) { report(0.4 + 0.5 * f); });
    } else {
      const std::vector<Experiment> balanced = Weighted(ident->experiments, ident->weights);
      BdLeastSquares(balanced.empty() ? ident->experiments : balanced, model.A, model.C, &model.B,
                     &model.D, nullptr, options.BdRidge(sub.name));
    }
  }
  // Warm-up priors from the training trials, computed on the normalised data with the normalised
  // model (scaling changes B, C, D but not the state): state statistics, per-walker offsets and
  // residual noise, the last two brought back to physical units.
  const int p = f.p;
  Eigen::VectorXd state_sum = Eigen::VectorXd::Zero(n);
  Eigen::MatrixXd state_sq = Eigen::MatrixXd::Zero(n, n);
  Eigen::VectorXd bias_sq = Eigen::VectorXd::Zero(p), noise_sq = Eigen::VectorXd::Zero(p);
  double count = 0.0, gain_sq = 0.0;
  int gains = 0;
  const bool want_gain = options.warm_up_gain && sub.kind != SubsystemKind::kOscillator && f.m > 0;
  report(0.9);
  const std::vector<Eigen::VectorXd> starts = InitialStates(model, ident->experiments);
  const double experiments = static_cast<double>(ident->experiments.size());
  for (size_t k = 0; k < ident->experiments.size(); ++k) {
    report(0.9 + 0.09 * static_cast<double>(k) / std::max(1.0, experiments));
    const Experiment& e = ident->experiments[k];
    const int t_count = static_cast<int>(e.y.rows());
    Eigen::MatrixXd yhat;
    const Eigen::MatrixXd x = SimulateStates(model, starts[k], e.u, t_count, &yhat);
    state_sum += x.rowwise().sum();
    state_sq.selfadjointView<Eigen::Lower>().rankUpdate(x);
    const Eigen::MatrixXd resid = e.y - yhat;
    const Eigen::VectorXd bias = resid.colwise().mean().transpose();
    bias_sq += bias.cwiseAbs2();
    noise_sq += (resid.rowwise() - bias.transpose()).colwise().squaredNorm().transpose();
    count += t_count;
    if (want_gain) {
      // The trial's own amplitude: least squares of its outputs less its offset on the
      // predicted deviations (WarmUp's gain).
      const Eigen::MatrixXd target = e.y.rowwise() - bias.transpose();
      const double dd = yhat.squaredNorm();
      if (dd > 0.0) {
        gain_sq += std::pow((target.array() * yhat.array()).sum() / dd - 1.0, 2);
        ++gains;
      }
    }
  }
  const Eigen::ArrayXd sy2 = ident->scaling.output_scale.array().square();
  sub.reference_state.resize(0);
  if (sub.kind == SubsystemKind::kOscillator && !starts.empty()) {
    // Align each trial's start with the first one by advancing it along the cycle (A^k), then
    // average: a typical point of the limit cycle, with the harmonics in their usual phases.
    const Eigen::VectorXd& ref = starts.front();
    Eigen::VectorXd sum = Eigen::VectorXd::Zero(n);
    double norm_sum = 0.0;
    const int period = std::max(2, static_cast<int>(std::lround(kTwoPi / ident->stride_angle)));
    for (const Eigen::VectorXd& x0 : starts) {
      Eigen::VectorXd x = x0, best = x0;
      double best_score = -1e300;
      for (int k = 0; k < period; ++k) {
        const double score = x.dot(ref) / std::max(x.norm() * ref.norm(), 1e-300);
        if (score > best_score) {
          best_score = score;
          best = x;
        }
        x = model.A * x;
      }
      sum += best;
      norm_sum += x0.norm();
    }
    // The average's direction with the trials' mean amplitude (averaging alone shrinks it).
    sub.reference_state = sum.normalized() * (norm_sum / starts.size());
    sub.phase_readout = PhaseReadout(model.A, model.C, ident->stride_angle);
  }
  sub.state_mean = state_sum / count;
  state_sq = state_sq.selfadjointView<Eigen::Lower>();
  sub.state_cov = state_sq / count - sub.state_mean * sub.state_mean.transpose();
  sub.state_cov.diagonal().array() += 1e-6 * std::max(sub.state_cov.trace() / n, 1e-12);
  // Walker offsets: the spread of the per-trial residual means around zero (they are
  // deviations); with trial offsets removed, the spread of the trials' own output means.
  sub.bias_var = (bias_sq.array() / ident->experiments.size() * sy2).matrix().cwiseMax(1e-10);
  if (options.trial_offsets && sub.kind != SubsystemKind::kOscillator)
    sub.bias_var = (sub.bias_var + ident->trial_offset_var).cwiseMax(1e-10);
  sub.noise_var = (noise_sq.array() / count * sy2).matrix().cwiseMax(1e-10);
  // The training trials' gains around 1 (at least 1e-4: a gain prior is never a clamp).
  sub.gain_var = want_gain && gains > 0 ? std::max(gain_sq / gains, 1e-4) : 0.0;
  // Back from unit-variance signals to physical units.
  ToPhysicalUnits(ident->scaling, &model);
  sub.model = model;
  report(1.0);
}

WalkModel FitWalkModel(const std::vector<Clip>& clips, const FitOptions& opts,
                       Evaluation* held_out, TrainingData* prepared) {
  if (clips.empty()) throw std::invalid_argument("no clips to fit");
  const TrainingData data = PrepareTrainingData(clips, opts.model);
  if (prepared != nullptr) *prepared = data;
  std::set<std::string> subjects;
  for (const Clip& c : clips) subjects.insert(c.subject);
  const bool folds = opts.held_out && subjects.size() >= 2;
  const double total_steps = (folds ? subjects.size() + 1.0 : 1.0) * SubsystemNames().size();
  double done = 0.0;
  auto report = [&](const std::string& what) {
    if (opts.progress) opts.progress(done / total_steps, what);
    done += 1.0;
  };
  WalkModel model;
  model.options = OptionsFor(opts.model, data);
  model.program_version = STRIDE_VERSION;
  for (const Clip& c : clips) model.clips.push_back(c.name);
  // Mean skeleton over the clips (and their mirrors when they are trained on: a symmetric one).
  std::vector<Skeleton> skeletons;
  for (const Clip& c : clips) skeletons.push_back(c.skeleton);
  if (opts.model.mirror_training)
    for (const Clip& c : clips) skeletons.push_back(MirrorSkeleton(c.skeleton));
  for (int j = 0; j < kNumJoints; ++j) {
    model.skeleton.offsets[j].setZero();
    model.skeleton.end_offsets[j].setZero();
    for (const Skeleton& s : skeletons) {
      model.skeleton.offsets[j] += s.offsets[j] / skeletons.size();
      model.skeleton.end_offsets[j] += s.end_offsets[j] / skeletons.size();
    }
  }
  model.cadence = FitCadence(data);
  model.toe_floor_height = ToeFloorHeight(clips);
  FitOptions full = opts;
  full.model = model.options;
  model.subsystems = FitSubsystems(data, full, [&](const std::string& n) { report("fit " + n); });
  // Leave one subject out: fit on the others, score on the subject's clips.
  Evaluation eval;
  if (folds) {
    for (const std::string& subject : subjects) {
      WalkModel fold = model;
      const TrainingData train = SubjectClips(data, subject, false);
      FitOptions fold_opts = opts;
      fold_opts.model = fold.options = OptionsFor(opts.model, train);
      fold.subsystems = FitSubsystems(train, fold_opts, [&](const std::string& n) {
        report("held-out " + subject + ": " + n);
      });
      // Scored on the subject's clips as recorded, never on their mirrors.
      eval.Add(Evaluate(fold, SubjectClips(data, subject, true, true).clips, data.fs).clips);
    }
    for (Subsystem& s : model.subsystems) {
      const SubsystemScores& sc = eval.subsystems[s.name];
      s.held_out = {{"fit_measured", sc.measured.fit},
                    {"angle_err_measured_deg", sc.measured.angle_err_deg},
                    {"fit_b0_measured", sc.measured.fit_b0},
                    {"fit_cascade", sc.cascade.fit},
                    {"angle_err_cascade_deg", sc.cascade.angle_err_deg},
                    {"fit_b0_cascade", sc.cascade.fit_b0},
                    {"mean_pose_err_deg", sc.cascade.mean_pose_err_deg},
                    {"frames", sc.cascade.frames}};
      if (s.kind == SubsystemKind::kOscillator) {
        s.held_out.erase("angle_err_measured_deg");
        s.held_out.erase("angle_err_cascade_deg");
        s.held_out.erase("mean_pose_err_deg");
      }
    }
  }
  if (opts.progress) opts.progress(1.0, "done");
  if (held_out) *held_out = eval;
  return model;
}

}  // namespace stride

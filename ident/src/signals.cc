#include "stride/ident/signals.h"

#include <cassert>
#include <algorithm>
#include <cmath>
#include <complex>

#include "stride/engine/exp_map.h"
#include "stride/engine/gait_inputs.h"

namespace stride {

namespace {

constexpr double kTwoPi = 6.283185307179586;

// In-place iterative radix-2 FFT (size must be a power of two); inverse when `inverse`.
void Fft(std::vector<std::complex<double>>* a, bool inverse) {
  const size_t n = a->size();
  for (size_t i = 1, j = 0; i < n; ++i) {
    size_t bit = n >> 1;
    for (; j & bit; bit >>= 1) j ^= bit;
    j ^= bit;
    if (i < j) std::swap((*a)[i], (*a)[j]);
  }
  for (size_t len = 2; len <= n; len <<= 1) {
    const double ang = kTwoPi / static_cast<double>(len) * (inverse ? 1.0 : -1.0);
    const std::complex<double> wl(std::cos(ang), std::sin(ang));
    for (size_t i = 0; i < n; i += len) {
      std::complex<double> w(1.0);
      for (size_t k = 0; k < len / 2; ++k) {
        const std::complex<double> u = (*a)[i + k], v = (*a)[i + k + len / 2] * w;
        (*a)[i + k] = u + v;
        (*a)[i + k + len / 2] = u - v;
        w *= wl;
      }
    }
  }
  if (inverse) {
    for (auto& x : *a) x /= static_cast<double>(n);
  }
}

// Odd reflection about the ends: keeps value and slope continuous at the boundary.
double Padded(const Eigen::Ref<const Eigen::MatrixXd>& x, Eigen::Index i, Eigen::Index c) {
  const Eigen::Index n = x.rows();
  if (i < 0) return 2.0 * x(0, c) - x(std::min(-i, n - 1), c);
  if (i >= n) return 2.0 * x(n - 1, c) - x(std::max(2 * n - 2 - i, Eigen::Index{0}), c);
  return x(i, c);
}

// Power of a mean-removed, Hann-windowed signal at frequency f (Hz).
double PowerAt(const Eigen::VectorXd& x, double fs, double f) {
  std::complex<double> acc(0.0);
  const std::complex<double> step = std::polar(1.0, -kTwoPi * f / fs);
  std::complex<double> w(1.0);
  for (Eigen::Index t = 0; t < x.size(); ++t) {
    acc += x[t] * w;
    w *= step;
  }
  return std::norm(acc);
}

Eigen::VectorXd Prewhiten(const Eigen::Ref<const Eigen::VectorXd>& x) {
  // Remove the mean and linear trend, then apply a Hann window.
  const Eigen::Index n = x.size();
  Eigen::VectorXd t = Eigen::VectorXd::LinSpaced(n, -1.0, 1.0);
  const double mean = x.mean();
  const double slope = n > 1 ? t.dot(x) / t.squaredNorm() : 0.0;
  Eigen::VectorXd y = x.array() - mean - slope * t.array();
  for (Eigen::Index i = 0; i < n; ++i) y[i] *= 0.5 - 0.5 * std::cos(kTwoPi * (i + 0.5) / n);
  return y;
}

// Central differences of each column (one-sided at the ends), per second.
Eigen::MatrixXd Derivative(const Eigen::MatrixXd& x, double fs) {
  const Eigen::Index n = x.rows();
  Eigen::MatrixXd d(n, x.cols());
  for (Eigen::Index i = 0; i < n; ++i) {
    const Eigen::Index a = std::max<Eigen::Index>(i - 1, 0),
                       b = std::min<Eigen::Index>(i + 1, n - 1);
    d.row(i) = (x.row(b) - x.row(a)) * fs / static_cast<double>(std::max<Eigen::Index>(b - a, 1));
  }
  return d;
}

}  // namespace

Eigen::MatrixXd LowPass(const Eigen::Ref<const Eigen::MatrixXd>& x, double fs, double fc) {
  // Gaussian kernel: the -3 dB frequency fc sets sigma = sqrt(ln 2) / (2 pi fc) seconds.
  const double sigma = std::sqrt(std::log(2.0)) / (kTwoPi * fc) * fs;
  if (x.rows() < 2 || sigma < 0.3) return x;
  const int radius = static_cast<int>(std::ceil(4.0 * sigma));
  Eigen::VectorXd kernel(2 * radius + 1);
  for (int k = -radius; k <= radius; ++k)
    kernel[k + radius] = std::exp(-0.5 * k * k / (sigma * sigma));
  kernel /= kernel.sum();
  Eigen::MatrixXd y(x.rows(), x.cols());
  for (Eigen::Index c = 0; c < x.cols(); ++c) {
    for (Eigen::Index i = 0; i < x.rows(); ++i) {
      double acc = 0.0;
      // Inner samples read x directly; only the edges need padding.
      if (i - radius >= 0 && i + radius < x.rows()) {
        acc = kernel.dot(x.col(c).segment(i - radius, 2 * radius + 1));
      } else {
        for (int k = -radius; k <= radius; ++k) acc += kernel[k + radius] * Padded(x, i + k, c);
      }
      y(i, c) = acc;
    }
  }
  return y;
}

Eigen::MatrixXd InterpolateRows(const Eigen::Ref<const Eigen::MatrixXd>& x,
                                const std::vector<double>& positions) {
  assert((x.rows() > 0 || positions.empty()) && "interpolating rows of an empty signal");
  Eigen::MatrixXd y(positions.size(), x.cols());
  const double last = static_cast<double>(x.rows() - 1);
  for (size_t r = 0; r < positions.size(); ++r) {
    const double p = std::clamp(positions[r], 0.0, last);
    const Eigen::Index i =
        std::min(static_cast<Eigen::Index>(p), x.rows() - 2 < 0 ? 0 : x.rows() - 2);
    const double a = p - static_cast<double>(i);
    if (x.rows() == 1) {
      y.row(r) = x.row(0);
    } else {
      y.row(r) = (1.0 - a) * x.row(i) + a * x.row(i + 1);
    }
  }
  return y;
}

double StrideFrequency(const Eigen::Ref<const Eigen::VectorXd>& lateral,
                       const Eigen::Ref<const Eigen::VectorXd>& vertical, double fs) {
  const Eigen::VectorXd l = Prewhiten(lateral), v = Prewhiten(vertical);
  std::vector<double> freqs, pl, pv;
  for (double f = 0.45; f <= 1.4; f += 0.005) {
    freqs.push_back(f);
    pl.push_back(PowerAt(l, fs, f));
    pv.push_back(PowerAt(v, fs, 2.0 * f));
  }
  const double ml = *std::max_element(pl.begin(), pl.end()) + 1e-300;
  const double mv = *std::max_element(pv.begin(), pv.end()) + 1e-300;
  // Agreement of both spectra: a product, floored so one weak spectrum cannot veto the other.
  size_t best = 0;
  double best_score = -1.0;
  for (size_t i = 0; i < freqs.size(); ++i) {
    const double score = (pl[i] / ml + 0.15) * (pv[i] / mv + 0.15);
    if (score > best_score) {
      best_score = score;
      best = i;
    }
  }
  return freqs[best];
}

Eigen::VectorXd GaitPhase(const Eigen::Ref<const Eigen::VectorXd>& lateral,
                          const Eigen::Ref<const Eigen::VectorXd>& vertical, double fs,
                          double stride_hz) {
  const Eigen::Index n = vertical.size();
  size_t size = 1;
  while (size < static_cast<size_t>(2 * n)) size <<= 1;
  // Analytic signal of the bob, band-passed around twice the stride frequency (one-sided).
  std::vector<std::complex<double>> a(size, 0.0);
  const double mean = vertical.mean();
  for (Eigen::Index i = 0; i < n; ++i) a[i] = vertical[i] - mean;
  Fft(&a, false);
  const double f0 = 2.0 * stride_hz, width = 0.35 * stride_hz;
  for (size_t k = 0; k < size; ++k) {
    const double f = static_cast<double>(k) * fs / static_cast<double>(size);
    const double g =
        (k == 0 || k >= size / 2) ? 0.0 : 2.0 * std::exp(-0.5 * std::pow((f - f0) / width, 2));
    a[k] *= g;
  }
  Fft(&a, true);
  // Unwrapped phase, with the instantaneous frequency kept within a factor of two of nominal,
  // so that the phase always advances.
  Eigen::VectorXd psi(n);
  const double nominal = kTwoPi * f0 / fs;
  double prev = std::arg(a[0]);
  psi[0] = prev;
  for (Eigen::Index i = 1; i < n; ++i) {
    const double cur = std::arg(a[i]);
    double d = cur - prev;
    d -= kTwoPi * std::round(d / kTwoPi);
    prev = cur;
    psi[i] = psi[i - 1] + std::clamp(d, 0.5 * nominal, 1.5 * nominal);
  }
  // Two bob cycles per stride; the sway decides which half is phase 0 (pelvis furthest left).
  Eigen::VectorXd phase = 0.5 * psi;
  double c = 0.0;
  for (Eigen::Index i = 0; i < n; ++i) c += (lateral[i] - lateral.mean()) * std::cos(phase[i]);
  if (c < 0.0) phase.array() += 0.5 * kTwoPi;
  return phase;
}

ClipSignals SignalsFromClip(const Clip& clip, const ModelOptions& options) {
  ClipSignals s;
  s.name = clip.name;
  s.subject = clip.subject;
  s.fs = 1.0 / clip.frame_time;
  const int n = static_cast<int>(clip.frames.size());
  // Main path and heading: yaw of the low-passed path's tangent (held where it barely moves).
  Eigen::MatrixXd root(n, 3);
  for (int i = 0; i < n; ++i) root.row(i) = clip.frames[i].root.transpose();
  const Eigen::MatrixXd main_path = LowPass(root, s.fs, options.path_cutoff_hz);
  // Heading: the low-passed yaw of the pelvis' forward axis. Walking forward it is the main
  // path's tangent; unlike the tangent it stays smooth through turn-arounds and backward steps.
  const Eigen::MatrixXd main_velocity = Derivative(main_path, s.fs);
  const Eigen::MatrixXd root_velocity = Derivative(root, s.fs);
  double speed_sum = 0.0;
  Eigen::MatrixXd yaw(n, 1);
  for (int i = 0; i < n; ++i) {
    speed_sum += std::hypot(main_velocity(i, 0), main_velocity(i, 2));
    const Eigen::Vector3d fwd = clip.frames[i].local[0] * Eigen::Vector3d::UnitZ();
    double psi = std::atan2(fwd.x(), fwd.z());
    if (i > 0) psi += kTwoPi * std::round((yaw(i - 1, 0) - psi) / kTwoPi);
    yaw(i, 0) = psi;
  }
  s.heading = LowPass(yaw, s.fs, options.path_cutoff_hz).col(0);
  s.speed = speed_sum / n;
  s.path_speed.resize(n);
  for (int i = 0; i < n; ++i)
    s.path_speed[i] = std::hypot(main_velocity(i, 0), main_velocity(i, 2));
  s.turn_rate = Derivative(Eigen::MatrixXd(s.heading), s.fs).col(0);
  // Per frame: exp maps (pelvis in the heading frame), velocity, height, sway.
  Eigen::MatrixXd joints(n, 3 * kNumJoints), velocity(n, 3), sway(n, 3);
  Eigen::VectorXd height(n);
  for (int i = 0; i < n; ++i) {
    const Eigen::Quaterniond to_heading = QuatFromYaw(-s.heading[i]);
    for (int j = 0; j < kNumJoints; ++j) {
      const Eigen::Quaterniond q =
          j == 0 ? to_heading * clip.frames[i].local[0] : clip.frames[i].local[j];
      Eigen::Vector3d v = ExpMapFromQuat(q);
      if (i > 0) v = ContinuousExpMap(v, joints.block<1, 3>(i - 1, 3 * j).transpose());
      joints.block<1, 3>(i, 3 * j) = v.transpose();
    }
    velocity.row(i) = (to_heading * Eigen::Vector3d(root_velocity.row(i).transpose())).transpose();
    sway.row(i) = (to_heading * (clip.frames[i].root - main_path.row(i).transpose())).transpose();
    height[i] = clip.frames[i].root.y();
  }
  // Anti-alias filter before any resampling.
  const double aa = options.samples_per_stride > 0 ? 6.0 : std::min(6.0, 0.4 * options.rate_hz);
  s.joints = LowPass(joints, s.fs, aa);
  s.velocity = LowPass(velocity, s.fs, aa);
  s.sway = LowPass(sway, s.fs, aa);
  s.height = LowPass(height, s.fs, aa);
  // Cadence and phase from the pelvis oscillation.
  s.stride_hz = StrideFrequency(s.sway.col(0), s.sway.col(1), s.fs);
  s.phase = GaitPhase(s.sway.col(0), s.sway.col(1), s.fs, s.stride_hz);
  return s;
}

SampledClip SampleClip(const ClipSignals& s, const ModelOptions& options) {
  SampledClip c;
  c.name = s.name;
  c.subject = s.subject;
  const int n = s.frames();
  const int spp = options.samples_per_stride;
  const double frames_per_score = s.fs / options.rate_hz;
  // Model samples: equal steps of gait phase (canonical) or of time.
  std::vector<double> sample_phase;
  double k_start = 0.0;
  if (spp > 0) {
    const double per = kTwoPi / spp;
    k_start = std::ceil(s.phase[0] / per);
    const double k_end = std::floor(s.phase[n - 1] / per);
    int i = 0;
    for (double k = k_start; k <= k_end; k += 1.0) {
      const double target = k * per;
      while (i + 1 < n - 1 && s.phase[i + 1] < target) ++i;
      const double span = s.phase[i + 1] - s.phase[i];
      const double a = span > 0 ? std::clamp((target - s.phase[i]) / span, 0.0, 1.0) : 0.0;
      c.positions.push_back(i + a);
      sample_phase.push_back(target);
    }
  } else {
    for (double p = 0.0; p <= n - 1; p += frames_per_score) c.positions.push_back(p);
  }
  c.joints = InterpolateRows(s.joints, c.positions);
  c.velocity = InterpolateRows(s.velocity, c.positions);
  c.sway = InterpolateRows(s.sway, c.positions);
  c.height = InterpolateRows(s.height, c.positions);
  c.path_speed = InterpolateRows(s.path_speed, c.positions);
  c.turn_rate = InterpolateRows(s.turn_rate, c.positions);
  if (spp > 0) {
    c.phase = Eigen::Map<Eigen::VectorXd>(sample_phase.data(), sample_phase.size());
  } else {
    c.phase = InterpolateRows(s.phase, c.positions);
  }
  // Scoring grid in real time, within the span of the model samples.
  if (c.positions.empty()) return c;
  for (double p = c.positions.front(); p <= c.positions.back() + 1e-9; p += frames_per_score) {
    c.score_frames.push_back(p);
  }
  const Eigen::MatrixXd score_phase = InterpolateRows(s.phase, c.score_frames);
  for (size_t j = 0; j < c.score_frames.size(); ++j) {
    c.score_samples.push_back(spp > 0 ? score_phase(j, 0) * spp / kTwoPi - k_start
                                      : c.score_frames[j] / frames_per_score);
  }
  c.score_joints = InterpolateRows(s.joints, c.score_frames);
  c.score_sway = InterpolateRows(s.sway, c.score_frames);
  return c;
}

void PelvisFeaturesAt(const SampledClip& c, int k, PelvisFeatures* f) {
  assert(k >= 0 && k < c.samples() && "sample index outside the clip");
  assert(c.velocity.rows() == c.samples() && c.height.size() == c.samples() &&
         c.phase.size() == c.samples() && "clip signals of different lengths");
  f->rotation = c.joints.block<1, 3>(k, 0).transpose();
  f->velocity = c.velocity.row(k).transpose();
  f->height = c.height[k];
  f->phase = c.phase[k];
  f->speed = c.path_speed.size() > k ? c.path_speed[k] : 0.0;
  f->turn_rate = c.turn_rate.size() > k ? c.turn_rate[k] : 0.0;
}

void SubsystemData(const SampledClip& c, const ModelOptions& options, SubsystemKind kind,
                   const std::vector<int>& joints, const Eigen::MatrixXd* pelvis_rotation,
                   const Eigen::MatrixXd* neck, Eigen::MatrixXd* u, Eigen::MatrixXd* y) {
  const int t_count = c.samples();
  const int m = InputCount(options, kind);
  // Outputs: the chain's joints, or the pelvis oscillation for the oscillator.
  if (kind == SubsystemKind::kOscillator) {
    *y = c.sway;
  } else {
    y->resize(t_count, 3 * joints.size());
    for (size_t j = 0; j < joints.size(); ++j)
      y->middleCols(3 * j, 3) = c.joints.middleCols(3 * joints[j], 3);
  }
  u->resize(t_count, m);
  PelvisFeatures f;
  Eigen::VectorXd row(m);
  for (int k = 0; k < t_count; ++k) {
    PelvisFeaturesAt(c, k, &f);
    if (pelvis_rotation != nullptr) f.rotation = pelvis_rotation->row(k).transpose();
    const Eigen::Vector3d nk =
        neck != nullptr ? Eigen::Vector3d(neck->row(k).transpose())
                        : Eigen::Vector3d(c.joints.block<1, 3>(k, 3 * kNeckJoint).transpose());
    [[maybe_unused]] const bool ok = SubsystemInput(options, kind, f, nk, row);
    assert(ok && "input row size is not the layout of the model options");
    u->row(k) = row.transpose();
  }
}

}  // namespace stride

#include "stride/ident/evaluate.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <limits>

#include "stride/engine/exp_map.h"

namespace stride {

namespace {

constexpr double kRadToDeg = 57.29577951308232;
constexpr double kMovingAngle = 0.5 / kRadToDeg;  // signals that move: std >= 0.5 deg
constexpr double kMovingLength = 0.001;           // oscillator signals: std >= 1 mm

// Scores a prediction (model samples x p) against the truth on the clip's real-time grid.
struct Scored {
  double fit = 0.0, err = 0.0, frames = 0.0;
};

Scored ScoreOn(const Subsystem& s, const SampledClip& c, const Eigen::MatrixXd& yhat, double fs,
               bool angles) {
  // Truth and prediction on the scoring grid, after the warm-up.
  const double start = c.positions.front() + kWarmUpSeconds * fs;
  std::vector<double> samples;
  std::vector<int> rows;
  for (size_t j = 0; j < c.score_frames.size(); ++j) {
    if (c.score_frames[j] >= start) {
      samples.push_back(c.score_samples[j]);
      rows.push_back(static_cast<int>(j));
    }
  }
  Scored out;
  if (rows.size() < 2) return out;
  const Eigen::MatrixXd pred = InterpolateRows(yhat, samples);
  Eigen::MatrixXd truth(rows.size(), yhat.cols());
  for (size_t r = 0; r < rows.size(); ++r) {
    if (s.kind == SubsystemKind::kOscillator) {
      truth.row(r) = c.score_sway.row(rows[r]);
    } else {
      for (size_t j = 0; j < s.joints.size(); ++j) {
        truth.block(r, 3 * j, 1, 3) = c.score_joints.block(rows[r], 3 * s.joints[j], 1, 3);
      }
    }
  }
  // Fit %: mean over the signals that move.
  double fit_sum = 0.0;
  int moving = 0;
  const double threshold = s.kind == SubsystemKind::kOscillator ? kMovingLength : kMovingAngle;
  for (Eigen::Index k = 0; k < truth.cols(); ++k) {
    const Eigen::ArrayXd centred = truth.col(k).array() - truth.col(k).mean();
    const double sd = std::sqrt(centred.square().mean());
    if (sd < threshold) continue;
    fit_sum += 100.0 * (1.0 - (truth.col(k) - pred.col(k)).norm() / (centred.matrix().norm()));
    ++moving;
  }
  out.fit = moving > 0 ? fit_sum / moving : 0.0;
  out.frames = static_cast<double>(rows.size());
  // RMS geodesic error over joints and frames.
  if (angles) {
    double sq = 0.0;
    int count = 0;
    for (Eigen::Index r = 0; r < truth.rows(); ++r) {
      for (Eigen::Index j = 0; j < truth.cols() / 3; ++j) {
        const double a = GeodesicAngle(QuatFromExpMap(truth.block<1, 3>(r, 3 * j).transpose()),
                                       QuatFromExpMap(pred.block<1, 3>(r, 3 * j).transpose()));
        sq += a * a;
        ++count;
      }
    }
    out.err = std::sqrt(sq / std::max(count, 1)) * kRadToDeg;
  } else {
    out.err = std::numeric_limits<double>::quiet_NaN();
  }
  return out;
}

void Accumulate(Scores* acc, const Scores& s) {
  const double w = acc->frames + s.frames;
  if (w <= 0) return;
  auto mix = [&](double a, double b) { return (a * acc->frames + b * s.frames) / w; };
  acc->fit = mix(acc->fit, s.fit);
  acc->angle_err_deg = mix(acc->angle_err_deg, s.angle_err_deg);
  acc->fit_b0 = mix(acc->fit_b0, s.fit_b0);
  acc->mean_pose_err_deg = mix(acc->mean_pose_err_deg, s.mean_pose_err_deg);
  acc->frames = w;
}

}  // namespace

void Evaluation::Add(const std::vector<ClipEvaluation>& more) {
  for (const ClipEvaluation& c : more) clips.push_back(c);
  // Per subject: frame-weighted over its clips.
  subjects.clear();
  for (const ClipEvaluation& c : clips) {
    for (const auto& [name, sc] : c.subsystems) {
      Accumulate(&subjects[c.subject][name].measured, sc.measured);
      Accumulate(&subjects[c.subject][name].cascade, sc.cascade);
    }
  }
  // Across subjects: equal weights (frames only add up), and the worst subject per figure.
  subsystems.clear();
  worst.clear();
  const double count = static_cast<double>(subjects.size());
  for (const auto& [subject, subs] : subjects) {
    for (const auto& [name, sc] : subs) {
      for (int mode = 0; mode < 2; ++mode) {
        const Scores& s = mode == 0 ? sc.measured : sc.cascade;
        Scores& mean = mode == 0 ? subsystems[name].measured : subsystems[name].cascade;
        Scores& bad = mode == 0 ? worst[name].measured : worst[name].cascade;
        const bool first = mean.frames == 0.0;
        mean.fit += s.fit / count;
        mean.angle_err_deg += s.angle_err_deg / count;
        mean.fit_b0 += s.fit_b0 / count;
        mean.mean_pose_err_deg += s.mean_pose_err_deg / count;
        mean.frames += s.frames;
        // Worst: lowest fit, highest error (NaN errors stay NaN).
        bad.fit = first ? s.fit : std::min(bad.fit, s.fit);
        bad.fit_b0 = first ? s.fit_b0 : std::min(bad.fit_b0, s.fit_b0);
        bad.angle_err_deg = first ? s.angle_err_deg : std::max(bad.angle_err_deg, s.angle_err_deg);
        bad.mean_pose_err_deg =
            first ? s.mean_pose_err_deg : std::max(bad.mean_pose_err_deg, s.mean_pose_err_deg);
        bad.frames += s.frames;
      }
    }
  }
}

void WarmUp(const Subsystem& s, const Eigen::Ref<const Eigen::MatrixXd>& u,
            const Eigen::Ref<const Eigen::MatrixXd>& y, int warm, bool zero_b, Eigen::VectorXd* x0,
            Eigen::VectorXd* bias, double* gain) {
  const StateSpaceModel& m = s.model;
  const int n = m.order(), p = m.outputs();
  warm = std::min<int>(warm, static_cast<int>(y.rows()));
  // Forced response from a zero state over the warm-up.
  Eigen::MatrixXd forced = Eigen::MatrixXd::Zero(warm, p);
  if (!zero_b && m.inputs() > 0)
    forced = Simulate(m, Eigen::VectorXd::Zero(n), u.topRows(warm), warm);
  // MAP estimate of [x0; b]: Gaussian priors on the state (training statistics) and the offset.
  const int q = n + p;
  Eigen::MatrixXd normal = Eigen::MatrixXd::Zero(q, q);
  Eigen::VectorXd rhs = Eigen::VectorXd::Zero(q);
  const Eigen::VectorXd w = s.noise_var.cwiseInverse();
  Eigen::MatrixXd reg(p, q);
  Eigen::MatrixXd ca = m.C;
  for (int t = 0; t < warm; ++t) {
    reg.leftCols(n) = ca;
    reg.rightCols(p).setIdentity();
    normal.noalias() += reg.transpose() * w.asDiagonal() * reg;
    rhs.noalias() += reg.transpose() * w.asDiagonal() * (y.row(t) - forced.row(t)).transpose();
    ca = ca * m.A;
  }
  const Eigen::MatrixXd cov_inv = s.state_cov.ldlt().solve(Eigen::MatrixXd::Identity(n, n));
  normal.topLeftCorner(n, n) += cov_inv;
  rhs.head(n) += cov_inv * s.state_mean;
  normal.bottomRightCorner(p, p).diagonal() += s.bias_var.cwiseInverse();
  const Eigen::VectorXd theta = normal.ldlt().solve(rhs);
  *x0 = theta.head(n);
  *bias = theta.tail(p);
  if (!x0->allFinite() || !bias->allFinite()) {
    *x0 = s.state_mean;
    bias->setZero();
  }
  if (gain == nullptr) return;
  *gain = 1.0;
  if (s.gain_var <= 0.0 || zero_b || m.inputs() == 0 || warm == 0) return;
  // The walker's amplitude: with that x0, the predicted deviations d(t) (the state's and the
  // inputs' response together) scaled by a gain g, and the offset again beside it: MAP of [b; g]
  // with the gain's prior N(1, gain_var). (Estimated jointly with x0, a gain on the inputs'
  // response alone trades with the state's over half a stride and went to 0.)
  const Eigen::MatrixXd d = Simulate(m, *x0, u.topRows(warm), warm);
  Eigen::MatrixXd nbg = Eigen::MatrixXd::Zero(p + 1, p + 1);
  Eigen::VectorXd rbg = Eigen::VectorXd::Zero(p + 1);
  Eigen::MatrixXd rg(p, p + 1);
  for (int t = 0; t < warm; ++t) {
    rg.leftCols(p).setIdentity();
    rg.col(p) = d.row(t).transpose();
    nbg.noalias() += rg.transpose() * w.asDiagonal() * rg;
    rbg.noalias() += rg.transpose() * w.asDiagonal() * y.row(t).transpose();
  }
  nbg.topLeftCorner(p, p).diagonal() += s.bias_var.cwiseInverse();
  nbg(p, p) += 1.0 / s.gain_var;
  rbg(p) += 1.0 / s.gain_var;
  const Eigen::VectorXd bg = nbg.ldlt().solve(rbg);
  if (bg.allFinite()) {
    *bias = bg.head(p);
    *gain = bg(p);
  }
}

Eigen::MatrixXd Predict(const Subsystem& s, const Eigen::Ref<const Eigen::MatrixXd>& u,
                        const Eigen::Ref<const Eigen::MatrixXd>& y, int warm, bool zero_b) {
  Eigen::VectorXd x0, bias;
  double gain = 1.0;
  WarmUp(s, u, y, warm, zero_b, &x0, &bias, &gain);
  StateSpaceModel m = s.model;
  if (zero_b) {
    m.B.setZero();
    m.D.setZero();
  } else if (gain != 1.0) {
    // The walker's amplitude scales the whole response, x0's and the inputs': C and D.
    m.C *= gain;
    m.D *= gain;
  }
  Eigen::MatrixXd yhat = Simulate(m, x0, u, static_cast<int>(y.rows()));
  yhat.rowwise() += (bias + s.output_mean).transpose();
  return yhat;
}

int WarmUpSamples(const SampledClip& c, double fs) {
  int warm = 0;
  const double end = c.positions.front() + kWarmUpSeconds * fs;
  while (warm < static_cast<int>(c.positions.size()) && c.positions[warm] < end) ++warm;
  return warm;
}

Evaluation Evaluate(const WalkModel& model, const std::vector<SampledClip>& clips, double fs) {
  std::vector<ClipEvaluation> out;
  for (const SampledClip& c : clips) {
    ClipEvaluation ce;
    ce.name = c.name;
    ce.subject = c.subject;
    const int warm = WarmUpSamples(c, fs);
    Eigen::MatrixXd pelvis_cascade, neck_cascade;
    for (const std::string& name : SubsystemNames()) {
      const Subsystem* s = model.Find(name);
      if (s == nullptr) continue;
      const bool angles = s->kind != SubsystemKind::kOscillator;
      // The training mean pose does not depend on the inputs: one score serves both modes.
      const Scored mean_pose =
          ScoreOn(*s, c, s->output_mean.transpose().replicate(c.samples(), 1), fs, angles);
      SubsystemScores sc;
      for (int mode = 0; mode < 2; ++mode) {
        const bool cascade = mode == 1;
        // Inputs: measured, or in the cascade the upstream subsystems' predictions.
        const Eigen::MatrixXd* pelvis =
            cascade && s->kind == SubsystemKind::kPelvisDriven ? &pelvis_cascade : nullptr;
        const Eigen::MatrixXd* neck =
            cascade && s->kind == SubsystemKind::kNeckDriven ? &neck_cascade : nullptr;
        Eigen::MatrixXd u, y;
        SubsystemData(c, model.options, s->kind, s->joints, pelvis, neck, &u, &y);
        const Eigen::MatrixXd ud = u.rowwise() - s->input_mean.transpose();
        const Eigen::MatrixXd yd = y.rowwise() - s->output_mean.transpose();
        const Eigen::MatrixXd yhat = Predict(*s, ud, yd, warm, false);
        const Eigen::MatrixXd yb0 = Predict(*s, ud, yd, warm, true);
        const Scored full = ScoreOn(*s, c, yhat, fs, angles);
        const Scored b0 = ScoreOn(*s, c, yb0, fs, angles);
        Scores& target = cascade ? sc.cascade : sc.measured;
        target = {full.fit, full.err, b0.fit, mean_pose.err, full.frames};
        if (cascade && name == "sp") pelvis_cascade = yhat;
        if (cascade && name == "spine") neck_cascade = yhat.middleCols(3 * (kNeckJoint - 9), 3);
      }
      ce.subsystems[name] = sc;
    }
    out.push_back(std::move(ce));
  }
  Evaluation e;
  e.Add(out);
  return e;
}

}  // namespace stride

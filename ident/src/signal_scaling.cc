#include "stride/ident/signal_scaling.h"

#include <stdexcept>
#include <string>

namespace stride {

namespace {

// Column means and standard deviations of the stacked rows of `blocks`.
void Moments(const std::vector<const Eigen::MatrixXd*>& blocks, Eigen::VectorXd* mean,
             Eigen::VectorXd* scale) {
  const Eigen::Index cols = blocks.empty() ? 0 : blocks[0]->cols();
  Eigen::VectorXd sum = Eigen::VectorXd::Zero(cols), sq = Eigen::VectorXd::Zero(cols);
  double count = 0.0;
  for (const Eigen::MatrixXd* b : blocks) {
    sum += b->colwise().sum().transpose();
    count += static_cast<double>(b->rows());
  }
  *mean = sum / count;
  for (const Eigen::MatrixXd* b : blocks)
    sq += (b->rowwise() - mean->transpose()).colwise().squaredNorm().transpose();
  *scale = (sq / count).cwiseSqrt();
  for (Eigen::Index c = 0; c < cols; ++c) {
    if (!((*scale)[c] > 0.0)) (*scale)[c] = 1.0;
  }
}

}  // namespace

SignalScaling ScalingOf(const std::vector<Experiment>& experiments) {
  if (experiments.empty()) throw std::invalid_argument("ScalingOf: no experiments");
  const Eigen::Index m = experiments[0].u.cols(), p = experiments[0].y.cols();
  std::vector<const Eigen::MatrixXd*> us, ys;
  long samples = 0;
  for (size_t k = 0; k < experiments.size(); ++k) {
    const Experiment& e = experiments[k];
    if (e.u.cols() != m || e.y.cols() != p || (m > 0 && e.u.rows() != e.y.rows())) {
      throw std::invalid_argument(
          "experiment " + std::to_string(k) + " has " + std::to_string(e.u.cols()) +
          " inputs and " + std::to_string(e.y.cols()) + " outputs, expected " + std::to_string(m) +
          " and " + std::to_string(p) + " on the same samples");
    }
    us.push_back(&e.u);
    ys.push_back(&e.y);
    samples += e.y.rows();
  }
  if (samples == 0) throw std::invalid_argument("ScalingOf: the experiments hold no sample");
  SignalScaling s;
  if (m > 0) Moments(us, &s.input_mean, &s.input_scale);
  Moments(ys, &s.output_mean, &s.output_scale);
  return s;
}

std::vector<Experiment> Normalise(const std::vector<Experiment>& experiments,
                                  const SignalScaling& s) {
  std::vector<Experiment> out;
  out.reserve(experiments.size());
  for (const Experiment& e : experiments) {
    Experiment n;
    n.u = e.u.cols() > 0
              ? Eigen::MatrixXd(((e.u.rowwise() - s.input_mean.transpose()).array().rowwise() /
                                 s.input_scale.transpose().array())
                                    .matrix())
              : Eigen::MatrixXd(e.y.rows(), 0);
    n.y = ((e.y.rowwise() - s.output_mean.transpose()).array().rowwise() /
           s.output_scale.transpose().array())
              .matrix();
    out.push_back(std::move(n));
  }
  return out;
}

void ToPhysicalUnits(const SignalScaling& s, StateSpaceModel* model) {
  model->C = s.output_scale.asDiagonal() * model->C;
  if (model->inputs() == 0) return;
  const Eigen::VectorXd inv_su = s.input_scale.cwiseInverse();
  model->B = model->B * inv_su.asDiagonal();
  model->D = s.output_scale.asDiagonal() * model->D * inv_su.asDiagonal();
}

}  // namespace stride

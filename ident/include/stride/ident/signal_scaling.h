// Per-signal means and scales of a set of experiments: identification runs on deviations from the
// means scaled to unit variance (it conditions the Hankel matrices), and the identified model is
// then brought back to deviations in physical units.
#ifndef STRIDE_IDENT_SIGNAL_SCALING_H_
#define STRIDE_IDENT_SIGNAL_SCALING_H_

#include <Eigen/Core>
#include <vector>

#include "stride/engine/state_space_model.h"
#include "stride/ident/po_moesp.h"

namespace stride {

struct SignalScaling {
  Eigen::VectorXd input_mean, input_scale;    // m each (empty for autonomous data)
  Eigen::VectorXd output_mean, output_scale;  // p each
};

// Means and standard deviations over all samples of all experiments; a constant signal gets
// scale 1. Throws std::invalid_argument when experiments disagree on m or p, or hold no sample.
SignalScaling ScalingOf(const std::vector<Experiment>& experiments);

// (signal - mean) / scale for every input and output.
std::vector<Experiment> Normalise(const std::vector<Experiment>& experiments,
                                  const SignalScaling& s);

// A model identified on normalised signals, rewritten for deviations in physical units:
// B <- B diag(1/su), C <- diag(sy) C, D <- diag(sy) D diag(1/su). A and the state are unchanged.
void ToPhysicalUnits(const SignalScaling& s, StateSpaceModel* model);

}  // namespace stride

#endif  // STRIDE_IDENT_SIGNAL_SCALING_H_

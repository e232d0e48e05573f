// General-purpose multi-experiment PO-MOESP on CSV data (`stride sysid`).
#ifndef STRIDE_IDENT_SYSID_CSV_H_
#define STRIDE_IDENT_SYSID_CSV_H_

#include <string>
#include <vector>

#include "stride/engine/state_space_model.h"
#include "stride/ident/po_moesp.h"

namespace stride {

// Reads one experiment: a header row, then one row of numbers per sample. Columns named u... are
// inputs and y... outputs, in file order; any other column, a short row, or a non-number is an
// error naming the file, line and what was expected.
bool ReadExperimentCsv(const std::string& path, Experiment* out,
                       std::vector<std::string>* input_names,
                       std::vector<std::string>* output_names, std::string* error);
// The same from text already read; `path` names it in errors.
bool ParseExperimentCsv(const std::string& text, const std::string& path, Experiment* out,
                        std::vector<std::string>* input_names,
                        std::vector<std::string>* output_names, std::string* error);

struct SysidResult {
  StateSpaceModel model;
  Eigen::VectorXd singular_values;
  std::vector<double>
      fit;  // per experiment: mean simulation fit % over outputs (x0 by least squares)
};

// Identifies an order-n model from experiments (signals scaled to unit variance internally; the
// model is returned in the data's units, with offsets removed by the per-signal means). Throws
// std::invalid_argument on bad sizes or orders.
SysidResult Sysid(const std::vector<Experiment>& experiments, int order, int alpha,
                  bool least_squares_bd);

}  // namespace stride

#endif  // STRIDE_IDENT_SYSID_CSV_H_

#include "stride/ident/sysid_csv.h"

#include <charconv>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "stride/engine/atomic_file.h"
#include "stride/engine/message_text.h"
#include "stride/ident/signal_scaling.h"

namespace stride {

namespace {

std::vector<std::string> SplitCsv(const std::string& line) {
  std::vector<std::string> cells;
  std::string cell;
  std::istringstream in(line);
  while (std::getline(in, cell, ',')) {
    const size_t b = cell.find_first_not_of(" \t\r");
    const size_t e = cell.find_last_not_of(" \t\r");
    cells.push_back(b == std::string::npos ? "" : cell.substr(b, e - b + 1));
  }
  if (!line.empty() && line.back() == ',') cells.push_back("");
  return cells;
}

}  // namespace

bool ReadExperimentCsv(const std::string& path, Experiment* out,
                       std::vector<std::string>* input_names,
                       std::vector<std::string>* output_names, std::string* error) {
  std::string text;
  if (!ReadFile(path, &text, error)) return false;
  return ParseExperimentCsv(text, path, out, input_names, output_names, error);
}

bool ParseExperimentCsv(const std::string& text, const std::string& path, Experiment* out,
                        std::vector<std::string>* input_names,
                        std::vector<std::string>* output_names, std::string* error) {
  std::istringstream in(text);
  std::string line;
  if (!std::getline(in, line)) {
    *error = path + ":1: expected a header row (u..., y... column names)";
    return false;
  }
  const std::vector<std::string> header = SplitCsv(line);
  std::vector<int> in_cols, out_cols;
  std::vector<std::string> in_names, out_names;
  for (size_t c = 0; c < header.size(); ++c) {
    if (!header[c].empty() && header[c][0] == 'u') {
      in_cols.push_back(static_cast<int>(c));
      in_names.push_back(header[c]);
    } else if (!header[c].empty() && header[c][0] == 'y') {
      out_cols.push_back(static_cast<int>(c));
      out_names.push_back(header[c]);
    } else {
      *error = path + ":1: column " + std::to_string(c + 1) + " " + Quoted(header[c]) +
               ": expected a name starting with u (input) or y (output)";
      return false;
    }
  }
  if (out_cols.empty()) {
    *error = path + ":1: expected at least one output column (y...)";
    return false;
  }
  std::vector<std::vector<double>> rows;
  for (int n = 2; std::getline(in, line); ++n) {
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    const std::vector<std::string> cells = SplitCsv(line);
    if (cells.size() != header.size()) {
      *error = path + ":" + std::to_string(n) + ": expected " + std::to_string(header.size()) +
               " values, found " + std::to_string(cells.size());
      return false;
    }
    std::vector<double> row(cells.size());
    for (size_t c = 0; c < cells.size(); ++c) {
      const char* b = cells[c].data();
      const char* e = b + cells[c].size();
      if (b != e && *b == '+') ++b;
      const auto r = std::from_chars(b, e, row[c]);
      if (cells[c].empty() || r.ec != std::errc() || r.ptr != e || !std::isfinite(row[c])) {
        *error = path + ":" + std::to_string(n) + ": column " + Quoted(header[c]) +
                 ": expected a finite number, found " + Quoted(cells[c]);
        return false;
      }
    }
    rows.push_back(std::move(row));
  }
  if (rows.empty()) {
    *error = path + ": expected data rows after the header";
    return false;
  }
  Experiment e;
  e.u.resize(rows.size(), in_cols.size());
  e.y.resize(rows.size(), out_cols.size());
  for (size_t r = 0; r < rows.size(); ++r) {
    for (size_t c = 0; c < in_cols.size(); ++c) e.u(r, c) = rows[r][in_cols[c]];
    for (size_t c = 0; c < out_cols.size(); ++c) e.y(r, c) = rows[r][out_cols[c]];
  }
  *out = std::move(e);
  if (input_names) *input_names = in_names;
  if (output_names) *output_names = out_names;
  return true;
}

SysidResult Sysid(const std::vector<Experiment>& experiments, int order, int alpha,
                  bool least_squares_bd) {
  if (experiments.empty()) throw std::invalid_argument("sysid: no experiments");
  const SignalScaling scaling = ScalingOf(experiments);
  const std::vector<Experiment> scaled = Normalise(experiments, scaling);
  const MoespFactorisation f = Factorise(scaled, alpha);
  SysidResult r;
  r.singular_values = f.singular_values;
  StateSpaceModel model = ModelFromFactorisation(f, order, !least_squares_bd);
  if (least_squares_bd && f.m > 0) BdLeastSquares(scaled, model.A, model.C, &model.B, &model.D);
  // Fit of each experiment (on the scaled data: the same percentages).
  for (const Experiment& e : scaled) {
    const Eigen::VectorXd x0 = InitialState(model, e);
    const Eigen::MatrixXd yhat = Simulate(model, x0, e.u, static_cast<int>(e.y.rows()));
    r.fit.push_back(FitPercent(e.y, yhat).mean());
  }
  ToPhysicalUnits(scaling, &model);
  r.model = model;
  return r;
}

}  // namespace stride

#include "stride/engine/walk_model.h"

#include <algorithm>
#include <cmath>

#include "stride/engine/gait_inputs.h"

namespace stride {

const Subsystem* WalkModel::Find(const std::string& name) const {
  for (const Subsystem& s : subsystems) {
    if (s.name == name) return &s;
  }
  return nullptr;
}

Subsystem* WalkModel::Find(const std::string& name) {
  for (Subsystem& s : subsystems) {
    if (s.name == name) return &s;
  }
  return nullptr;
}

const std::vector<std::string>& SubsystemNames() {
  static const std::vector<std::string> names = {"sp",       "left_leg",  "right_leg", "spine",
                                                 "left_arm", "right_arm", "oscillator"};
  return names;
}

bool IsDrivenSubsystem(const std::string& name) {
  const std::vector<std::string>& names = SubsystemNames();
  return name != "oscillator" && std::find(names.begin(), names.end(), name) != names.end();
}

bool FindCascade(const WalkModel& model, Cascade* cascade, std::string* why) {
  const std::vector<std::string>& names = SubsystemNames();
  for (size_t i = 0; i < names.size() && i < cascade->subsystems.size(); ++i) {
    cascade->subsystems[i] = model.Find(names[i]);
    if (cascade->subsystems[i] == nullptr) {
      *why = "the model has no subsystem '" + names[i] + "'";
      return false;
    }
  }
  const std::vector<int>& spine = cascade->subsystems[3]->joints;
  const auto neck = std::find(spine.begin(), spine.end(), kNeckJoint);
  if (neck == spine.end()) {
    *why = "the model's spine does not output the Neck joint";
    return false;
  }
  cascade->neck_row = 3 * static_cast<int>(neck - spine.begin());
  return true;
}

bool OscillatorPhase(const Subsystem& oscillator, const Eigen::Ref<const Eigen::VectorXd>& x,
                     double* phase) {
  const Eigen::MatrixXd& r = oscillator.phase_readout;
  if (r.rows() != 4 || r.cols() != x.size() || x.size() == 0) return false;
  const double p =
      PhaseFromReadout(r.row(0).dot(x), r.row(1).dot(x), r.row(2).dot(x), r.row(3).dot(x));
  *phase = p;
  return std::isfinite(p);
}

bool ValidateWalkModel(const WalkModel& model, std::string* why) {
  auto fail = [why](const std::string& s) {
    if (why) *why = s;
    return false;
  };
  if (model.options.rate_hz <= 0.0 || model.options.samples_per_stride < 0 ||
      model.options.phase_harmonics < 0 || model.options.phase_harmonics > 16 ||
      model.options.speed_harmonics < -1 || model.options.speed_harmonics > 16 ||
      model.options.phase_lift < 0 || model.options.phase_lift > 8 ||
      model.options.unit_scale <= 0.0) {
    return fail(
        "options: rate_hz and unit_scale must be positive, harmonics counts in [0, 16] "
        "(speed_harmonics in [-1, 16])");
  }
  for (const std::string& name : SubsystemNames()) {
    const Subsystem* s = model.Find(name);
    if (s == nullptr) return fail("missing subsystem '" + name + "'");
    const StateSpaceModel& m = s->model;
    const int n = m.order();
    if (!m.Validate()) return fail(name + ": A, B, C, D sizes are inconsistent");
    if (m.inputs() != InputCount(model.options, s->kind)) {
      return fail(name + ": expected " + std::to_string(InputCount(model.options, s->kind)) +
                  " inputs for these options, got " + std::to_string(m.inputs()));
    }
    const int p =
        s->kind == SubsystemKind::kOscillator ? 3 : 3 * static_cast<int>(s->joints.size());
    if (m.outputs() != p) {
      return fail(name + ": expected " + std::to_string(p) + " outputs, got " +
                  std::to_string(m.outputs()));
    }
    if (s->input_mean.size() != m.inputs() || s->output_mean.size() != p ||
        s->state_mean.size() != n || s->state_cov.rows() != n || s->state_cov.cols() != n ||
        s->bias_var.size() != p || s->noise_var.size() != p) {
      return fail(name + ": means or warm-up priors have the wrong size");
    }
    if (!m.A.allFinite() || !m.B.allFinite() || !m.C.allFinite() || !m.D.allFinite()) {
      return fail(name + ": matrices contain NaN or infinity");
    }
  }
  return true;
}

}  // namespace stride

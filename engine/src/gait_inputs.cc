#include "stride/engine/gait_inputs.h"

#include <algorithm>
#include <cmath>

#include "stride/engine/skeleton.h"

namespace stride {

namespace {
int PhaseCount(const ModelOptions& o) {
  return 2 * o.phase_harmonics + (o.speed_harmonics >= 0 ? 1 + 2 * o.speed_harmonics : 0);
}
// The turn rate drives SP only when turn_input is set (the chains see it through the pelvis).
bool HasTurn(const ModelOptions& o, SubsystemKind kind) {
  return o.turn_input && kind == SubsystemKind::kSp;
}
bool HasVelocity(const ModelOptions& o, SubsystemKind kind) {
  return o.velocity_inputs || kind == SubsystemKind::kSp;
}
}  // namespace

int InputCount(const ModelOptions& options, SubsystemKind kind) {
  switch (kind) {
    case SubsystemKind::kOscillator:
      return 0;
    case SubsystemKind::kSp:
      // The path's velocity (and its height when velocity inputs are on) plus the phase.
      return 3 + (options.velocity_inputs ? 1 : 0) + PhaseCount(options) +
             (HasTurn(options, kind) ? 1 : 0);
    case SubsystemKind::kPelvisDriven:
    case SubsystemKind::kNeckDriven:
      return 3 + (HasVelocity(options, kind) ? 4 : 0) + PhaseCount(options) +
             (HasTurn(options, kind) ? 1 : 0) + 6 * options.phase_lift;
  }
  return 0;
}

std::vector<std::string> InputNames(const ModelOptions& options, SubsystemKind kind) {
  std::vector<std::string> names;
  if (kind == SubsystemKind::kOscillator) return names;
  if (kind == SubsystemKind::kPelvisDriven) names = {"pelvis_rx", "pelvis_ry", "pelvis_rz"};
  if (kind == SubsystemKind::kNeckDriven) names = {"neck_rx", "neck_ry", "neck_rz"};
  if (HasVelocity(options, kind)) {
    for (const char* v : {"vel_lateral", "vel_up", "vel_forward"}) names.push_back(v);
    if (kind != SubsystemKind::kSp || options.velocity_inputs) names.push_back("height");
  }
  for (int h = 1; h <= options.phase_harmonics; ++h) {
    names.push_back("sin" + std::to_string(h) + "phase");
    names.push_back("cos" + std::to_string(h) + "phase");
  }
  if (options.speed_harmonics >= 0) names.push_back("speed");
  for (int h = 1; h <= options.speed_harmonics; ++h) {
    names.push_back("speed_sin" + std::to_string(h) + "phase");
    names.push_back("speed_cos" + std::to_string(h) + "phase");
  }
  if (HasTurn(options, kind)) names.push_back("turn_rate");
  if (kind == SubsystemKind::kPelvisDriven || kind == SubsystemKind::kNeckDriven) {
    const std::string base = kind == SubsystemKind::kPelvisDriven ? "pelvis_r" : "neck_r";
    for (int h = 1; h <= options.phase_lift; ++h) {
      for (const char* f : {"sin", "cos"}) {
        for (const char* axis : {"x", "y", "z"})
          names.push_back(base + axis + "_" + f + std::to_string(h) + "phase");
      }
    }
  }
  return names;
}

bool SubsystemInput(const ModelOptions& options, SubsystemKind kind, const PelvisFeatures& pelvis,
                    const Eigen::Vector3d& neck, Eigen::Ref<Eigen::VectorXd> u) {
  if (u.size() != InputCount(options, kind)) return false;
  if (kind == SubsystemKind::kOscillator) return true;
  int i = 0;
  // Driving rotation first (the paper's input), then the path, then the gait phase.
  if (kind == SubsystemKind::kPelvisDriven) {
    u.segment<3>(i) = pelvis.rotation;
    i += 3;
  } else if (kind == SubsystemKind::kNeckDriven) {
    u.segment<3>(i) = neck;
    i += 3;
  }
  if (kind != SubsystemKind::kOscillator && HasVelocity(options, kind)) {
    u.segment<3>(i) = pelvis.velocity;
    i += 3;
    if (kind != SubsystemKind::kSp || options.velocity_inputs) u[i++] = pelvis.height;
  }
  for (int h = 1; h <= options.phase_harmonics; ++h) {
    u[i++] = std::sin(h * pelvis.phase);
    u[i++] = std::cos(h * pelvis.phase);
  }
  // Speed scheduling: the speed and its products with the phase harmonics.
  const double speed = options.speed_max > options.speed_min
                           ? std::clamp(pelvis.speed, options.SpeedInputLow(), options.speed_max)
                           : pelvis.speed;
  const double dv = speed - kReferenceSpeed;
  if (options.speed_harmonics >= 0) u[i++] = dv;
  for (int h = 1; h <= options.speed_harmonics; ++h) {
    u[i++] = dv * std::sin(h * pelvis.phase);
    u[i++] = dv * std::cos(h * pelvis.phase);
  }
  if (HasTurn(options, kind)) u[i++] = pelvis.turn_rate;
  // Phase-varying maps of the driving rotation.
  if (kind == SubsystemKind::kPelvisDriven || kind == SubsystemKind::kNeckDriven) {
    const Eigen::Vector3d& r = kind == SubsystemKind::kPelvisDriven ? pelvis.rotation : neck;
    for (int h = 1; h <= options.phase_lift; ++h) {
      u.segment<3>(i) = std::sin(h * pelvis.phase) * r;
      u.segment<3>(i + 3) = std::cos(h * pelvis.phase) * r;
      i += 6;
    }
  }
  return i == u.size();
}

double NominalPelvisHeight(const WalkModel& model) {
  for (const char* name : {"sp", "left_leg"}) {
    const Subsystem* s = model.Find(name);
    if (s == nullptr) continue;
    const std::vector<std::string> names = InputNames(model.options, s->kind);
    for (size_t i = 0; i < names.size(); ++i) {
      if (names[i] == "height" && static_cast<Eigen::Index>(i) < s->input_mean.size())
        return s->input_mean[static_cast<Eigen::Index>(i)];
    }
  }
  return 1.05 * LegLength(model.skeleton);
}

double LimitedTurnRate(const ModelOptions& options, double turn_rate) {
  const double c = options.turn_rate_limit;
  const double knee = 0.5 * c, r = std::abs(turn_rate);
  if (!(c > 0.0) || r <= knee) return turn_rate;
  return std::copysign(knee + (c - knee) * std::tanh((r - knee) / (c - knee)), turn_rate);
}

}  // namespace stride

#include "stride/engine/gait_inputs.h"

#include <cmath>

namespace stride {

namespace {
int PhaseCount(const ModelOptions& o) { return 2 * o.phase_harmonics; }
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
      return 3 + (options.velocity_inputs ? 1 : 0) + PhaseCount(options);
    case SubsystemKind::kPelvisDriven:
    case SubsystemKind::kNeckDriven:
      return 3 + (HasVelocity(options, kind) ? 4 : 0) + PhaseCount(options);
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
  return i == u.size();
}

}  // namespace stride

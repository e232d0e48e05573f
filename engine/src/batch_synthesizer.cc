#include "stride/engine/batch_synthesizer.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <limits>

#include "stride/engine/locomotion.h"
#include "stride/engine/synthesizer.h"

namespace stride {

namespace {

// Exp map to quaternion in single precision (series near zero).
Eigen::Quaternionf QuatFromExpMapF(float x, float y, float z) {
  const float t2 = x * x + y * y + z * z;
  float s, c;
  if (t2 < 1e-8f) {
    s = 0.5f - t2 / 48.0f;
    c = 1.0f - t2 / 8.0f;
  } else {
    const float t = std::sqrt(t2);
    s = std::sin(0.5f * t) / t;
    c = std::cos(0.5f * t);
  }
  return Eigen::Quaternionf(c, s * x, s * y, s * z);
}

}  // namespace

void BatchSynthesizer::InitBlock(const Subsystem& s, Block* b, bool oscillator) {
  b->A = s.model.A.cast<float>();
  b->B = s.model.B.cast<float>();
  b->C = s.model.C.cast<float>();
  b->D = s.model.D.cast<float>();
  b->u_mean = s.input_mean.cast<float>();
  b->y_mean = s.output_mean.cast<float>();
  b->joints = s.joints;
  const int n = s.order();
  b->X.resize(n, count_);
  b->Xn.resize(n, count_);
  b->U.setZero(s.model.inputs(), count_);
  b->Y.setZero(s.model.outputs(), count_);
  Eigen::VectorXd x0 = Eigen::VectorXd::Zero(n);
  if (oscillator && s.reference_state.size() == n) {
    x0 = s.reference_state;
  } else if (s.state_mean.size() == n) {
    x0 = s.state_mean;
  }
  b->x0 = x0.cast<float>();
  for (int i = 0; i < count_; ++i) b->X.col(i) = b->x0;
}

void BatchSynthesizer::Run(Block* b) {
  assert(b->X.rows() == b->A.rows() && b->U.rows() == b->B.cols() && "block not initialised");
  // Inputs are written absolute; the models run on deviations.
  if (b->U.rows() > 0) b->U.colwise() -= b->u_mean;
  b->Y.noalias() = b->C * b->X;
  if (b->U.rows() > 0) b->Y.noalias() += b->D * b->U;
  b->Xn.noalias() = b->A * b->X;
  if (b->U.rows() > 0) b->Xn.noalias() += b->B * b->U;
  // A character whose state or output is not finite or has blown up is reset to the reference
  // state and given the mean output, as the synthesizer does (NaN fails every comparison).
  constexpr float kBlownUp = 100.0f, kFloatMax = std::numeric_limits<float>::max();
  for (Eigen::Index i = 0; i < b->Y.cols(); ++i) {
    if (!(b->Y.col(i).array().abs() <= kBlownUp).all() ||
        !(b->Xn.col(i).array().abs() <= kFloatMax).all()) {
      b->Xn.col(i) = b->x0;
      b->Y.col(i).setZero();
      ++b->resets;
    }
  }
  b->Y.colwise() += b->y_mean;
  b->X.swap(b->Xn);
}

bool BatchSynthesizer::Init(const WalkModel& model, const BezierPath& path, int count, double speed,
                            std::string* error, const CrowdLayout& layout) {
  if (count < 1 || count > 1000000) {
    *error = "the number of characters must be between 1 and 1000000";
    return false;
  }
  if (!path_.Build(path, error)) return false;
  Cascade cascade;
  if (!FindCascade(model, &cascade, error)) return false;
  const auto& s = cascade.subsystems;
  neck_row_ = cascade.neck_row;
  count_ = count;
  skeleton_ = model.skeleton;
  options_ = model.options;
  readout_ = s[6]->phase_readout.rows() == 4 && s[6]->phase_readout.cols() == s[6]->order()
                 ? Eigen::MatrixXf(s[6]->phase_readout.cast<float>())
                 : Eigen::MatrixXf();
  speed_ = std::clamp(speed, model.cadence.min_speed, model.cadence.max_speed);
  followed_.Build(path_, FollowSigma(model, speed_));
  const int spp = std::max(1, model.options.samples_per_stride);
  dt_ = 1.0 / (model.cadence.StrideFrequency(speed_) * spp);
  phase_step_ = 6.283185307179586 / spp;
  height_ = NominalPelvisHeight(model);
  for (int k = 0; k < 3; ++k) u_[k].setZero(s[k == 0 ? 0 : (k == 1 ? 1 : 4)]->model.inputs());
  features_.assign(count_, PelvisFeatures());
  InitBlock(*s[0], &sp_, false);
  InitBlock(*s[1], &legs_[0], false);
  InitBlock(*s[2], &legs_[1], false);
  InitBlock(*s[3], &spine_, false);
  InitBlock(*s[4], &arms_[0], false);
  InitBlock(*s[5], &arms_[1], false);
  InitBlock(*s[6], &osc_, true);
  // Spread the characters over the gait cycle (advance each oscillator by its own phase) and
  // along the path.
  arc_.resize(count_);
  heading_.assign(count_, 0.0);
  lateral_.resize(count_);
  lift_.assign(count_, 0.0f);
  const int lanes = std::clamp(layout.lanes, 1, 1000);
  const double spacing = std::isfinite(layout.lane_spacing) ? layout.lane_spacing : 0.9;
  for (int i = 0; i < count_; ++i) lateral_[i] = spacing * ((i % lanes) - 0.5 * (lanes - 1));
  {
    LocomotionModel loco;
    if (!BuildLocomotion(model, &loco, error)) return false;
    toe_floor_ = static_cast<float>(loco.toe_floor);
    ankle_floor_ = static_cast<float>(loco.ankle_floor);
  }
  // The synthesizer's pre-roll: two strides of the cascade before the first step, so that the
  // driven states follow the gait (each oscillator starts that much earlier on its cycle).
  const int preroll = 2 * spp;
  for (int i = 0; i < count_; ++i) {
    const int advance = (((i * 7) % spp - preroll) % spp + spp) % spp;
    Eigen::VectorXf x = osc_.X.col(i);
    for (int k = 0; k < advance; ++k) x = osc_.A * x;
    osc_.X.col(i) = x;
    arc_[i] = path_.length() * i / count_;
  }
  phase_.resize(count_);
  next_phase_.resize(count_);
  for (int i = 0; i < count_; ++i) PhaseOf(i, &phase_[i]);
  Run(&osc_);
  sway_cur_ = osc_.Y;
  // The sway one step back, for the first central difference: run the cycle backwards once.
  const Eigen::MatrixXf back = osc_.A.inverse() * (osc_.A.inverse() * osc_.X);
  sway_prev_ = osc_.C * back;
  sway_prev_.colwise() += osc_.y_mean;
  local_.assign(static_cast<size_t>(count_) * kNumJoints, Eigen::Quaternionf::Identity());
  pos_.assign(static_cast<size_t>(count_) * kNumJoints, Eigen::Vector3f::Zero());
  skin_.assign(static_cast<size_t>(count_) * kNumJoints, Eigen::Matrix4f::Identity());
  const SkinnedMesh ibm_source = BuildMannequin(model.skeleton, 0.2);
  inverse_bind_ = ibm_source.inverse_bind;
  for (int k = 0; k < preroll; ++k) StepModels(false);
  return true;
}

void BatchSynthesizer::PhaseOf(int i, double* phase) const {
  // The oscillator's phase readout (as OscillatorPhase, the products in single precision); model
  // files without one advance the phase by the step count.
  if (readout_.rows() == 4) {
    const auto x = osc_.X.col(i);
    *phase = PhaseFromReadout(readout_.row(0).dot(x), readout_.row(1).dot(x),
                              readout_.row(2).dot(x), readout_.row(3).dot(x));
  } else {
    *phase = std::fmod(*phase + phase_step_, 6.283185307179586);
  }
}

void BatchSynthesizer::Step() { StepModels(true); }

long BatchSynthesizer::model_resets() const {
  long n = 0;
  for (const Block* b : {&sp_, &legs_[0], &legs_[1], &spine_, &arms_[0], &arms_[1], &osc_})
    n += b->resets;
  return n;
}

void BatchSynthesizer::StepModels(bool advance) {
  // Gait phase of the next step, then the oscillator one step ahead: sway at k+1 for the central
  // difference of the velocity.
  for (int i = 0; i < count_; ++i) {
    next_phase_[i] = phase_[i];
    PhaseOf(i, &next_phase_[i]);
  }
  Run(&osc_);
  const double inv2dt = 0.5 / dt_;
  const Eigen::Vector3d no_neck = Eigen::Vector3d::Zero();
  // SP's inputs: what the path and the oscillator say.
  for (int i = 0; i < count_; ++i) {
    PelvisFeatures& f = features_[i];
    f.velocity = ((osc_.Y.col(i) - sway_prev_.col(i)).cast<double>() * inv2dt);
    f.velocity.z() += speed_;
    f.height = height_ + sway_cur_(1, i);
    f.phase = phase_[i];
    f.speed = speed_;
    if (options_.turn_input) f.turn_rate = speed_ * path_.Curvature(arc_[i], 0.5 * speed_);
    [[maybe_unused]] const bool ok =
        SubsystemInput(options_, SubsystemKind::kSp, f, no_neck, u_[0]);
    assert(ok && "SP's input size is not the layout of its model options");
    sp_.U.col(i) = u_[0].cast<float>();
  }
  Run(&sp_);
  // Legs and spine: SP's pelvis rotation with the same path inputs.
  for (int i = 0; i < count_; ++i) {
    features_[i].rotation = sp_.Y.col(i).cast<double>();
    [[maybe_unused]] const bool ok =
        SubsystemInput(options_, SubsystemKind::kPelvisDriven, features_[i], no_neck, u_[1]);
    assert(ok && "a pelvis-driven input size is not the layout of the model options");
    for (Block* b : {&legs_[0], &legs_[1], &spine_}) b->U.col(i) = u_[1].cast<float>();
  }
  for (Block* b : {&legs_[0], &legs_[1], &spine_}) Run(b);
  // Arms: the spine's Neck.
  for (int i = 0; i < count_; ++i) {
    const Eigen::Vector3d neck = spine_.Y.col(i).segment<3>(neck_row_).cast<double>();
    [[maybe_unused]] const bool ok =
        SubsystemInput(options_, SubsystemKind::kNeckDriven, features_[i], neck, u_[2]);
    assert(ok && "an arm's input size is not the layout of the model options");
    for (Block& b : arms_) b.U.col(i) = u_[2].cast<float>();
  }
  for (Block& b : arms_) Run(&b);
  // Poses, FK and skinning matrices per character.
  for (int i = 0; i < count_; ++i) {
    Eigen::Quaternionf* q = &local_[static_cast<size_t>(i) * kNumJoints];
    const PathSample ps = followed_.Sample(arc_[i]);
    if (advance) arc_[i] += speed_ * dt_;
    if (!path_.closed() && arc_[i] > path_.length()) arc_[i] -= path_.length();
    heading_[i] = ps.heading;
    const Eigen::Vector2d side(std::cos(ps.heading), -std::sin(ps.heading));  // the walker's left
    const Eigen::Vector2d ground = ps.position + lateral_[i] * side;
    const Eigen::Quaternionf heading(
        Eigen::AngleAxisf(static_cast<float>(ps.heading), Eigen::Vector3f::UnitY()));
    q[0] = heading * QuatFromExpMapF(sp_.Y(0, i), sp_.Y(1, i), sp_.Y(2, i));
    for (const Block* b : {&legs_[0], &legs_[1], &spine_, &arms_[0], &arms_[1]}) {
      for (size_t j = 0; j < b->joints.size(); ++j) {
        const int r = static_cast<int>(3 * j);
        q[b->joints[j]] = QuatFromExpMapF(b->Y(r, i), b->Y(r + 1, i), b->Y(r + 2, i));
      }
    }
    Eigen::Vector3f* p = &pos_[static_cast<size_t>(i) * kNumJoints];
    Eigen::Matrix4f* m = &skin_[static_cast<size_t>(i) * kNumJoints];
    Eigen::Quaternionf world[kNumJoints];
    const Eigen::Vector3f sway = sway_cur_.col(i);
    p[0] = Eigen::Vector3f(static_cast<float>(ground.x()), static_cast<float>(height_),
                           static_cast<float>(ground.y())) +
           heading * sway;
    world[0] = q[0];
    for (int j = 1; j < kNumJoints; ++j) {
      const int parent = kJointParents[j];
      p[j] = p[parent] + world[parent] * skeleton_.offsets[j].cast<float>();
      world[j] = world[parent] * q[j];
    }
    // The lowest foot on the floor (its toe on the toe floor or its ankle on the ankle floor),
    // as the synthesizer grounds its keys; eased over a step or two, since a crowd has no look
    // ahead to smooth over.
    float clearance = 1e30f;
    for (int toe : {kLeftToeJoint, kRightToeJoint})
      clearance = std::min({clearance, p[toe].y() - toe_floor_, p[toe - 1].y() - ankle_floor_});
    lift_[i] = 0.5f * (lift_[i] + clearance);  // (the pre-roll settles it)
    for (int j = 0; j < kNumJoints; ++j) p[j].y() -= lift_[i];
    for (int j = 0; j < kNumJoints; ++j) {
      Eigen::Matrix4f& s = m[j];
      s.setIdentity();
      s.topLeftCorner<3, 3>() = world[j].toRotationMatrix();
      // inverse bind is a pure translation: world * ibm = [R | p + R t]
      s.topRightCorner<3, 1>() =
          p[j] + s.topLeftCorner<3, 3>() * inverse_bind_[j].topRightCorner<3, 1>();
    }
  }
  sway_prev_ = sway_cur_;
  sway_cur_ = osc_.Y;
  phase_.swap(next_phase_);
}

}  // namespace stride

// What every reader promises for any input, checked by the libFuzzer targets
// (tests/fuzz/*_fuzzer.cc) and, on the seed corpora and every past finding
// (tests/fuzz/regressions/), by fuzz_regression_test: the input gives an object or an error naming
// the file, never an exception or a crash, and what is accepted is consistent. Each returns false
// when a promise is broken.
#ifndef STRIDE_TESTS_FUZZ_FUZZ_CHECKS_H_
#define STRIDE_TESTS_FUZZ_FUZZ_CHECKS_H_

#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include "stride/engine/bezier_path.h"
#include "stride/engine/character.h"
#include "stride/engine/model_file.h"
#include "stride/engine/speed_profile.h"
#include "stride/ident/bvh_import.h"
#include "stride/ident/clip.h"
#include "stride/ident/sysid_csv.h"
#include "stride/ident/training_pack.h"
#include "stride/ident/walk_fit.h"

namespace stride::fuzz {

inline bool NamesFile(const std::string& err, const std::string& file) {
  return err.rfind(file, 0) == 0;
}

// The body rigs are mapped onto: the mannequin's proportions, roughly (a T-pose in metres), enough
// to align a rig.
inline const WalkBody& FuzzBody() {
  static const Skeleton skeleton = [] {
    Skeleton s;
    for (int j = 0; j < kNumJoints; ++j) s.offsets[j] = Eigen::Vector3d(0, 0.1, 0);
    s.offsets[1] = Eigen::Vector3d(0.1, -0.05, 0);
    s.offsets[5] = Eigen::Vector3d(-0.1, -0.05, 0);
    for (int j : {2, 3, 6, 7}) s.offsets[j] = Eigen::Vector3d(0, -0.42, 0);
    s.offsets[4] = s.offsets[8] = Eigen::Vector3d(0, -0.05, 0.12);
    s.offsets[15] = Eigen::Vector3d(0.15, 0, 0);
    s.offsets[19] = Eigen::Vector3d(-0.15, 0, 0);
    for (int j : {16, 17, 18}) s.offsets[j] = Eigen::Vector3d(0.28, 0, 0);
    for (int j : {20, 21, 22}) s.offsets[j] = Eigen::Vector3d(-0.28, 0, 0);
    for (auto& e : s.end_offsets) e = Eigen::Vector3d(0, 0.05, 0);
    return s;
  }();
  static const WalkBody body = [] {
    WalkBody b;
    b.skeleton = skeleton;
    b.toe_floor = 0.02;
    return b;
  }();
  return body;
}

// BVH: parse, then map onto Stride's joints as `stride fit` does.
inline bool CheckBvh(const std::string& text) {
  RawBvh bvh;
  std::string err;
  if (!ParseBvh(text, "fuzz.bvh", &bvh, &err)) return NamesFile(err, "fuzz.bvh");
  if (!bvh.Validate()) return false;
  // As a character's skeleton (stride synth --character FILE.bvh): mapped, or an error naming it.
  const std::vector<CharacterBone> bones = BvhBones(bvh);
  Character character;
  if (!CharacterFromBones("fuzz.bvh", bones, 0.0, FuzzBody(), nullptr, &character, &err)) {
    if (!NamesFile(err, "fuzz.bvh")) return false;
  } else {
    for (int j : {0, 1, 2, 3, 5, 6, 7})
      if (character.bone_of[j] < 0 || character.bone_of[j] >= static_cast<int>(bones.size()))
        return false;
  }
  err.clear();
  Clip clip;
  err.clear();
  if (!ClipFromBvh(bvh, JointMap::Cmu(), 0.056444, "fuzz.bvh", &clip, &err))
    return NamesFile(err, "fuzz.bvh");
  return true;
}

// Model file: a model it accepts passes its own validation.
inline bool CheckModel(const std::string& text) {
  WalkModel model;
  std::string err;
  if (!WalkModelFromJson(text, "fuzz.json", &model, &err)) return NamesFile(err, "fuzz.json");
  std::string why;
  return ValidateWalkModel(model, &why);
}

// Path file: a path it accepts builds, samples and follows without a non-finite number.
inline bool CheckPath(const std::string& text) {
  BezierPath path;
  std::string err;
  if (!ParsePath(text, "fuzz.json", &path, &err)) return NamesFile(err, "fuzz.json");
  ArcLengthPath arc;
  if (!arc.Build(path, &err)) return !err.empty();  // parsed, but not walkable: an error, fine
  FollowedPath followed;
  followed.Build(arc, 0.3);
  for (double s : {0.0, 0.5 * arc.length(), arc.length(), 2.5 * arc.length()}) {
    const PathSample p = followed.Sample(s);
    if (!std::isfinite(p.heading) || !p.position.allFinite()) return false;
    // The gait speed's factor: a Gaussian average of unit-speed points moves at most 1 m per
    // metre (and the grid's differences may round a hair over it).
    const double factor = followed.SpeedFactor(s);
    if (!(factor >= 0.0 && factor <= 1.0 + 1e-6)) return false;
    if (!std::isfinite(followed.Curvature(s))) return false;
  }
  // Its speeds (the points' own, slowing in curves): within the range, and the walking clock
  // and its inverse finite and increasing.
  if (arc.anchor_arcs().size() != path.points.size()) return false;
  SpeedOptions so;
  so.min_speed = 0.8;
  so.max_speed = 1.9;
  so.lateral_accel = 1.0;
  SpeedProfile profile;
  profile.Build(path, arc, so);
  double last = -1.0;
  for (double s : {0.0, 0.25 * arc.length(), 0.5 * arc.length(), arc.length()}) {
    const double v = profile.At(s), t = profile.TimeTo(s), back = profile.ArcAfter(t);
    if (!(v >= 0.8 - 1e-9 && v <= 1.9 + 1e-9) || !std::isfinite(t) || t < last ||
        !std::isfinite(back))
      return false;
    last = t;
  }
  return true;
}

// Training pack: consistent sizes and finite numbers; re-identifying SP from it (what the viewer's
// order sliders do) works or reports bad sizes as documented.
inline bool CheckPack(const std::string& bytes) {
  TrainingData pack;
  std::string err;
  if (!ParseTrainingPack(bytes, "fuzz.pack", &pack, &err))
    return NamesFile(err, "fuzz.pack") && pack.clips.empty();
  if (pack.clips.size() != pack.stride_hz.size() || !(pack.fs > 0.0)) return false;
  int samples = 0;
  for (const SampledClip& c : pack.clips) {
    if (c.joints.cols() != 3 * kNumJoints || c.phase.size() != c.joints.rows()) return false;
    samples += c.samples();
  }
  if (samples > 4000) return true;  // keep each run short
  try {
    SubsystemIdent ident = PrepareSubsystem(pack, ModelOptions{}, "sp", 4);
    IdentifyOrder(&ident, ModelOptions{}, 2);
  } catch (const std::invalid_argument&) {
    // documented: too few samples for the factorisation, or an order out of range
  }
  return true;
}

// `stride sysid` CSV: an experiment it accepts has finite numbers and matching rows, and
// identifies.
inline bool CheckCsv(const std::string& text) {
  Experiment e;
  std::vector<std::string> in, out;
  std::string err;
  if (!ParseExperimentCsv(text, "fuzz.csv", &e, &in, &out, &err)) return NamesFile(err, "fuzz.csv");
  if (e.y.rows() == 0 || e.y.cols() != static_cast<Eigen::Index>(out.size()) ||
      e.u.cols() != static_cast<Eigen::Index>(in.size()) || e.u.rows() != e.y.rows() ||
      !e.u.allFinite() || !e.y.allFinite())
    return false;
  if (e.y.rows() > 400 || e.y.cols() + e.u.cols() > 8) return true;
  try {
    const SysidResult r = Sysid({e}, 1, 2, true);
    if (r.model.A.rows() != 1) return false;
  } catch (const std::invalid_argument&) {
    // documented: too few samples for the Hankel matrices
  }
  return true;
}

// Joint map (`--joint-map`): every pair it accepts names one of the 23 joints and a source name
// without blanks.
inline bool CheckJointMap(const std::string& text) {
  JointMap map;
  std::string err;
  if (!ParseJointMap(text, "fuzz.map", &map, &err)) return NamesFile(err, "fuzz.map");
  if (map.source_of.size() != static_cast<size_t>(kNumJoints)) return false;
  for (const auto& [stride_name, source] : map.source_of) {
    if (JointIndex(stride_name) < 0 || source.empty()) return false;
    if (source.find_first_of(" \t\n") != std::string::npos) return false;
  }
  return true;
}

// A rigged character (glTF): a rig it accepts maps the required joints onto its own bones, and
// retargeting the standing pose onto it gives finite transforms.
inline bool CheckCharacter(const std::string& bytes) {
  const WalkBody& body = FuzzBody();
  const Skeleton& skeleton = body.skeleton;
  Character c;
  std::string err;
  if (!ParseCharacter(bytes, "fuzz.glb", "/nonexistent-fuzz-dir", body, nullptr, &c, &err))
    return NamesFile(err, "fuzz.glb");
  for (int j : {0, 1, 2, 3, 5, 6, 7})
    if (c.bone_of[j] < 0 || c.bone_of[j] >= static_cast<int>(c.bones.size())) return false;
  Pose stand;
  stand.local.fill(Eigen::Quaterniond::Identity());
  stand.root = Eigen::Vector3d(0, 0.9, 0);
  BonePose pose;
  RetargetPose(c, skeleton, stand, &pose);
  std::vector<Eigen::Matrix4d> world;
  CharacterWorld(c, pose, &world);
  for (const Eigen::Matrix4d& w : world)
    if (!w.allFinite()) return false;
  // The meshes for drawing: read, or an error naming the file; every index in range.
  CharacterMesh mesh;
  if (!ParseCharacterMesh(bytes, "/nonexistent-fuzz-dir", c, &mesh, &err))
    return NamesFile(err, "fuzz.glb");
  const SkinnedMesh& g = mesh.geometry;
  if (g.normals.size() != g.positions.size() || g.joints.size() != g.positions.size() ||
      g.weights.size() != g.positions.size() || mesh.inverse_bind.size() != mesh.skin_bones.size())
    return false;
  for (uint32_t i : g.indices)
    if (i >= g.positions.size()) return false;
  for (const auto& j : g.joints)
    for (uint16_t k : j)
      if (k >= mesh.skin_bones.size() && !mesh.skin_bones.empty()) return false;
  for (int b : mesh.skin_bones)
    if (b < 0 || b >= static_cast<int>(c.bones.size())) return false;
  std::vector<Eigen::Matrix4f> skin;
  CharacterSkinning(mesh, world, &skin);
  return skin.size() == mesh.skin_bones.size();
}

}  // namespace stride::fuzz

#endif  // STRIDE_TESTS_FUZZ_FUZZ_CHECKS_H_

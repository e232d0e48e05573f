#include "stride/engine/character.h"

#include <tiny_gltf.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <set>
#include <sstream>

#include "gltf_write.h"
#include "stride/engine/atomic_file.h"
#include "stride/engine/bezier_path.h"
#include "stride/engine/foot_plant.h"
#include "stride/engine/gait_metrics.h"
#include "stride/engine/synthesizer.h"
#include "stride/engine/walk_export.h"

namespace stride {

namespace {

// The rig's images are kept as they are: never decoded.
bool KeepImage(tinygltf::Image*, const int, std::string*, std::string*, int, int,
               const unsigned char*, int, void*) {
  return true;
}

bool EndsWithNoCase(const std::string& s, const std::string& suffix) {
  if (s.size() < suffix.size()) return false;
  for (size_t i = 0; i < suffix.size(); ++i) {
    if (std::tolower(static_cast<unsigned char>(s[s.size() - suffix.size() + i])) !=
        std::tolower(static_cast<unsigned char>(suffix[i])))
      return false;
  }
  return true;
}

// Reads glTF from bytes (binary .glb or JSON .gltf, told by the magic); external files are looked
// up in base_dir. `name` names it in errors.
bool ParseGltf(const std::string& bytes, const std::string& name, const std::string& base_dir,
               tinygltf::Model* model, std::string* error) {
  tinygltf::TinyGLTF loader;
  loader.SetImageLoader(KeepImage, nullptr);
  std::string err, warn;
  if (bytes.size() > 0xFFFFFFFFu) {
    *error = name + ": larger than 4 GB";
    return false;
  }
  const bool binary = bytes.size() >= 4 && std::memcmp(bytes.data(), "glTF", 4) == 0;
  const auto n = static_cast<unsigned int>(bytes.size());
  const bool ok =
      binary ? loader.LoadBinaryFromMemory(model, &err, &warn,
                                           reinterpret_cast<const unsigned char*>(bytes.data()), n,
                                           base_dir)
             : loader.LoadASCIIFromString(model, &err, &warn, bytes.data(), n, base_dir);
  if (!ok) {
    *error = name + ": not a glTF file tinygltf can read (" + (err.empty() ? warn : err) + ")";
    return false;
  }
  return true;
}

std::string DirOf(const std::string& file) {
  const size_t slash = file.rfind('/');
  return slash == std::string::npos ? std::string(".") : file.substr(0, slash);
}

bool LoadGltf(const std::string& file, tinygltf::Model* model, std::string* error) {
  std::string bytes;
  if (!ReadFile(file, &bytes, error)) return false;
  return ParseGltf(bytes, file, DirOf(file), model, error);
}

void Decompose(const Eigen::Matrix4d& m, Eigen::Vector3d* t, Eigen::Quaterniond* r,
               Eigen::Vector3d* s) {
  *t = m.block<3, 1>(0, 3);
  Eigen::Matrix3d a = m.block<3, 3>(0, 0);
  for (int c = 0; c < 3; ++c) {
    (*s)[c] = a.col(c).norm();
    if ((*s)[c] > 0) a.col(c) /= (*s)[c];
  }
  if (a.determinant() < 0) {  // a mirror: keep a rotation, put the sign in the scale
    a.col(0) = -a.col(0);
    (*s)[0] = -(*s)[0];
  }
  *r = Eigen::Quaterniond(a).normalized();
}

Eigen::Matrix4d Compose(const Eigen::Vector3d& t, const Eigen::Quaterniond& r,
                        const Eigen::Vector3d& s) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.block<3, 3>(0, 0) = r.toRotationMatrix() * s.asDiagonal();
  m.block<3, 1>(0, 3) = t;
  return m;
}

Eigen::Quaterniond RotationOf(const Eigen::Matrix4d& m) {
  Eigen::Vector3d t, s;
  Eigen::Quaterniond r;
  Decompose(m, &t, &r, &s);
  return r;
}

// Bone names as people spell them, reduced to a key: lower case, no "prefix:" (mixamorig:), no
// "DEF-", no separators (thigh.L, thigh_l and thigh l meet).
std::string Key(std::string name) {
  if (const size_t colon = name.rfind(':'); colon != std::string::npos) name.erase(0, colon + 1);
  std::string lower;
  for (char c : name) lower += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (lower.rfind("def-", 0) == 0 || lower.rfind("def_", 0) == 0) lower.erase(0, 4);
  std::string key;
  for (char c : lower)
    if (c != '.' && c != '_' && c != ' ' && c != '-') key += c;
  return key;
}

struct Scheme {
  const char* name;
  std::array<const char*, kNumJoints> keys;  // per Stride joint; "" = the scheme has none
};

// In Stride's joint order: Hips, LeftUpLeg, LeftLeg, LeftFoot, LeftToeBase, RightUpLeg, RightLeg,
// RightFoot, RightToeBase, LowerBack, Spine, Spine1, Neck, Neck1, Head, LeftShoulder, LeftArm,
// LeftForeArm, LeftHand, RightShoulder, RightArm, RightForeArm, RightHand.
const std::array<Scheme, 4>& Schemes() {
  static const std::array<Scheme, 4> schemes = {{
      {"CMU",
       {"hips",     "leftupleg",     "leftleg",      "leftfoot",     "lefttoebase", "rightupleg",
        "rightleg", "rightfoot",     "righttoebase", "lowerback",    "spine",       "spine1",
        "neck",     "neck1",         "head",         "leftshoulder", "leftarm",     "leftforearm",
        "lefthand", "rightshoulder", "rightarm",     "rightforearm", "righthand"}},
      {"Mixamo", {"hips",         "leftupleg",
                  "leftleg",      "leftfoot",
                  "lefttoebase",  "rightupleg",
                  "rightleg",     "rightfoot",
                  "righttoebase", "spine",
                  "spine1",       "spine2",
                  "neck",         "",
                  "head",         "leftshoulder",
                  "leftarm",      "leftforearm",
                  "lefthand",     "rightshoulder",
                  "rightarm",     "rightforearm",
                  "righthand"}},
      {"Rigify", {"spine",    "thighl",    "shinl",     "footl",     "toel",      "thighr",
                  "shinr",    "footr",     "toer",      "spine001",  "spine002",  "spine003",
                  "spine004", "spine005",  "spine006",  "shoulderl", "upperarml", "forearml",
                  "handl",    "shoulderr", "upperarmr", "forearmr",  "handr"}},
      {"Unreal", {"pelvis", "thighl",    "calfl",     "footl",     "balll",     "thighr",
                  "calfr",  "footr",     "ballr",     "spine01",   "spine02",   "spine03",
                  "neck01", "",          "head",      "claviclel", "upperarml", "lowerarml",
                  "handl",  "clavicler", "upperarmr", "lowerarmr", "handr"}},
  }};
  return schemes;
}

// Joints without which a walk cannot be shown on the rig.
constexpr int kRequired[] = {0, 1, 2, 3, 5, 6, 7, 14, 16, 17, 20, 21};

// The next joint of each joint's chain (the direction its rest correction aligns), -1 at an end.
constexpr std::array<int, kNumJoints> kNext = {-1, 2,  3,  4,  -1, 6,  7,  8,  -1, 10, 11, 12,
                                               13, 14, -1, 16, 17, 18, -1, 20, 21, 22, -1};

// VRM's humanoid bone names, in Stride's joint order ("" = VRM has none).
constexpr std::array<const char*, kNumJoints> kVrmBones = {
    "hips",          "leftUpperLeg",  "leftLowerLeg", "leftFoot",  "leftToes",
    "rightUpperLeg", "rightLowerLeg", "rightFoot",    "rightToes", "spine",
    "chest",         "upperChest",    "neck",         "",          "head",
    "leftShoulder",  "leftUpperArm",  "leftLowerArm", "leftHand",  "rightShoulder",
    "rightUpperArm", "rightLowerArm", "rightHand"};

const tinygltf::Value* Member(const tinygltf::Value& v, const char* key) {
  if (!v.IsObject() || !v.Has(key)) return nullptr;
  return &v.Get(key);
}

// A node index from JSON: a whole number that an int holds, else -1 (tinygltf's GetNumberAsInt
// converts any double, which is undefined past int's range).
int NodeIndex(const tinygltf::Value& v) {
  if (!v.IsNumber()) return -1;
  const double d = v.GetNumberAsDouble();
  return d >= 0 && d < 2147483647.0 && d == std::floor(d) ? static_cast<int>(d) : -1;
}

// The VRM humanoid's bones, node by VRM name: VRM 1.0 (VRMC_vrm: humanBones is an object of
// {node}) or VRM 0.x (VRM: humanBones is an array of {bone, node}). Empty when the file has none.
std::map<std::string, int> VrmHumanBones(const tinygltf::Model& m) {
  std::map<std::string, int> out;
  for (const char* ext : {"VRMC_vrm", "VRM"}) {
    const auto it = m.extensions.find(ext);
    if (it == m.extensions.end()) continue;
    const tinygltf::Value* humanoid = Member(it->second, "humanoid");
    const tinygltf::Value* bones = humanoid ? Member(*humanoid, "humanBones") : nullptr;
    if (bones == nullptr) continue;
    if (bones->IsObject()) {
      for (const std::string& name : bones->Keys()) {
        const tinygltf::Value* node = Member(bones->Get(name), "node");
        if (node && NodeIndex(*node) >= 0) out[name] = NodeIndex(*node);
      }
    } else if (bones->IsArray()) {
      for (size_t i = 0; i < bones->ArrayLen(); ++i) {
        const tinygltf::Value& b = bones->Get(static_cast<int>(i));
        const tinygltf::Value* name = Member(b, "bone");
        const tinygltf::Value* node = Member(b, "node");
        if (name && name->IsString() && node && NodeIndex(*node) >= 0)
          out[name->Get<std::string>()] = NodeIndex(*node);
      }
    }
    if (!out.empty()) break;
  }
  return out;
}

}  // namespace

int Character::mapped() const {
  return static_cast<int>(
      std::count_if(bone_of.begin(), bone_of.end(), [](int b) { return b >= 0; }));
}

WalkBody::WalkBody() {
  for (auto& o : skeleton.offsets) o.setZero();
  for (auto& o : skeleton.end_offsets) o.setZero();
  flat_foot_pitch.fill(std::numeric_limits<double>::quiet_NaN());
}

namespace {

// Pitch of a direction: radians above the horizontal.
double PitchOf(const Eigen::Vector3d& d) { return std::atan2(d.y(), std::hypot(d.x(), d.z())); }

}  // namespace

WalkBody WalkBodyOf(const WalkModel& model) {
  WalkBody body;
  body.skeleton = model.skeleton;
  body.toe_floor = model.toe_floor_height;
  BezierPath path;
  SynthOptions options;
  options.speed = 1.3;
  Walk walk;
  std::string error;
  if (!PathPreset("line", &path) || !SynthesizeWalk(model, path, options, &walk, &error))
    return body;  // the rest pose stands in
  std::array<std::vector<double>, 2> pitch;
  Pose pose;
  pose.local.fill(Eigen::Quaterniond::Identity());
  WorldPose world;
  for (const WalkKey& key : walk.keys) {
    ForwardKinematics(walk.skeleton, key.pose, &world);
    for (int f = 0; f < 2; ++f) {
      const int foot = f == 0 ? 3 : 7;
      if (key.contact[f])  // planted (held on the floor, not stepped)
        pitch[f].push_back(PitchOf(world.position[foot + 1] - world.position[foot]));
    }
  }
  for (int f = 0; f < 2; ++f)
    if (pitch[f].size() >= 5) body.flat_foot_pitch[f] = Percentile(pitch[f], 0.5);
  return body;
}

namespace {

// Maps a rig's bones (parents first, rest transforms set) onto the walk's body: the bone map, the
// rest corrections, the scale and the floors. `vrm`: a VRM humanoid's bones (VRM name -> index in
// c->bones), empty without one; `lowest`: the height of the rig's soles at rest (1e300: none).
bool MapCharacter(Character* out, const std::map<std::string, int>& vrm, double lowest,
                  const WalkBody& body, const JointMap* map, std::string* error) {
  Character& c = *out;
  const std::string& file = c.file;
  const Skeleton& skeleton = body.skeleton;
  c.stride_toe_floor = body.toe_floor;
  // The bone map: the user's, or the naming scheme that finds the most joints.
  c.bone_of.fill(-1);
  std::vector<std::string> missing;
  if (map != nullptr) {
    c.scheme = "bone map";
    for (int j = 0; j < kNumJoints; ++j) {
      const auto it = map->source_of.find(kJointNames[j]);
      if (it == map->source_of.end()) continue;
      for (size_t b = 0; b < c.bones.size(); ++b)
        if (c.bones[b].joint && c.bones[b].name == it->second) c.bone_of[j] = static_cast<int>(b);
    }
  }
  // VRM's humanoid names its bones: used when the file has it and no map is given.
  if (!vrm.empty() && map == nullptr) {
    c.scheme = "VRM humanoid";
    for (int j = 0; j < kNumJoints; ++j) {
      if (*kVrmBones[j] == '\0') continue;
      const auto it = vrm.find(kVrmBones[j]);
      if (it != vrm.end()) c.bone_of[j] = it->second;
    }
  } else if (map == nullptr) {
    std::map<std::string, int> by_key;
    for (size_t b = 0; b < c.bones.size(); ++b)
      if (c.bones[b].joint) by_key.emplace(Key(c.bones[b].name), static_cast<int>(b));
    int best = -1;
    for (const Scheme& s : Schemes()) {
      std::array<int, kNumJoints> found;
      found.fill(-1);
      int count = 0;
      for (int j = 0; j < kNumJoints; ++j) {
        if (*s.keys[j] == '\0') continue;
        const auto it = by_key.find(s.keys[j]);
        if (it != by_key.end()) {
          found[j] = it->second;
          ++count;
        }
      }
      if (count > best) {
        best = count;
        c.bone_of = found;
        c.scheme = s.name;
      }
    }
  }
  for (int j : kRequired)
    if (c.bone_of[j] < 0) missing.push_back(kJointNames[j]);
  if (c.bone_of[9] < 0 && c.bone_of[10] < 0 && c.bone_of[11] < 0) missing.push_back("Spine");
  if (!missing.empty()) {
    std::string list;
    for (const std::string& s : missing) list += (list.empty() ? "" : ", ") + s;
    *error = file + ": not a humanoid Stride can map: no bone for " + list +
             (map != nullptr ? " in the bone map"
              : !vrm.empty() ? " in its VRM humanoid"
                             : " (tried the Mixamo, Rigify, Unreal and CMU names; give a bone "
                               "map: lines 'StrideJoint BoneName')");
    return false;
  }
  // Rest poses: the mannequin's (every rotation zero) and the rig's, in world space.
  Pose rest;  // every rotation zero (Pose leaves them unset)
  rest.local.fill(Eigen::Quaterniond::Identity());
  rest.root = Eigen::Vector3d::Zero();
  WorldPose sw;
  ForwardKinematics(skeleton, rest, &sw);
  auto rig_pos = [&](int j) -> Eigen::Vector3d {
    return c.bones[c.bone_of[j]].rest_world.block<3, 1>(0, 3);
  };
  auto next_mapped = [&](int j) {
    for (int k = kNext[j]; k >= 0; k = kNext[k])
      if (c.bone_of[k] >= 0) return k;
    return -1;
  };
  // The Hips: a frame, left (right hip to left hip) and up (towards the spine).
  int spine = -1;
  for (int k : {9, 10, 11, 12, 13, 14})
    if (c.bone_of[k] >= 0 && (rig_pos(k) - rig_pos(0)).norm() > 1e-6) {
      spine = k;
      break;
    }
  auto frame = [](Eigen::Vector3d left, Eigen::Vector3d up) {
    Eigen::Matrix3d f;
    left.normalize();
    up = (up - up.dot(left) * left).normalized();
    f.col(0) = left;
    f.col(1) = up;
    f.col(2) = left.cross(up);
    return f;
  };
  if (spine < 0) {
    *error = file + ": the spine bones sit on the hips: no direction to align";
    return false;
  }
  const Eigen::Matrix3d fs =
      frame(sw.position[1] - sw.position[5], sw.position[spine] - sw.position[0]);
  const Eigen::Matrix3d fr = frame(rig_pos(1) - rig_pos(5), rig_pos(spine) - rig_pos(0));
  c.stride_flat_foot_pitch = body.flat_foot_pitch;
  for (int f = 0; f < 2; ++f) {
    const int foot = f == 0 ? 3 : 7;
    const int toe = c.bone_of[foot + 1] >= 0 ? foot + 1 : -1;
    c.rig_flat_foot_pitch[f] =
        toe >= 0 ? PitchOf(rig_pos(toe) - rig_pos(foot)) : std::numeric_limits<double>::quiet_NaN();
  }
  c.correction.fill(Eigen::Quaterniond::Identity());
  c.correction[0] = Eigen::Quaterniond(fs * fr.transpose()).normalized();
  for (int j = 1; j < kNumJoints; ++j) {
    if (c.bone_of[j] < 0) {
      c.correction[j] = c.correction[kJointParents[j]];
      continue;
    }
    const int k = next_mapped(j);
    if (k < 0) {
      c.correction[j] = c.correction[kJointParents[j]];
      continue;
    }
    Eigen::Vector3d ds = sw.position[k] - sw.position[j];
    const Eigen::Vector3d dr = rig_pos(k) - rig_pos(j);
    if ((j == 3 || j == 7) && dr.norm() > 1e-9 && ds.norm() > 1e-9 &&
        std::isfinite(body.flat_foot_pitch[j == 3 ? 0 : 1])) {
      // A foot: flat on the mannequin is flat on the rig. F turns the mannequin's rest foot to
      // its flat pitch (same heading); at F the rig's foot is to have its own rest pitch.
      const Eigen::Vector3d h = Eigen::Vector3d(ds.x(), 0.0, ds.z()).normalized();
      auto at_pitch = [&](double p) {
        return h * std::cos(p) + Eigen::Vector3d::UnitY() * std::sin(p);
      };
      if (h.allFinite()) {
        const Eigen::Quaterniond flat =
            Eigen::Quaterniond::FromTwoVectors(ds, at_pitch(body.flat_foot_pitch[j == 3 ? 0 : 1]));
        ds = ds.norm() * (flat.conjugate() * at_pitch(PitchOf(dr)));
      }
    }
    if (ds.norm() < 1e-9 || dr.norm() < 1e-9) {
      c.correction[j] = c.correction[kJointParents[j]];
      continue;
    }
    // The shortest arc from the rig's direction to the mannequin's, after the parent's correction
    // (so that the twist about the bone follows the parent's alignment).
    const Eigen::Vector3d dr_p = c.correction[kJointParents[j]] * dr;
    c.correction[j] =
        (Eigen::Quaterniond::FromTwoVectors(dr_p, ds) * c.correction[kJointParents[j]])
            .normalized();
  }
  // Scale: leg length (thigh + shank, both legs).
  double rig_leg = 0.0, stride_leg = 0.0;
  for (const int hip : {1, 5}) {
    rig_leg +=
        (rig_pos(hip + 1) - rig_pos(hip)).norm() + (rig_pos(hip + 2) - rig_pos(hip + 1)).norm();
    stride_leg += skeleton.offsets[hip + 1].norm() + skeleton.offsets[hip + 2].norm();
  }
  if (!(rig_leg > 1e-6 && stride_leg > 1e-6)) {
    *error = file + ": the legs have no length (thigh, shin and foot bones at one place)";
    return false;
  }
  c.scale = rig_leg / stride_leg;
  // The soles: `lowest` (the meshes' lowest point at rest), below the rig's toe (or foot) bones.
  const int toe_l = c.bone_of[4] >= 0 ? 4 : 3, toe_r = c.bone_of[8] >= 0 ? 8 : 7;
  const double toe_y = 0.5 * (rig_pos(toe_l).y() + rig_pos(toe_r).y());
  c.toe_floor = lowest < 1e299 ? std::max(0.0, toe_y - lowest) : 0.0;
  const double ankle_y = 0.5 * (rig_pos(3).y() + rig_pos(7).y());
  c.ankle_floor = lowest < 1e299 ? std::max(0.0, ankle_y - lowest) : ankle_y - toe_y;
  if (lowest >= 1e299) c.notes.push_back("no mesh positions: the toe bones are put on the ground");
  // What every frame's retargeting reads, once: the bone -> joint table, rest rotations without
  // scale, and the hips' height above the toes at rest on the mannequin and on the rig.
  c.joint_of.assign(c.bones.size(), -1);
  for (int j = 0; j < kNumJoints; ++j)
    if (c.bone_of[j] >= 0) c.joint_of[c.bone_of[j]] = j;
  for (CharacterBone& b : c.bones) b.rest_world_rotation = RotationOf(b.rest_world);
  c.stride_hips_over_toes = -0.5 * (sw.position[4].y() + sw.position[8].y());
  c.rig_hips_over_toes = rig_pos(0).y() - toe_y;
  return true;
}

}  // namespace

bool CharacterFromBones(const std::string& file, std::vector<CharacterBone> bones, double unit,
                        const WalkBody& body, const JointMap* map, Character* out,
                        std::string* error) {
  if (bones.empty()) {
    *error = file + ": no bones";
    return false;
  }
  auto build = [&](double u, Character* c) {
    c->file = file;
    c->gltf = false;
    c->bones = bones;
    for (size_t i = 0; i < c->bones.size(); ++i) {
      CharacterBone& b = c->bones[i];
      if (b.parent >= static_cast<int>(i)) {
        *error = file + ": bone '" + b.name + "' comes before its parent";
        return false;
      }
      b.joint = true;
      b.translation *= u;
      const Eigen::Matrix4d local = Compose(b.translation, b.rotation, b.scale);
      b.rest_world = b.parent >= 0 ? Eigen::Matrix4d(c->bones[b.parent].rest_world * local) : local;
      if (!b.rest_world.allFinite()) {
        *error = file + ": bone '" + b.name + "' has no finite rest transform";
        return false;
      }
    }
    c->notes.push_back("no meshes: the walk is written as BVH");
    return MapCharacter(c, {}, 1e300, body, map, error);
  };
  Character c;
  if (!build(unit > 0 ? unit : 1.0, &c)) return false;
  if (!(unit > 0)) {  // the unit that makes a human leg (thigh + shank, 0.5 to 1.3 m)
    double rig_leg = 0.0;
    for (const int hip : {1, 5}) {
      const auto at = [&](int j) { return c.bones[c.bone_of[j]].rest_world.block<3, 1>(0, 3); };
      rig_leg += 0.5 * ((at(hip + 1) - at(hip)).norm() + (at(hip + 2) - at(hip + 1)).norm());
    }
    for (const double u : {1.0, 0.01, 0.0254 / 0.45, 0.0254, 0.001}) {
      if (rig_leg * u >= 0.5 && rig_leg * u <= 1.3) {
        if (u != 1.0) {
          Character scaled;
          if (!build(u, &scaled)) return false;
          c = std::move(scaled);
        }
        char note[96];
        std::snprintf(note, sizeof note, "%.6g m per unit, read off its legs", u);
        c.notes.push_back(note);
        break;
      }
    }
  }
  *out = std::move(c);
  return true;
}

bool LoadCharacter(const std::string& file, const WalkBody& body, const JointMap* map,
                   Character* out, std::string* error) {
  std::string bytes;
  if (!ReadFile(file, &bytes, error)) return false;
  return ParseCharacter(bytes, file, DirOf(file), body, map, out, error);
}

bool ParseCharacter(const std::string& bytes, const std::string& file, const std::string& base_dir,
                    const WalkBody& body, const JointMap* map, Character* out, std::string* error) {
  tinygltf::Model m;
  if (!ParseGltf(bytes, file, base_dir, &m, error)) return false;
  if (m.skins.empty()) {
    *error = file +
             ": no skin (a rigged character has a skin: its joints and the meshes bound "
             "to them)";
    return false;
  }
  Character c;
  c.file = file;
  if (m.skins.size() > 1)
    c.notes.push_back(std::to_string(m.skins.size()) + " skins: the first one's joints are mapped");
  if (!m.animations.empty())
    c.notes.push_back(std::to_string(m.animations.size()) + " animation(s) kept beside the walk");
  if (!m.cameras.empty()) c.notes.push_back(std::to_string(m.cameras.size()) + " camera(s) kept");
  for (const tinygltf::Mesh& mesh : m.meshes) {
    for (const tinygltf::Primitive& p : mesh.primitives) {
      if (!p.targets.empty()) {
        c.notes.push_back("morph targets kept (not animated by the walk)");
        break;
      }
    }
  }
  if (!m.extensionsUsed.empty()) {
    std::string list;
    for (const std::string& e : m.extensionsUsed) list += (list.empty() ? "" : ", ") + e;
    c.notes.push_back("extensions kept as they are: " + list);
  }
  c.meshes = static_cast<int>(m.meshes.size());
  c.materials = static_cast<int>(m.materials.size());
  c.images = static_cast<int>(m.images.size());
  // The skin's joints and their ancestors, parents first.
  const int n = static_cast<int>(m.nodes.size());
  std::vector<int> parent(n, -1);
  for (int i = 0; i < n; ++i) {
    for (int ch : m.nodes[i].children) {
      if (ch < 0 || ch >= n || parent[ch] >= 0) {
        *error = file + ": node " + std::to_string(i) + " has a bad or second-parent child";
        return false;
      }
      parent[ch] = i;
    }
  }
  std::vector<char> keep(n, 0), joint(n, 0);
  for (int j : m.skins[0].joints) {
    if (j < 0 || j >= n) {
      *error = file + ": skin 0 names node " + std::to_string(j) + ", which does not exist";
      return false;
    }
    joint[j] = 1;
    for (int k = j, guard = 0; k >= 0 && guard <= n; k = parent[k], ++guard) keep[k] = 1;
  }
  std::vector<int> bone_index(n, -1);
  std::function<void(int, int)> visit = [&](int node, int depth) {
    if (depth > n) return;
    if (keep[node]) {
      CharacterBone b;
      b.name = m.nodes[node].name.empty() ? "node" + std::to_string(node) : m.nodes[node].name;
      b.node = node;
      b.parent = parent[node] >= 0 ? bone_index[parent[node]] : -1;
      b.joint = joint[node] != 0;
      const tinygltf::Node& nd = m.nodes[node];
      if (nd.matrix.size() == 16) {
        Eigen::Matrix4d mat;
        for (int k = 0; k < 16; ++k) mat(k % 4, k / 4) = nd.matrix[k];
        Decompose(mat, &b.translation, &b.rotation, &b.scale);
      } else {
        if (nd.translation.size() == 3)
          b.translation = Eigen::Vector3d(nd.translation[0], nd.translation[1], nd.translation[2]);
        if (nd.rotation.size() == 4)
          b.rotation =
              Eigen::Quaterniond(nd.rotation[3], nd.rotation[0], nd.rotation[1], nd.rotation[2])
                  .normalized();
        if (nd.scale.size() == 3) b.scale = Eigen::Vector3d(nd.scale[0], nd.scale[1], nd.scale[2]);
      }
      const Eigen::Matrix4d local = Compose(b.translation, b.rotation, b.scale);
      b.rest_world = b.parent >= 0 ? Eigen::Matrix4d(c.bones[b.parent].rest_world * local) : local;
      if (!b.rest_world.allFinite()) return;
      bone_index[node] = static_cast<int>(c.bones.size());
      c.bones.push_back(b);
    }
    for (int ch : m.nodes[node].children) visit(ch, depth + 1);
  };
  for (int i = 0; i < n; ++i)
    if (parent[i] < 0) visit(i, 0);
  // A VRM humanoid's bones, by index among the rig's; the soles (the lowest point of the meshes
  // at rest: POSITION min, in bind space).
  std::map<std::string, int> vrm;
  for (const auto& [name, node] : VrmHumanBones(m)) {
    if (node < 0 || node >= n) continue;
    const int b = bone_index[node];
    if (b >= 0 && c.bones[b].joint) vrm[name] = b;
  }
  double lowest = 1e300;
  for (const tinygltf::Mesh& mesh : m.meshes) {
    for (const tinygltf::Primitive& p : mesh.primitives) {
      const auto it = p.attributes.find("POSITION");
      if (it == p.attributes.end() || it->second < 0 ||
          it->second >= static_cast<int>(m.accessors.size()))
        continue;
      const tinygltf::Accessor& a = m.accessors[it->second];
      if (a.minValues.size() == 3) lowest = std::min(lowest, a.minValues[1]);
    }
  }
  if (!MapCharacter(&c, vrm, lowest, body, map, error)) return false;
  *out = std::move(c);
  return true;
}

void RetargetPose(const Character& c, const Skeleton& skeleton, const Pose& pose, BonePose* out) {
  WorldPose sw;
  ForwardKinematics(skeleton, pose, &sw);
  const size_t nb = c.bones.size();
  out->translation.resize(nb);
  out->rotation.resize(nb);
  out->scale.resize(nb);
  std::vector<Eigen::Matrix4d> world(nb);
  for (size_t i = 0; i < nb; ++i) {
    const CharacterBone& b = c.bones[i];
    Eigen::Vector3d t = b.translation;
    Eigen::Quaterniond r = b.rotation;
    const Eigen::Matrix4d parent_world =
        b.parent >= 0 ? world[b.parent] : Eigen::Matrix4d(Eigen::Matrix4d::Identity());
    const int j = c.joint_of[i];
    if (j >= 0) {
      const Eigen::Quaterniond target = sw.rotation[j] * c.correction[j] * b.rest_world_rotation;
      r = (RotationOf(parent_world).conjugate() * target).normalized();
      if (j == 0) {
        // Root motion scaled by the leg length; standing tall on the mannequin (toes at the walk's
        // toe floor) is standing tall on the rig (its toes at their rest height above its soles).
        const Eigen::Vector3d& p = pose.root;
        const Eigen::Vector4d hips(
            c.scale * p.x(),
            c.toe_floor + c.rig_hips_over_toes +
                c.scale * (p.y() - c.stride_toe_floor - c.stride_hips_over_toes),
            c.scale * p.z(), 1.0);
        t = (parent_world.inverse() * hips).head<3>();
      }
    }
    out->translation[i] = t;
    out->rotation[i] = r;
    out->scale[i] = b.scale;
    world[i] = parent_world * Compose(t, r, b.scale);
  }
  // The ground is the rig's own: the lowest foot touches the floor (its toe at the toe's rest
  // height above the soles, or its ankle at the ankle's), as the mannequin's walk is grounded.
  double clearance = 1e300;
  for (const int foot : {3, 7}) {
    const int toe = c.bone_of[foot + 1] >= 0 ? foot + 1 : foot;
    clearance = std::min(clearance, world[c.bone_of[toe]](1, 3) - c.toe_floor);
    if (toe != foot) clearance = std::min(clearance, world[c.bone_of[foot]](1, 3) - c.ankle_floor);
  }
  const int h = c.bone_of[0];
  const CharacterBone& hb = c.bones[h];
  const Eigen::Matrix4d parent_world =
      hb.parent >= 0 ? world[hb.parent] : Eigen::Matrix4d(Eigen::Matrix4d::Identity());
  Eigen::Vector4d hips = world[h].col(3);
  hips.y() -= clearance;
  out->translation[h] = (parent_world.inverse() * hips).head<3>();
}

void CharacterWorld(const Character& c, const BonePose& pose, std::vector<Eigen::Matrix4d>* world) {
  world->resize(c.bones.size());
  for (size_t i = 0; i < c.bones.size(); ++i) {
    const Eigen::Matrix4d local = Compose(pose.translation[i], pose.rotation[i], pose.scale[i]);
    (*world)[i] =
        c.bones[i].parent >= 0 ? Eigen::Matrix4d((*world)[c.bones[i].parent] * local) : local;
  }
}

namespace {

// World matrices again from bone `from` on (bones are stored parents first, so a bone's subtree
// follows it): only the bones under `from` change.
void UpdateWorld(const Character& c, const BonePose& pose, int from,
                 std::vector<Eigen::Matrix4d>* world, std::vector<char>* dirty) {
  const int nb = static_cast<int>(c.bones.size());
  dirty->assign(nb, 0);
  (*dirty)[from] = 1;
  for (int i = from; i < nb; ++i) {
    const int p = c.bones[i].parent;
    if (i != from && (p < 0 || !(*dirty)[p])) continue;
    (*dirty)[i] = 1;
    const Eigen::Matrix4d local = Compose(pose.translation[i], pose.rotation[i], pose.scale[i]);
    (*world)[i] = p >= 0 ? Eigen::Matrix4d((*world)[p] * local) : local;
  }
}

// Sets bone i's world rotation (its parent's world as it is now), then its subtree's worlds.
void SetWorldRotation(const Character& c, int i, const Eigen::Quaterniond& q, BonePose* pose,
                      std::vector<Eigen::Matrix4d>* world, std::vector<char>* dirty) {
  const int p = c.bones[i].parent;
  const Eigen::Quaterniond parent =
      p >= 0 ? RotationOf((*world)[p]) : Eigen::Quaterniond::Identity();
  pose->rotation[i] = (parent.conjugate() * q).normalized();
  UpdateWorld(c, *pose, i, world, dirty);
}

Eigen::Vector3d PositionOf(const std::vector<Eigen::Matrix4d>& world, int b) {
  return world[b].block<3, 1>(0, 3);
}

// Two-bone IK on one of the rig's legs (hip joint 1 or 5): the shin turns in the leg's bend plane
// until the hip-to-ankle distance is the target's, then the thigh aims the leg at it; the foot
// keeps its world rotation, so the toe lands on `toe_target`. Bones between the thigh, shin and
// foot (twist bones) move with their parents.
void SolveRigLeg(const Character& c, int hip_joint, const Eigen::Vector3d& toe_target,
                 BonePose* pose, std::vector<Eigen::Matrix4d>* world, std::vector<char>* dirty) {
  const int hb = c.bone_of[hip_joint], kb = c.bone_of[hip_joint + 1], fb = c.bone_of[hip_joint + 2];
  const int tb = c.bone_of[hip_joint + 3] >= 0 ? c.bone_of[hip_joint + 3] : fb;
  const Eigen::Vector3d a = PositionOf(*world, hb), b = PositionOf(*world, kb),
                        f = PositionOf(*world, fb);
  const Eigen::Vector3d target = toe_target - (PositionOf(*world, tb) - f);
  const double lab = (b - a).norm(), lbf = (f - b).norm();
  if (lab < 1e-9 || lbf < 1e-9) return;
  const double lat =
      std::clamp((target - a).norm(), std::abs(lab - lbf) + 1e-6, (lab + lbf) * (1.0 - 1e-6));
  const Eigen::Quaterniond foot_world = RotationOf((*world)[fb]);
  // The bend plane's normal; a straight leg bends its knee forward (the hips' left x up).
  Eigen::Vector3d normal = (b - a).cross(f - b);
  const Eigen::Vector3d left = PositionOf(*world, c.bone_of[1]) - PositionOf(*world, c.bone_of[5]);
  const Eigen::Vector3d forward = left.cross(Eigen::Vector3d::UnitY()).normalized();
  if (normal.norm() < 1e-6 * lab * lbf) normal = (f - a).cross(-forward);
  if (normal.norm() < 1e-12) return;
  normal.normalize();
  // The shin's turn: the interior knee angle from the law of cosines.
  auto interior = [](const Eigen::Vector3d& u, const Eigen::Vector3d& v) {
    return std::acos(std::clamp(u.normalized().dot(v.normalized()), -1.0, 1.0));
  };
  const double now = interior(a - b, f - b);
  const double want =
      std::acos(std::clamp((lab * lab + lbf * lbf - lat * lat) / (2.0 * lab * lbf), -1.0, 1.0));
  // Turning the shin about `normal` by +x opens or closes the knee; take the sign that reaches
  // the wanted distance.
  Eigen::Quaterniond knee_turn(Eigen::AngleAxisd(now - want, normal));
  const Eigen::Quaterniond other(Eigen::AngleAxisd(want - now, normal));
  if (std::abs(((b + other * (f - b)) - a).norm() - lat) <
      std::abs(((b + knee_turn * (f - b)) - a).norm() - lat))
    knee_turn = other;
  const Eigen::Vector3d f1 = b + knee_turn * (f - b);
  const Eigen::Quaterniond aim = Eigen::Quaterniond::FromTwoVectors(f1 - a, target - a);
  const Eigen::Quaterniond knee_world = aim * knee_turn * RotationOf((*world)[kb]);
  SetWorldRotation(c, hb, aim * RotationOf((*world)[hb]), pose, world, dirty);
  SetWorldRotation(c, kb, knee_world, pose, world, dirty);
  SetWorldRotation(c, fb, foot_world, pose, world, dirty);
}

}  // namespace

namespace {

// Sets bone b's local translation and rotation so that its world matrix is `target` (its parent's
// world as `world` has it); its own scale stays.
void SetWorld(const Character& c, int b, const Eigen::Matrix4d& target,
              const std::vector<Eigen::Matrix4d>& world, BonePose* pose) {
  const int p = c.bones[b].parent;
  const Eigen::Matrix4d local = p >= 0 ? Eigen::Matrix4d(world[p].inverse() * target) : target;
  Eigen::Vector3d t, s;
  Eigen::Quaterniond r;
  Decompose(local, &t, &r, &s);
  pose->translation[b] = t;
  pose->rotation[b] = r;
}

// The clip's root motion out of the hips: onto the rig's root bone when it has one (the walk in
// the world unchanged), else dropped (the rig walks on the spot).
void MakeInPlace(const Character& c, const AnimationClip& clip, CharacterClip* out) {
  const int hips = c.bone_of[0];
  out->in_place = true;
  out->root_bone = -1;
  for (int b = c.bones[hips].parent; b >= 0; b = c.bones[b].parent)
    if (c.bones[b].joint) out->root_bone = b;
  const int root = out->root_bone;
  std::vector<Eigen::Matrix4d> world;
  for (size_t k = 0; k < out->frames.size() && k < clip.root_position.size(); ++k) {
    BonePose& pose = out->frames[k];
    CharacterWorld(c, pose, &world);
    const Eigen::Matrix4d hips_world = world[hips];
    Eigen::Matrix4d motion = Eigen::Matrix4d::Identity();  // the path's point and heading
    motion.block<3, 3>(0, 0) =
        Eigen::AngleAxisd(clip.root_heading[k], Eigen::Vector3d::UnitY()).toRotationMatrix();
    motion.block<3, 1>(0, 3) = c.scale * clip.root_position[k];
    if (root >= 0) {
      SetWorld(c, root, motion * c.bones[root].rest_world, world, &pose);
      CharacterWorld(c, pose, &world);
      SetWorld(c, hips, hips_world, world, &pose);
    } else {
      SetWorld(c, hips, motion.inverse() * hips_world, world, &pose);
    }
  }
}

}  // namespace

void HoldRigFeet(const Character& c, const std::array<double, 2>& weight,
                 const std::array<Eigen::Vector3d, 2>& toe_target, BonePose* pose,
                 std::vector<Eigen::Matrix4d>* world) {
  std::vector<Eigen::Matrix4d> own;
  if (world == nullptr) {
    CharacterWorld(c, *pose, &own);
    world = &own;
  }
  std::vector<char> dirty;
  for (int f = 0; f < 2; ++f) {
    if (!(weight[f] > 0)) continue;
    const int hip = f == 0 ? 1 : 5;
    const std::array<int, 3> chain = {c.bone_of[hip], c.bone_of[hip + 1], c.bone_of[hip + 2]};
    std::array<Eigen::Quaterniond, 3> before;
    for (int i = 0; i < 3; ++i) before[i] = pose->rotation[chain[i]];
    // The toe is held on the plant, never lower than its floor, nor so low that the foot, at its
    // present pitch, puts its ankle under the ankle's floor (heel strike, toe off).
    const int toe = c.bone_of[hip + 3] >= 0 ? c.bone_of[hip + 3] : c.bone_of[hip + 2];
    const double toe_over_ankle = (*world)[toe](1, 3) - (*world)[chain[2]](1, 3);
    Eigen::Vector3d target = toe_target[f];
    target.y() = std::max(
        {target.y(), c.toe_floor, toe != chain[2] ? c.ankle_floor + toe_over_ankle : -1e300});
    SolveRigLeg(c, hip, target, pose, world, &dirty);
    if (weight[f] < 1.0) {  // a pose blend: the leg returns exactly to the walk at weight 0
      for (int i = 0; i < 3; ++i)
        pose->rotation[chain[i]] = before[i].slerp(weight[f], pose->rotation[chain[i]]);
      UpdateWorld(c, *pose, chain[0], world, &dirty);
    }
  }
}

namespace {

// Toe targets of the walk's mannequin (metres over a floor at y = 0, planted at `walk_toe_floor`)
// as the rig's: grown with the rig, and a target over the walk's toe floor as far over the rig's.
void RigFootTargets(const Character& c, double walk_toe_floor,
                    std::array<Eigen::Vector3d, 2>* targets) {
  for (Eigen::Vector3d& t : *targets) {
    const double over = t.y() - walk_toe_floor;
    t *= c.scale;
    t.y() = c.toe_floor + over * c.scale;
  }
}

}  // namespace

void HoldRigFeetOnPose(const Character& c, const Skeleton& walk_skeleton, const Pose& walk_pose,
                       double walk_toe_floor, const std::array<double, 2>& weight, BonePose* pose,
                       std::vector<Eigen::Matrix4d>* world) {
  if (!(weight[0] > 0) && !(weight[1] > 0)) return;
  WorldPose mannequin;
  ForwardKinematics(walk_skeleton, walk_pose, &mannequin);
  std::array<Eigen::Vector3d, 2> target = {mannequin.position[kLeftToeJoint],
                                           mannequin.position[kRightToeJoint]};
  RigFootTargets(c, walk_toe_floor, &target);
  HoldRigFeet(c, weight, target, pose, world);
}

// The walk a rig plays has its swing feet steered onto their plants already (the mannequin's
// ramp in): the rig's plants only mend its own proportions, so they come in over a few frames.
constexpr int kRigRampIn = kFootRampOut;

void RetargetClip(const Character& c, const AnimationClip& clip, bool foot_lock,
                  CharacterClip* out) {
  out->fps = clip.fps;
  out->generator = clip.generator;
  out->locked_frames = 0;
  const size_t n = clip.frames.size();
  out->frames.resize(n);
  out->lock_weight.assign(n, {0.0, 0.0});
  out->planted.assign(n, {false, false});
  std::vector<std::vector<Eigen::Matrix4d>> world(n);
  for (size_t k = 0; k < n; ++k) {
    RetargetPose(c, clip.skeleton, clip.frames[k], &out->frames[k]);
    CharacterWorld(c, out->frames[k], &world[k]);
  }
  if (!foot_lock || n < 3 || !(clip.fps > 0)) return;
  // The walk's speed on the rig: the hips' mean horizontal speed.
  const int hips = c.bone_of[0];
  double walked = 0.0;
  for (size_t k = 1; k < n; ++k) {
    const Eigen::Vector3d d = PositionOf(world[k], hips) - PositionOf(world[k - 1], hips);
    walked += std::hypot(d.x(), d.z());
  }
  const double speed = walked / ((n - 1) / clip.fps);
  // A clip that starts (ends) with the walker standing still: the hips do not move over its first
  // (last) three frames. There the rig's feet are planted where they stand, and stepped rather
  // than drawn along the floor (PlanFootLocks' stands_at_start, stands_at_end).
  auto still = [&](size_t a, size_t b) {
    const Eigen::Vector3d d = PositionOf(world[b], hips) - PositionOf(world[a], hips);
    return std::hypot(d.x(), d.z()) < 0.005 * c.scale;
  };
  const bool starts = !clip.loop && n > 4 && still(0, 3);
  const bool ends = !clip.loop && n > 4 && still(n - 4, n - 1);
  // Each foot's samples (a loop: over three laps end to end, each moved on by the loop's
  // advance, the middle one kept, so that a plant across the seam is one plant and the loop
  // stays closed), then the plan of each with the other's contacts (a foot always down).
  const bool laps = clip.loop && n > 3;
  const size_t period = n - 1;
  std::array<std::vector<LegSample>, 2> samples;
  std::array<double, 2> leg_length{};
  for (int f = 0; f < 2; ++f) {
    const int hip = f == 0 ? 1 : 5;
    const int toe = c.bone_of[hip + 3] >= 0 ? hip + 3 : hip + 2;
    std::vector<LegSample> legs(n);
    for (size_t k = 0; k < n; ++k)
      legs[k] = {PositionOf(world[k], c.bone_of[hip]), PositionOf(world[k], c.bone_of[hip + 2]),
                 PositionOf(world[k], c.bone_of[toe])};
    const auto rest = [&](int j) { return c.bones[c.bone_of[j]].rest_world.block<3, 1>(0, 3); };
    leg_length[f] = (rest(hip + 1) - rest(hip)).norm() + (rest(hip + 2) - rest(hip + 1)).norm();
    if (laps) {
      const Eigen::Vector3d advance = PositionOf(world[n - 1], hips) - PositionOf(world[0], hips);
      samples[f].resize(3 * period + 1);
      for (size_t i = 0; i < samples[f].size(); ++i) {
        const Eigen::Vector3d shift = (static_cast<double>(i / period) - 1.0) * advance;
        const LegSample& l = legs[i % period];
        samples[f][i] = {l.hip + shift, l.ankle + shift, l.toe + shift};
      }
    } else {
      samples[f] = std::move(legs);
    }
  }
  std::array<std::vector<char>, 2> down;
  for (int f = 0; f < 2; ++f)
    ToeContacts(samples[f], 1.0 / clip.fps, speed, c.toe_floor, c.scale, &down[f]);
  std::array<std::vector<FootLock>, 2> locks;
  for (int f = 0; f < 2; ++f) {
    const std::vector<FootLock> all =
        PlanFootLocks(samples[f], leg_length[f], 1.0 / clip.fps, speed, c.toe_floor, c.scale,
                      kRigRampIn, !laps && starts, !laps && ends, &down[1 - f], &down[f]);
    if (laps)
      locks[f].assign(all.begin() + period, all.begin() + 2 * period + 1);
    else
      locks[f] = all;
  }
  for (size_t k = 0; k < n; ++k) {
    const std::array<double, 2> weight = {locks[0][k].weight, locks[1][k].weight};
    out->lock_weight[k] = weight;
    out->planted[k] = {locks[0][k].contact, locks[1][k].contact};
    HoldRigFeet(c, weight, {locks[0][k].Placed(), locks[1][k].Placed()}, &out->frames[k],
                &world[k]);
    if (weight[0] > 0 || weight[1] > 0) ++out->locked_frames;
  }
  if (clip.in_place()) MakeInPlace(c, clip, out);
}

RigFeet MeasureRigFeet(const Character& c, const CharacterClip& clip) {
  RigFeet out;
  std::array<std::vector<Eigen::Vector3d>, 2> toes;
  std::vector<Eigen::Matrix4d> world;
  double rig_leg = 0.0;
  // As LegLength: thigh, shank and foot (to the toe bone when the rig has one), both legs' mean.
  for (const int hip : {1, 5}) {
    for (const int k : {hip, hip + 1, hip + 2}) {
      if (c.bone_of[k + 1] < 0) continue;
      const Eigen::Vector3d a = c.bones[c.bone_of[k]].rest_world.block<3, 1>(0, 3);
      const Eigen::Vector3d b = c.bones[c.bone_of[k + 1]].rest_world.block<3, 1>(0, 3);
      rig_leg += 0.5 * (b - a).norm();
    }
  }
  const double scale = rig_leg > 1e-6 ? kReferenceLegLength / rig_leg : 1.0;
  for (const BonePose& pose : clip.frames) {
    CharacterWorld(c, pose, &world);
    for (int f = 0; f < 2; ++f) {
      const int foot = f == 0 ? 3 : 7;
      const int toe = c.bone_of[foot + 1] >= 0 ? foot + 1 : foot;
      const Eigen::Vector3d t = world[c.bone_of[toe]].block<3, 1>(0, 3);
      toes[f].push_back(t * scale);
      out.deepest = std::min(out.deepest, t.y() - c.toe_floor);
      if (toe != foot)
        out.deepest = std::min(out.deepest, world[c.bone_of[foot]](1, 3) - c.ankle_floor);
    }
  }
  out.skating_cm_s = MeasureToeSkating(toes, clip.fps).mean;
  return out;
}

namespace {

// Appends bytes to buffer 0 at a 4-byte boundary; returns their offset.
size_t Append(tinygltf::Model* m, const void* data, size_t n) {
  std::vector<unsigned char>& b = m->buffers[0].data;
  while (b.size() % 4 != 0) b.push_back(0);
  const size_t at = b.size();
  b.insert(b.end(), static_cast<const unsigned char*>(data),
           static_cast<const unsigned char*>(data) + n);
  return at;
}

int AddView(tinygltf::Model* m, size_t offset, size_t length) {
  tinygltf::BufferView v;
  v.buffer = 0;
  v.byteOffset = offset;
  v.byteLength = length;
  m->bufferViews.push_back(v);
  return static_cast<int>(m->bufferViews.size()) - 1;
}

int AddFloats(tinygltf::Model* m, const std::vector<float>& values, int type, int components,
              bool min_max) {
  const size_t at = Append(m, values.data(), values.size() * sizeof(float));
  tinygltf::Accessor a;
  a.bufferView = AddView(m, at, values.size() * sizeof(float));
  a.componentType = TINYGLTF_COMPONENT_TYPE_FLOAT;
  a.type = type;
  a.count = values.size() / components;
  if (min_max) {
    a.minValues.assign(components, 1e300);
    a.maxValues.assign(components, -1e300);
    for (size_t i = 0; i < values.size(); ++i) {
      a.minValues[i % components] = std::min<double>(a.minValues[i % components], values[i]);
      a.maxValues[i % components] = std::max<double>(a.maxValues[i % components], values[i]);
    }
  }
  m->accessors.push_back(a);
  return static_cast<int>(m->accessors.size()) - 1;
}

}  // namespace

bool ExportCharacterGltf(const Character& c, const CharacterClip& clip, const std::string& filename,
                         std::string* error) {
  if (!EndsWithNoCase(filename, ".glb") && !EndsWithNoCase(filename, ".gltf")) {
    *error = filename + ": a walk on your own character is written as .glb or .gltf";
    return false;
  }
  if (!c.gltf) {
    *error = filename + ": " + c.file + " has bones only (no meshes): write the walk as .bvh";
    return false;
  }
  if (clip.frames.size() < 2 || !(clip.fps > 0)) {
    *error = filename + ": the walk has no frames";
    return false;
  }
  tinygltf::Model m;
  if (!LoadGltf(c.file, &m, error)) return false;
  // One buffer (the .glb's BIN chunk): other buffers, and images in files beside a .gltf, move in.
  if (m.buffers.empty()) m.buffers.emplace_back();
  for (size_t b = 1; b < m.buffers.size(); ++b) {
    const size_t at = Append(&m, m.buffers[b].data.data(), m.buffers[b].data.size());
    for (tinygltf::BufferView& v : m.bufferViews) {
      if (v.buffer == static_cast<int>(b)) {
        v.buffer = 0;
        v.byteOffset += at;
      }
    }
  }
  m.buffers.resize(1);
  m.buffers[0].uri.clear();
  const std::string dir = DirOf(c.file);
  for (tinygltf::Image& img : m.images) {
    if (img.uri.empty() || img.uri.rfind("data:", 0) == 0) continue;
    std::string bytes;
    std::string uri = img.uri;
    for (size_t p; (p = uri.find("%20")) != std::string::npos;) uri.replace(p, 3, " ");
    if (!ReadFile(dir + "/" + uri, &bytes, error)) return false;
    img.bufferView = AddView(&m, Append(&m, bytes.data(), bytes.size()), bytes.size());
    if (img.mimeType.empty())
      img.mimeType = EndsWithNoCase(uri, ".png") ? "image/png" : "image/jpeg";
    img.uri.clear();
  }
  // A skinned mesh's node under another node: parent transforms do not move skinned meshes, so
  // it becomes a root of the scene (the picture is the same; the validator warns otherwise).
  for (size_t i = 0; i < m.nodes.size(); ++i) {
    if (m.nodes[i].skin < 0 || m.nodes[i].mesh < 0) continue;
    for (tinygltf::Node& p : m.nodes) {
      auto& ch = p.children;
      const auto it = std::find(ch.begin(), ch.end(), static_cast<int>(i));
      if (it == ch.end()) continue;
      ch.erase(it);
      for (tinygltf::Scene& scene : m.scenes) {
        if (std::find(scene.nodes.begin(), scene.nodes.end(), static_cast<int>(i)) ==
            scene.nodes.end())
          scene.nodes.push_back(static_cast<int>(i));
      }
    }
  }
  // The walk: a rotation channel per mapped bone, the Hips' translation.
  const int frames = static_cast<int>(clip.frames.size());
  std::vector<float> times(frames);
  for (int f = 0; f < frames; ++f) times[f] = static_cast<float>(f / clip.fps);
  for (int f = 1; f < frames; ++f)  // strictly increasing in float, as glTF wants (long walks)
    if (!(times[f] > times[f - 1])) times[f] = std::nextafter(times[f - 1], 1e30f);
  std::vector<std::vector<float>> rot(kNumJoints), hips;
  std::vector<float> hips_t;
  for (int f = 0; f < frames; ++f) {
    const BonePose& pose = clip.frames[f];
    for (int j = 0; j < kNumJoints; ++j) {
      const int b = c.bone_of[j];
      if (b < 0) continue;
      const Eigen::Quaterniond& q = pose.rotation[b];
      for (double v : {q.x(), q.y(), q.z(), q.w()}) rot[j].push_back(static_cast<float>(v));
      if (j == 0)
        for (int k = 0; k < 3; ++k) hips_t.push_back(static_cast<float>(pose.translation[b][k]));
    }
  }
  tinygltf::Animation anim;
  anim.name = "Stride walk";
  const int input = AddFloats(&m, times, TINYGLTF_TYPE_SCALAR, 1, true);
  auto channel = [&](int node, const char* path, int output) {
    tinygltf::AnimationSampler s;
    s.input = input;
    s.output = output;
    s.interpolation = "LINEAR";
    anim.samplers.push_back(s);
    tinygltf::AnimationChannel ch;
    ch.sampler = static_cast<int>(anim.samplers.size()) - 1;
    ch.target_node = node;
    ch.target_path = path;
    anim.channels.push_back(ch);
  };
  if (clip.root_bone >= 0) {  // in place: the root motion on the rig's root bone
    std::vector<float> rt, rr;
    for (const BonePose& pose : clip.frames) {
      const Eigen::Quaterniond& q = pose.rotation[clip.root_bone];
      for (double v : {q.x(), q.y(), q.z(), q.w()}) rr.push_back(static_cast<float>(v));
      for (int k = 0; k < 3; ++k)
        rt.push_back(static_cast<float>(pose.translation[clip.root_bone][k]));
    }
    const int node = c.bones[clip.root_bone].node;
    channel(node, "translation", AddFloats(&m, rt, TINYGLTF_TYPE_VEC3, 3, false));
    channel(node, "rotation", AddFloats(&m, rr, TINYGLTF_TYPE_VEC4, 4, false));
  }
  for (int j = 0; j < kNumJoints; ++j) {
    const int b = c.bone_of[j];
    if (b < 0) continue;
    channel(c.bones[b].node, "rotation", AddFloats(&m, rot[j], TINYGLTF_TYPE_VEC4, 4, false));
    if (j == 0)
      channel(c.bones[b].node, "translation", AddFloats(&m, hips_t, TINYGLTF_TYPE_VEC3, 3, false));
  }
  m.animations.push_back(anim);
  m.buffers[0].uri.clear();
  if (m.asset.generator.empty() || m.asset.generator.find("Stride") == std::string::npos)
    m.asset.generator = clip.generator + " (retargeted onto " + m.asset.generator + ")";
  return WriteGltfFile(&m, filename, error);
}

namespace {

// The uniform scale of a world matrix (the cube root of its 3x3 part's determinant's size).
double UniformScale(const Eigen::Matrix4d& m) {
  return std::cbrt(std::abs(m.block<3, 3>(0, 0).determinant()));
}

std::string BvhName(const std::string& name) {
  std::string out;
  for (char ch : name)
    out += std::isspace(static_cast<unsigned char>(ch)) || ch == '{' || ch == '}' ? '_' : ch;
  return out.empty() ? std::string("bone") : out;
}

}  // namespace

bool ExportCharacterBvh(const Character& c, const CharacterClip& clip, const std::string& filename,
                        std::string* error) {
  if (clip.frames.empty() || !(clip.fps > 0)) {
    *error = filename + ": nothing to export (no frames or no frame rate)";
    return false;
  }
  constexpr double kCm = 100.0;
  const int nb = static_cast<int>(c.bones.size());
  const int hips = c.bone_of[0];
  std::vector<std::vector<int>> children(nb);
  std::vector<char> under(nb, 0);  // the Hips and its subtree (bones are stored parents first)
  under[hips] = 1;
  for (int i = hips + 1; i < nb; ++i) {
    const int p = c.bones[i].parent;
    if (p >= 0 && under[p]) {
      under[i] = 1;
      children[p].push_back(i);
    }
  }
  // Names unique in the file.
  std::vector<std::string> names(nb);
  std::set<std::string> used;
  for (int i = 0; i < nb; ++i) {
    if (!under[i]) continue;
    std::string n = BvhName(c.bones[i].name);
    for (int k = 2; used.count(n); ++k) n = BvhName(c.bones[i].name) + "_" + std::to_string(k);
    used.insert(n);
    names[i] = n;
  }
  std::ostringstream o;
  o.setf(std::ios::fixed);
  o.precision(6);
  std::function<void(int, int)> write = [&](int b, int depth) {
    const std::string pad(2 * depth, ' ');
    const CharacterBone& bone = c.bones[b];
    Eigen::Vector3d off = Eigen::Vector3d::Zero();
    if (b != hips) off = UniformScale(c.bones[bone.parent].rest_world) * bone.translation * kCm;
    o << pad << (b == hips ? "ROOT " : "JOINT ") << names[b] << "\n" << pad << "{\n";
    o << pad << "  OFFSET " << off.x() << " " << off.y() << " " << off.z() << "\n";
    o << pad << "  CHANNELS "
      << (b == hips ? "6 Xposition Yposition Zposition Zrotation Yrotation Xrotation"
                    : "3 Zrotation Yrotation Xrotation")
      << "\n";
    for (int ch : children[b]) write(ch, depth + 1);
    if (children[b].empty()) {  // an end site along the bone's y (glTF bones' axis)
      const double len = std::max(1.0, 0.5 * off.norm());
      o << pad << "  End Site\n" << pad << "  {\n";
      o << pad << "    OFFSET 0.000000 " << len << " 0.000000\n";
      o << pad << "  }\n";
    }
    o << pad << "}\n";
  };
  o << "HIERARCHY\n";
  write(hips, 0);
  o << "MOTION\nFrames: " << clip.frames.size() << "\nFrame Time: ";
  o.precision(9);
  o << 1.0 / clip.fps << "\n";
  o.precision(6);
  std::vector<Eigen::Vector3d> prev(nb, Eigen::Vector3d::Zero());
  std::vector<Eigen::Matrix4d> world;
  std::vector<int> order;  // depth first, as the hierarchy lists them
  std::function<void(int)> list = [&](int b) {
    order.push_back(b);
    for (int ch : children[b]) list(ch);
  };
  list(hips);
  for (const BonePose& pose : clip.frames) {
    CharacterWorld(c, pose, &world);
    const Eigen::Vector3d r = world[hips].block<3, 1>(0, 3) * kCm;
    o << r.x() << " " << r.y() << " " << r.z();
    for (int b : order) {
      const Eigen::Quaterniond q = b == hips ? RotationOf(world[hips]) : pose.rotation[b];
      prev[b] = EulerZyx(q, prev[b]);
      o << " " << prev[b].z() << " " << prev[b].y() << " " << prev[b].x();
    }
    o << "\n";
  }
  return WriteFileAtomic(filename, o.str(), error);
}

namespace {

// Reads `components` numbers per element of accessor `index` as floats: float data, or integers
// (normalized to 0..1 when the accessor says so, as weights may be). False on anything out of
// bounds or of a kind this does not read.
bool ReadAccessor(const tinygltf::Model& m, int index, int components, bool allow_integers,
                  std::vector<float>* out, std::string* why) {
  if (index < 0 || index >= static_cast<int>(m.accessors.size())) {
    *why = "accessor " + std::to_string(index) + " does not exist";
    return false;
  }
  const tinygltf::Accessor& a = m.accessors[index];
  if (a.sparse.isSparse) {
    *why = "sparse accessors are not read";
    return false;
  }
  if (tinygltf::GetNumComponentsInType(a.type) != components) {
    *why = "accessor " + std::to_string(index) + " has the wrong type";
    return false;
  }
  if (a.bufferView < 0 || a.bufferView >= static_cast<int>(m.bufferViews.size())) {
    *why = "accessor " + std::to_string(index) + " has no buffer view";
    return false;
  }
  const tinygltf::BufferView& v = m.bufferViews[a.bufferView];
  if (v.buffer < 0 || v.buffer >= static_cast<int>(m.buffers.size())) {
    *why = "buffer view " + std::to_string(a.bufferView) + " has no buffer";
    return false;
  }
  const std::vector<unsigned char>& data = m.buffers[v.buffer].data;
  const int size = tinygltf::GetComponentSizeInBytes(static_cast<uint32_t>(a.componentType));
  if (size <= 0 || (a.componentType != TINYGLTF_COMPONENT_TYPE_FLOAT && !allow_integers)) {
    *why = "accessor " + std::to_string(index) + " is not float data";
    return false;
  }
  const size_t element = static_cast<size_t>(size) * components;
  const size_t stride = v.byteStride > 0 ? v.byteStride : element;
  const size_t count = a.count;
  const size_t start = v.byteOffset + a.byteOffset;
  // The view inside its buffer, and the last element inside the view (no sums that overflow).
  const bool view_ok = v.byteLength <= data.size() && v.byteOffset <= data.size() - v.byteLength;
  const bool elements_ok =
      count == 0 || (stride >= element && a.byteOffset <= v.byteLength &&
                     element <= v.byteLength - a.byteOffset &&
                     count - 1 <= (v.byteLength - a.byteOffset - element) / stride);
  if (!view_ok || !elements_ok) {
    *why = "accessor " + std::to_string(index) + " reaches past its buffer";
    return false;
  }
  out->resize(count * components);
  for (size_t i = 0; i < count; ++i) {
    const unsigned char* e = data.data() + start + i * stride;
    for (int k = 0; k < components; ++k) {
      const unsigned char* c = e + static_cast<size_t>(k) * size;
      float x = 0.0f;
      switch (a.componentType) {
        case TINYGLTF_COMPONENT_TYPE_FLOAT:
          std::memcpy(&x, c, 4);
          break;
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
          x = a.normalized ? c[0] / 255.0f : c[0];
          break;
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: {
          uint16_t u;
          std::memcpy(&u, c, 2);
          x = a.normalized ? u / 65535.0f : u;
          break;
        }
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: {
          uint32_t u;
          std::memcpy(&u, c, 4);
          x = static_cast<float>(u);
          break;
        }
        default:
          *why = "accessor " + std::to_string(index) + " has a component type this does not read";
          return false;
      }
      (*out)[i * components + k] = x;
    }
  }
  return true;
}

}  // namespace

bool LoadCharacterMesh(const Character& c, CharacterMesh* out, std::string* error) {
  std::string bytes;
  if (!ReadFile(c.file, &bytes, error)) return false;
  return ParseCharacterMesh(bytes, DirOf(c.file), c, out, error);
}

bool ParseCharacterMesh(const std::string& bytes, const std::string& base_dir, const Character& c,
                        CharacterMesh* out, std::string* error) {
  tinygltf::Model m;
  if (!ParseGltf(bytes, c.file, base_dir, &m, error)) return false;
  if (m.skins.empty()) {
    *error = c.file + ": no skin";
    return false;
  }
  CharacterMesh mesh;
  std::map<int, int> bone_of_node;
  for (size_t b = 0; b < c.bones.size(); ++b) bone_of_node[c.bones[b].node] = static_cast<int>(b);
  const tinygltf::Skin& skin = m.skins[0];
  for (int node : skin.joints) {
    const auto it = bone_of_node.find(node);
    if (it == bone_of_node.end()) {
      *error = c.file + ": skin 0 names node " + std::to_string(node) + ", not one of the rig's";
      return false;
    }
    mesh.skin_bones.push_back(it->second);
  }
  const size_t joints = mesh.skin_bones.size();
  mesh.inverse_bind.assign(joints, Eigen::Matrix4f::Identity());
  std::string why;
  if (skin.inverseBindMatrices >= 0) {
    std::vector<float> ibm;
    if (!ReadAccessor(m, skin.inverseBindMatrices, 16, false, &ibm, &why) ||
        ibm.size() < 16 * joints) {
      *error = c.file +
               ": skin 0's inverse bind matrices: " + (why.empty() ? "fewer than its joints" : why);
      return false;
    }
    for (size_t j = 0; j < joints; ++j)
      for (int k = 0; k < 16; ++k) mesh.inverse_bind[j](k % 4, k / 4) = ibm[16 * j + k];
  }
  SkinnedMesh& g = mesh.geometry;
  int other_skins = 0, skipped = 0, material = -1;
  for (const tinygltf::Node& node : m.nodes) {
    if (node.mesh < 0 || node.mesh >= static_cast<int>(m.meshes.size())) continue;
    if (node.skin != 0) {
      ++other_skins;
      continue;
    }
    for (const tinygltf::Primitive& p : m.meshes[node.mesh].primitives) {
      const auto pos = p.attributes.find("POSITION");
      const auto jnt = p.attributes.find("JOINTS_0");
      const auto wgt = p.attributes.find("WEIGHTS_0");
      if (p.mode != TINYGLTF_MODE_TRIANGLES || pos == p.attributes.end() ||
          jnt == p.attributes.end() || wgt == p.attributes.end()) {
        ++skipped;
        continue;
      }
      std::vector<float> P, N, J, W, I;
      if (!ReadAccessor(m, pos->second, 3, false, &P, &why) ||
          !ReadAccessor(m, jnt->second, 4, true, &J, &why) ||
          !ReadAccessor(m, wgt->second, 4, true, &W, &why)) {
        *error = c.file + ": mesh '" + m.meshes[node.mesh].name + "': " + why;
        return false;
      }
      const size_t n = P.size() / 3;
      if (J.size() / 4 != n || W.size() / 4 != n) {
        *error = c.file + ": mesh '" + m.meshes[node.mesh].name +
                 "': POSITION, JOINTS_0 and WEIGHTS_0 differ in length";
        return false;
      }
      const auto nrm = p.attributes.find("NORMAL");
      if (nrm != p.attributes.end() &&
          (!ReadAccessor(m, nrm->second, 3, false, &N, &why) || N.size() != P.size()))
        N.clear();
      if (p.indices >= 0) {
        if (!ReadAccessor(m, p.indices, 1, true, &I, &why)) {
          *error = c.file + ": mesh '" + m.meshes[node.mesh].name + "' indices: " + why;
          return false;
        }
      } else {
        I.resize(n);
        for (size_t i = 0; i < n; ++i) I[i] = static_cast<float>(i);
      }
      if (g.positions.size() + n > 0xFFFFFFFFu) {
        *error = c.file + ": more vertices than one mesh can hold";
        return false;
      }
      const uint32_t base = static_cast<uint32_t>(g.positions.size());
      for (size_t i = 0; i < n; ++i) {
        g.positions.emplace_back(P[3 * i], P[3 * i + 1], P[3 * i + 2]);
        g.normals.push_back(N.empty() ? Eigen::Vector3f::Zero()
                                      : Eigen::Vector3f(N[3 * i], N[3 * i + 1], N[3 * i + 2]));
        std::array<uint16_t, 4> j{};
        Eigen::Vector4f w;
        for (int k = 0; k < 4; ++k) {
          const float jk = J[4 * i + k];
          const bool valid = jk >= 0 && jk < static_cast<float>(joints);
          j[k] = valid ? static_cast<uint16_t>(jk) : 0;
          w[k] = valid && std::isfinite(W[4 * i + k]) ? std::max(0.0f, W[4 * i + k]) : 0.0f;
        }
        const float sum = w.sum();
        w = sum > 0 ? Eigen::Vector4f(w / sum) : Eigen::Vector4f(1, 0, 0, 0);
        g.joints.push_back(j);
        g.weights.push_back(w);
      }
      for (size_t t = 0; t + 2 < I.size(); t += 3) {
        bool ok = true;
        for (int k = 0; k < 3; ++k) ok = ok && I[t + k] >= 0 && I[t + k] < static_cast<float>(n);
        if (!ok) continue;
        for (int k = 0; k < 3; ++k) g.indices.push_back(base + static_cast<uint32_t>(I[t + k]));
      }
      if (N.empty()) {  // normals from the faces, where the file has none
        for (size_t t = 0; t + 2 < I.size(); t += 3) {
          const uint32_t a = base + static_cast<uint32_t>(I[t]),
                         b = base + static_cast<uint32_t>(I[t + 1]),
                         d = base + static_cast<uint32_t>(I[t + 2]);
          if (a >= g.positions.size() || b >= g.positions.size() || d >= g.positions.size())
            continue;
          const Eigen::Vector3f f =
              (g.positions[b] - g.positions[a]).cross(g.positions[d] - g.positions[a]);
          for (uint32_t v : {a, b, d}) g.normals[v] += f;
        }
        for (size_t v = base; v < g.positions.size(); ++v) {
          const float len = g.normals[v].norm();
          g.normals[v] = len > 0 ? Eigen::Vector3f(g.normals[v] / len) : Eigen::Vector3f::UnitY();
        }
      }
      if (material < 0) material = p.material;
    }
  }
  if (g.indices.empty()) {
    *error = c.file + ": no skinned triangles bound to skin 0 to draw";
    return false;
  }
  if (material >= 0 && material < static_cast<int>(m.materials.size())) {
    const std::vector<double>& f = m.materials[material].pbrMetallicRoughness.baseColorFactor;
    if (f.size() >= 3) mesh.color = Eigen::Vector3f(f[0], f[1], f[2]).cwiseMax(0.0f).cwiseMin(1.0f);
  }
  if (!m.textures.empty())
    mesh.notes.push_back("textures are not drawn in the viewer (exports keep them)");
  if (other_skins > 0)
    mesh.notes.push_back(std::to_string(other_skins) + " mesh(es) of other skins are not drawn");
  if (skipped > 0)
    mesh.notes.push_back(std::to_string(skipped) +
                         " primitive(s) without triangles or skin weights are not drawn");
  *out = std::move(mesh);
  return true;
}

void CharacterSkinning(const CharacterMesh& mesh, const std::vector<Eigen::Matrix4d>& world,
                       std::vector<Eigen::Matrix4f>* out) {
  out->resize(mesh.skin_bones.size());
  for (size_t j = 0; j < mesh.skin_bones.size(); ++j)
    (*out)[j] = world[mesh.skin_bones[j]].cast<float>() * mesh.inverse_bind[j];
}

}  // namespace stride

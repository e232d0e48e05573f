#include "stride/ident/clip.h"

#include <cmath>
#include <filesystem>
#include <sstream>

#include "stride/engine/atomic_file.h"
#include "stride/engine/exp_map.h"
#include "stride/engine/message_text.h"

namespace stride {

namespace {

// Rotation and translation of one source joint at one frame.
Eigen::Quaterniond JointRotation(const RawBvhJoint& j,
                                 const Eigen::Ref<const Eigen::RowVectorXd>& row) {
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
  for (size_t c = 0; c < j.channels.size(); ++c) {
    const BvhChannel ch = j.channels[c];
    if (ch < BvhChannel::kXrotation) continue;
    Eigen::Vector3d axis = Eigen::Vector3d::Zero();
    axis[static_cast<int>(ch) - static_cast<int>(BvhChannel::kXrotation)] = 1.0;
    q = q * Eigen::Quaterniond(Eigen::AngleAxisd(row[j.first_channel + c] * M_PI / 180.0, axis));
  }
  return q;
}

Eigen::Vector3d JointTranslation(const RawBvhJoint& j,
                                 const Eigen::Ref<const Eigen::RowVectorXd>& row) {
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  for (size_t c = 0; c < j.channels.size(); ++c) {
    const BvhChannel ch = j.channels[c];
    if (ch < BvhChannel::kXrotation) t[static_cast<int>(ch)] = row[j.first_channel + c];
  }
  return t;
}

bool IsTPoseRow(const RawBvh& bvh, const Eigen::Ref<const Eigen::RowVectorXd>& row) {
  // The converter's T-pose has every rotation a whole number of degrees, most of them zero.
  int nonzero = 0;
  for (const RawBvhJoint& j : bvh.joints) {
    for (size_t c = 0; c < j.channels.size(); ++c) {
      if (j.channels[c] < BvhChannel::kXrotation) continue;
      const double v = row[j.first_channel + c];
      if (std::abs(v - std::round(v)) > 1e-9) return false;
      if (v != 0.0) ++nonzero;
    }
  }
  return nonzero * 4 < bvh.channel_count();
}

bool IsZeroRow(const Eigen::Ref<const Eigen::RowVectorXd>& row) {
  return row.cwiseAbs().maxCoeff() == 0.0;
}

}  // namespace

std::string CleanReport::Describe() const {
  std::ostringstream s;
  s << tpose_frames << " T-pose frame(s), " << zero_frames << " all-zero frame(s) removed";
  return s.str();
}

bool ClipFromBvh(const RawBvh& bvh, const JointMap& map, double unit_scale,
                 const std::string& source, Clip* out, std::string* error) {
  auto fail = [&](const std::string& what) {
    if (error) *error = source + ": " + what;
    return false;
  };
  if (!bvh.Validate()) return fail("inconsistent BVH data");
  // Source joint of each Stride joint, and its chain of pass-through ancestors.
  std::array<int, kNumJoints> src{};
  std::array<std::vector<int>, kNumJoints> folded;  // pass-through joints, top-down
  for (int j = 0; j < kNumJoints; ++j) {
    const auto it = map.source_of.find(kJointNames[j]);
    src[j] = it == map.source_of.end() ? -1 : bvh.Find(it->second);
    if (src[j] < 0) {
      return fail("joint '" +
                  (it == map.source_of.end() ? std::string(kJointNames[j]) : it->second) +
                  "' (Stride " + kJointNames[j] + ") is missing from the hierarchy");
    }
  }
  if (bvh.joints[src[0]].parent != -1) return fail("the pelvis joint must be the root");
  for (int j = 1; j < kNumJoints; ++j) {
    // Walk up from the source joint to the source of the Stride parent.
    const int target = src[kJointParents[j]];
    int a = bvh.joints[src[j]].parent;
    std::vector<int> chain;
    while (a >= 0 && a != target) {
      for (int k = 0; k < kNumJoints; ++k) {
        if (src[k] == a) {
          return fail("joint '" + bvh.joints[src[j]].name + "' hangs below '" + bvh.joints[a].name +
                      "', expected it below '" + bvh.joints[target].name + "'");
        }
      }
      chain.insert(chain.begin(), a);
      a = bvh.joints[a].parent;
    }
    if (a != target) {
      return fail("joint '" + bvh.joints[src[j]].name + "' is not a descendant of '" +
                  bvh.joints[target].name + "'");
    }
    folded[j] = chain;
  }
  // Skeleton: offsets of folded joints are added to the child's (exact for zero offsets).
  Clip clip;
  for (int j = 0; j < kNumJoints; ++j) {
    Eigen::Vector3d off = j == 0 ? Eigen::Vector3d::Zero() : bvh.joints[src[j]].offset;
    for (int f : folded[j]) off += bvh.joints[f].offset;
    clip.skeleton.offsets[j] = off * unit_scale;
    const RawBvhJoint& sj = bvh.joints[src[j]];
    Eigen::Vector3d end = Eigen::Vector3d::Zero();
    if (sj.has_end_site) {
      end = sj.end_offset;
    } else {
      // Tip of a joint whose children were dropped (hands): the first child's offset.
      for (const RawBvhJoint& c : bvh.joints) {
        if (c.parent == src[j]) {
          end = c.offset;
          break;
        }
      }
    }
    clip.skeleton.end_offsets[j] = end * unit_scale;
  }
  // Artefact frames at the start and the end.
  int first = 0, last = bvh.frame_count() - 1;
  auto classify = [&](int f, bool count) {
    const auto row = bvh.motion.row(f);
    if (IsZeroRow(row)) {
      if (count) ++clip.report.zero_frames;
      return true;
    }
    if (IsTPoseRow(bvh, row)) {
      if (count) ++clip.report.tpose_frames;
      return true;
    }
    return false;
  };
  while (first <= last && classify(first, true)) ++first;
  while (last >= first && classify(last, true)) --last;
  if (last - first + 1 < 2) return fail("no motion frames left after removing T-pose/zero frames");
  clip.report.first_frame = first;
  clip.frame_time = bvh.frame_time;
  // Poses: local rotations (folded through pass-through joints) and the root position.
  clip.frames.resize(last - first + 1);
  for (int f = first; f <= last; ++f) {
    const auto row = bvh.motion.row(f);
    Pose& pose = clip.frames[f - first];
    for (int j = 0; j < kNumJoints; ++j) {
      Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
      for (int k : folded[j]) q = q * JointRotation(bvh.joints[k], row);
      pose.local[j] = (q * JointRotation(bvh.joints[src[j]], row)).normalized();
    }
    pose.root =
        (bvh.joints[src[0]].offset + JointTranslation(bvh.joints[src[0]], row)) * unit_scale;
  }
  *out = std::move(clip);
  return true;
}

double DetectUnitScale(const RawBvh& bvh, const JointMap& map, double preferred) {
  double leg = 0.0;
  for (const char* name : {"LeftLeg", "LeftFoot"}) {
    const auto it = map.source_of.find(name);
    const int j = it != map.source_of.end() ? bvh.Find(it->second) : -1;
    if (j < 0) return preferred;
    leg += bvh.joints[j].offset.norm();
  }
  for (const double s : {preferred, 0.01, 1.0, 0.0254, 0.001}) {
    if (leg * s >= 0.5 && leg * s <= 1.3) return s;
  }
  return preferred;
}

Clip MirrorClip(const Clip& clip) {
  // M R M for the reflection M = diag(-1, 1, 1): the axis' x kept, y and z negated, same angle.
  const auto reflect_rotation = [](const Eigen::Quaterniond& q) {
    return Eigen::Quaterniond(q.w(), q.x(), -q.y(), -q.z());
  };
  Clip out = clip;
  out.name = clip.name + kMirrorSuffix;
  out.skeleton = MirrorSkeleton(clip.skeleton);
  for (size_t f = 0; f < clip.frames.size(); ++f) {
    const Pose& in = clip.frames[f];
    Pose& p = out.frames[f];
    for (int j = 0; j < kNumJoints; ++j) p.local[j] = reflect_rotation(in.local[MirrorJoint(j)]);
    p.root = Eigen::Vector3d(-in.root.x(), in.root.y(), in.root.z());
  }
  return out;
}

bool IsMirroredClip(const std::string& name) {
  const std::string tag = kMirrorSuffix;
  return name.size() > tag.size() && name.compare(name.size() - tag.size(), tag.size(), tag) == 0;
}

bool LoadClip(const std::string& path, const JointMap& map, double unit_scale, Clip* out,
              std::string* error) {
  RawBvh bvh;
  if (!LoadBvh(path, &bvh, error)) return false;
  if (!(unit_scale > 0)) unit_scale = DetectUnitScale(bvh, map, kCmuUnitScale);
  Clip clip;
  if (!ClipFromBvh(bvh, map, unit_scale, path, &clip, error)) return false;
  clip.unit_scale = unit_scale;
  // Name: file stem; subject: the part before the first '_'.
  const std::string stem = std::filesystem::path(path).stem().string();
  clip.name = stem;
  clip.subject = stem.substr(0, stem.find('_'));
  *out = std::move(clip);
  return true;
}

std::vector<CharacterBone> BvhBones(const RawBvh& bvh) {
  std::vector<CharacterBone> bones;
  for (const RawBvhJoint& j : bvh.joints) {
    CharacterBone b;
    b.name = j.name;
    b.parent = j.parent;
    b.translation = j.offset;
    bones.push_back(b);
  }
  return bones;
}

bool LoadBvhCharacter(const std::string& path, const WalkBody& body, const JointMap* map,
                      double unit_scale, Character* out, std::string* error) {
  RawBvh bvh;
  if (!LoadBvh(path, &bvh, error)) return false;
  return CharacterFromBones(path, BvhBones(bvh), unit_scale, body, map, out, error);
}

}  // namespace stride

// A motion clip mapped onto Stride's 23-joint skeleton: per frame, the local rotation of every
// joint and the pelvis position in metres, plus the clip's own bone offsets and a report of the
// artefact frames that were removed.
#ifndef STRIDE_IDENT_CLIP_H_
#define STRIDE_IDENT_CLIP_H_

#include <map>
#include <string>
#include <vector>

#include "stride/engine/character.h"
#include "stride/engine/joint_map.h"
#include "stride/engine/skeleton.h"
#include "stride/ident/bvh_import.h"

namespace stride {

// What cleaning removed.
struct CleanReport {
  int tpose_frames = 0;  // converter T-pose frames (all rotations whole degrees)
  int zero_frames = 0;   // all-zero frames
  int first_frame = 0;   // first kept frame of the file
  std::string Describe() const;
};

struct Clip {
  std::string name;       // file stem, e.g. 07_01
  std::string subject;    // prefix before '_', e.g. 07
  double frame_time = 0;  // seconds
  Skeleton skeleton;      // metres
  std::vector<Pose> frames;
  CleanReport report;
  double unit_scale = 0.0;  // metres per file unit, as read
  double duration() const { return frame_time * static_cast<double>(frames.size()); }
};

// Maps a parsed BVH onto the 23 joints: pass-through joints between two mapped joints (CMU's
// LHipJoint/RHipJoint) are folded into their child (rotations multiplied, offsets added), joints
// with no mapped descendant (fingers, thumbs) are dropped. Artefact frames at either end (T-pose,
// all-zero) are removed and reported. `unit_scale` converts file units to metres. Returns false
// with an error naming `source` when a mapped joint is missing or the hierarchy does not match.
bool ClipFromBvh(const RawBvh& bvh, const JointMap& map, double unit_scale,
                 const std::string& source, Clip* out, std::string* error);

// Loads a BVH file and maps it (name and subject from the file name).
// CMU's unit: metres per BVH length unit (1/0.45 inch), as ModelOptions::unit_scale.
inline constexpr double kCmuUnitScale = 0.056444;

// Metres per unit of a BVH whose unit is not known, from its skeleton: `preferred` when it makes a
// human leg (thigh + shank between 0.5 and 1.3 m), otherwise the first of centimetres, metres,
// inches and millimetres that does; `preferred` when none does (or the legs are not found).
double DetectUnitScale(const RawBvh& bvh, const JointMap& map, double preferred);

// `unit_scale` 0: detected (DetectUnitScale with CMU's unit preferred).
bool LoadClip(const std::string& path, const JointMap& map, double unit_scale, Clip* out,
              std::string* error);

// The clip mirrored left to right in the world plane x = 0: left and right joints swap, each local
// rotation R becomes M R M with M = diag(-1, 1, 1), the pelvis position and every bone offset are
// reflected. The result is the walk a walker mirrored in that plane would make (forward kinematics
// of the mirror equals the mirror of forward kinematics, joint for joint). The name gets
// kMirrorSuffix.
inline constexpr char kMirrorSuffix[] = "~mirror";
Clip MirrorClip(const Clip& clip);
// True for a clip name MirrorClip made.
bool IsMirroredClip(const std::string& name);

// A BVH file's skeleton as a character to retarget onto (the walk exported as BVH in that
// skeleton): its joints as bones at their rest offsets; `unit_scale` metres per unit, 0 to read it
// off the legs. Errors name the file (and line, for a file that does not parse).
// A BVH's joints as a character's bones (names, parents, rest offsets in file units).
std::vector<CharacterBone> BvhBones(const RawBvh& bvh);
bool LoadBvhCharacter(const std::string& path, const WalkBody& body, const JointMap* map,
                      double unit_scale, Character* out, std::string* error);

}  // namespace stride

#endif  // STRIDE_IDENT_CLIP_H_

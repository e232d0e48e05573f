// Leaving Stride: a walk sampled at an export rate, written as glTF 2.0 (.glb, or .gltf + .bin)
// with the skinned mannequin, or as BVH with the 23 CMU joints in centimetres. Writes are atomic:
// a failed export leaves no partial file.
#ifndef STRIDE_ENGINE_WALK_EXPORT_H_
#define STRIDE_ENGINE_WALK_EXPORT_H_

#include <Eigen/Core>
#include <string>
#include <vector>

#include "stride/engine/mannequin.h"
#include "stride/engine/skeleton.h"
#include "stride/engine/synthesizer.h"
#include "stride/engine/walk_model.h"

namespace stride {

// What is exported: poses at a fixed rate.
struct AnimationClip {
  Skeleton skeleton;
  double fps = 30.0;
  std::vector<Pose> frames;
  // In-place: root motion (the main path's point and heading) on a separate "Root" joint above
  // the Hips, and the Hips expressed relative to it. Empty when not in place.
  std::vector<Eigen::Vector3d> root_position;
  std::vector<double> root_heading;
  std::vector<Eigen::Vector3d> path;  // the walked path on the ground, for a line primitive
  std::string generator = "Stride";
  // A loop (CycleClip): the last frame is the first one, moved on by the loop's advance.
  bool loop = false;
  bool in_place() const { return !root_position.empty(); }
  double duration() const { return frames.size() > 1 ? (frames.size() - 1) / fps : 0.0; }
};

// Euler angles (degrees, x y z) with R = Rz(z) Ry(y) Rx(x), as BVH's "Zrotation Yrotation
// Xrotation" channels read them: of the two solutions, the one nearest `prev` (unwrapped by 360s).
Eigen::Vector3d EulerZyx(const Eigen::Quaterniond& q, const Eigen::Vector3d& prev);

// Samples `walk` at `fps` over its whole duration (foot locking as the walk says).
bool SampleWalk(const Walk& walk, double fps, bool in_place, AnimationClip* clip,
                std::string* error);

// `strides` strides of steady walking at `speed` on a straight line as a seamless loop: the last
// frame repeats the first (joint rotations and the pelvis relative to the root motion). The time
// step is adjusted (by less than half a frame over the loop) so that the loop is a whole number
// of frames. `seam_deg` (optional) gets the largest joint-rotation difference between the first
// frame and the frame one loop later before the two are made equal.
bool CycleClip(const WalkModel& model, double speed, int strides, double fps, bool foot_lock,
               bool in_place, AnimationClip* clip, std::string* error, double* seam_deg = nullptr);

// Writes glTF 2.0: binary when `filename` ends in .glb, else JSON .gltf with a .bin beside it.
bool ExportGltf(const AnimationClip& clip, const SkinnedMesh& mesh, const std::string& filename,
                std::string* error);

// BVH text of a clip: CMU joint names and hierarchy, offsets in centimetres, ZYX rotations.
std::string BvhText(const AnimationClip& clip);
bool ExportBvh(const AnimationClip& clip, const std::string& filename, std::string* error);

}  // namespace stride

#endif  // STRIDE_ENGINE_WALK_EXPORT_H_

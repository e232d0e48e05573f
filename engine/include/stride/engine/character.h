// A rigged humanoid of the user's (a .glb/.gltf with a skin) and the retargeting of Stride's walk
// onto it. The bone map is resolved once when the rig loads (Stride joint -> bone, with a rest-pose
// correction per joint); each frame is then a loop over that table:
//   world rotation of bone b = (Stride joint's world rotation) * C_j * (bone's rest world
//   rotation),
// where C_j turns the bone's rest direction (towards the next mapped bone of its chain) onto the
// mannequin's, so that T- and A-poses, bone rolls and axis conventions all line up; the Hips align
// a frame (up and left), not just a direction. Unmapped bones (fingers, twist and helper bones)
// keep their rest pose relative to their parent. The root motion scales with the leg length.
#ifndef STRIDE_ENGINE_CHARACTER_H_
#define STRIDE_ENGINE_CHARACTER_H_

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <string>
#include <vector>

#include "stride/engine/joint_map.h"
#include "stride/engine/mannequin.h"
#include "stride/engine/skeleton.h"

namespace stride {

struct AnimationClip;
struct WalkModel;

// One node of the rig: a skin joint or one of their ancestors, with its rest transform.
struct CharacterBone {
  std::string name;
  int node = -1;       // glTF node index
  int parent = -1;     // index in Character::bones, -1 for a root
  bool joint = false;  // a joint of the skin
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();
  Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();
  Eigen::Vector3d scale = Eigen::Vector3d::Ones();
  Eigen::Matrix4d rest_world = Eigen::Matrix4d::Identity();
  Eigen::Quaterniond rest_world_rotation = Eigen::Quaterniond::Identity();  // scale removed
};

struct Character {
  std::string file;
  std::vector<CharacterBone> bones;     // parents before children
  std::string scheme;                   // the naming scheme the bones were matched by
  std::array<int, kNumJoints> bone_of;  // Stride joint -> index in bones, -1: not in the rig
  std::vector<int> joint_of;            // index in bones -> Stride joint, -1: not mapped
  std::array<Eigen::Quaterniond, kNumJoints> correction;  // C_j (world frame)
  double scale = 1.0;             // the rig's leg length over the mannequin's
  double toe_floor = 0.0;         // height of the rig's toe (or foot) bone above its soles at rest
  double ankle_floor = 0.0;       // the same for the foot (ankle) bone: its floor at heel strike
  double stride_toe_floor = 0.0;  // the mannequin's, for the walk
  // Hips over the toes at rest (metres): the mannequin's, the rig's.
  double stride_hips_over_toes = 0.0, rig_hips_over_toes = 0.0;
  // Each foot's pitch (ankle to toe, radians; left, right) when flat: the mannequin's (NaN when
  // its rest pose stood in), the rig's (its rest pose).
  std::array<double, 2> stride_flat_foot_pitch{}, rig_flat_foot_pitch{};
  bool gltf = true;  // read from glTF (meshes to export); false: bones only (BVH export only)
  std::vector<std::string> notes;  // what the file holds that retargeting leaves as it is
  int meshes = 0, materials = 0, images = 0;
  int mapped() const;
};

// The body a rig is mapped from: the walk's skeleton, its planted toe height (Walk::toe_floor)
// and the pitch of each foot (ankle to toe, radians above the horizontal; left, right) when it is
// flat on the floor. The rig's feet are flat in its rest pose, so that pitch on the mannequin is
// its rest pitch on the rig. NaN: the mannequin's rest pose is taken as flat.
struct WalkBody {
  Skeleton skeleton;
  double toe_floor = 0.03;
  std::array<double, 2> flat_foot_pitch;
  WalkBody();
};
// The body of a model's walks: its skeleton and planted toe height, and each foot's median pitch
// while it is planted in a reference walk (the line preset at 1.3 m/s), where the sole is flat.
WalkBody WalkBodyOf(const WalkModel& model);

// Loads a rig and maps it onto `body`: the bone map by `map` when given (its names looked up
// among the nodes), otherwise by the naming schemes people have (Mixamo with or without
// "mixamorig:", Blender's Rigify/metarig with or without "DEF-", Unreal's mannequin, CMU).
// A file that is not a humanoid says which required bones it could not find.
bool LoadCharacter(const std::string& file, const WalkBody& body, const JointMap* map,
                   Character* out, std::string* error);

// The same from bytes already read (`file` names them; external buffers and images are looked up
// in base_dir).
bool ParseCharacter(const std::string& bytes, const std::string& file, const std::string& base_dir,
                    const WalkBody& body, const JointMap* map, Character* out, std::string* error);

// A rig given as bones only (a BVH's skeleton, say: names, parents first, rest translations and
// rotations; `joint` and the rest matrices are filled here), mapped as a glTF rig is. `unit`:
// metres per unit of the translations, 0 to read it off the legs (metres, centimetres, CMU's
// unit, inches or millimetres: the first that makes a human leg). No meshes: the toe bones stand
// on the ground; such a character is exported as BVH only.
bool CharacterFromBones(const std::string& file, std::vector<CharacterBone> bones, double unit,
                        const WalkBody& body, const JointMap* map, Character* out,
                        std::string* error);

// Local transforms of every bone for one Stride pose (root position in metres on the mannequin).
struct BonePose {
  std::vector<Eigen::Vector3d> translation;
  std::vector<Eigen::Quaterniond> rotation;
  std::vector<Eigen::Vector3d> scale;
};
void RetargetPose(const Character& character, const Skeleton& skeleton, const Pose& pose,
                  BonePose* out);
// World matrices of every bone of a retargeted pose.
void CharacterWorld(const Character& character, const BonePose& pose,
                    std::vector<Eigen::Matrix4d>* world);

// A clip retargeted onto the rig frame by frame, then the rig's own feet planted: contacts are
// detected on the rig's toes (foot_plant.h, lengths scaled to the rig) and each plant is held by
// two-bone IK on the rig's thigh, shin and foot bones, blended in and out with the plant's
// weight; the foot keeps its world orientation. `foot_lock` false: the retargeted poses only.
struct CharacterClip {
  double fps = 30.0;
  std::vector<BonePose> frames;
  int locked_frames = 0;  // frames with at least one foot held by the rig's IK
  std::vector<std::array<double, 2>> lock_weight;  // per frame (left, right): 1 held, 0 free
  // Per frame (left, right): the foot is planted (held on a plant on the floor, not steered in
  // the air onto one or stepped from one to the next).
  std::vector<std::array<bool, 2>> planted;
  std::string generator = "Stride";
  // In place (the clip was sampled in place): the root motion (the path's point, scaled to the
  // rig, and heading) is on `root_bone`, the topmost skin joint above the hips (a game rig's
  // "root"), and the rig moves as it walks; a rig without one walks on the spot (root_bone -1).
  bool in_place = false;
  int root_bone = -1;
};
void RetargetClip(const Character& character, const AnimationClip& clip, bool foot_lock,
                  CharacterClip* out);

// Holds the rig's feet (left, right) on toe targets by its leg IK, each blended in by its weight
// (0: as posed, 1: on the target), as RetargetClip does with the plants it finds; `world`, when
// given, is the pose's CharacterWorld and is kept up to date.
void HoldRigFeet(const Character& character, const std::array<double, 2>& weight,
                 const std::array<Eigen::Vector3d, 2>& toe_target, BonePose* pose,
                 std::vector<Eigen::Matrix4d>* world = nullptr);

// The live rig's feet (the viewer's): held by its leg IK where the walk's locks hold the
// mannequin's toes, each by its lock's `weight` (Walk::SampleLocks, times any fade), on those toes
// as `walk_pose` has them (the walk's sampled pose, foot-locked: steered onto its plants already;
// steered onto the plants a second time, by the same weights, the swing knee straightened early),
// grown with the rig. `world`, when given, is the pose's CharacterWorld and is kept up to date.
void HoldRigFeetOnPose(const Character& character, const Skeleton& walk_skeleton,
                       const Pose& walk_pose, double walk_toe_floor,
                       const std::array<double, 2>& weight, BonePose* pose,
                       std::vector<Eigen::Matrix4d>* world = nullptr);

// The rig's feet over a retargeted clip: foot skating by the independent measure of
// gait_metrics.h on the rig's own toes (scaled to the reference leg), and how far the lowest toe
// or ankle goes below its floor (metres; soles on the ground at y = 0).
struct RigFeet {
  double skating_cm_s = 0.0;
  double deepest = 0.0;  // most negative height above the floor, 0 if never below
};
RigFeet MeasureRigFeet(const Character& character, const CharacterClip& clip);

// Writes the rig with the retargeted clip as an animation ("Stride walk"): every mesh, material,
// texture and node of the input is kept. .glb only. Atomic.
bool ExportCharacterGltf(const Character& character, const CharacterClip& clip,
                         const std::string& filename, std::string* error);

// The rig's skinned meshes, for drawing: every triangle primitive of the meshes bound to the
// first skin, in bind space, merged into one. `geometry.joints` index `skin_bones` (its
// `inverse_bind` is not used); skinning matrix i = world[skin_bones[i]] * inverse_bind[i].
struct CharacterMesh {
  SkinnedMesh geometry;
  std::vector<int> skin_bones;                // per skin joint: its index in Character::bones
  std::vector<Eigen::Matrix4f> inverse_bind;  // per skin joint
  Eigen::Vector3f color = Eigen::Vector3f(0.8f, 0.8f, 0.8f);  // first material's base colour
  std::vector<std::string> notes;  // what the drawing leaves out (textures, other skins, ...)
};
bool LoadCharacterMesh(const Character& character, CharacterMesh* out, std::string* error);
// The same from the rig's bytes (base_dir: where a .gltf's external files are).
bool ParseCharacterMesh(const std::string& bytes, const std::string& base_dir,
                        const Character& character, CharacterMesh* out, std::string* error);
// Skinning matrices of a retargeted pose (CharacterWorld's matrices).
void CharacterSkinning(const CharacterMesh& mesh, const std::vector<Eigen::Matrix4d>& world,
                       std::vector<Eigen::Matrix4f>* out);

// Writes the retargeted walk as BVH in the rig's own skeleton: the Hips and every bone under it,
// with the rig's bone names (blanks as '_'), offsets from its rest pose in centimetres (scales
// above and along the chain applied, as uniform scales), and its bones' own local rotations, so
// that each bone's world position is where the glTF export puts it. The Hips' channels carry its
// world transform (whatever the rig has above it: an armature's scale, a root bone). Atomic.
bool ExportCharacterBvh(const Character& character, const CharacterClip& clip,
                        const std::string& filename, std::string* error);

}  // namespace stride

#endif  // STRIDE_ENGINE_CHARACTER_H_

// Retargeting onto a rig, in process: Stride's own mannequin exported as a .glb is a rig with CMU
// names, and the same rig with shins a third longer is one whose proportions differ, so the walk's
// rotations alone leave its feet sliding and the rig's own foot plants must hold them.
#include "stride/engine/character.h"

#include <gtest/gtest.h>
#include <tiny_gltf.h>

#include <cmath>

#include "stride/engine/foot_plant.h"
#include "stride/engine/gait_metrics.h"
#include "stride/engine/mannequin.h"
#include "stride/engine/walk_export.h"
#include "test_data.h"

namespace stride {
namespace {

const WalkModel& Model() { return testing::DefaultModel(); }

std::string Temp(const std::string& name) { return ::testing::TempDir() + "/" + name; }

AnimationClip SCurveClip() { return testing::PresetClip("s-curve"); }

// The mannequin as a rig file; `shin` scales the knee-to-ankle bones.
std::string MannequinRig(const AnimationClip& clip, double shin, const std::string& name) {
  const std::string file = Temp(name);
  std::string err;
  EXPECT_TRUE(ExportGltf(clip, BuildMannequin(clip.skeleton), file, &err)) << err;
  if (shin == 1.0) return file;
  tinygltf::TinyGLTF io;
  tinygltf::Model m;
  std::string warn;
  EXPECT_TRUE(io.LoadBinaryFromFile(&m, &err, &warn, file)) << err;
  int scaled = 0;
  for (tinygltf::Node& n : m.nodes) {
    if ((n.name == "LeftFoot" || n.name == "RightFoot") && n.translation.size() == 3) {
      for (double& t : n.translation) t *= shin;
      ++scaled;
    }
  }
  EXPECT_EQ(scaled, 2);
  EXPECT_TRUE(io.WriteGltfSceneToFile(&m, file, true, true, false, true));
  return file;
}

TEST(Character, MannequinAsARigFollowsTheWalk) {
  const AnimationClip clip = SCurveClip();
  Character c;
  std::string err;
  ASSERT_TRUE(LoadCharacter(MannequinRig(clip, 1.0, "mannequin_rig.glb"), WalkBodyOf(Model()),
                            nullptr, &c, &err))
      << err;
  EXPECT_EQ(c.scheme, "CMU");
  EXPECT_EQ(c.mapped(), kNumJoints);
  EXPECT_NEAR(c.scale, 1.0, 1e-6);
  CharacterClip rig;
  RetargetClip(c, clip, false, &rig);
  ASSERT_EQ(rig.frames.size(), clip.frames.size());
  // Same skeleton: hips, knees and ankles land where the mannequin's are, up to the ground.
  std::vector<Eigen::Matrix4d> world;
  double worst = 0.0;
  for (size_t f = 0; f < clip.frames.size(); f += 7) {
    WorldPose w;
    ForwardKinematics(clip.skeleton, clip.frames[f], &w);
    CharacterWorld(c, rig.frames[f], &world);
    const double dy = world[c.bone_of[0]](1, 3) - w.position[0].y();
    for (int j : {0, 1, 2, 3, 5, 6, 7}) {
      Eigen::Vector3d d = world[c.bone_of[j]].block<3, 1>(0, 3) - w.position[j];
      d.y() -= dy;
      worst = std::max(worst, d.norm());
    }
  }
  EXPECT_LT(worst, 1e-3);
}

TEST(Character, MeshDrawsAsTheMannequins) {
  const AnimationClip clip = SCurveClip();
  Character c;
  std::string err;
  WalkBody body = WalkBodyOf(Model());
  body.flat_foot_pitch.fill(std::nan(""));  // the rig's rest feet are the mannequin's
  ASSERT_TRUE(LoadCharacter(MannequinRig(clip, 1.0, "mannequin_mesh.glb"), body, nullptr, &c, &err))
      << err;
  CharacterMesh mesh;
  ASSERT_TRUE(LoadCharacterMesh(c, &mesh, &err)) << err;
  const SkinnedMesh mannequin = BuildMannequin(clip.skeleton);
  ASSERT_EQ(mesh.geometry.vertices(), mannequin.vertices());
  ASSERT_EQ(mesh.geometry.triangles(), mannequin.triangles());
  EXPECT_EQ(mesh.skin_bones.size(), static_cast<size_t>(kNumJoints));
  // A frame of the walk skinned on the rig is the mannequin's (same skeleton), up to the ground.
  const Pose& p = clip.frames[40];
  CharacterClip rig;
  RetargetClip(c, clip, false, &rig);
  std::vector<Eigen::Matrix4d> world;
  CharacterWorld(c, rig.frames[40], &world);
  std::vector<Eigen::Matrix4f> skin;
  CharacterSkinning(mesh, world, &skin);
  WorldPose w;
  ForwardKinematics(clip.skeleton, p, &w);
  std::array<Eigen::Matrix4f, kNumJoints> ms;
  SkinningMatrices(mannequin, w, &ms);
  std::vector<Eigen::Vector3f> b(mannequin.vertices()), bn(mannequin.vertices());
  ASSERT_TRUE(SkinVertices(mannequin, ms, &b, &bn));
  const float dy = static_cast<float>(world[c.bone_of[0]](1, 3) - w.position[0].y());
  double worst = 0.0;
  for (int v = 0; v < mesh.geometry.vertices(); v += 17) {
    Eigen::Vector4f q = Eigen::Vector4f::Zero();
    for (int k = 0; k < 4; ++k)
      q += mesh.geometry.weights[v][k] *
           (skin[mesh.geometry.joints[v][k]] * mesh.geometry.positions[v].homogeneous());
    worst = std::max(worst,
                     static_cast<double>((q.head<3>() - b[v] - Eigen::Vector3f(0, dy, 0)).norm()));
  }
  EXPECT_LT(worst, 1e-4);
}

// A VRM avatar: its bones' names say nothing (J_Bip_...), its humanoid extension says which is
// which, as VRM 1.0 (VRMC_vrm) or 0.x (VRM) writes it.
std::string VrmRig(const AnimationClip& clip, bool vrm1, const std::string& name) {
  const std::string file = MannequinRig(clip, 1.0, name);
  tinygltf::TinyGLTF io;
  tinygltf::Model m;
  std::string err, warn;
  EXPECT_TRUE(io.LoadBinaryFromFile(&m, &err, &warn, file)) << err;
  const char* vrm_names[] = {
      "hips",          "leftUpperLeg",  "leftLowerLeg", "leftFoot",  "leftToes",
      "rightUpperLeg", "rightLowerLeg", "rightFoot",    "rightToes", "spine",
      "chest",         "upperChest",    "neck",         "",          "head",
      "leftShoulder",  "leftUpperArm",  "leftLowerArm", "leftHand",  "rightShoulder",
      "rightUpperArm", "rightLowerArm", "rightHand"};
  tinygltf::Value::Object by_name;
  tinygltf::Value::Array list;
  for (size_t i = 0; i < m.nodes.size(); ++i) {
    const int j = JointIndex(m.nodes[i].name);
    m.nodes[i].name = "J_Bip_" + std::to_string(i);
    if (j < 0 || *vrm_names[j] == '\0') continue;
    tinygltf::Value::Object bone;
    bone["node"] = tinygltf::Value(static_cast<int>(i));
    if (!vrm1) bone["bone"] = tinygltf::Value(std::string(vrm_names[j]));
    by_name[vrm_names[j]] = tinygltf::Value(bone);
    list.push_back(tinygltf::Value(bone));
  }
  tinygltf::Value::Object humanoid;
  humanoid["humanBones"] = vrm1 ? tinygltf::Value(by_name) : tinygltf::Value(list);
  tinygltf::Value::Object ext;
  ext["humanoid"] = tinygltf::Value(humanoid);
  const std::string ext_name = vrm1 ? "VRMC_vrm" : "VRM";
  m.extensions[ext_name] = tinygltf::Value(ext);
  m.extensionsUsed.push_back(ext_name);
  EXPECT_TRUE(io.WriteGltfSceneToFile(&m, file, true, true, false, true));
  return file;
}

TEST(Character, VrmHumanoidMapsTheBones) {
  const AnimationClip clip = SCurveClip();
  for (const bool vrm1 : {true, false}) {
    Character c;
    std::string err;
    ASSERT_TRUE(LoadCharacter(VrmRig(clip, vrm1, vrm1 ? "vrm1.glb" : "vrm0.glb"),
                              WalkBodyOf(Model()), nullptr, &c, &err))
        << err;
    EXPECT_EQ(c.scheme, "VRM humanoid");
    EXPECT_EQ(c.mapped(), kNumJoints - 1);  // VRM has no second neck bone
    for (int j = 0; j < kNumJoints; ++j) {
      if (j == 13) continue;
      ASSERT_GE(c.bone_of[j], 0) << kJointNames[j];
      EXPECT_EQ(c.bones[c.bone_of[j]].name.rfind("J_Bip_", 0), 0u);
    }
    // The same bones as by the CMU names of the plain rig: same walk.
    CharacterClip rig;
    RetargetClip(c, clip, false, &rig);
    std::vector<Eigen::Matrix4d> world;
    CharacterWorld(c, rig.frames[30], &world);
    WorldPose w;
    ForwardKinematics(clip.skeleton, clip.frames[30], &w);
    const double dy = world[c.bone_of[0]](1, 3) - w.position[0].y();
    const Eigen::Vector3d knee = world[c.bone_of[2]].block<3, 1>(0, 3) - Eigen::Vector3d(0, dy, 0);
    EXPECT_LT((knee - w.position[2]).norm(), 1e-3);
  }
}

// In place: a rig with a root bone above its hips (here the mannequin exported in place, whose
// "Root" joint carries the path) gets the root motion on it and walks the same in the world; a
// rig without one walks on the spot.
TEST(Character, InPlaceOnTheRootBoneOrOnTheSpot) {
  BezierPath path;
  ASSERT_TRUE(PathPreset("s-curve", &path));
  Walk w;
  std::string err;
  ASSERT_TRUE(SynthesizeWalk(Model(), path, SynthOptions(), &w, &err)) << err;
  AnimationClip in_place, world_clip;
  ASSERT_TRUE(SampleWalk(w, 30.0, true, &in_place, &err)) << err;
  ASSERT_TRUE(SampleWalk(w, 30.0, false, &world_clip, &err)) << err;
  const std::string with_root = Temp("rig_with_root.glb");
  ASSERT_TRUE(ExportGltf(in_place, BuildMannequin(in_place.skeleton), with_root, &err)) << err;
  for (const bool has_root : {true, false}) {
    Character c;
    ASSERT_TRUE(LoadCharacter(has_root ? with_root : MannequinRig(world_clip, 1.0, "no_root.glb"),
                              WalkBodyOf(Model()), nullptr, &c, &err))
        << err;
    CharacterClip a, b;
    RetargetClip(c, in_place, true, &a);
    RetargetClip(c, world_clip, true, &b);
    EXPECT_TRUE(a.in_place);
    EXPECT_FALSE(b.in_place);
    ASSERT_EQ(a.root_bone >= 0, has_root);
    if (has_root) {
      EXPECT_EQ(c.bones[a.root_bone].name, "Root");
    }
    std::vector<Eigen::Matrix4d> wa, wb;
    CharacterWorld(c, b.frames[0], &wb);
    const Eigen::Vector3d start = wb[c.bone_of[0]].block<3, 1>(0, 3);
    double same = 0.0, spot = 0.0, walked = 0.0;
    for (size_t f = 0; f < a.frames.size(); f += 9) {
      CharacterWorld(c, a.frames[f], &wa);
      CharacterWorld(c, b.frames[f], &wb);
      for (size_t i = 0; i < wa.size();
           ++i)  // every bone but the root bone, which carries the path
        if (static_cast<int>(i) != a.root_bone) same = std::max(same, (wa[i] - wb[i]).norm());
      const Eigen::Vector3d h = wa[c.bone_of[0]].block<3, 1>(0, 3);
      spot = std::max(spot, std::hypot(h.x(), h.z()));
      const Eigen::Vector3d g = wb[c.bone_of[0]].block<3, 1>(0, 3) - start;
      walked = std::max(walked, std::hypot(g.x(), g.z()));
    }
    if (has_root) {
      EXPECT_LT(same, 1e-9) << "the root motion on the root bone: the same walk in the world";
    } else {
      EXPECT_LT(spot, 0.3) << "on the spot";
      EXPECT_GT(walked, 3.0);
    }
  }
}

// A loop (--cycle) stays closed on the rig: its foot plants are planned across the seam.
TEST(Character, ALoopStaysClosedWithTheRigsFootPlants) {
  const AnimationClip clip = SCurveClip();
  Character c;
  std::string err;
  ASSERT_TRUE(LoadCharacter(MannequinRig(clip, 1.3, "loop_rig.glb"), WalkBodyOf(Model()), nullptr,
                            &c, &err))
      << err;
  AnimationClip loop;
  ASSERT_TRUE(CycleClip(Model(), 1.3 / c.scale, 2, 30.0, true, false, &loop, &err)) << err;
  ASSERT_TRUE(loop.loop);
  CharacterClip rig;
  RetargetClip(c, loop, true, &rig);
  EXPECT_GT(rig.locked_frames, 10);
  double seam = 0.0;
  for (size_t b = 0; b < c.bones.size(); ++b)
    seam = std::max(seam,
                    rig.frames.front().rotation[b].angularDistance(rig.frames.back().rotation[b]));
  EXPECT_LT(seam, 1e-6) << "radians, first against last frame";
}

TEST(Character, FlatFeetOfTheModelsWalk) {
  const WalkBody body = WalkBodyOf(Model());
  for (double p : body.flat_foot_pitch) {
    EXPECT_TRUE(std::isfinite(p));
    EXPECT_LT(p, 0.0);  // the toe below the ankle
    EXPECT_GT(p, -0.7);
  }
  // The feet are alike when planted (the standing pose's differ by 6.5 degrees).
  EXPECT_LT(std::abs(body.flat_foot_pitch[0] - body.flat_foot_pitch[1]), 0.09);
}

TEST(Character, RigIkPlantsTheFeetOfLongerShins) {
  const AnimationClip clip = SCurveClip();
  Character c;
  std::string err;
  // This rig's rest pose is the mannequin's, feet and all: the mannequin's rest stands for flat
  // on both (NaN pitches), so that what is measured here is the rig's foot plants alone.
  WalkBody body = WalkBodyOf(Model());
  body.flat_foot_pitch.fill(std::nan(""));
  ASSERT_TRUE(LoadCharacter(MannequinRig(clip, 1.3, "long_shins.glb"), body, nullptr, &c, &err))
      << err;
  EXPECT_GT(c.scale, 1.1);
  CharacterClip locked, free;
  RetargetClip(c, clip, true, &locked);
  RetargetClip(c, clip, false, &free);
  EXPECT_GT(locked.locked_frames, static_cast<int>(clip.frames.size()) / 2);
  EXPECT_EQ(free.locked_frames, 0);
  const RigFeet with_ik = MeasureRigFeet(c, locked), without = MeasureRigFeet(c, free);
  const double mannequin = MeasureFootSkating(clip.skeleton, clip.frames, clip.fps).mean;
  EXPECT_LT(with_ik.skating_cm_s, without.skating_cm_s)
      << "rig " << with_ik.skating_cm_s << " cm/s, without IK " << without.skating_cm_s
      << ", mannequin " << mannequin;
  // Where the rig holds a foot, its toe moves a small fraction of what it moves without the IK.
  // (Most of the measure above with the IK is the swing: on shins 1.3 times as long, the swing
  // toe passes through the measure's 2.5 cm band, and no plant is there to mend it.)
  double moved_ik = 0.0, moved_free = 0.0;
  {
    std::vector<Eigen::Matrix4d> w0, w1, f0, f1;
    for (size_t f = 1; f < clip.frames.size(); ++f) {
      CharacterWorld(c, locked.frames[f - 1], &w0);
      CharacterWorld(c, locked.frames[f], &w1);
      CharacterWorld(c, free.frames[f - 1], &f0);
      CharacterWorld(c, free.frames[f], &f1);
      for (int foot = 0; foot < 2; ++foot) {
        if (!locked.planted[f][foot] || !locked.planted[f - 1][foot]) continue;
        const int toe = c.bone_of[foot == 0 ? 4 : 8];
        const Eigen::Vector3d a = w1[toe].block<3, 1>(0, 3) - w0[toe].block<3, 1>(0, 3);
        const Eigen::Vector3d b = f1[toe].block<3, 1>(0, 3) - f0[toe].block<3, 1>(0, 3);
        moved_ik += std::hypot(a.x(), a.z());
        moved_free += std::hypot(b.x(), b.z());
      }
    }
  }
  EXPECT_LT(moved_ik, 0.05 * moved_free)
      << "held frames: " << moved_ik << " m with the IK, " << moved_free << " m without";
  // A held toe stays where it was planted (horizontally; it may roll up over the ball of the foot).
  std::vector<Eigen::Matrix4d> now, before;
  double drift = 0.0;
  int held = 0;
  for (size_t f = 1; f < clip.frames.size(); ++f) {
    for (int foot = 0; foot < 2; ++foot) {
      if (!locked.planted[f][foot] || !locked.planted[f - 1][foot]) continue;
      CharacterWorld(c, locked.frames[f], &now);
      CharacterWorld(c, locked.frames[f - 1], &before);
      const int toe = c.bone_of[foot == 0 ? 4 : 8];
      const Eigen::Vector3d d = now[toe].block<3, 1>(0, 3) - before[toe].block<3, 1>(0, 3);
      drift = std::max(drift, std::hypot(d.x(), d.z()));
      ++held;
    }
  }
  EXPECT_GT(held, 50);
  EXPECT_LT(drift, 1e-3);
  EXPECT_GT(with_ik.deepest, -0.01);
  // The IK moves only the legs: the hips and arms are the walk's.
  std::vector<Eigen::Matrix4d> a, b;
  for (size_t f = 0; f < clip.frames.size(); f += 5) {
    CharacterWorld(c, locked.frames[f], &a);
    CharacterWorld(c, free.frames[f], &b);
    for (int j : {0, 12, 18, 22})
      EXPECT_LT((a[c.bone_of[j]] - b[c.bone_of[j]]).norm(), 1e-9) << kJointNames[j];
  }
}

std::vector<LegSample> StepTrajectory(double floor, int stop_from, int stop_to) {
  // A toe walking at 1 m/s (30 Hz), stopped on the floor for frames [stop_from, stop_to].
  std::vector<LegSample> legs;
  double x = 0.0;
  for (int k = 0; k < 40; ++k) {
    const bool stopped = k >= stop_from && k <= stop_to;
    if (!stopped) x += 1.0 / 30.0;
    LegSample s;
    s.toe = Eigen::Vector3d(x, stopped ? floor : floor + 0.1, 0.0);
    s.ankle = s.toe + Eigen::Vector3d(-0.1, 0.05, 0.0);
    s.hip = s.toe + Eigen::Vector3d(-0.1, 0.8, 0.0);
    legs.push_back(s);
  }
  return legs;
}

TEST(FootPlant, OneContactOnePlantRampedInAndOut) {
  const std::vector<LegSample> legs = StepTrajectory(0.03, 10, 20);
  const std::vector<FootLock> locks = PlanFootLocks(legs, 0.9, 1.0 / 30.0, 1.0, 0.03);
  for (int k = 0; k < 40; ++k) {
    EXPECT_EQ(locks[k].contact, k >= 10 && k <= 20) << k;
    if (k >= 10 && k <= 20) {
      EXPECT_EQ(locks[k].weight, 1.0);
      EXPECT_NEAR(locks[k].target.x(), legs[15].toe.x(), 1e-12);
      EXPECT_EQ(locks[k].target.y(), 0.03);
    }
  }
  // Before the contact the foot is steered onto the plant in the air: the plant's place at the
  // toe's own height, eased in from kFootRampIn frames ahead.
  const int first = 10 - kFootRampIn;
  EXPECT_EQ(locks[first - 1].weight, 0.0);
  for (int k = first; k < 10; ++k) {
    EXPECT_GT(locks[k].weight, k == first ? 0.0 : locks[k - 1].weight) << k;
    EXPECT_LT(locks[k].weight, 1.0) << k;
    EXPECT_NEAR(locks[k].target.x(), legs[15].toe.x(), 1e-12) << k;
    EXPECT_EQ(locks[k].target.y(), legs[k].toe.y()) << k;
  }
  // After it, let go over the plant's place at the toe's own height: the toe lifts as the
  // animation lifts it, instead of being drawn low along the floor, but no faster than
  // kMaxLiftSpeed (this animation lifts it 7 cm in one frame: caught up with in three).
  for (int k = 21; k <= 20 + kFootRampOut; ++k) {
    EXPECT_LT(locks[k].weight, locks[k - 1].weight) << k;
    EXPECT_GT(locks[k].weight, 0.0) << k;
    EXPECT_NEAR(locks[k].target.x(), legs[15].toe.x(), 1e-12) << k;
    const double caught_up = std::min(legs[k].toe.y(), 0.03 + (k - 20) * kMaxLiftSpeed / 30.0);
    EXPECT_NEAR(locks[k].target.y(), caught_up, 1e-12) << k;
  }
  EXPECT_LT(locks[21].target.y(), legs[21].toe.y());
  EXPECT_NEAR(locks[20 + kFootRampOut].target.y(), legs[20 + kFootRampOut].toe.y(), 1e-12);
  EXPECT_EQ(locks[21 + kFootRampOut].weight, 0.0);
  // The toe comes down over the contact's first kFootSlap frames: its plant the same, the lift
  // over it falling to none (this animation's toe is on the floor already: no lift).
  for (int k = 10; k <= 20; ++k) EXPECT_EQ(locks[k].lift, 0.0) << k;
  std::vector<LegSample> landing = legs;
  for (int k = 10; k < 10 + kFootSlap; ++k) landing[k].toe.y() = 0.03 + 0.02;
  const std::vector<FootLock> slap = PlanFootLocks(landing, 0.9, 1.0 / 30.0, 1.0, 0.03);
  ASSERT_TRUE(slap[10].contact);
  double before = 0.02;
  for (int k = 10; k < 10 + kFootSlap; ++k) {
    EXPECT_EQ(slap[k].target.y(), 0.03) << k;
    EXPECT_GT(slap[k].lift, 0.0) << k;
    EXPECT_LT(slap[k].lift, before) << k;
    EXPECT_NEAR(slap[k].Placed().y(), 0.03 + slap[k].lift, 1e-15) << k;
    before = slap[k].lift;
  }
  EXPECT_EQ(slap[10 + kFootSlap].lift, 0.0);
  EXPECT_EQ(locks[30].weight, 0.0);
  // A shorter ramp in (a streamed walker that sees less ahead) starts later.
  const std::vector<FootLock> short_ramp = PlanFootLocks(legs, 0.9, 1.0 / 30.0, 1.0, 0.03, 1.0, 2);
  EXPECT_EQ(short_ramp[7].weight, 0.0);
  EXPECT_GT(short_ramp[8].weight, 0.0);
}

// Issue 8: an animated stance toe slides back under the body and lifts off behind its plant. Let
// go at once, the held toe was drawn back along the floor, then forward (0.6 m/s at 1 cm over
// the floor, once a stride at 1.75 m/s). It is held on its plant until the animation's toe passes
// it, then let go: the toe leaves its plant forward.
TEST(FootPlant, AToeLiftingOffBehindItsPlantLeavesItForward) {
  std::vector<LegSample> legs;
  double x = 0.0;
  for (int k = 0; k < 40; ++k) {
    const bool stopped = k >= 10 && k <= 20;
    x += stopped ? -0.01 : 1.0 / 30.0;  // stance: 1 cm back per frame (0.3 m/s, still a contact)
    LegSample s;
    s.toe = Eigen::Vector3d(x, stopped ? 0.03 : 0.05, 0.0);
    s.ankle = s.toe + Eigen::Vector3d(-0.1, 0.05, 0.0);
    s.hip = s.toe + Eigen::Vector3d(-0.1, 0.8, 0.0);
    legs.push_back(s);
  }
  const std::vector<FootLock> locks = PlanFootLocks(legs, 0.9, 1.0 / 30.0, 1.0, 0.03);
  ASSERT_TRUE(locks[20].contact && !locks[21].contact);
  const double plant = locks[20].target.x();
  ASSERT_LT(legs[21].toe.x(), plant);  // lifted off behind it
  ASSERT_GT(legs[22].toe.x(), plant);  // and past it a frame later
  EXPECT_EQ(locks[21].weight, 1.0);
  EXPECT_EQ(locks[21].target.x(), plant);
  double last = plant;
  for (int k = 21; k <= 21 + kFootRampOut + 1; ++k) {
    const double at =
        locks[k].weight * locks[k].target.x() + (1.0 - locks[k].weight) * legs[k].toe.x();
    EXPECT_GE(at, last - 1e-12) << k;
    last = at;
  }
  EXPECT_GT(locks[21 + kFootRampOut].weight, 0.0);
  EXPECT_EQ(locks[22 + kFootRampOut].weight, 0.0);
  // Never longer than kFootHoldOut frames: a toe that stays behind is let go after them.
  for (int k = 21; k < 40; ++k) legs[k].toe = Eigen::Vector3d(plant - 0.05 + 0.001 * k, 0.12, 0.0);
  const std::vector<FootLock> behind = PlanFootLocks(legs, 0.9, 1.0 / 30.0, 1.0, 0.03);
  EXPECT_EQ(behind[20 + kFootHoldOut].weight, 1.0);
  EXPECT_LT(behind[21 + kFootHoldOut].weight, 1.0);
}

// Issue 8, "no flight phase at any speed": at 1.75 m/s the trailing toe lifted off a frame before
// the other foot came down (1 % of the time no foot supported). A toe lifting off is held on its
// plant, one frame at most, while the other foot has not come down and its animation's toe is
// still near the floor; not when the other foot stands already, nor once the animation lifted it.
TEST(FootPlant, AToeIsHeldUntilTheOtherFootComesDown) {
  std::vector<LegSample> legs;
  double x = 0.0;
  for (int k = 0; k < 40; ++k) {
    const bool stopped = k >= 10 && k <= 20;
    if (!stopped) x += 1.0 / 30.0;
    LegSample s;
    s.toe = Eigen::Vector3d(x, 0.03 + (k > 20 ? 0.01 * (k - 20) : stopped ? 0.0 : 0.08), 0.0);
    s.ankle = s.toe + Eigen::Vector3d(-0.1, 0.05, 0.0);
    s.hip = s.toe + Eigen::Vector3d(-0.1, 0.8, 0.0);
    legs.push_back(s);
  }
  auto other_from = [](int first) {
    std::vector<char> c(40, 0);
    for (int k = first; k < 36; ++k) c[k] = 1;
    return c;
  };
  const std::vector<FootLock> alone = PlanFootLocks(legs, 0.9, 1.0 / 30.0, 1.0, 0.03);
  ASSERT_TRUE(alone[20].contact && !alone[21].contact);
  EXPECT_LT(alone[21].weight, 1.0) << "moving forward, not behind its plant: let go at once";
  const std::vector<char> later = other_from(23);
  const std::vector<FootLock> held =
      PlanFootLocks(legs, 0.9, 1.0 / 30.0, 1.0, 0.03, 1.0, kFootRampIn, false, false, &later);
  EXPECT_EQ(held[21].weight, 1.0);
  EXPECT_EQ(held[21].target.y(), 0.03) << "held on the floor";
  EXPECT_EQ(held[21].target.x(), held[20].target.x());
  EXPECT_LT(held[21 + kFootHoldSupport].weight, 1.0) << "never more than kFootHoldSupport frames";
  const std::vector<char> standing = other_from(18);
  const std::vector<FootLock> both =
      PlanFootLocks(legs, 0.9, 1.0 / 30.0, 1.0, 0.03, 1.0, kFootRampIn, false, false, &standing);
  EXPECT_LT(both[21].weight, 1.0) << "the other foot stands: no need";
  for (int k = 21; k < 40; ++k) legs[k].toe.y() += 0.04;  // the animation lifts it high at once
  const std::vector<FootLock> lifted =
      PlanFootLocks(legs, 0.9, 1.0 / 30.0, 1.0, 0.03, 1.0, kFootRampIn, false, false, &later);
  EXPECT_LT(lifted[21].weight, 1.0) << "an animation's toe lifted high is not held down";
}

TEST(FootPlant, BandScalesWithTheBodyAndReachBounds) {
  // A toe stopped 6 cm over its floor: out of the 4 cm band, inside it for a body twice as big.
  std::vector<LegSample> legs = StepTrajectory(0.09, 10, 20);
  const auto none = PlanFootLocks(legs, 0.9, 1.0 / 30.0, 1.0, 0.03, 1.0);
  const auto big = PlanFootLocks(legs, 1.8, 1.0 / 30.0, 1.0, 0.03, 2.0);
  EXPECT_FALSE(none[15].contact);
  EXPECT_TRUE(big[15].contact);
  // A leg too short to reach its plant keeps no lock.
  const auto short_leg = PlanFootLocks(StepTrajectory(0.03, 10, 20), 0.2, 1.0 / 30.0, 1.0, 0.03);
  for (const FootLock& l : short_leg) EXPECT_EQ(l.weight, 0.0);
}

// A toe standing at x = 0 (frames 0-9), drawn along the floor to x = 0.3 m (10-19), standing
// there (20-29): a walk's start or end, where the blend from or into standing moves the foot.
std::vector<LegSample> DrawnAlongTheFloor() {
  std::vector<LegSample> legs;
  for (int k = 0; k < 30; ++k) {
    const double x = 0.3 * std::clamp((k - 9) / 11.0, 0.0, 1.0);
    LegSample s;
    s.toe = Eigen::Vector3d(x, 0.03 + 0.005 * (k > 9 && k < 20), 0.0);
    s.ankle = s.toe + Eigen::Vector3d(-0.1, 0.05, 0.0);
    s.hip = Eigen::Vector3d(0.15, 0.85, 0.0);
    legs.push_back(s);
  }
  return legs;
}

TEST(FootPlant, AFootDrawnAlongTheFloorIsSteppedFromPlantToPlant) {
  const std::vector<LegSample> legs = DrawnAlongTheFloor();
  for (const bool at_end : {true, false}) {
    const auto locks =
        PlanFootLocks(legs, 0.9, 1.0 / 30.0, 1.0, 0.03, 1.0, kFootRampIn, !at_end, at_end);
    const std::string where = at_end ? "standing at the end" : "standing at the start";
    // Held where it stands, first and last.
    for (int k : {0, 5, 9, 20, 25, 29}) {
      EXPECT_TRUE(locks[k].contact) << where << " " << k;
      EXPECT_EQ(locks[k].weight, 1.0) << where << " " << k;
      EXPECT_NEAR(locks[k].target.x(), k < 10 ? 0.0 : 0.3, 1e-9) << where << " " << k;
      EXPECT_EQ(locks[k].target.y(), 0.03) << where << " " << k;
    }
    // Between, stepped: fully steered from one plant to the other, lifted over the floor.
    double top = 0.0;
    for (int k = 10; k < 20; ++k) {
      EXPECT_TRUE(locks[k].steer) << where << " " << k;
      EXPECT_FALSE(locks[k].contact) << where << " " << k;
      EXPECT_EQ(locks[k].weight, 1.0) << where << " " << k;
      EXPECT_GT(locks[k].target.x(), locks[k - 1].target.x()) << where << " " << k;
      EXPECT_GE(locks[k].target.y(), legs[k].toe.y()) << where << " " << k;
      top = std::max(top, locks[k].target.y() - 0.03);
    }
    EXPECT_GT(top, 0.05) << where;  // a third of the 0.3 m step, at most 6 cm
    EXPECT_LE(top, 0.06 + 1e-12) << where;
  }
  // Walking (neither end standing), the same toe is not stepped.
  const auto walking = PlanFootLocks(legs, 0.9, 1.0 / 30.0, 1.0, 0.03);
  for (int k = 12; k < 18; ++k) EXPECT_FALSE(walking[k].steer && walking[k].weight >= 1.0) << k;
}

// A walk's last swing, made as the walk blends into standing: a toe planted at x = 0 (frames
// 0-9), swung 0.9 m (10-24) only 1.2 cm over the floor at its lowest, standing at x = 0.9 (25-39).
// Its straightening leg brings the swinging toe down to the floor at walking speed: it is lifted
// to the arc of a step there, its place on the ground kept; before the last swing it is not.
TEST(FootPlant, TheLastSwingClearsTheFloor) {
  std::vector<LegSample> legs;
  for (int k = 0; k < 40; ++k) {
    const double x = 0.9 * std::clamp((k - 9) / 16.0, 0.0, 1.0);
    const double swing = k > 9 && k < 25 ? (k - 9) / 16.0 : 0.0;
    LegSample s;
    // High after it leaves the floor and as it comes down, low in the middle.
    s.toe = Eigen::Vector3d(
        x, 0.03 + (swing > 0.0 ? 0.012 + 0.08 * std::pow(2.0 * swing - 1.0, 4) : 0.0), 0.0);
    s.ankle = s.toe + Eigen::Vector3d(-0.1, 0.05, 0.0);
    s.hip = Eigen::Vector3d(x > 0.45 ? 0.9 : 0.0, 0.85, 0.0);
    legs.push_back(s);
  }
  const auto plain = PlanFootLocks(legs, 0.9, 1.0 / 30.0, 1.0, 0.03);
  const auto ending =
      PlanFootLocks(legs, 0.9, 1.0 / 30.0, 1.0, 0.03, 1.0, kFootRampIn, false, true);
  int lifted = 0;
  for (int k = 10; k < 25; ++k) {
    // Where the planner lets go of the plant (the toe held down as it lifts), it is as walking.
    if (plain[k].weight > 0.0 && !plain[k].steer) {
      EXPECT_EQ(ending[k].target, plain[k].target) << k;
      EXPECT_EQ(ending[k].weight, plain[k].weight) << k;
      continue;
    }
    // Elsewhere the toe goes where it went, or lifted straight up from there, steered: fully,
    // but where the lift comes in and goes (its weight changes by at most a half a frame).
    const Eigen::Vector3d at =
        plain[k].weight * plain[k].target + (1.0 - plain[k].weight) * legs[k].toe;
    const Eigen::Vector3d now =
        ending[k].weight * ending[k].target + (1.0 - ending[k].weight) * legs[k].toe;
    EXPECT_NEAR(now.x(), at.x(), 1e-12) << k;
    EXPECT_NEAR(now.z(), at.z(), 1e-12) << k;
    EXPECT_GE(now.y(), at.y() - 1e-12) << k;
    if (now.y() > at.y() + 1e-9) {
      ++lifted;
      EXPECT_TRUE(ending[k].steer) << k;
      EXPECT_GE(ending[k].weight, 0.5) << k;
      EXPECT_LE(std::abs(ending[k].weight - ending[k - 1].weight), 0.5 + 1e-12) << k;
      EXPECT_LE(std::abs(ending[k].weight - ending[k + 1].weight), 0.5 + 1e-12) << k;
    }
    // Through the middle of the swing, fully lifted and 4 cm over the floor at least (the arc of
    // a 0.9 m step: 6 cm at its top).
    if (k >= 14 && k <= 20) {
      EXPECT_GT(now.y(), 0.03 + 0.04) << k;
      EXPECT_EQ(ending[k].weight, 1.0) << k;
    }
  }
  EXPECT_GE(lifted, 5) << "the low middle of the swing";
  // The stance frames are held as they were.
  for (int k : {3, 30, 39}) EXPECT_TRUE(ending[k].contact) << k;
}

TEST(FootPlant, EveryHeldFrameReachesItsPlant) {
  // A toe down for frames [5, 30] and creeping forward (0.3 m/s) while the hip walks over it at
  // 1.5 m/s: the leg reaches the toe's mean place only in the middle of the contact. Trimming the
  // contact moves its plant, so the frames kept are trimmed again until each reaches its plant.
  std::vector<LegSample> legs;
  for (int k = 0; k < 36; ++k) {
    const bool down = k >= 5 && k <= 30;
    LegSample s;
    s.toe = Eigen::Vector3d(0.01 * k, down ? 0.03 : 0.2, 0.0);
    s.ankle = s.toe + Eigen::Vector3d(-0.1, 0.05, 0.0);
    s.hip = Eigen::Vector3d(-0.35 + 0.05 * k, 0.75, 0.0);
    legs.push_back(s);
  }
  const double leg = 0.8;
  const std::vector<FootLock> locks = PlanFootLocks(legs, leg, 1.0 / 30.0, 1.0, 0.03);
  int held = 0;
  for (size_t k = 0; k < legs.size(); ++k) {
    if (locks[k].weight < 1.0) continue;
    ++held;
    const Eigen::Vector3d ankle = locks[k].target - (legs[k].toe - legs[k].ankle);
    EXPECT_LE((ankle - legs[k].hip).norm(), leg) << "frame " << k;
  }
  EXPECT_GE(held, 3);
}

}  // namespace
}  // namespace stride

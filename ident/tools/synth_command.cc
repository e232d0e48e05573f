// `stride synth`: walk a path with a model and export the walk (glTF or BVH); `--report` prints
// the gait realism of synthesized walks beside the mocap's.
#include "synth_command.h"

#include <cctype>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "cli_util.h"
#include "stride/engine/atomic_file.h"
#include "stride/engine/bezier_path.h"
#include "stride/engine/character.h"
#include "stride/engine/gait_metrics.h"
#include "stride/engine/mannequin.h"
#include "stride/engine/model_file.h"
#include "stride/engine/synthesizer.h"
#include "stride/engine/walk_export.h"
#include "stride/ident/gait_report.h"

namespace {

using namespace stride_cli;  // NOLINT: the tool's own helpers

std::string DefaultModel() {
  for (const std::string& p : {std::string(STRIDE_SOURCE_ASSETS) + "/default_model.json",
                               std::string(STRIDE_INSTALL_ASSETS) + "/default_model.json"}) {
    std::error_code ec;
    if (std::filesystem::exists(p, ec)) return p;
  }
  return "";
}

std::string DefaultMocap() {
  if (const char* env = std::getenv("STRIDE_MOCAP")) return env;
  return std::string(STRIDE_SOURCE_ASSETS) + "/../../shared/mocap/cmu";
}

// Case-insensitive, as the exporters take the extension (WALK.GLB is a .glb).
bool EndsWith(const std::string& s, const std::string& suffix) {
  if (s.size() < suffix.size()) return false;
  for (size_t i = 0; i < suffix.size(); ++i) {
    const unsigned char a = static_cast<unsigned char>(s[s.size() - suffix.size() + i]);
    if (std::tolower(a) != std::tolower(static_cast<unsigned char>(suffix[i]))) return false;
  }
  return true;
}

// Joint world positions of 7 exported frames, by engine's forward kinematics.
bool WriteJoints(const stride::AnimationClip& clip, const std::string& file, std::string* error) {
  const int n = static_cast<int>(clip.frames.size());
  std::ostringstream o;
  o.precision(9);
  std::vector<int> frames;
  for (int k = 0; k < 7; ++k) frames.push_back(std::min(n - 1, k * (n - 1) / 6));
  o << "{\"fps\": " << clip.fps << ", \"frames\": [";
  for (size_t k = 0; k < frames.size(); ++k) o << (k ? ", " : "") << frames[k];
  o << "], \"times\": [";
  for (size_t k = 0; k < frames.size(); ++k) o << (k ? ", " : "") << frames[k] / clip.fps;
  o << "], \"joints\": {";
  std::vector<stride::WorldPose> world(frames.size());
  for (size_t k = 0; k < frames.size(); ++k)
    stride::ForwardKinematics(clip.skeleton, clip.frames[frames[k]], &world[k]);
  for (int j = 0; j < stride::kNumJoints; ++j) {
    o << (j ? ", " : "") << "\"" << stride::kJointNames[j] << "\": [";
    for (size_t k = 0; k < frames.size(); ++k) {
      const Eigen::Vector3d& p = world[k].position[j];
      o << (k ? ", " : "") << "[" << p.x() << ", " << p.y() << ", " << p.z() << "]";
    }
    o << "]";
  }
  o << "}}\n";
  return stride::WriteFileAtomic(file, o.str(), error);
}

// The same for a retargeted character: the world positions of its mapped bones (by name).
// `clip` is the mannequin's walk (in the world), `rig` its retargeting as exported (in place or
// not), `rig_world` the same in the world (its feet are measured).
bool WriteCharacterJoints(const stride::Character& c, const stride::AnimationClip& clip,
                          const stride::CharacterClip& rig, const stride::CharacterClip& rig_world,
                          const std::string& file, std::string* error) {
  const int n = static_cast<int>(clip.frames.size());
  std::vector<int> frames;
  for (int k = 0; k < 7; ++k) frames.push_back(std::min(n - 1, k * (n - 1) / 6));
  std::vector<std::vector<Eigen::Matrix4d>> world(frames.size());
  for (size_t k = 0; k < frames.size(); ++k)
    stride::CharacterWorld(c, rig.frames[frames[k]], &world[k]);
  std::ostringstream o;
  o.precision(9);
  o << "{\"fps\": " << clip.fps << ", \"frames\": [";
  for (size_t k = 0; k < frames.size(); ++k) o << (k ? ", " : "") << frames[k];
  o << "], \"times\": [";
  for (size_t k = 0; k < frames.size(); ++k) o << (k ? ", " : "") << frames[k] / clip.fps;
  o << "], \"stride_joints\": {";
  bool first = true;
  for (int j = 0; j < stride::kNumJoints; ++j) {
    if (c.bone_of[j] < 0) continue;
    o << (first ? "" : ", ") << "\"" << stride::kJointNames[j] << "\": \""
      << c.bones[c.bone_of[j]].name << "\"";
    first = false;
  }
  o << "}, \"joints\": {";
  first = true;
  for (int j = 0; j < stride::kNumJoints; ++j) {
    const int b = c.bone_of[j];
    if (b < 0) continue;
    o << (first ? "" : ", ") << "\"" << c.bones[b].name << "\": [";
    first = false;
    for (size_t k = 0; k < frames.size(); ++k) {
      const Eigen::Vector3d p = world[k][b].block<3, 1>(0, 3);
      o << (k ? ", " : "") << "[" << p.x() << ", " << p.y() << ", " << p.z() << "]";
    }
    o << "]";
  }
  const stride::RigFeet feet = stride::MeasureRigFeet(c, rig_world);
  stride::CharacterClip unlocked;
  stride::RetargetClip(c, clip, false, &unlocked);
  o << "}, \"rig_feet\": {\"skating_cm_s\": " << feet.skating_cm_s
    << ", \"deepest_m\": " << feet.deepest << ", \"locked_frames\": " << rig.locked_frames
    << ", \"without_rig_ik_skating_cm_s\": " << stride::MeasureRigFeet(c, unlocked).skating_cm_s
    << ", \"mannequin_skating_cm_s\": "
    << stride::MeasureFootSkating(clip.skeleton, clip.frames, clip.fps).mean << "}";
  o << ", \"flat_foot_pitch_deg\": {\"mannequin\": ["
    << c.stride_flat_foot_pitch[0] * 57.29577951308232 << ", "
    << c.stride_flat_foot_pitch[1] * 57.29577951308232 << "], \"rig\": ["
    << c.rig_flat_foot_pitch[0] * 57.29577951308232 << ", "
    << c.rig_flat_foot_pitch[1] * 57.29577951308232 << "]}";
  // The walk on the mannequin that was retargeted, at the same frames (engine FK).
  o << ", \"mannequin_joints\": {";
  std::vector<stride::WorldPose> man(frames.size());
  for (size_t k = 0; k < frames.size(); ++k)
    stride::ForwardKinematics(clip.skeleton, clip.frames[frames[k]], &man[k]);
  for (int j = 0; j < stride::kNumJoints; ++j) {
    o << (j ? ", " : "") << "\"" << stride::kJointNames[j] << "\": [";
    for (size_t k = 0; k < frames.size(); ++k) {
      const Eigen::Vector3d& p = man[k].position[j];
      o << (k ? ", " : "") << "[" << p.x() << ", " << p.y() << ", " << p.z() << "]";
    }
    o << "]";
  }
  o << "}}\n";
  return stride::WriteFileAtomic(file, o.str(), error);
}

int Report(const stride::WalkModel& model, const std::string& mocap, double hour) {
  std::vector<std::string> files;
  for (const std::string& name : model.clips) files.push_back(mocap + "/" + name + ".bvh");
  std::vector<stride::Clip> clips;
  std::string error;
  if (!LoadClips(files, stride::JointMap::Cmu(), model.options.unit_scale, &clips, &error))
    return Fail(error + " (the report compares with the model's training clips: --mocap DIR)");
  stride::RealismReport report;
  if (!stride::GaitRealism(model, clips, hour, &report, &error)) return Fail(error);
  report.Print(std::cout);
  return report.Failures().empty() ? 0 : 1;
}

}  // namespace

CLI::App* AddSynth(CLI::App* app, SynthArgs* a) {
  a->model_file = DefaultModel();
  a->mocap = DefaultMocap();
  CLI::App* cmd = app->add_subcommand(
      "synth",
      "Walk a path with the model's cascade (SP -> legs, spine -> neck -> arms, the pelvis "
      "oscillation from the autonomous model) and export the walk. The walk blends in from "
      "standing over its first second and out to standing at an open path's end. With "
      "--report: the gait realism of synthesized walks beside the mocap's.");
  cmd->add_option("--model", a->model_file,
                  "model file (default: the bundled assets/default_model.json)")
      ->type_name("MODEL");
  cmd->add_option("--path", a->path_arg,
                  "a path file (JSON, see README) or preset:line|circle|s-curve|figure-eight")
      ->type_name("FILE|preset:NAME");
  cmd->add_option("--out", a->out, ".glb, .gltf (+ .bin beside it) or .bvh; written atomically")
      ->type_name("FILE");
  AddDouble(
      cmd, "--fps", &a->fps, [](double v) { return v >= 1 && v <= 240; },
      "a rate between 1 and 240", "export rate (default 30)", "N");
  AddDouble(
      cmd, "--speed", &a->opts.speed, [](double v) { return v > 0; }, "a positive speed in m/s",
      "walking speed in m/s (default 1.3; clamped to the training range)", "V");
  AddDouble(
      cmd, "--slow-in-curves", &a->opts.curve_accel, [](double v) { return v > 0 && v <= 20; },
      "a lateral acceleration in m/s^2 (0 to 20)",
      "slow down in curves: at most this lateral acceleration in m/s^2 (1.0 slows a 2 m "
      "radius turn to 1.41 m/s); speeds change by at most 0.5 m/s per second, and a path "
      "point's own \"speed\" (see README) does too (default: curves at full speed)",
      "A");
  AddDouble(
      cmd, "--duration", &a->opts.duration, [](double v) { return v > 0 && v <= 48 * 3600; },
      "seconds, more than 0 and at most 48 hours",
      "length of the walk in seconds: a closed path is walked round and round, an open "
      "one ends standing at its end (default: the path once)",
      "S");
  cmd->add_flag_callback(
      "--no-foot-lock", [a] { a->opts.foot_lock = false; },
      "no foot locking (planted feet may slide)");
  cmd->add_flag("--in-place", a->in_place,
                "root motion on a separate 'Root' joint (glTF); the Hips keep only their motion "
                "relative to it");
  AddInt(
      cmd, "--cycle", &a->cycle, [](int v) { return v >= 1 && v <= 1000; },
      "a number of strides between 1 and 1000",
      "N strides of steady walking on a straight line as a seamless loop (first and last "
      "pose equal; --path and --duration are not used)");
  cmd->add_option("--joints", a->joints_file,
                  "also write joint world positions (engine FK) at 7 frame times, JSON (what the "
                  "re-import tests compare against)")
      ->type_name("FILE");
  cmd->add_option("--character", a->character,
                  "walk your own rigged humanoid (.glb/.gltf with a skin) instead of the "
                  "mannequin: its meshes, materials and textures walk the path (.glb out)")
      ->type_name("FILE");
  cmd->add_option("--bone-map", a->bone_map,
                  "with --character: 'StrideJoint BoneName' lines, for bone names none of the "
                  "known schemes (Mixamo, Rigify, Unreal, CMU) match")
      ->type_name("FILE");
  cmd->add_flag("--quiet", a->quiet, "no progress bar and no summary (errors are still printed)");
  cmd->add_flag("--report", a->report,
                "cadence, ranges of motion, left/right phase, foot skating, ground penetration "
                "at three speeds on a line and a circle, beside the clips");
  cmd->add_option("--mocap", a->mocap,
                  "report: folder of the model's training clips (default ../shared/mocap/cmu or "
                  "$STRIDE_MOCAP)")
      ->type_name("DIR");
  AddDouble(
      cmd, "--hour", &a->hour, [](double v) { return v >= 0; }, "seconds (0 or more)",
      "report: also walk S seconds on the circle and report the amplitude drift (default "
      "3600; 0 = skip)",
      "S");
  return cmd;
}

int RunSynth(const SynthArgs& a) {
  const std::string &model_file = a.model_file, &path_arg = a.path_arg, &out = a.out,
                    &mocap = a.mocap, &joints_file = a.joints_file;
  const double fps = a.fps, hour = a.hour;
  stride::SynthOptions opts = a.opts;
  const bool quiet = a.quiet, report = a.report, in_place = a.in_place;
  const int cycle = a.cycle;
  if (model_file.empty()) return Fail("no model: pass --model MODEL");
  stride::WalkModel model;
  std::string error;
  if (!stride::LoadWalkModel(model_file, &model, &error)) return Fail(error);
  if (report) return Report(model, mocap, hour);
  if (out.empty()) return Usage("synth", "--out FILE.glb|.gltf|.bvh is required");
  const bool bvh = EndsWith(out, ".bvh");
  if (!bvh && !EndsWith(out, ".glb") && !EndsWith(out, ".gltf"))
    return Usage("synth", out + ": the output must end in .glb, .gltf or .bvh");
  stride::Character character;
  const bool on_character = !a.character.empty();
  if (!a.bone_map.empty() && !on_character)
    return Usage("synth", "--bone-map goes with --character");
  if (on_character) {
    stride::JointMap map;
    if (!a.bone_map.empty() && !stride::LoadJointMap(a.bone_map, &map, &error)) return Fail(error);
    const stride::JointMap* bone_map = a.bone_map.empty() ? nullptr : &map;
    if (EndsWith(a.character, ".bvh")) {  // a skeleton only: the walk in that skeleton, as BVH
      if (!bvh)
        return Usage("synth", a.character + " has bones only (no meshes): write the walk as .bvh");
      if (!stride::LoadBvhCharacter(a.character, stride::WalkBodyOf(model), bone_map, 0.0,
                                    &character, &error))
        return Fail(error);
    } else if (!stride::LoadCharacter(a.character, stride::WalkBodyOf(model), bone_map, &character,
                                      &error)) {
      return Fail(error);
    }
    if (!quiet) {
      std::fprintf(stderr,
                   "stride: %s: %d of 23 joints mapped by the %s names (%zu bones; legs %.2f "
                   "times the mannequin's)\n",
                   a.character.c_str(), character.mapped(), character.scheme.c_str(),
                   character.bones.size(), character.scale);
    }
    for (const std::string& n : character.notes)
      std::cerr << "stride: " << a.character << ": " << n << "\n";
  }

  ProgressBar bar(!quiet);
  stride::AnimationClip clip;
  clip.generator = "Stride " STRIDE_VERSION;
  stride::Walk walk;
  double seam = 0.0;
  if (cycle > 0) {
    if (!path_arg.empty())
      std::cerr << "stride: --cycle walks a straight line; --path is not used\n";
    std::string note;
    if (!stride::CycleClip(model, on_character ? opts.speed / character.scale : opts.speed, cycle,
                           fps, opts.foot_lock, in_place, &clip, &note, &seam))
      return Fail(note);
    if (!note.empty()) std::cerr << "stride: " << note << "\n";
    clip.generator = "Stride " STRIDE_VERSION;
  } else {
    if (path_arg.empty()) return Usage("synth", "--path FILE or --path preset:NAME is required");
    stride::BezierPath path;
    if (path_arg.rfind("preset:", 0) == 0) {
      if (!stride::PathPreset(path_arg.substr(7), &path)) {
        std::string names;
        for (const std::string& n : stride::PathPresetNames()) names += " " + n;
        return Usage("synth",
                     "unknown preset '" + path_arg.substr(7) + "' (presets:" + names + ")");
      }
    } else if (!stride::LoadPath(path_arg, &path, &error)) {
      return Fail(error);
    }
    if (on_character) {
      // The walk is made at the mannequin's size on the path shrunk by the rig's leg ratio, then
      // grown with the rig: its hips follow the path as drawn, with strides that fit its legs.
      for (stride::PathPoint& p : path.points) {
        p.anchor /= character.scale;
        p.handle_in /= character.scale;
        p.handle_out /= character.scale;
        p.speed /= character.scale;
      }
      opts.speed /= character.scale;
      opts.curve_accel /= character.scale;  // v^2 * curvature on the shrunk path
      opts.speed_accel /= character.scale;
    }
    if (!stride::SynthesizeWalk(model, path, opts, &walk, &error,
                                [&](double f) { bar(0.5 * f, "synthesizing"); })) {
      bar.Break();
      return Fail(path_arg + ": " + error);
    }
    bar.Break();
    for (const std::string& m : walk.messages) std::cerr << "stride: " << m << "\n";
    if (!stride::SampleWalk(walk, fps, in_place, &clip, &error)) return Fail(error);
    clip.generator = "Stride " STRIDE_VERSION;
    bar(0.75, "sampling");
  }
  bool ok;
  stride::CharacterClip rig, rig_world;
  stride::AnimationClip world_clip = clip;  // the walk in the world (root motion in the hips)
  world_clip.root_position.clear();
  world_clip.root_heading.clear();
  if (on_character) {
    // In place (glTF only, as on the mannequin): the root motion goes onto the rig's root bone.
    stride::RetargetClip(character, world_clip, opts.foot_lock, &rig_world);
    if (in_place && !bvh) {
      stride::RetargetClip(character, clip, opts.foot_lock, &rig);
      if (!quiet)
        std::cerr << "stride: in place: "
                  << (rig.root_bone >= 0
                          ? "the root motion is on the rig's root bone '" +
                                character.bones[rig.root_bone].name + "'"
                          : std::string("the rig has no root bone above its hips: it walks on the "
                                        "spot (the root motion is not in the file)"))
                  << "\n";
    } else {
      if (in_place) std::cerr << "stride: --in-place applies to glTF; the BVH keeps root motion\n";
      rig = rig_world;
    }
    ok = bvh ? stride::ExportCharacterBvh(character, rig, out, &error)
             : stride::ExportCharacterGltf(character, rig, out, &error);
  } else if (bvh) {
    if (in_place) std::cerr << "stride: --in-place applies to glTF; the BVH keeps root motion\n";
    ok = stride::ExportBvh(clip, out, &error);
  } else {
    const stride::SkinnedMesh mesh = stride::BuildMannequin(clip.skeleton);
    ok = stride::ExportGltf(clip, mesh, out, &error);
  }
  if (!ok) {
    bar.Break();
    return Fail("export failed: " + error);
  }
  bar(1.0, "written");
  if (!joints_file.empty() && !(on_character ? WriteCharacterJoints(character, world_clip, rig,
                                                                    rig_world, joints_file, &error)
                                             : WriteJoints(clip, joints_file, &error)))
    return Fail(error);
  // Summary.
  const stride::FootSkating skating =
      stride::MeasureFootSkating(clip.skeleton, clip.frames, clip.fps);
  double distance = 0.0;
  for (size_t i = 1; i < clip.path.size(); ++i)
    distance += (clip.path[i] - clip.path[i - 1]).norm();
  if (quiet) return 0;  // --quiet: the exit status says it all
  std::printf("wrote %s\n", out.c_str());
  std::printf("  distance   %.2f m\n", cycle > 0 ? distance : walk.distance);
  std::printf("  duration   %.2f s (%zu frames at %.3f fps)\n", clip.duration(), clip.frames.size(),
              clip.fps);
  if (cycle > 0) {
    std::printf("  loop       %d strides; seam before closing it %.3f deg\n", cycle, seam);
  } else {
    std::printf("  steps      %d model steps of %.1f ms\n", walk.steps(), 1000 * walk.step_seconds);
    std::printf("  cadence    %.3f strides/s (%.1f steps/min) at %.2f m/s\n", walk.stride_hz,
                120 * walk.stride_hz, walk.speed);
    if (walk.max_speed > walk.min_speed)
      std::printf("  speeds     %.2f to %.2f m/s along the path (cadence %.1f to %.1f steps/min)\n",
                  walk.min_speed, walk.max_speed,
                  120 * model.cadence.StrideFrequency(walk.min_speed),
                  120 * model.cadence.StrideFrequency(walk.max_speed));
  }
  std::printf("  skating    %.1f cm/s (left %.1f, right %.1f; foot locking %s)\n", skating.mean,
              skating.left, skating.right, opts.foot_lock ? "on" : "off");
  if (on_character) {
    const stride::RigFeet feet = stride::MeasureRigFeet(character, rig_world);
    std::printf(
        "  character  %s: %d of 23 joints (%s names), legs %.2f x the mannequin's; its "
        "feet skate %.1f cm/s, lowest %.1f mm below its floor\n",
        a.character.c_str(), character.mapped(), character.scheme.c_str(), character.scale,
        feet.skating_cm_s, -1000.0 * feet.deepest);
  }
  return 0;
}

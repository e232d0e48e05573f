// `stride synth`: walk a path with a model and export the walk (glTF or BVH); `--report` prints
// the gait realism of synthesized walks beside the mocap's.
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
#include "stride/engine/gait_metrics.h"
#include "stride/engine/mannequin.h"
#include "stride/engine/model_file.h"
#include "stride/engine/synthesizer.h"
#include "stride/engine/walk_export.h"
#include "stride/ident/gait_report.h"

namespace {

using namespace stride_cli;  // NOLINT: the tool's own helpers

constexpr const char* kSynthUsage =
    "usage: stride synth --path FILE|preset:NAME --out FILE.glb|.gltf|.bvh [options]\n"
    "       stride synth --report [--model MODEL] [--mocap DIR] [--hour SECONDS]\n"
    "  Walks the path with the model's cascade (SP -> legs, spine -> neck -> arms, the pelvis\n"
    "  oscillation from the autonomous model) and exports the walk. The walk blends in from\n"
    "  standing over its first second and out to standing at an open path's end.\n"
    "options:\n"
    "  --model MODEL     model file (default: the bundled assets/default_model.json)\n"
    "  --path P          a path file (JSON, see README) or "
    "preset:line|circle|s-curve|figure-eight\n"
    "  --out FILE        .glb, .gltf (+ .bin beside it) or .bvh; written atomically\n"
    "  --fps N           export rate (default 30)\n"
    "  --speed V         walking speed in m/s (default 1.3; clamped to the training range)\n"
    "  --duration S      length of the walk in seconds: a closed path is walked round and round,\n"
    "                    an open one ends standing at its end (default: the path once)\n"
    "  --no-foot-lock    no foot locking (planted feet may slide)\n"
    "  --in-place        root motion on a separate 'Root' joint (glTF); the Hips keep only\n"
    "                    their motion relative to it\n"
    "  --cycle N         N strides of steady walking on a straight line as a seamless loop\n"
    "                    (first and last pose equal; --path and --duration are not used)\n"
    "  --joints FILE     also write joint world positions (engine FK) at 7 frame times, JSON\n"
    "                    (what the re-import tests compare against)\n"
    "  --quiet           no progress bar and no summary (errors are still printed)\n"
    "report options:\n"
    "  --report          cadence, ranges of motion, left/right phase, foot skating, ground\n"
    "                    penetration at three speeds on a line and a circle, beside the clips\n"
    "  --mocap DIR       folder of the model's training clips (default ../shared/mocap/cmu or\n"
    "                    $STRIDE_MOCAP)\n"
    "  --hour S          also walk S seconds on the circle and report the amplitude drift\n"
    "                    (default 3600; 0 = skip)\n";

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

int CmdSynth(const std::vector<std::string>& args) {
  std::string model_file = DefaultModel(), path_arg, out, mocap = DefaultMocap(), joints_file;
  double fps = 30.0, hour = 3600.0;
  stride::SynthOptions opts;
  bool quiet = false, report = false, in_place = false;
  int cycle = 0;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    auto value = [&](std::string* v) {
      if (i + 1 >= args.size()) return false;
      *v = args[++i];
      return true;
    };
    std::string v;
    if (a == "--help" || a == "-h") {
      std::cout << kSynthUsage;
      return 0;
    } else if (a == "--model") {
      if (!value(&model_file)) return Fail("--model needs a file name");
    } else if (a == "--path") {
      if (!value(&path_arg)) return Fail("--path needs a file name or preset:NAME");
    } else if (a == "--out") {
      if (!value(&out)) return Fail("--out needs a file name");
    } else if (a == "--fps") {
      if (!value(&v) || !ParseDouble(v, &fps) || fps < 1 || fps > 240)
        return Fail("--fps expects a rate between 1 and 240");
    } else if (a == "--speed") {
      if (!value(&v) || !ParseDouble(v, &opts.speed) || opts.speed <= 0)
        return Fail("--speed expects a positive speed in m/s");
    } else if (a == "--duration") {
      if (!value(&v) || !ParseDouble(v, &opts.duration) || opts.duration <= 0 ||
          opts.duration > 48 * 3600)
        return Fail("--duration expects seconds, more than 0 and at most 48 hours");
    } else if (a == "--no-foot-lock") {
      opts.foot_lock = false;
    } else if (a == "--in-place") {
      in_place = true;
    } else if (a == "--cycle") {
      if (!value(&v) || !ParseInt(v, &cycle) || cycle < 1 || cycle > 1000)
        return Fail("--cycle expects a number of strides between 1 and 1000");
    } else if (a == "--joints") {
      if (!value(&joints_file)) return Fail("--joints needs a file name");
    } else if (a == "--quiet") {
      quiet = true;
    } else if (a == "--report") {
      report = true;
    } else if (a == "--mocap") {
      if (!value(&mocap)) return Fail("--mocap needs a folder");
    } else if (a == "--hour") {
      if (!value(&v) || !ParseDouble(v, &hour) || hour < 0) return Fail("--hour expects seconds");
    } else {
      return Fail("synth: unknown option '" + a + "' (see stride synth --help)");
    }
  }
  if (model_file.empty()) return Fail("no model: pass --model MODEL");
  stride::WalkModel model;
  std::string error;
  if (!stride::LoadWalkModel(model_file, &model, &error)) return Fail(error);
  if (report) return Report(model, mocap, hour);
  if (out.empty()) return Fail("synth: --out FILE.glb|.gltf|.bvh is required");
  const bool bvh = EndsWith(out, ".bvh");
  if (!bvh && !EndsWith(out, ".glb") && !EndsWith(out, ".gltf"))
    return Fail(out + ": the output must end in .glb, .gltf or .bvh");

  ProgressBar bar(!quiet);
  stride::AnimationClip clip;
  clip.generator = "Stride " STRIDE_VERSION;
  stride::Walk walk;
  double seam = 0.0;
  if (cycle > 0) {
    if (!path_arg.empty())
      std::cerr << "stride: --cycle walks a straight line; --path is not used\n";
    std::string note;
    if (!stride::CycleClip(model, opts.speed, cycle, fps, opts.foot_lock, in_place, &clip, &note,
                           &seam))
      return Fail(note);
    if (!note.empty()) std::cerr << "stride: " << note << "\n";
    clip.generator = "Stride " STRIDE_VERSION;
  } else {
    if (path_arg.empty()) return Fail("synth: --path FILE or --path preset:NAME is required");
    stride::BezierPath path;
    if (path_arg.rfind("preset:", 0) == 0) {
      if (!stride::PathPreset(path_arg.substr(7), &path)) {
        std::string names;
        for (const std::string& n : stride::PathPresetNames()) names += " " + n;
        return Fail("unknown preset '" + path_arg.substr(7) + "' (presets:" + names + ")");
      }
    } else if (!stride::LoadPath(path_arg, &path, &error)) {
      return Fail(error);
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
  if (bvh) {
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
  if (!joints_file.empty() && !WriteJoints(clip, joints_file, &error)) return Fail(error);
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
  }
  std::printf("  skating    %.1f cm/s (left %.1f, right %.1f; foot locking %s)\n", skating.mean,
              skating.left, skating.right, opts.foot_lock ? "on" : "off");
  return 0;
}

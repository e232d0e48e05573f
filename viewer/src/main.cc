// stride-viewer: draw a path, watch the character walk it, tune model orders live, export.
// No GL header here: only src/gl/ includes them (the renderer loads the functions).
#define GLFW_INCLUDE_NONE
#include <GLFW/glfw3.h>
#include <imgui.h>
#include <imgui_impl_glfw.h>
#include <imgui_impl_opengl3.h>
#include <stb_image_write.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <glm/gtc/matrix_transform.hpp>
#include <string>
#include <vector>

#include "app.h"
#include "cli_options.h"
#include "controller.h"
#include "gl/renderer.h"
#include "stride/engine/mannequin.h"
#include "ui.h"

namespace {

using stride::viewer::App;
using stride::viewer::ColorVertex;

constexpr const char* kControls =
    "controls: left click ground = add point (Shift+click on the path = insert one there), drag\n"
    "  point/handle (Alt: corner), right click point = delete, right drag = orbit, middle or\n"
    "  Shift+right drag = pan, wheel = zoom, Space = play/pause, , and . = step a frame,\n"
    "  1/2/3 = camera from the side/front/above, F = follow camera, Ctrl+Z/Ctrl+Y = undo/redo,\n"
    "  Delete = delete selected point, Ctrl+S = save the path, F2 = dump state (to --dump-state's\n"
    "  file or stride_state.json), Ctrl+Q = quit\n"
    "steering (--steer, or Playback > steer): Up/W = walk, faster; Down/S = slower, stop;\n"
    "  Left/Right or A/D = turn; a gamepad's left stick steers too; G = back to the path";

struct Input {
  double scroll = 0.0;
};
Input g_input;

void ScrollCallback(GLFWwindow*, double, double dy) { g_input.scroll += dy; }

glm::vec3 ToGlm(const Eigen::Vector3d& v) {
  return glm::vec3(static_cast<float>(v.x()), static_cast<float>(v.y()), static_cast<float>(v.z()));
}

using View = stride::viewer::ViewRect;
using stride::viewer::Project;

bool WritePng(stride::viewer::Renderer& r, const std::string& file, int w, int h,
              std::string* error) {
  std::vector<unsigned char> rgb;
  r.ReadPixels(w, h, &rgb);
  const std::string tmp = file + ".tmp";
  if (!stbi_write_png(tmp.c_str(), w, h, 3, rgb.data(), w * 3)) {
    *error = file + ": cannot write the PNG";
    return false;
  }
  std::error_code ec;
  std::filesystem::rename(tmp, file, ec);
  if (ec) {
    *error = file + ": " + ec.message();
    return false;
  }
  return true;
}

std::string DefaultAutosave() {
  const char* state = std::getenv("XDG_STATE_HOME");
  const char* home = std::getenv("HOME");
  if (state && *state) return std::string(state) + "/stride/autosave_path.json";
  if (home && *home) return std::string(home) + "/.local/state/stride/autosave_path.json";
  return "";
}

// What a frame draws, kept from frame to frame: once they have grown, a frame allocates nothing.
struct DrawScratch {
  std::vector<ColorVertex> lines, points, trail, bone_lines, feet, crowd_lines, clip_lines;
  std::vector<Eigen::Matrix4d> character_bones;
  std::vector<Eigen::Matrix4f> character_skin;
};

void DrawScene(App& app, stride::viewer::Renderer& r, const glm::mat4& vp, int w, int h,
               const View& view, const stride::Pose* pose, bool have_pose, DrawScratch& scratch) {
  using stride::kNumJoints;
  r.BeginFrame(w, h, view.x, h - view.y - view.h, view.w, view.h);
  r.DrawSky();
  glm::vec3 shadow(0, 0, 0.0001f);
  stride::WorldPose world;
  std::vector<Eigen::Matrix4d>& bones = scratch.character_bones;  // the character's, if shown
  bones.clear();
  if (have_pose) {
    app.DrawnJoints(*pose, &world, &bones);  // the character's bones too, retargeted once
    shadow = glm::vec3(world.position[0].x(), world.position[0].z(), 0.35f);
  }
  r.DrawGround(vp, app.display.camera.Eye(), shadow);
  // Path.
  std::vector<ColorVertex>& lines = scratch.lines;
  lines.clear();
  const glm::vec4 path_color(0.95f, 0.5f, 0.1f, 1.0f);
  // Steering: the track ahead (where the walker's newest key is and what the keys ask) in place
  // of the path, which is not followed then.
  static const std::vector<Eigen::Vector2d> kNone;
  const auto& poly = app.steer.on ? kNone : app.doc.polyline;
  if (app.steer.on) {
    const glm::vec4 track_color(0.2f, 0.75f, 0.9f, 1.0f);
    const auto& track = app.steer.track;
    const double s = app.BodyScale();
    for (size_t i = 1; i < track.size(); ++i) {
      lines.push_back({glm::vec3(s * track[i - 1].x(), 0.01f, s * track[i - 1].y()), track_color});
      lines.push_back({glm::vec3(s * track[i].x(), 0.01f, s * track[i].y()), track_color});
    }
    if (track.size() >= 2) {  // an arrowhead at its end
      const Eigen::Vector2d end = s * track.back();
      const Eigen::Vector2d d = track.back() - track[track.size() - 2];
      if (d.norm() > 1e-9) {
        const Eigen::Vector2d t = d.normalized(), n(-t.y(), t.x());
        for (double side : {-1.0, 1.0}) {
          const Eigen::Vector2d arm = end - 0.3 * t + side * 0.18 * n;
          lines.push_back({glm::vec3(end.x(), 0.01f, end.y()), track_color});
          lines.push_back({glm::vec3(arm.x(), 0.01f, arm.y()), track_color});
        }
      }
    }
  }
  for (size_t i = 1; i < poly.size(); ++i) {
    lines.push_back({glm::vec3(poly[i - 1].x(), 0.01f, poly[i - 1].y()), path_color});
    lines.push_back({glm::vec3(poly[i].x(), 0.01f, poly[i].y()), path_color});
  }
  // Its direction: an arrowhead every metre and a ring where it starts.
  {
    double walked = 0.0, next = 0.5;
    for (size_t i = 1; i < poly.size(); ++i) {
      const Eigen::Vector2d d = poly[i] - poly[i - 1];
      const double len = d.norm();
      if (len < 1e-9) continue;
      const Eigen::Vector2d t = d / len, n(-t.y(), t.x());
      while (walked + len >= next) {
        const Eigen::Vector2d at = poly[i - 1] + (next - walked) * t;
        for (double side : {-1.0, 1.0}) {
          const Eigen::Vector2d arm = at - 0.22 * t + side * 0.12 * n;
          lines.push_back({glm::vec3(at.x(), 0.01f, at.y()), path_color});
          lines.push_back({glm::vec3(arm.x(), 0.01f, arm.y()), path_color});
        }
        next += 1.0;
      }
      walked += len;
    }
    if (!poly.empty()) {
      const glm::vec4 start_color(0.2f, 0.75f, 0.3f, 1.0f);
      constexpr int kRing = 24;
      for (int k = 0; k < kRing; ++k) {
        const double a0 = 6.2831853 * k / kRing, a1 = 6.2831853 * (k + 1) / kRing;
        lines.push_back(
            {glm::vec3(poly[0].x() + 0.25 * std::cos(a0), 0.01f, poly[0].y() + 0.25 * std::sin(a0)),
             start_color});
        lines.push_back(
            {glm::vec3(poly[0].x() + 0.25 * std::cos(a1), 0.01f, poly[0].y() + 0.25 * std::sin(a1)),
             start_color});
      }
    }
  }
  // Footprints where the feet have planted so far: a sole's outline along the walk's heading.
  if (app.display.show_footprints && app.walk_ok) {
    for (const App::Footprint& fp : app.footprints) {
      if (fp.time > app.play.time) break;
      const Eigen::Vector2d f(std::sin(fp.heading), std::cos(fp.heading)), l(f.y(), -f.x());
      const double s = app.BodyScale();
      const Eigen::Vector2d c(fp.at.x(), fp.at.z());
      // The toe is planted: the sole reaches back from it.
      const Eigen::Vector2d corners[4] = {
          c + s * (0.03 * f + 0.045 * l), c + s * (0.03 * f - 0.045 * l),
          c + s * (-0.22 * f - 0.04 * l), c + s * (-0.22 * f + 0.04 * l)};
      const glm::vec4 col =
          fp.foot == 0 ? glm::vec4(0.2f, 0.3f, 0.6f, 0.8f) : glm::vec4(0.55f, 0.3f, 0.15f, 0.8f);
      for (int k = 0; k < 4; ++k) {
        const Eigen::Vector2d& a = corners[k];
        const Eigen::Vector2d& b = corners[(k + 1) % 4];
        lines.push_back({glm::vec3(a.x(), 0.008f, a.y()), col});
        lines.push_back({glm::vec3(b.x(), 0.008f, b.y()), col});
      }
    }
  }
  std::vector<ColorVertex>& points = scratch.points;
  points.clear();
  if (app.display.show_handles && !app.steer.on) {
    for (size_t i = 0; i < app.doc.path.points.size(); ++i) {
      const stride::PathPoint& p = app.doc.path.points[i];
      const glm::vec3 a(p.anchor.x(), 0.01f, p.anchor.y());
      const glm::vec4 hc(0.3f, 0.3f, 0.35f, 0.9f);
      for (const Eigen::Vector2d* hnd : {&p.handle_in, &p.handle_out}) {
        const glm::vec3 hp(hnd->x(), 0.01f, hnd->y());
        lines.push_back({a, hc});
        lines.push_back({hp, hc});
        points.push_back({hp, glm::vec4(0.3f, 0.3f, 0.34f, 0.8f)});
      }
      points.push_back({a, static_cast<int>(i) == app.doc.selected
                               ? glm::vec4(1.0f, 0.9f, 0.2f, 1.0f)
                               : glm::vec4(0.9f, 0.3f, 0.05f, 1.0f)});
    }
  }
  // The path, its handles and anchors lie on the ground: drawn over it without the depth test (no
  // dashes where the line and the ground meet in depth far away), and before the character, which
  // then hides what is behind it.
  r.DrawLines(lines, vp, false);
  r.DrawPoints(points, vp, 8.0f);
  if (app.display.show_trail) {
    std::vector<ColorVertex>& trail = scratch.trail;
    trail.clear();
    for (size_t i = 1; i < app.display.trail.size(); ++i) {
      const glm::vec4 c(0.15f, 0.55f, 0.35f, 0.3f + 0.7f * i / app.display.trail.size());
      trail.push_back({ToGlm(app.display.trail[i - 1]), c});
      trail.push_back({ToGlm(app.display.trail[i]), c});
    }
    r.DrawLines(trail, vp, true);
  }
  // Character.
  // The walker's skeleton lines and feet markers, drawn with the overlays after every mesh (one
  // render state for the meshes, one for the lines, one for the points).
  scratch.bone_lines.clear();
  scratch.feet.clear();
  bool walker_bones_depth = true;  // drawn without its mesh: in the scene, not over it
  if (have_pose) {
    const bool mesh = app.display.show != stride::viewer::ShowMode::kSkeleton && r.mesh_pass();
    walker_bones_depth = !mesh;
    if (mesh && app.has_character) {
      std::vector<Eigen::Matrix4f>& skin = scratch.character_skin;
      stride::CharacterSkinning(app.character_mesh, bones, &skin);
      const Eigen::Vector3f& c = app.character_mesh.color;
      r.DrawSkinned(2, vp, app.display.camera.Eye(), skin.data(), static_cast<int>(skin.size()),
                    glm::vec3(c.x(), c.y(), c.z()));
    } else if (mesh) {
      std::array<Eigen::Matrix4f, kNumJoints> skin;
      stride::SkinningMatrices(app.mesh, world, &skin);
      r.DrawSkinned(0, vp, app.display.camera.Eye(), skin.data(), kNumJoints,
                    glm::vec3(0.42f, 0.58f, 0.88f));
    }
    if (!mesh || app.display.show != stride::viewer::ShowMode::kMesh) {
      std::vector<ColorVertex>& bones = scratch.bone_lines;
      bones.clear();
      for (int j = 1; j < kNumJoints; ++j) {
        const glm::vec4 c(0.1f, 0.1f, 0.12f, 1.0f);
        bones.push_back({ToGlm(world.position[stride::kJointParents[j]]), c});
        bones.push_back({ToGlm(world.position[j]), c});
      }
    }
    if (app.display.show_contacts && app.walk_ok) {
      std::vector<ColorVertex>& feet = scratch.feet;
      feet.clear();
      const int k = std::max(0, app.walk.NearestKey(app.play.time));
      for (int foot = 0; foot < 2; ++foot) {
        const int toe = foot == 0 ? stride::kLeftToeJoint : stride::kRightToeJoint;
        const bool planted = app.walk.keys[k].lock_weight[foot] >= 0.99;
        feet.push_back(
            {ToGlm(world.position[toe]) + glm::vec3(0, 0.005f, 0),
             planted ? glm::vec4(0.1f, 0.8f, 0.3f, 1.0f) : glm::vec4(0.6f, 0.6f, 0.6f, 0.6f)});
      }
    }
  }
  // The crowd: culled to the view (a sphere about each character's hips), near characters with
  // the mannequin, far ones with its low-polygon version, each set in one instanced draw.
  // Lanes (the batch) or wandering walkers: both give each character's joints and matrices.
  auto draw_crowd = [&](const auto& b) {
    auto& c = app.crowd;
    c.near_joints.clear();
    c.far_joints.clear();
    const glm::vec3 eye = app.display.camera.Eye();
    constexpr float kRadius = 1.2f;  // metres: a character fits in it about its hips
    for (int i = 0; i < b.count(); ++i) {
      const Eigen::Vector3f p = b.JointPosition(i, 0);
      const glm::vec4 clip = vp * glm::vec4(p.x(), p.y(), p.z(), 1.0f);
      const float margin = kRadius * 2.0f;  // clip units of about a metre at any distance
      if (clip.w < -kRadius || std::abs(clip.x) > clip.w + margin ||
          std::abs(clip.y) > clip.w + margin)
        continue;
      auto& out = glm::length(glm::vec3(p.x(), p.y(), p.z()) - eye) > c.far_metres ? c.far_joints
                                                                                   : c.near_joints;
      const Eigen::Matrix4f* m = b.SkinningMatrices(i);
      out.insert(out.end(), m, m + kNumJoints);
      out[out.size() - kNumJoints](3, 0) = static_cast<float>(i + 1);  // its tint
    }
    c.drawn_near = static_cast<int>(c.near_joints.size() / kNumJoints);
    c.drawn_far = static_cast<int>(c.far_joints.size() / kNumJoints);
    const glm::vec3 color(0.62f, 0.6f, 0.58f);
    if (app.display.show != stride::viewer::ShowMode::kSkeleton && r.crowd_pass()) {
      if (c.drawn_near > 0)
        r.DrawCrowd(3, vp, eye, c.near_joints.data(), c.drawn_near, kNumJoints, color);
      if (c.drawn_far > 0)
        r.DrawCrowd(4, vp, eye, c.far_joints.data(), c.drawn_far, kNumJoints, color);
    } else {  // no crowd shader: their skeletons (drawn with the overlays)
      std::vector<ColorVertex>& bones = scratch.crowd_lines;
      for (int i = 0; i < b.count(); ++i)
        for (int j = 1; j < kNumJoints; ++j) {
          const Eigen::Vector3f a = b.JointPosition(i, stride::kJointParents[j]);
          const Eigen::Vector3f e = b.JointPosition(i, j);
          bones.push_back({glm::vec3(a.x(), a.y(), a.z()), glm::vec4(0.3f, 0.3f, 0.3f, 1.0f)});
          bones.push_back({glm::vec3(e.x(), e.y(), e.z()), glm::vec4(0.3f, 0.3f, 0.3f, 1.0f)});
        }
    }
  };
  scratch.crowd_lines.clear();
  if (app.crowd.ok) {
    const auto t0 = std::chrono::steady_clock::now();
    auto& c = app.crowd;
    if (c.wander)
      draw_crowd(c.wanderers);
    else
      draw_crowd(c.batch);
    c.draw_us =
        std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
  }
  // Mocap clip beside the walk.
  stride::Pose clip_pose;
  if (app.ClipPose(&clip_pose)) {
    stride::WorldPose cw;
    stride::ForwardKinematics(app.clip.skeleton, clip_pose, &cw);
    std::array<Eigen::Matrix4f, kNumJoints> skin;
    stride::SkinningMatrices(app.clip_mesh, cw, &skin);
    if (r.mesh_pass() && app.display.show != stride::viewer::ShowMode::kSkeleton)
      r.DrawSkinned(1, vp, app.display.camera.Eye(), skin.data(), kNumJoints,
                    glm::vec3(0.85f, 0.62f, 0.45f));
    std::vector<ColorVertex>& bones = scratch.clip_lines;
    bones.clear();
    if (app.display.show != stride::viewer::ShowMode::kMesh || !r.mesh_pass()) {
      for (int j = 1; j < kNumJoints; ++j) {
        const glm::vec4 c(0.35f, 0.2f, 0.1f, 1.0f);
        bones.push_back({ToGlm(cw.position[stride::kJointParents[j]]), c});
        bones.push_back({ToGlm(cw.position[j]), c});
      }
    }
  } else {
    scratch.clip_lines.clear();
  }
  // The overlays: lines in the scene (the crowd's and the clip's skeletons, the walker's when it
  // is drawn without its mesh), then the walker's bones over its mesh, then its feet markers.
  r.DrawLines(scratch.crowd_lines, vp, true);
  r.DrawLines(scratch.clip_lines, vp, true);
  r.DrawLines(scratch.bone_lines, vp, walker_bones_depth);
  r.DrawPoints(scratch.feet, vp, 9.0f);
  app.render_state_changes = r.state_changes();
  app.render_draws = r.draws();
  r.EndScene(w, h);
}

}  // namespace

int main(int argc, char** argv) {
  App app;
  const std::string source = STRIDE_SOURCE_DIR;
  std::string model_file = source + "/assets/default_model.json";
  if (!std::filesystem::exists(model_file))
    model_file = std::string(STRIDE_INSTALL_DATA) + "/default_model.json";
  app.shader_dir = std::filesystem::exists(source + "/shaders/skinned.vert")
                       ? source + "/shaders"
                       : std::string(STRIDE_INSTALL_DATA) + "/shaders";
  app.mocap_dir =
      std::getenv("STRIDE_MOCAP") ? std::getenv("STRIDE_MOCAP") : source + "/../shared/mocap/cmu";
  app.autosave_file = DefaultAutosave();
  app.echo_messages = true;
  std::string path_arg, screenshot, character_file, clip_file;
  std::vector<std::string> crowd_paths;
  bool steer = false;
  int crowd = 1;
  int frames = 60, exit_after = -1, width = 1280, height = 720, msaa = 4;
  {
    using stride_cli::AddDouble;
    using stride_cli::AddInt;
    CLI::App cli(
        "stride-viewer " STRIDE_VERSION
        ": draw a pelvis path with Bezier curves, watch the mannequin walk it, tune model orders.",
        "stride-viewer");
    cli.footer(kControls);
    cli.add_option("--model", model_file, "model (default: the bundled assets/default_model.json)")
        ->type_name("FILE");
    cli.add_option("--path", path_arg,
                   "start with this path (default: the autosaved one, else a preset)")
        ->type_name("FILE|preset:NAME");
    cli.add_option("--mocap", app.mocap_dir,
                   "training clips, for rate/cutoff refits (default ../shared/mocap/cmu)")
        ->type_name("DIR");
    cli.add_option("--character", character_file,
                   "walk your own rigged humanoid (.glb/.gltf) instead of the mannequin")
        ->type_name("FILE");
    cli.add_option("--clip", clip_file,
                   "play this mocap clip (BVH) beside the walker, stride-matched to it")
        ->type_name("FILE");
    AddInt(
        &cli, "--crowd", &crowd, [](int v) { return v >= 1 && v <= App::kMaxCrowd; },
        "a number of characters from 1 to 10000",
        "N characters: the walker and N - 1 more in lanes around the path (default 1)");
    cli.add_flag("--wander", app.crowd.wander,
                 "with --crowd N: the others wander a region around the path, keeping clear of "
                 "each other and of the walker (at most 500), instead of walking lanes");
    cli.add_option("--crowd-path", crowd_paths,
                   "with --crowd N: the others walk paths of their own, character i the i-th "
                   "path (round), instead of lanes around the walker's; repeat for more paths")
        ->type_name("FILE|preset:NAME");
    cli.add_flag("--steer", steer,
                 "start steering the walker with the keys (or a gamepad) instead of the path");
    cli.add_option("--shaders", app.shader_dir, "GLSL folder (default: the bundled shaders/)")
        ->type_name("DIR");
    cli.add_option_function<std::string>(
           "--size",
           [&width, &height](const std::string& v) {
             std::sscanf(v.c_str(), "%dx%d", &width, &height);
           },
           "window size (default 1280x720)")
        ->check(CLI::Validator(
            [](std::string& v) {
              int w = 0, h = 0;
              char rest = 0;
              return std::sscanf(v.c_str(), "%dx%d%c", &w, &h, &rest) == 2 && w >= 64 && h >= 64 &&
                             w <= 8192 && h <= 8192
                         ? std::string()
                         : "expects WxH, e.g. 1280x720 (64 to 8192 each), got '" + v + "'";
            },
            ""))
        ->type_name("WxH");
    cli.add_option("--screenshot", screenshot,
                   "render --frames frames (1/60 s of walk each), write FILE (PNG), exit")
        ->type_name("FILE");
    AddInt(
        &cli, "--frames", &frames, [](int v) { return v >= 1; }, "a number of frames >= 1",
        "frames before the screenshot (default 60)");
    cli.add_option("--dump-state", app.dump_state_file,
                   "write the state JSON at exit; F2 writes it (and FILE.png) at once")
        ->type_name("FILE");
    cli.add_option("--autosave", app.autosave_file,
                   "where unsaved path edits are kept (default "
                   "$XDG_STATE_HOME/stride/autosave_path.json)")
        ->type_name("FILE");
    cli.add_flag_callback(
        "--no-autosave", [&app] { app.autosave_file.clear(); }, "no autosave");
    AddDouble(
        &cli, "--fixed-step", &app.play.fixed_step, [](double v) { return v > 0 && v <= 1; },
        "seconds in (0, 1]", "advance S seconds of walk per frame (deterministic runs)", "S");
    AddInt(
        &cli, "--exit-after", &exit_after, [](int v) { return v >= 1; }, "a number of frames >= 1",
        "quit after N frames");
    AddInt(
        &cli, "--msaa", &msaa, [](int v) { return v >= 0 && v <= 16; }, "0 to 16 samples",
        "multisampling (default 4; 0 = off)");
    try {
      cli.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
      if (e.get_exit_code() == 0) return cli.exit(e);
      std::fprintf(stderr, "stride-viewer: %s (stride-viewer --help lists the options)\n",
                   e.what());
      return 2;
    }
  }
  if (!screenshot.empty() && app.play.fixed_step <= 0) app.play.fixed_step = 1.0 / 60.0;

  // Model and path before any window, so that errors are plain.
  std::string error;
  if (!app.LoadModel(model_file, &error)) {
    std::fprintf(stderr, "stride-viewer: %s\n", error.c_str());
    return 1;
  }
  std::snprintf(app.files.model, sizeof app.files.model, "%s", model_file.c_str());
  // A path argument: a file, or preset:NAME; false with the exit status in `status`.
  auto read_path = [&error](const std::string& arg, stride::BezierPath* path, int* status) {
    if (arg.rfind("preset:", 0) == 0) {
      if (stride::PathPreset(arg.substr(7), path)) return true;
      std::fprintf(stderr, "stride-viewer: unknown preset '%s'\n", arg.c_str());
      *status = 2;
      return false;
    }
    if (stride::LoadPath(arg, path, &error)) return true;
    std::fprintf(stderr, "stride-viewer: %s\n", error.c_str());
    *status = 1;
    return false;
  };
  int read_status = 0;
  stride::BezierPath start;
  for (const std::string& arg : crowd_paths) {
    stride::BezierPath p;
    if (!read_path(arg, &p, &read_status)) return read_status;
    stride::ArcLengthPath walkable;  // refused now, not when the crowd is made
    if (!walkable.Build(p, &error)) {
      std::fprintf(stderr, "stride-viewer: --crowd-path %s: %s\n", arg.c_str(), error.c_str());
      return 1;
    }
    app.crowd.paths.push_back(p);
    app.crowd.own_paths = true;
  }
  if (!path_arg.empty()) {
    if (!read_path(path_arg, &start, &read_status)) return read_status;
  } else if (!app.RestoreAutosave(&start) &&
             app.status.find("autosaved path") == std::string::npos) {
    stride::PathPreset("figure-eight", &start);  // no autosave yet: a preset to start from
  }
  app.SetPath(start, false);
  app.FramePath();
  if (!character_file.empty()) {
    if (!app.LoadCharacterFile(character_file, &error)) {
      std::fprintf(stderr, "stride-viewer: %s\n", error.c_str());
      return 1;
    }
    std::snprintf(app.files.character, sizeof app.files.character, "%s", character_file.c_str());
    app.Message("walking " + character_file);
  }
  if (!clip_file.empty()) {
    if (!app.LoadClipFile(clip_file, &error)) {
      std::fprintf(stderr, "stride-viewer: %s\n", error.c_str());
      return 1;
    }
    std::snprintf(app.files.clip, sizeof app.files.clip, "%s", clip_file.c_str());
    app.Message("playing " + clip_file + " beside the walker");
  }
  if (crowd > 1) app.SetCrowd(crowd);
  if (steer && !app.StartSteering(&error)) {
    std::fprintf(stderr, "stride-viewer: cannot steer: %s\n", error.c_str());
    return 1;
  }

  if (!glfwInit()) {
    std::fprintf(stderr,
                 "stride-viewer: no display (%s). Without a desktop, run it under Xvfb, e.g.\n"
                 "  xvfb-run -a -s '-screen 0 1280x720x24' stride-viewer --screenshot out.png "
                 "--frames 120\n",
                 std::getenv("DISPLAY") ? "cannot open it" : "DISPLAY is not set");
    return 1;
  }
  glfwWindowHint(GLFW_CONTEXT_VERSION_MAJOR, 3);
  glfwWindowHint(GLFW_CONTEXT_VERSION_MINOR, 3);
  glfwWindowHint(GLFW_OPENGL_PROFILE, GLFW_OPENGL_CORE_PROFILE);
  glfwWindowHint(GLFW_OPENGL_FORWARD_COMPAT, GLFW_TRUE);
  glfwWindowHint(GLFW_SAMPLES, msaa);
  GLFWwindow* window = glfwCreateWindow(width, height, "Stride", nullptr, nullptr);
  if (window == nullptr) {
    std::fprintf(stderr, "stride-viewer: could not open an OpenGL 3.3 window\n");
    glfwTerminate();
    return 1;
  }
  glfwMakeContextCurrent(window);
  glfwSwapInterval(screenshot.empty() ? 1 : 0);
  if (!stride::viewer::LoadGlFunctions(glfwGetProcAddress)) {
    std::fprintf(stderr, "stride-viewer: could not load OpenGL 3.3 functions\n");
    return 1;
  }
  glfwSetScrollCallback(window, ScrollCallback);
  // A press and release between two frames (fast typists, xdotool) must still count once.
  glfwSetInputMode(window, GLFW_STICKY_KEYS, GLFW_TRUE);
  glfwSetInputMode(window, GLFW_STICKY_MOUSE_BUTTONS, GLFW_TRUE);
  IMGUI_CHECKVERSION();
  ImGui::CreateContext();
  ImGui::GetIO().IniFilename = nullptr;  // the layout is fixed (and the tests rely on it)
  ImGui::StyleColorsDark();
  ImGui::GetStyle().WindowRounding = 0.0f;
  ImGui_ImplGlfw_InitForOpenGL(window, true);
  ImGui_ImplOpenGL3_Init("#version 330 core");
  int status = 0;
  {
    stride::viewer::Renderer renderer;  // GL objects die before the window
    std::vector<std::string> shader_errors;
    if (!renderer.Init(app.shader_dir, &shader_errors)) {
      for (const std::string& e : shader_errors) {
        std::fprintf(stderr, "stride-viewer: %s\n", e.c_str());
        app.Message("shader problem: " + e);
      }
    }
    stride::viewer::Controller controller;
    DrawScratch scratch;
    bool prev_keys[512] = {false};
    auto pressed = [&](int key) {
      const bool down = glfwGetKey(window, key) == GLFW_PRESS;
      const bool edge = down && !prev_keys[key];
      prev_keys[key] = down;
      return edge;
    };
    auto last = std::chrono::steady_clock::now();
    glm::mat4 vp(1.0f);
    int fb_w = width, fb_h = height;
    while (!glfwWindowShouldClose(window)) {
      glfwPollEvents();
      glfwGetFramebufferSize(window, &fb_w, &fb_h);
      if (fb_w <= 0 || fb_h <= 0) {  // minimised
        glfwWaitEventsTimeout(0.1);
        last = std::chrono::steady_clock::now();
        continue;
      }
      const auto now = std::chrono::steady_clock::now();
      const double dt = std::min(0.1, std::chrono::duration<double>(now - last).count());
      app.frame_ms = 1000.0 * std::chrono::duration<double>(now - last).count();
      if (app.frame > 30) {  // the first frames compile shaders and fill caches
        app.frame_ms_sum += app.frame_ms;
        ++app.frame_ms_count;
      }
      last = now;
      if (app.mesh_dirty) {
        renderer.SetMesh(0, app.mesh);
        app.mesh_dirty = false;
      }
      if (app.character_mesh_dirty) {
        renderer.SetMesh(2, app.character_mesh.geometry);
        app.character_mesh_dirty = false;
      }
      if (app.crowd.meshes_dirty) {
        renderer.SetMesh(3, app.crowd.near_mesh);
        renderer.SetMesh(4, app.crowd.far_mesh);
        app.crowd.meshes_dirty = false;
      }
      if (app.clip_mesh_dirty) {
        renderer.SetMesh(1, app.clip_mesh);
        app.clip_mesh_dirty = false;
      }
      // Window size in screen coordinates (mouse) may differ from the framebuffer (HiDPI).
      int win_w = 1, win_h = 1;
      glfwGetWindowSize(window, &win_w, &win_h);
      const double sx = static_cast<double>(fb_w) / win_w, sy = static_cast<double>(fb_h) / win_h;
      View view;
      view.x = static_cast<int>(std::lround(stride::viewer::PanelWidth(win_w) * sx));
      view.y = 0;
      view.w = std::max(1, fb_w - view.x);
      view.h =
          std::max(1, fb_h - static_cast<int>(std::lround(stride::viewer::kStatusHeight * sy)));
      const float aspect = static_cast<float>(view.w) / view.h;
      vp = app.display.camera.Projection(aspect) * app.display.camera.View();

      // Input: this frame's keys, mouse and gamepad, handed to the GL-free controller.
      ImGuiIO& io = ImGui::GetIO();
      stride::viewer::InputFrame input;
      auto down = [&](int key) { return glfwGetKey(window, key) == GLFW_PRESS; };
      input.ctrl = down(GLFW_KEY_LEFT_CONTROL) || down(GLFW_KEY_RIGHT_CONTROL);
      input.shift = down(GLFW_KEY_LEFT_SHIFT) || down(GLFW_KEY_RIGHT_SHIFT);
      input.alt = down(GLFW_KEY_LEFT_ALT) || down(GLFW_KEY_RIGHT_ALT);
      input.typing = io.WantTextInput;
      {
        using stride::viewer::Key;
        const std::pair<int, Key> keys[] = {{GLFW_KEY_Q, Key::kQ},
                                            {GLFW_KEY_Z, Key::kZ},
                                            {GLFW_KEY_Y, Key::kY},
                                            {GLFW_KEY_S, Key::kS},
                                            {GLFW_KEY_SPACE, Key::kSpace},
                                            {GLFW_KEY_F, Key::kF},
                                            {GLFW_KEY_1, Key::k1},
                                            {GLFW_KEY_2, Key::k2},
                                            {GLFW_KEY_3, Key::k3},
                                            {GLFW_KEY_PERIOD, Key::kPeriod},
                                            {GLFW_KEY_COMMA, Key::kComma},
                                            {GLFW_KEY_DELETE, Key::kDelete},
                                            {GLFW_KEY_BACKSPACE, Key::kDelete},
                                            {GLFW_KEY_F2, Key::kF2},
                                            {GLFW_KEY_G, Key::kG}};
        // Every key polled every frame, typing or not (a sticky press typed into a text field
        // is consumed there).
        for (const auto& [glfw_key, key] : keys)
          if (pressed(glfw_key)) input.pressed.push_back(key);
      }
      input.steer.up = down(GLFW_KEY_UP) || down(GLFW_KEY_W);
      input.steer.down = down(GLFW_KEY_DOWN) || down(GLFW_KEY_S);
      input.steer.left = down(GLFW_KEY_LEFT) || down(GLFW_KEY_A);
      input.steer.right = down(GLFW_KEY_RIGHT) || down(GLFW_KEY_D);
      GLFWgamepadstate pad;
      if (glfwJoystickIsGamepad(GLFW_JOYSTICK_1) && glfwGetGamepadState(GLFW_JOYSTICK_1, &pad)) {
        input.steer.stick_x = pad.axes[GLFW_GAMEPAD_AXIS_LEFT_X];
        input.steer.stick_y = -pad.axes[GLFW_GAMEPAD_AXIS_LEFT_Y];  // GLFW's y is down
      }
      input.dt = app.play.fixed_step > 0 ? app.play.fixed_step : dt;
      double mx, my;
      glfwGetCursorPos(window, &mx, &my);
      input.x = mx * sx;  // framebuffer pixels
      input.y = my * sy;
      input.pixel_scale = sx;
      input.left = glfwGetMouseButton(window, GLFW_MOUSE_BUTTON_LEFT) == GLFW_PRESS;
      input.right = glfwGetMouseButton(window, GLFW_MOUSE_BUTTON_RIGHT) == GLFW_PRESS;
      input.middle = glfwGetMouseButton(window, GLFW_MOUSE_BUTTON_MIDDLE) == GLFW_PRESS;
      // Over the panels: where they are, now (ImGui's WantCaptureMouse is a frame old: a move
      // from the panel into the view and a click within one frame must reach the ground, and one
      // the other way must not), or an ImGui item held (a slider dragged out over the view) or a
      // popup open (a combo's list may hang over the view).
      input.over_ui = input.x < view.x || input.y >= view.y + view.h || ImGui::IsAnyItemActive() ||
                      ImGui::IsPopupOpen("", ImGuiPopupFlags_AnyPopupId);
      input.scroll = g_input.scroll;
      g_input.scroll = 0.0;
      const stride::viewer::InputResult acted =
          controller.Frame(app, input, vp, view, static_cast<float>(fb_h));
      if (acted.quit) glfwSetWindowShouldClose(window, GLFW_TRUE);
      const bool dump_now = acted.dump_state;

      // Update, then the panels (which may change the model or the path), then the pose of this
      // frame: a change made in the panels is drawn in this very frame.
      app.Update(dt);
      ImGui_ImplOpenGL3_NewFrame();
      ImGui_ImplGlfw_NewFrame();
      ImGui::NewFrame();
      stride::viewer::DrawPanels(app, win_w, win_h);
      ImGui::Render();
      const auto pose_start = std::chrono::steady_clock::now();
      stride::Pose pose;
      const bool have_pose = app.CurrentPose(&pose);
      app.drawn_pose = pose;
      app.has_drawn_pose = have_pose;
      app.pose_us =
          std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - pose_start)
              .count();
      if (app.display.camera.follow && have_pose) {
        const glm::vec3 goal(static_cast<float>(pose.root.x() * app.BodyScale()), 0.9f,
                             static_cast<float>(pose.root.z() * app.BodyScale()));
        app.display.camera.target +=
            (goal - app.display.camera.target) * static_cast<float>(std::min(1.0, 4.0 * dt + 0.02));
      }
      vp = app.display.camera.Projection(aspect) * app.display.camera.View();
      app.view_rect = {static_cast<float>(view.x), static_cast<float>(view.y),
                       static_cast<float>(view.x + view.w), static_cast<float>(view.y + view.h)};
      DrawScene(app, renderer, vp, fb_w, fb_h, view, &pose, have_pose, scratch);
      ImGui_ImplOpenGL3_RenderDrawData(ImGui::GetDrawData());
      ++app.frame;
      if (app.live.reident_pending) {
        renderer.Finish();
        app.live.reident_ms = std::chrono::duration<double, std::milli>(
                                  std::chrono::steady_clock::now() - app.live.reident_start)
                                  .count();
        app.live.reident_pending = false;
      }
      if (dump_now) {
        std::string err;
        const std::string file = app.DumpFile();
        if (!app.DumpState(file, vp, fb_w, fb_h, &err) ||
            !WritePng(renderer, file + ".png", fb_w, fb_h, &err))
          app.Message("dump failed: " + err);
        else
          app.Message("state written to " + file + " (and " + file + ".png)");
      }
      if (app.display.screenshot_request) {
        app.display.screenshot_request = false;
        std::string err;
        std::string file;
        do {  // the next free name
          file = "stride_screenshot_" + std::to_string(++app.display.screenshots_taken) + ".png";
        } while (std::filesystem::exists(file) && app.display.screenshots_taken < 100000);
        app.Message(WritePng(renderer, file, fb_w, fb_h, &err) ? "screenshot written to " + file
                                                               : "screenshot failed: " + err);
      }
      if (app.display.recording) {
        std::string err;
        char name[64];
        std::snprintf(name, sizeof name, "/frame_%05ld.png", app.display.recorded_frames);
        std::error_code ec;
        std::filesystem::create_directories(app.display.record_dir, ec);
        if (ec ||
            !WritePng(renderer, app.display.record_dir + std::string(name), fb_w, fb_h, &err)) {
          app.display.recording = false;
          app.Message("recording stopped: " +
                      (ec ? std::string(app.display.record_dir) + ": " + ec.message() : err));
        } else {
          ++app.display.recorded_frames;
        }
      }
      if (!screenshot.empty() && app.frame >= frames) {
        std::string err;
        if (!WritePng(renderer, screenshot, fb_w, fb_h, &err)) {
          std::fprintf(stderr, "stride-viewer: %s\n", err.c_str());
          status = 1;
        }
        glfwSetWindowShouldClose(window, GLFW_TRUE);
      }
      if (exit_after > 0 && app.frame >= exit_after) glfwSetWindowShouldClose(window, GLFW_TRUE);
      glfwSwapBuffers(window);
    }
    // Let a running job finish before its results' owner goes away.
    while (app.worker.busy()) {
      app.worker.Poll();
      glfwWaitEventsTimeout(0.01);
    }
    if (!app.dump_state_file.empty()) {
      std::string err;
      if (!app.DumpState(app.dump_state_file, vp, fb_w, fb_h, &err)) {
        std::fprintf(stderr, "stride-viewer: %s\n", err.c_str());
        status = 1;
      }
    }
  }
  ImGui_ImplOpenGL3_Shutdown();
  ImGui_ImplGlfw_Shutdown();
  ImGui::DestroyContext();
  glfwDestroyWindow(window);
  glfwTerminate();
  return status;
}

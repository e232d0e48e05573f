// Checks of viewer screenshots against engine: the mesh's pixels lie around the screen projections
// of the joints that engine's forward kinematics gives for the frame, the grid shows, and two
// screenshots some frames apart differ where the character moved.
// usage: viewer_check pose STATE.json SHOT.png
//        viewer_check moved STATE_A.json SHOT_A.png STATE_B.json SHOT_B.png
//        viewer_check path STATE.json SHOT.png     (the path's anchors are drawn where they are)
//        viewer_check crowd STATE.json SHOT.png ALONE.png  (a crowd's screenshot and the same
//                     frame with the walker alone: every character of the crowd in view is drawn
//                     around its hips, and nothing is drawn where none of them is)
#include <stb_image.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "stride/engine/character.h"
#include "stride/engine/locomotion.h"
#include "stride/engine/model_file.h"
#include "stride/engine/synthesizer.h"

namespace {

using nlohmann::json;

struct Image {
  int w = 0, h = 0;
  std::vector<unsigned char> rgb;
  const unsigned char* at(int x, int y) const { return &rgb[(static_cast<size_t>(y) * w + x) * 3]; }
};

bool LoadPng(const std::string& f, Image* img) {
  int n = 0;
  unsigned char* d = stbi_load(f.c_str(), &img->w, &img->h, &n, 3);
  if (!d) {
    std::fprintf(stderr, "%s: cannot read the PNG\n", f.c_str());
    return false;
  }
  img->rgb.assign(d, d + static_cast<size_t>(img->w) * img->h * 3);
  stbi_image_free(d);
  return true;
}

bool LoadJson(const std::string& f, json* j) {
  std::ifstream in(f);
  if (!in) {
    std::fprintf(stderr, "%s: cannot read\n", f.c_str());
    return false;
  }
  *j = json::parse(in, nullptr, false);
  return !j->is_discarded();
}

// The mannequin's blue: clearly bluer than the grey ground, sky and path. A user's character is
// drawn in its own base colour: a pixel of it is that colour lit (a multiple of it, within 22
// levels) and not dark.
Eigen::Vector3d g_character_color(-1, -1, -1);
bool MeshPixel(const unsigned char* p) {
  if (g_character_color.x() < 0) return p[2] > p[0] + 25 && p[2] > p[1] + 5;
  const Eigen::Vector3d q(p[0], p[1], p[2]), c = 255.0 * g_character_color;
  const double k = q.dot(c) / std::max(1e-9, c.dot(c));
  return k > 0.55 && (q - k * c).norm() < 22.0;
}

struct Frame {
  json state;
  Image img;
  std::vector<Eigen::Vector2d> joints;  // engine FK projected, pixels
  double view[4];
};

bool Project(const json& vpj, const double view[4], const Eigen::Vector3d& p,
             Eigen::Vector2d* out) {
  Eigen::Matrix4d vp;
  for (int c = 0; c < 4; ++c)
    for (int r = 0; r < 4; ++r) vp(r, c) = vpj[c * 4 + r].get<double>();
  const Eigen::Vector4d q = vp * Eigen::Vector4d(p.x(), p.y(), p.z(), 1.0);
  if (q.w() <= 1e-9) return false;
  const double w = view[2] - view[0], h = view[3] - view[1];
  *out = Eigen::Vector2d(view[0] + (q.x() / q.w() * 0.5 + 0.5) * w,
                         view[1] + (1.0 - (q.y() / q.w() * 0.5 + 0.5)) * h);
  return true;
}

// Loads a frame and computes the joints with engine: the walk the viewer shows, re-synthesized
// here.
bool LoadFrame(const std::string& state_file, const std::string& png, Frame* f) {
  if (!LoadJson(state_file, &f->state) || !LoadPng(png, &f->img)) return false;
  const json& s = f->state;
  for (int k = 0; k < 4; ++k) f->view[k] = s["view"][k].get<double>();
  stride::WalkModel model;
  std::string err;
  if (!stride::LoadWalkModel(s["model_file"].get<std::string>(), &model, &err)) {
    std::fprintf(stderr, "%s\n", err.c_str());
    return false;
  }
  stride::BezierPath path;
  path.closed = s["path"]["closed"].get<bool>();
  for (size_t i = 0; i < s["path"]["control_points"].size(); ++i) {
    stride::PathPoint p;
    p.anchor = {s["path"]["control_points"][i][0].get<double>(),
                s["path"]["control_points"][i][1].get<double>()};
    p.handle_in = {s["path"]["handles"][i][0][0].get<double>(),
                   s["path"]["handles"][i][0][1].get<double>()};
    p.handle_out = {s["path"]["handles"][i][1][0].get<double>(),
                    s["path"]["handles"][i][1][1].get<double>()};
    if (s["path"].contains("speeds")) p.speed = s["path"]["speeds"][i].get<double>();
    path.points.push_back(p);
  }
  stride::SynthOptions o;
  o.speed = s["speed"].get<double>();
  o.foot_lock = s["foot_lock"].get<bool>();
  o.duration = s["synth_duration"].get<double>();
  if (s.contains("curve_accel")) o.curve_accel = s["curve_accel"].get<double>();
  if (path.closed) {
    o.stop_at_end = false;
    o.start_arc = s["synth_start_arc"].get<double>();
    o.stand_at_ends = !s["synth_continued"].get<bool>();
  }
  // A user's character: the walk is made on the path shrunk by its leg ratio (at speed / ratio)
  // and retargeted onto it, as `stride synth --character` does.
  stride::Character character;
  const bool on_character = s.contains("character") && !s["character"].is_null();
  if (on_character) {
    if (!stride::LoadCharacter(s["character"]["file"].get<std::string>(), stride::WalkBodyOf(model),
                               nullptr, &character, &err)) {
      std::fprintf(stderr, "%s\n", err.c_str());
      return false;
    }
    for (stride::PathPoint& p : path.points) {
      p.anchor /= character.scale;
      p.handle_in /= character.scale;
      p.handle_out /= character.scale;
      p.speed /= character.scale;
    }
    o.speed /= character.scale;
    o.curve_accel /= character.scale;
    o.speed_accel /= character.scale;
    for (int k = 0; k < 3; ++k) g_character_color[k] = s["character"]["color"][k].get<double>();
  }
  stride::Walk walk;
  if (s.value("synth_stream", false)) {
    // A closed path's stream: the same follower stepped from the same start to the frame's time.
    if (s.contains("synth_start_step")) o.start_step = s["synth_start_step"].get<long>();
    stride::LocomotionModel loco;
    stride::PathFollower follower;
    stride::CharacterState state;
    if (!stride::BuildLocomotion(model, &loco, &err) || !follower.Build(loco, path, o, &err) ||
        !stride::StartOnPath(loco, follower, stride::StreamOptions(), o.start_step, &state, &walk,
                             &err)) {
      std::fprintf(stderr, "stream: %s\n", err.c_str());
      return false;
    }
    walk.foot_lock = o.foot_lock;
    while (walk.keys.size() < 2 || walk.duration < s["time"].get<double>() + 1.0)
      stride::StepPath(loco, follower, &state, &walk);
  } else if (!stride::SynthesizeWalk(model, path, o, &walk, &err)) {
    std::fprintf(stderr, "synthesis: %s\n", err.c_str());
    return false;
  }
  // The joints are those of the frame drawn; during a cross-fade they blend in the walk before
  // the last edit, which this check cannot rebuild: the test dumps again once the fade is over.
  if (s.value("fading", false)) {
    std::fprintf(stderr, "FAIL: %s was written during a cross-fade (blend %.3f)\n",
                 state_file.c_str(), s.value("fade_blend", -1.0));
    return false;
  }
  stride::Pose pose;
  walk.Sample(s["time"].get<double>(), &pose);
  stride::WorldPose world;
  stride::ForwardKinematics(walk.skeleton, pose, &world);
  if (on_character) {  // the joints drawn are the rig's mapped bones (unmapped: the parent's)
    stride::BonePose bones;
    std::vector<Eigen::Matrix4d> bw;
    stride::RetargetPose(character, walk.skeleton, pose, &bones);
    stride::CharacterWorld(character, bones, &bw);
    // Its feet held by its own leg IK where the walk's locks hold the mannequin's toes, on them,
    // grown with the rig (not mid-fade: checked above).
    std::array<double, 2> weight;
    std::array<Eigen::Vector3d, 2> plant;
    walk.SampleLocks(s["time"].get<double>(), &weight, &plant);
    stride::HoldRigFeetOnPose(character, walk.skeleton, pose, walk.toe_floor, weight, &bones, &bw);
    for (int j = 0; j < stride::kNumJoints; ++j) {
      const int b = character.bone_of[j];
      world.position[j] = b >= 0 ? Eigen::Vector3d(bw[b].block<3, 1>(0, 3))
                                 : world.position[std::max(0, stride::kJointParents[j])];
    }
  }
  double worst = 0;
  for (int j = 0; j < stride::kNumJoints; ++j) {
    const json& dj = s["joints"][j];
    worst = std::max(worst, (world.position[j] - Eigen::Vector3d(dj[0], dj[1], dj[2])).norm());
    Eigen::Vector2d px;
    if (!Project(s["view_proj"], f->view, world.position[j], &px)) return false;
    f->joints.push_back(px);
  }
  std::printf("%s: t = %.3f s, frame %d; engine FK vs the viewer's own joints: %.2e m\n",
              state_file.c_str(), s["time"].get<double>(), s["frame"].get<int>(), worst);
  if (worst > 1e-6) {
    std::fprintf(stderr, "FAIL: the viewer shows another pose than engine's FK (%.3g m)\n", worst);
    return false;
  }
  return true;
}

bool InView(const Frame& f, double x, double y) {
  return x >= f.view[0] + 2 && x < f.view[2] - 2 && y >= f.view[1] + 2 && y < f.view[3] - 2;
}

double NearestJoint(const Frame& f, double x, double y) {
  double best = 1e9;
  for (const Eigen::Vector2d& j : f.joints)
    best = std::min(best, (j - Eigen::Vector2d(x, y)).norm());
  return best;
}

int CheckPose(const Frame& f) {
  int fails = 0, visible = 0, covered = 0;
  for (const Eigen::Vector2d& j : f.joints) {
    if (!InView(f, j.x(), j.y())) continue;
    ++visible;
    bool hit = false;
    for (int dy = -6; dy <= 6 && !hit; ++dy)
      for (int dx = -6; dx <= 6 && !hit; ++dx) {
        const int x = static_cast<int>(j.x()) + dx, y = static_cast<int>(j.y()) + dy;
        if (x >= 0 && y >= 0 && x < f.img.w && y < f.img.h && MeshPixel(f.img.at(x, y))) hit = true;
      }
    covered += hit;
  }
  // Mesh pixels far from every joint would be a mesh drawn where FK does not put it.
  int mesh = 0, far = 0;
  double span = 0;
  for (const Eigen::Vector2d& a : f.joints)
    for (const Eigen::Vector2d& b : f.joints) span = std::max(span, (a - b).norm());
  for (int y = 0; y < f.img.h; ++y)
    for (int x = 0; x < f.img.w; ++x) {
      if (!InView(f, x, y) || !MeshPixel(f.img.at(x, y))) continue;
      ++mesh;
      if (NearestJoint(f, x, y) > 0.25 * span + 8) ++far;
    }
  std::printf(
      "  joints in view %d, with mesh pixels within 6 px %d; mesh pixels %d, far from every "
      "joint %d (figure %.0f px tall)\n",
      visible, covered, mesh, far, span);
  if (visible < 15 || covered < visible) {
    std::fprintf(stderr, "FAIL: mesh missing around %d joint(s)\n", visible - covered);
    ++fails;
  }
  if (mesh < 200 || far > mesh / 50) {
    std::fprintf(stderr, "FAIL: mesh pixels not where FK puts the joints\n");
    ++fails;
  }
  // The grid: along rows of the ground, darker lines alternate with the lighter ground.
  int rows_with_grid = 0;
  for (double fy : {0.75, 0.85, 0.95}) {
    const int y = static_cast<int>(f.view[1] + fy * (f.view[3] - f.view[1]));
    std::vector<double> lum;
    for (int x = static_cast<int>(f.view[0]) + 4; x < static_cast<int>(f.view[2]) - 4; ++x) {
      const unsigned char* p = f.img.at(x, y);
      lum.push_back(0.3 * p[0] + 0.59 * p[1] + 0.11 * p[2]);
    }
    int lines = 0;
    for (size_t i = 3; i + 3 < lum.size(); ++i) {
      const double around = 0.5 * (lum[i - 3] + lum[i + 3]);
      if (lum[i] < around - 12 && lum[i] <= lum[i - 1] && lum[i] <= lum[i + 1]) ++lines;
    }
    if (lines >= 4) ++rows_with_grid;
  }
  std::printf("  ground rows showing grid lines: %d of 3\n", rows_with_grid);
  if (rows_with_grid < 2) {
    std::fprintf(stderr, "FAIL: no grid on the ground\n");
    ++fails;
  }
  return fails;
}

int CheckMoved(const Frame& a, const Frame& b) {
  int diff = 0, near = 0;
  for (int y = 0; y < a.img.h; ++y)
    for (int x = 0; x < a.img.w; ++x) {
      if (!InView(a, x, y)) continue;
      const unsigned char* p = a.img.at(x, y);
      const unsigned char* q = b.img.at(x, y);
      if (std::abs(p[0] - q[0]) + std::abs(p[1] - q[1]) + std::abs(p[2] - q[2]) < 60) continue;
      ++diff;
      if (std::min(NearestJoint(a, x, y), NearestJoint(b, x, y)) < 60) ++near;
    }
  const double moved = (a.joints[0] - b.joints[0]).norm();
  std::printf(
      "  pelvis moved %.1f px on screen; %d pixels differ, %d of them within 60 px of the "
      "character\n",
      moved, diff, near);
  if (diff < 100 || near < 0.95 * diff) {
    std::fprintf(stderr, "FAIL: the screenshots do not differ where the character moved\n");
    return 1;
  }
  return 0;
}

int CheckPath(const Frame& f) {
  // Each anchor is drawn (orange marker or the selected yellow one) at its projection.
  int fails = 0;
  const json& cps = f.state["path"]["control_points"];
  for (size_t i = 0; i < cps.size(); ++i) {
    Eigen::Vector2d px;
    if (!Project(f.state["view_proj"], f.view, Eigen::Vector3d(cps[i][0], 0.0, cps[i][1]), &px))
      continue;
    bool found = false;
    for (int dy = -4; dy <= 4 && !found; ++dy)
      for (int dx = -4; dx <= 4 && !found; ++dx) {
        const int x = static_cast<int>(px.x()) + dx, y = static_cast<int>(px.y()) + dy;
        if (x < 0 || y < 0 || x >= f.img.w || y >= f.img.h) continue;
        const unsigned char* p = f.img.at(x, y);
        if (p[0] > 180 && p[2] < 90) found = true;  // orange or yellow
      }
    std::printf("  anchor %zu at (%.0f, %.0f) px: %s\n", i, px.x(), px.y(),
                found ? "drawn" : "MISSING");
    if (!found) ++fails;
  }
  return fails;
}

int CheckCrowd(const Frame& f, const Image& alone) {
  const json& crowd = f.state["crowd"];
  if (alone.w != f.img.w || alone.h != f.img.h || crowd.size() < 2) {
    std::fprintf(stderr, "FAIL: no crowd in the state, or the two screenshots differ in size\n");
    return 1;
  }
  auto differs = [&](int x, int y) {
    const unsigned char* p = f.img.at(x, y);
    const unsigned char* q = alone.at(x, y);
    return std::abs(p[0] - q[0]) + std::abs(p[1] - q[1]) + std::abs(p[2] - q[2]) >= 40;
  };
  // The crowd's hips on the screen (the first entry is the walker, drawn in both).
  std::vector<Eigen::Vector2d> hips;
  int visible = 0, drawn = 0;
  for (size_t i = 1; i < crowd.size(); ++i) {
    Eigen::Vector2d px;
    const Eigen::Vector3d at(crowd[i][0].get<double>(), 0.9, crowd[i][1].get<double>());
    if (!Project(f.state["view_proj"], f.view, at, &px)) continue;
    hips.push_back(px);
    if (!InView(f, px.x(), px.y()) || !InView(f, px.x(), px.y() + 40)) continue;
    ++visible;
    bool hit = false;
    for (int dy = -8; dy <= 8 && !hit; ++dy)
      for (int dx = -8; dx <= 8 && !hit; ++dx) {
        const int x = static_cast<int>(px.x()) + dx, y = static_cast<int>(px.y()) + dy;
        if (InView(f, x, y) && differs(x, y)) hit = true;
      }
    drawn += hit;
  }
  int diff = 0, stray = 0;
  for (int y = 0; y < f.img.h; ++y)
    for (int x = 0; x < f.img.w; ++x) {
      if (!InView(f, x, y) || !differs(x, y)) continue;
      ++diff;
      double best = 1e9;
      for (const Eigen::Vector2d& h : hips)
        best = std::min(best, (h - Eigen::Vector2d(x, y)).norm());
      if (best > 160) ++stray;
    }
  std::printf(
      "  crowd of %zu: %d in view, %d of them drawn around their hips; %d pixels differ from the "
      "walker alone, %d of them far from every character\n",
      crowd.size() - 1, visible, drawn, diff, stray);
  int fails = 0;
  if (visible < 5 || drawn < visible) {
    std::fprintf(stderr, "FAIL: %d character(s) of the crowd not drawn\n", visible - drawn);
    ++fails;
  }
  if (stray > diff / 100) {
    std::fprintf(stderr, "FAIL: the crowd drawn where none of its characters is\n");
    ++fails;
  }
  return fails;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 4) {
    std::fprintf(stderr,
                 "usage: viewer_check pose|path STATE PNG | moved STATE_A PNG_A STATE_B PNG_B | "
                 "crowd STATE PNG ALONE_PNG\n");
    return 2;
  }
  const std::string mode = argv[1];
  Frame a;
  if (!LoadFrame(argv[2], argv[3], &a)) return 1;
  int fails = 0;
  if (mode == "pose") {
    fails = CheckPose(a);
  } else if (mode == "path") {
    fails = CheckPath(a);
  } else if (mode == "crowd" && argc >= 5) {
    Image alone;
    if (!LoadPng(argv[4], &alone)) return 1;
    fails = CheckCrowd(a, alone);
  } else if (mode == "moved" && argc >= 6) {
    Frame b;
    if (!LoadFrame(argv[4], argv[5], &b)) return 1;
    fails = CheckMoved(a, b);
  } else {
    std::fprintf(stderr, "unknown mode %s\n", mode.c_str());
    return 2;
  }
  std::printf(fails == 0 ? "  ok\n" : "  %d check(s) failed\n", fails);
  return fails == 0 ? 0 : 1;
}

// The viewer's logic without a window: nothing a person does breaks it. Slider extremes on every
// subsystem, empty and one-point paths, undo/redo, a model file that fails to load (the previous
// model stays), autosave, export from the app, and the state JSON.
#include "app.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <thread>

#include "stride/engine/exp_map.h"
#include "stride/engine/gait_metrics.h"
#include "stride/engine/walk_export.h"
#include "stride/ident/bvh_import.h"
#include "test_data.h"

namespace stride::viewer {
namespace {

const std::string kModel = std::string(STRIDE_SOURCE_DIR) + "/assets/default_model.json";

// A path preset by name (a test failure when there is none).
BezierPath Preset(const std::string& name) {
  BezierPath p;
  EXPECT_TRUE(PathPreset(name, &p)) << name;
  return p;
}

// Polls the worker until its job is done; a job still running after 10 minutes is a hang and
// fails the test (a generous bound: no speed is asserted, only that the job ends).
void WaitForWorker(App* app) {
  const auto give_up = std::chrono::steady_clock::now() + std::chrono::minutes(10);
  while (app->worker.busy() && std::chrono::steady_clock::now() < give_up) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
    app->worker.Poll();
  }
  app->worker.Poll();
  if (app->worker.busy())
    ADD_FAILURE() << "the worker's job '" << app->worker.label() << "' did not end";
}

bool FinitePose(const App& app) {
  Pose p;
  if (!app.CurrentPose(&p)) return false;
  if (!p.root.allFinite()) return false;
  for (const auto& q : p.local)
    if (!q.coeffs().allFinite()) return false;
  return true;
}

TEST(ViewerApp, OrderSlidersAtTheirExtremesKeepAFiniteWalk) {
  App app;
  std::string err;
  ASSERT_TRUE(app.LoadModel(kModel, &err)) << err;
  WaitForWorker(&app);
  ASSERT_TRUE(app.live.idents_ready);
  app.SetPath(Preset("circle"));
  for (int s = 0; s < static_cast<int>(app.model.subsystems.size()); ++s) {
    const int original = app.model.subsystems[s].order();
    // The top of the slider for the narrow subsystems (seconds for the wide chains: the viewer
    // runs those on its worker thread, as here).
    const bool narrow = app.model.subsystems[s].model.outputs() <= 3;
    for (int n : {1, narrow ? MaxOrder(app, s) : kSyncOrderLimit + 5, original}) {
      app.SetOrder(s, n);
      WaitForWorker(&app);
      EXPECT_EQ(app.model.subsystems[s].order(), n) << app.model.subsystems[s].name;
      ASSERT_TRUE(app.walk_ok) << app.walk_error;
      for (double t : {0.5, 5.0, 30.0}) {
        app.play.time = t;
        ASSERT_TRUE(FinitePose(app)) << app.model.subsystems[s].name << " order " << n;
      }
    }
    // Out of range: refused with a message, the model unchanged.
    app.SetOrder(s, MaxOrder(app, s) + 1);
    EXPECT_EQ(app.model.subsystems[s].order(), original);
  }
  // Back at the model's orders, the held-out figures of the model file are shown again.
  EXPECT_FALSE(app.model.subsystems[1].held_out.empty());
}

TEST(ViewerApp, HeldOutScoringFromThePackReproducesTheModelFile) {
  App app;
  std::string err;
  ASSERT_TRUE(app.LoadModel(kModel, &err)) << err;
  WaitForWorker(&app);
  const int s = 1;  // left_leg
  const std::map<std::string, double> stored = app.model.subsystems[s].held_out;
  ASSERT_TRUE(stored.count("fit_measured"));
  app.model.subsystems[s].held_out.clear();
  app.ScoreHeldOut(s);
  WaitForWorker(&app);
  const auto& got = app.model.subsystems[s].held_out;
  ASSERT_TRUE(got.count("fit_measured")) << app.status;
  // Same folds and pipeline as `stride fit`; the pack is single precision.
  EXPECT_NEAR(got.at("fit_measured"), stored.at("fit_measured"), 0.5);
  EXPECT_NEAR(got.at("angle_err_measured_deg"), stored.at("angle_err_measured_deg"), 0.1);
  EXPECT_NEAR(got.at("fit_b0_measured"), stored.at("fit_b0_measured"), 0.5);
}

TEST(ViewerApp, AlphaChangesReidentifyOnTheWorker) {
  App app;
  std::string err;
  ASSERT_TRUE(app.LoadModel(kModel, &err)) << err;
  WaitForWorker(&app);
  app.SetPath(Preset("line"));
  const int s = 3;  // spine
  const int order = app.model.subsystems[s].order();
  const int max_before = MaxOrder(app, s);
  const int alpha = app.model.subsystems[s].alpha - 2;
  ASSERT_GT(alpha, order / 3);
  app.SetAlpha(s, alpha);
  // On the worker: the new alpha is applied when its job is polled, not before.
  EXPECT_TRUE(app.worker.busy());
  EXPECT_NE(app.model.subsystems[s].alpha, alpha);
  WaitForWorker(&app);
  EXPECT_EQ(app.model.subsystems[s].alpha, alpha);
  EXPECT_EQ(app.model.subsystems[s].order(), order);
  EXPECT_LT(MaxOrder(app, s), max_before);  // fewer block rows: a smaller largest order
  EXPECT_TRUE(app.walk_ok);
  EXPECT_TRUE(FinitePose(app));
  // A rate/cutoff refit without the clips says what it needs.
  app.mocap_dir = "/nonexistent-mocap";
  app.Refit(25.0, 0.3);
  EXPECT_NE(app.status.find("/nonexistent-mocap"), std::string::npos) << app.status;
  EXPECT_FALSE(app.worker.busy());
}

TEST(ViewerApp, PlaysAMocapClipBesideTheWalk) {
  STRIDE_REQUIRE_MOCAP();
  App app;
  std::string err;
  ASSERT_TRUE(app.LoadModel(kModel, &err)) << err;
  ASSERT_TRUE(app.LoadClipFile(testing::MocapDir() + "/07_01.bvh", &err)) << err;
  EXPECT_TRUE(app.has_clip);
  EXPECT_GT(app.clip_mesh.vertices(), 1000);
  Pose a, b;
  app.play.time = 0.5;
  ASSERT_TRUE(app.ClipPose(&a));
  app.play.time = 1.0;
  ASSERT_TRUE(app.ClipPose(&b));
  EXPECT_GT((a.root - b.root).norm(), 0.2);  // it walks
  EXPECT_FALSE(app.LoadClipFile("/nonexistent.bvh", &err));
  EXPECT_TRUE(app.has_clip);  // the previous clip stays
}

// Issue 12, bug 4: the clip played at its own recorded place (often off-screen) and jumped back
// every loop. It is now a ghost of the walker: beside it, heading with it, its strides matched to
// the walker's so that the left feet land together, with no jump as its loops go round.
TEST(ViewerApp, TheMocapClipWalksBesideTheWalkerInStep) {
  STRIDE_REQUIRE_MOCAP();
  App app;
  std::string err;
  ASSERT_TRUE(app.LoadModel(kModel, &err)) << err;
  app.SetPath(Preset("circle"), false);
  ASSERT_TRUE(app.walk_ok);
  ASSERT_TRUE(app.LoadClipFile(testing::MocapDir() + "/07_01.bvh", &err)) << err;
  ASSERT_GE(app.ghost.onsets.size(), 2u);  // 2.6 s: one whole stride between two onsets
  ASSERT_GE(app.walk_onsets.size(), 10u);
  // Where a toe is planted: low (4 cm over the clip's lowest toe) on its floor.
  std::vector<double> heights;
  WorldPose w;
  for (const Pose& f : app.clip.frames) {
    ForwardKinematics(app.clip.skeleton, f, &w);
    heights.push_back(w.position[kLeftToeJoint].y());
  }
  const double floor = Percentile(heights, 0.05);
  Pose walker, ghost, previous;
  int walking = 0, together = 0;
  double worst_gap = 0.0, worst_step = 0.0;
  for (double t = 2.0; t < 40.0; t += 1.0 / 30.0) {
    app.play.time = t;
    ASSERT_TRUE(app.CurrentPose(&walker));
    ASSERT_TRUE(app.ClipPose(&ghost));
    if (t > 2.0) worst_step = std::max(worst_step, (ghost.root - previous.root).norm());
    previous = ghost;
    Eigen::Vector3d ground;
    double heading;
    app.walk.SampleGround(t, &ground, &heading);
    const Eigen::Vector3d beside = QuatFromYaw(heading) * Eigen::Vector3d(app.ghost.offset, 0, 0);
    const Eigen::Vector3d d = ghost.root - walker.root - beside;
    worst_gap = std::max(worst_gap, std::hypot(d.x(), d.z()));
    // In step: while the walker's left foot is planted, so (mostly) is the clip's.
    std::array<double, 2> lock;
    std::array<Eigen::Vector3d, 2> plant;
    app.walk.SampleLocks(t, &lock, &plant);
    if (lock[0] < 1.0) continue;
    ++walking;
    ForwardKinematics(app.clip.skeleton, ghost, &w);
    if (w.position[kLeftToeJoint].y() < floor + 0.04) ++together;
  }
  EXPECT_LT(worst_gap, 0.35) << "the ghost strays from beside the walker";
  EXPECT_LT(worst_step, 0.12) << "the ghost jumps";
  EXPECT_GT(walking, 100);
  EXPECT_GT(together, 0.8 * walking) << together << " of " << walking;
  // Off: the clip at its own place, as recorded.
  app.ghost.aligned = false;
  app.play.time = 3.0;
  ASSERT_TRUE(app.ClipPose(&ghost));
  const double tau = std::fmod(3.0, app.clip.duration());
  const Pose& recorded = app.clip.frames[static_cast<size_t>(tau / app.clip.frame_time)];
  EXPECT_NEAR(ghost.root.z(), recorded.root.z(), 0.05);
}

// Issue 12, what people looked for: camera presets, frame stepping, a point inserted on the path
// or typed in, footprints, F2's default file.
TEST(ViewerApp, CameraPresetsFrameSteppingPointEditsAndFootprints) {
  App app;
  std::string err;
  ASSERT_TRUE(app.LoadModel(kModel, &err)) << err;
  app.SetPath(Preset("s-curve"), false);
  ASSERT_TRUE(app.walk_ok);
  app.play.time = 4.0;
  Pose p;
  ASSERT_TRUE(app.CurrentPose(&p));
  Eigen::Vector3d ground;
  double heading;
  app.walk.SampleGround(app.play.time, &ground, &heading);
  const Eigen::Vector3d forward(std::sin(heading), 0, std::cos(heading)),
      left(forward.z(), 0, -forward.x());
  auto eye_direction = [&] {
    const glm::vec3 d = app.display.camera.Eye() - app.display.camera.target;
    return Eigen::Vector3d(d.x, d.y, d.z).normalized();
  };
  app.SetCameraView(App::CameraView::kSide);
  EXPECT_GT(eye_direction().dot(left), 0.95);  // from the walker's left, level
  EXPECT_NEAR(app.display.camera.target.x, p.root.x(), 1e-3);
  EXPECT_TRUE(app.display.camera.follow);
  app.SetCameraView(App::CameraView::kFront);
  EXPECT_GT(eye_direction().dot(forward), 0.95);
  app.SetCameraView(App::CameraView::kTop);
  EXPECT_GT(eye_direction().y(), 0.99);
  // Frame stepping pauses and moves one frame of 1/30 s, never past the walk's ends.
  app.play.playing = true;
  app.StepFrame(1);
  EXPECT_FALSE(app.play.playing);
  EXPECT_NEAR(app.play.time, 4.0 + 1.0 / 30.0, 1e-12);
  app.StepFrame(-2);
  EXPECT_NEAR(app.play.time, 4.0 - 1.0 / 30.0, 1e-12);
  app.play.time = 0.0;
  app.StepFrame(-1);
  EXPECT_EQ(app.play.time, 0.0);
  // A point inserted where the path passes (the shape kept), not where it does not.
  ArcLengthPath arc;
  ASSERT_TRUE(arc.Build(app.doc.path, &err)) << err;
  const Eigen::Vector2d on = arc.Sample(0.4 * arc.length()).position;
  const size_t n = app.doc.path.points.size();
  EXPECT_FALSE(app.InsertPointAt(on + Eigen::Vector2d(3.0, 0.0), 0.2));
  EXPECT_EQ(app.doc.path.points.size(), n);
  ASSERT_TRUE(app.InsertPointAt(on + Eigen::Vector2d(0.05, 0.0), 0.2));
  ASSERT_EQ(app.doc.path.points.size(), n + 1);
  ASSERT_GE(app.doc.selected, 1);
  EXPECT_LT((app.doc.path.points[app.doc.selected].anchor - on).norm(), 0.06);
  EXPECT_FALSE(app.doc.undo.empty());
  ArcLengthPath after;
  ASSERT_TRUE(after.Build(app.doc.path, &err)) << err;
  EXPECT_NEAR(after.length(), arc.length(), 1e-3 * arc.length());
  // A point moved to typed coordinates, its handles with it.
  const PathPoint before = app.doc.path.points[0];
  app.MoveAnchor(0, Eigen::Vector2d(1.0, -2.0));
  EXPECT_EQ(app.doc.path.points[0].anchor, Eigen::Vector2d(1.0, -2.0));
  EXPECT_LT(((app.doc.path.points[0].handle_out - app.doc.path.points[0].anchor) -
             (before.handle_out - before.anchor))
                .norm(),
            1e-12);
  app.MoveAnchor(0, Eigen::Vector2d(std::nan(""), 0.0));  // ignored
  EXPECT_EQ(app.doc.path.points[0].anchor, Eigen::Vector2d(1.0, -2.0));
  // Footprints: one per step, alternating mostly, on the floor, a stride apart per foot.
  ASSERT_TRUE(app.walk_ok);
  const double steps = 2.0 * app.walk.stride_hz * app.walk.duration;
  EXPECT_GT(app.footprints.size(), 0.6 * steps);
  EXPECT_LT(app.footprints.size(), 1.3 * steps + 4);
  int alternating = 0;
  for (size_t i = 1; i < app.footprints.size(); ++i) {
    alternating += app.footprints[i].foot != app.footprints[i - 1].foot;
    EXPECT_NEAR(app.footprints[i].at.y(), app.walk.toe_floor, 1e-9);
    EXPECT_GE(app.footprints[i].time, app.footprints[i - 1].time);
  }
  EXPECT_GT(alternating, 0.8 * (app.footprints.size() - 1));
  // F2's file: --dump-state's, else one in the working directory.
  EXPECT_EQ(app.DumpFile(), "stride_state.json");
  app.dump_state_file = "/tmp/x.json";
  EXPECT_EQ(app.DumpFile(), "/tmp/x.json");
}

// Issue 11: a drag re-synthesizes the walk at every move but writes the autosave once, when it
// ends (it wrote and fsynced it at every mouse move).
TEST(ViewerApp, ADragAutosavesOnceWhenItEnds) {
  App app;
  std::string err;
  ASSERT_TRUE(app.LoadModel(kModel, &err)) << err;
  const std::string file =
      (std::filesystem::temp_directory_path() / "stride_drag_autosave.json").string();
  std::filesystem::remove(file);
  app.autosave_file = file;
  app.SetPath(Preset("s-curve"));
  ASSERT_EQ(app.doc.autosaves, 1);
  const double before = app.walk.distance;
  for (int move = 1; move <= 20; ++move) {
    BezierPath q = app.doc.path;
    q.points[1].anchor.x() += 0.05;
    app.DragPath(q);
  }
  EXPECT_EQ(app.doc.autosaves, 1);       // nothing written while dragging
  EXPECT_NE(app.walk.distance, before);  // but the walk follows every move
  BezierPath saved;
  ASSERT_TRUE(LoadPath(file, &saved, &err)) << err;
  EXPECT_NE(saved.points[1].anchor.x(), app.doc.path.points[1].anchor.x());
  app.EndDrag();
  EXPECT_EQ(app.doc.autosaves, 2);
  ASSERT_TRUE(LoadPath(file, &saved, &err)) << err;
  EXPECT_EQ(saved.points[1].anchor.x(), app.doc.path.points[1].anchor.x());
  // Deleting a point (key, right click or button: one operation) is an undo step and saved.
  const size_t n = app.doc.path.points.size();
  app.doc.selected = 2;
  app.DeletePoint(2);
  EXPECT_EQ(app.doc.path.points.size(), n - 1);
  EXPECT_EQ(app.doc.selected, -1);
  EXPECT_EQ(app.doc.autosaves, 3);
  app.DeletePoint(99);  // out of range: nothing
  EXPECT_EQ(app.doc.path.points.size(), n - 1);
  app.Undo();
  EXPECT_EQ(app.doc.path.points.size(), n);
  std::filesystem::remove(file);
}

// Issue 12, bug 2: paused at t = 4 s on the line, the speed slider from 1.3 to 1.9 m/s moved the
// hips 2.1 m (the new walk was shown at the same time, further along) and slid them there during
// the cross-fade. The new walk goes on from the same place along the path.
TEST(ViewerApp, ASpeedChangeKeepsTheCharacterWhereItIs) {
  App app;
  std::string err;
  ASSERT_TRUE(app.LoadModel(kModel, &err)) << err;
  app.synth.speed = 1.3;
  app.SetPath(Preset("line"));
  ASSERT_TRUE(app.walk_ok);
  app.play.playing = false;
  app.play.time = 4.0;
  Pose before;
  app.walk.Sample(app.play.time, &before);
  app.synth.speed = 1.9;
  app.Resynthesize();
  ASSERT_TRUE(app.walk_ok);
  EXPECT_LT(app.play.time, 4.0) << "the faster walk reaches the same place sooner";
  Pose after;
  app.walk.Sample(app.play.time, &after);  // the new walk itself, once the fade is over
  EXPECT_LT((after.root - before.root).norm(), 0.1)
      << "the hips moved from " << before.root.transpose() << " to " << after.root.transpose();
  // The fade starts from the old walk where it was.
  Pose shown;
  ASSERT_TRUE(app.CurrentPose(&shown));
  EXPECT_LT((shown.root - before.root).norm(), 1e-9);
}

// A point's own speed and slowing in curves (issue 11): the walk speeds up toward the point, the
// edit is one undo step, the state says the speeds; a closed path slowed in its curves goes on
// past its first minute without a jump.
TEST(ViewerApp, APointsOwnSpeedAndSlowingInCurvesChangeTheWalk) {
  App app;
  std::string err;
  ASSERT_TRUE(app.LoadModel(kModel, &err)) << err;
  app.synth.speed = 1.3;
  app.SetPath(Preset("line"));
  ASSERT_TRUE(app.walk_ok);
  ASSERT_TRUE(app.walk.uniform_steps);
  const size_t undo_before = app.doc.undo.size();
  const int last = static_cast<int>(app.doc.path.points.size()) - 1;
  app.SetPointSpeed(last, 1.8);
  ASSERT_TRUE(app.walk_ok) << app.walk_error;
  EXPECT_EQ(app.doc.undo.size(), undo_before + 1);
  EXPECT_FALSE(app.walk.uniform_steps);
  EXPECT_NEAR(app.walk.max_speed, 1.8, 1e-9);
  EXPECT_NEAR(app.walk.min_speed, 1.3, 1e-9);
  app.fade_length = 0.0;
  app.play.playing = false;
  app.play.time = 2.0;
  const double slow = app.WalkSpeedNow();
  app.play.time = app.walk.TimeAtArc(app.walk.distance - 1.5);
  const double fast = app.WalkSpeedNow();
  // The line's two anchors: the speed eases from 1.3 at its start to 1.8 at its end.
  EXPECT_LT(slow, 1.45);
  EXPECT_GT(fast, 1.65);
  nlohmann::json s = nlohmann::json::parse(app.StateJson(glm::mat4(1.0f), 1280, 720));
  EXPECT_EQ(s["path"]["speeds"][last].get<double>(), 1.8);
  EXPECT_EQ(s["path"]["speeds"][0].get<double>(), 0.0);
  EXPECT_NEAR(s["walk_speed"]["max"].get<double>(), 1.8, 1e-9);
  EXPECT_NEAR(s["walk_speed"]["now"].get<double>(), fast, 1e-9);
  // Out of range, or not a number: clamped or ignored, never a broken walk.
  app.SetPointSpeed(last, std::numeric_limits<double>::quiet_NaN());
  EXPECT_EQ(app.doc.path.points[last].speed, 1.8);
  app.SetPointSpeed(last, 1e9);
  EXPECT_EQ(app.doc.path.points[last].speed, kMaxPointSpeed);
  EXPECT_TRUE(app.walk_ok) << app.walk_error;
  app.Undo();
  app.Undo();
  EXPECT_EQ(app.doc.path.points[last].speed, 0.0);
  EXPECT_TRUE(app.walk.uniform_steps);

  app.SetPath(Preset("figure-eight"));
  app.synth.curve_accel = 1.0;
  app.Resynthesize();
  ASSERT_TRUE(app.walk_ok) << app.walk_error;
  EXPECT_LT(app.walk.min_speed, 1.2);
  app.play.playing = true;
  Pose prev, cur;
  ASSERT_TRUE(app.CurrentPose(&prev));
  double worst = 0.0, slowest = 1e9;
  for (int i = 0; i < 75 * 30; ++i) {  // past the first minute's stretch
    app.Update(1.0 / 30);
    ASSERT_TRUE(app.CurrentPose(&cur));
    worst = std::max(worst, (cur.root - prev.root).norm());
    if (app.play.time > 3.0) slowest = std::min(slowest, app.WalkSpeedNow());
    prev = cur;
  }
  EXPECT_TRUE(app.path_stream.on);  // the closed path streamed past its first minute
  EXPECT_GT(app.walk.duration, 75.0);
  EXPECT_LT(worst, 0.10);
  EXPECT_LT(slowest, 1.2);
}

// Issue 12, bug 3: a BVH Stride exported (centimetres) loaded back as a clip was read in CMU's unit
// and drawn five times too large, off the screen. The unit is read off the skeleton; the
// Files panel can set it.
TEST(ViewerApp, AStrideBvhLoadsBackAtItsSize) {
  App app;
  std::string err;
  ASSERT_TRUE(app.LoadModel(kModel, &err)) << err;
  app.SetPath(Preset("line"));
  ASSERT_TRUE(app.walk_ok);
  AnimationClip clip;
  ASSERT_TRUE(SampleWalk(app.walk, 30.0, false, &clip, &err)) << err;
  const std::string bvh = ::testing::TempDir() + "/stride_walk_back.bvh";
  ASSERT_TRUE(ExportBvh(clip, bvh, &err)) << err;
  ASSERT_TRUE(app.LoadClipFile(bvh, &err)) << err;
  const double leg = LegLength(app.clip.skeleton), want = LegLength(app.model.skeleton);
  EXPECT_NEAR(leg / want, 1.0, 0.01) << "unit " << app.clip.unit_scale;
  EXPECT_NEAR(app.clip.unit_scale, 0.01, 1e-12);
  Pose a;
  app.play.time = 1.0;
  ASSERT_TRUE(app.ClipPose(&a));
  EXPECT_NEAR(a.root.y(), app.walk.keys[0].pose.root.y(), 0.15);  // hips at the walker's height
  // A unit set in the panel is used as it is.
  app.files.clip_unit_scale = 0.02f;
  ASSERT_TRUE(app.LoadClipFile(bvh, &err)) << err;
  EXPECT_NEAR(LegLength(app.clip.skeleton) / want, 2.0, 0.02);
}

// Issue 12, bug 1: a binary file typed into the BVH field put its raw bytes into the message, and
// the state JSON then aborted (invalid UTF-8). Every message shown or written is valid UTF-8.
TEST(ViewerApp, ABinaryFileAsAClipGivesAValidMessageAndState) {
  App app;
  std::string err;
  ASSERT_TRUE(app.LoadModel(kModel, &err)) << err;
  const std::string bin = ::testing::TempDir() + "/stride_binary.bvh";
  {
    std::ofstream f(bin, std::ios::binary);
    f << "HIERARCHY\nROOT Hips\n{\n\xff\xfe\x80 0 0 0\n";  // the reader quotes the bytes
  }
  EXPECT_FALSE(app.LoadClipFile(bin, &err));
  // The reader escapes the bytes it quotes; a message with raw bytes (any other source) is made
  // valid by App::Message itself.
  EXPECT_NE(err.find("\\xff\\xfe\\x80"), std::string::npos) << err;
  EXPECT_EQ(err.find('\xff'), std::string::npos) << err;
  app.Message("clip not loaded: " + err + " raw \xff\xfe\x80");
  std::string state;
  ASSERT_NO_THROW(state = app.StateJson(glm::mat4(1.0f), 1280, 720));
  const nlohmann::json s = nlohmann::json::parse(state);
  const std::string status = s["status"].get<std::string>();
  EXPECT_NE(status.find("clip not loaded"), std::string::npos) << status;
  EXPECT_EQ(status.find('\xff'), std::string::npos);
  EXPECT_EQ(status.find('\x80'), std::string::npos);
}

TEST(ViewerApp, AClosedPathIsWalkedRoundWithoutAJump) {
  App app;
  std::string err;
  ASSERT_TRUE(app.LoadModel(kModel, &err)) << err;
  app.SetPath(Preset("circle"));
  app.fade_length = 0.0;  // compare the walks themselves
  Pose prev, cur;
  ASSERT_TRUE(app.CurrentPose(&prev));
  double worst = 0.0, travelled = 0.0;
  for (int i = 0; i < 150 * 30; ++i) {  // two and a half minutes at 30 fps
    app.Update(1.0 / 30);
    ASSERT_TRUE(app.CurrentPose(&cur));
    worst = std::max(worst, (cur.root - prev.root).norm());
    travelled += (cur.root - prev.root).norm();
    prev = cur;
  }
  // One stream all along (issue 11): no stretches, no restart, a minute of walk made ahead.
  EXPECT_TRUE(app.path_stream.on);
  EXPECT_FALSE(app.continued);
  EXPECT_EQ(app.walk_start_arc, 0.0);
  EXPECT_EQ(app.walk.keys.front().time, 0.0);
  EXPECT_GT(app.play.time, 149.0);
  EXPECT_GT(app.walk.duration, app.play.time + 59.0);
  // No jump back to the start: the pelvis never moves more than 10 cm in a frame (1.3 m/s is
  // 4.3 cm per frame), and it kept walking.
  EXPECT_LT(worst, 0.10);
  EXPECT_GT(travelled, 150.0 * 1.3 * 0.9);
  // An edit now starts the next stream where the walker is (its gait step kept), with no jump.
  app.fade_length = 0.35;
  Pose before, after;
  ASSERT_TRUE(app.CurrentPose(&before));
  BezierPath bigger = app.doc.path;
  for (PathPoint& q : bigger.points) {
    q.anchor *= 1.02;
    q.handle_in *= 1.02;
    q.handle_out *= 1.02;
  }
  app.SetPath(bigger);
  EXPECT_TRUE(app.continued);
  EXPECT_GT(app.walk_start_step, 4000);
  EXPECT_LT(app.play.time, 1.0);
  ASSERT_TRUE(app.CurrentPose(&after));
  EXPECT_LT((after.root - before.root).norm(), 1e-9) << "the fade starts from the old walk";
  double edit_worst = 0.0;
  prev = after;
  for (int i = 0; i < 30; ++i) {
    app.Update(1.0 / 30);
    ASSERT_TRUE(app.CurrentPose(&cur));
    edit_worst = std::max(edit_worst, (cur.root - prev.root).norm());
    prev = cur;
  }
  EXPECT_LT(edit_worst, 0.10);
  app.Restart();
  EXPECT_FALSE(app.continued);
  EXPECT_EQ(app.play.time, 0.0);
  EXPECT_EQ(app.walk_start_step, 0);
}

TEST(ViewerApp, DegeneratePathsGiveAMessageNotACrash) {
  App app;
  std::string err;
  ASSERT_TRUE(app.LoadModel(kModel, &err)) << err;
  app.SetPath(BezierPath());
  EXPECT_FALSE(app.walk_ok);
  EXPECT_NE(app.walk_error.find("two points"), std::string::npos) << app.walk_error;
  Pose pose;
  EXPECT_FALSE(app.CurrentPose(&pose));
  app.Update(0.016);  // no walk: nothing to advance
  BezierPath one = SmoothPathThrough({{1, 1}}, false);
  app.SetPath(one);
  EXPECT_FALSE(app.walk_ok);
  app.SetPath(SmoothPathThrough({{0, 0}, {0, 4}}, false));
  EXPECT_TRUE(app.walk_ok);
  app.Undo();
  EXPECT_EQ(app.doc.path.points.size(), 1u);
  app.Undo();
  EXPECT_EQ(app.doc.path.points.size(), 0u);
  app.Redo();
  app.Redo();
  EXPECT_EQ(app.doc.path.points.size(), 2u);
  EXPECT_TRUE(app.walk_ok);
  // Speed at the extremes of the slider and beyond.
  for (double v : {0.0, 0.88, 1.9, 50.0}) {
    app.synth.speed = v;
    app.Resynthesize();
    EXPECT_TRUE(app.walk_ok) << v;
    EXPECT_TRUE(FinitePose(app));
  }
}

TEST(ViewerApp, AModelThatFailsToLoadLeavesThePreviousOne) {
  App app;
  std::string err;
  ASSERT_TRUE(app.LoadModel(kModel, &err)) << err;
  WaitForWorker(&app);
  const std::string broken = ::testing::TempDir() + "/broken_model.json";
  std::ofstream(broken) << "{\"format\": \"stride-walk-model\", \"version\": 1, \"subsystems\": [";
  EXPECT_FALSE(app.LoadModel(broken, &err));
  EXPECT_NE(err.find("broken_model.json"), std::string::npos) << err;
  EXPECT_EQ(app.model_file, kModel);
  EXPECT_EQ(app.model.subsystems.size(), 7u);
  EXPECT_TRUE(app.live.idents_ready);
  EXPECT_FALSE(app.LoadModel("/nonexistent/model.json", &err));
  EXPECT_EQ(app.model_file, kModel);
}

TEST(ViewerApp, AutosaveExportAndState) {
  App app;
  std::string err;
  ASSERT_TRUE(app.LoadModel(kModel, &err)) << err;
  WaitForWorker(&app);
  const std::string dir = ::testing::TempDir() + "/stride_app_test";
  std::filesystem::remove_all(dir);
  app.autosave_file = dir + "/state/autosave.json";
  BezierPath p;
  ASSERT_TRUE(PathPreset("s-curve", &p));
  app.SetPath(p);
  BezierPath saved;
  ASSERT_TRUE(LoadPath(app.autosave_file, &saved, &err)) << err;
  EXPECT_EQ(saved.points.size(), p.points.size());
  std::snprintf(app.export_form.file, sizeof app.export_form.file, "%s/walk.glb", dir.c_str());
  app.Export();
  WaitForWorker(&app);
  EXPECT_TRUE(std::filesystem::exists(dir + "/walk.glb")) << app.status;
  EXPECT_NE(app.status.find("exported"), std::string::npos) << app.status;
  // An export that cannot be written says why and leaves nothing: its name is a folder's, so the
  // temporary file is written and the rename onto it fails; the folder must hold what it held.
  const std::string blocked = dir + "/blocked.glb";
  std::filesystem::create_directories(blocked);
  auto listing = [&dir] {
    std::vector<std::string> names;
    for (const auto& e : std::filesystem::directory_iterator(dir))
      names.push_back(e.path().filename());
    std::sort(names.begin(), names.end());
    return names;
  };
  const std::vector<std::string> before = listing();
  std::snprintf(app.export_form.file, sizeof app.export_form.file, "%s", blocked.c_str());
  app.Export();
  WaitForWorker(&app);
  EXPECT_NE(app.status.find("export failed"), std::string::npos) << app.status;
  EXPECT_EQ(listing(), before) << "a temporary file was left beside the export";
  EXPECT_TRUE(std::filesystem::is_directory(blocked));
  const nlohmann::json s = nlohmann::json::parse(app.StateJson(glm::mat4(1.0f), 1280, 720));
  EXPECT_EQ(s["path"]["control_points"].size(), p.points.size());
  EXPECT_EQ(s["orders"]["left_leg"], app.model.Find("left_leg")->order());
  EXPECT_TRUE(s.contains("frame"));
  // A bad autosave (issue 9: a number a double cannot hold made every start abort) is reported,
  // moved aside and kept, and the viewer starts with an empty path.
  {
    std::ofstream f(app.autosave_file);
    f << "{\"format\": \"stride-path\", \"version\": 1, \"points\": [{\"anchor\": [0, 0]}, "
         "{\"anchor\": [1e400, 5]}]}";
  }
  BezierPath restored;
  EXPECT_FALSE(app.RestoreAutosave(&restored));
  EXPECT_TRUE(restored.points.empty());
  EXPECT_NE(app.status.find("could not be read"), std::string::npos) << app.status;
  EXPECT_NE(app.status.find(app.autosave_file + ".bad"), std::string::npos) << app.status;
  EXPECT_FALSE(std::filesystem::exists(app.autosave_file));
  EXPECT_TRUE(std::filesystem::exists(app.autosave_file + ".bad"));
  app.Message("order sliders ready");  // a later message does not hide it
  EXPECT_NE(app.warning.find("could not be read"), std::string::npos) << app.warning;
  EXPECT_NE(nlohmann::json::parse(app.StateJson(glm::mat4(1.0f), 1280, 720))["warning"]
                .get<std::string>()
                .find("kept as"),
            std::string::npos);
  // A good one is restored; none at all is not an error.
  ASSERT_TRUE(SavePath(p, app.autosave_file, &err)) << err;
  EXPECT_TRUE(app.RestoreAutosave(&restored));
  EXPECT_EQ(restored.points.size(), p.points.size());
  std::filesystem::remove(app.autosave_file);
  EXPECT_FALSE(app.RestoreAutosave(&restored));
}

// Issue 10: the user's own character in the viewer. A mannequin with shins a third longer (a rig
// file written by the walk exporter) walks the drawn path at its own size, keeps the place along
// the path when it is loaded, exports as itself (.glb, .gltf, .bvh), and a file that does not load
// leaves it.
TEST(ViewerApp, WalksTheUsersOwnCharacter) {
  App app;
  std::string err;
  ASSERT_TRUE(app.LoadModel(kModel, &err)) << err;
  WaitForWorker(&app);  // the factorisations: the worker is free for the exports
  const std::string dir = ::testing::TempDir() + "/stride_app_character";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  AnimationClip rig_clip;
  rig_clip.skeleton = app.model.skeleton;
  for (int j : {3, 7}) rig_clip.skeleton.offsets[j] *= 1.3;  // knee to ankle
  Pose rest;
  rest.local.fill(Eigen::Quaterniond::Identity());
  rest.root = Eigen::Vector3d(0, 1, 0);
  rig_clip.frames = {rest, rest};
  const std::string rig = dir + "/long_shins.glb";
  ASSERT_TRUE(ExportGltf(rig_clip, BuildMannequin(rig_clip.skeleton), rig, &err)) << err;

  app.SetPath(Preset("line"));
  app.play.playing = false;
  app.play.time = 3.0;
  const double arc_before = app.walk.ArcAt(app.play.time) * app.BodyScale();
  Pose pose;
  ASSERT_TRUE(app.CurrentPose(&pose));
  WorldPose mannequin;
  app.DrawnJoints(pose, &mannequin);

  ASSERT_TRUE(app.LoadCharacterFile(rig, &err)) << err;
  EXPECT_TRUE(app.has_character);
  EXPECT_TRUE(app.character_mesh_dirty);
  EXPECT_GT(app.BodyScale(), 1.1);
  EXPECT_EQ(app.character.mapped(), kNumJoints);
  ASSERT_TRUE(app.walk_ok) << app.walk_error;
  EXPECT_NEAR(app.walk.ArcAt(app.play.time) * app.BodyScale(), arc_before, 0.05)
      << "the place along the path is kept";
  ASSERT_TRUE(app.CurrentPose(&pose));
  WorldPose drawn;
  app.DrawnJoints(pose, &drawn);
  // The hips go along the drawn path at the same place, standing taller.
  const Eigen::Vector3d d = drawn.position[0] - mannequin.position[0];
  EXPECT_LT(std::hypot(d.x(), d.z()), 0.1) << d.transpose();
  EXPECT_GT(drawn.position[0].y(), mannequin.position[0].y() + 0.05);
  std::vector<Eigen::Matrix4d> bones;
  app.CharacterPose(pose, &bones);
  EXPECT_LT((drawn.position[2] - bones[app.character.bone_of[2]].block<3, 1>(0, 3)).norm(), 1e-12);
  std::vector<Eigen::Matrix4f> skin;
  CharacterSkinning(app.character_mesh, bones, &skin);
  EXPECT_EQ(skin.size(), app.character_mesh.skin_bones.size());
  // Live, the rig's feet are held by its own IK on the walk's plants: they skate less than the
  // retargeted rotations alone leave them (the measure of DESIGN.md section 4 on its toes).
  {
    std::array<std::vector<Eigen::Vector3d>, 2> held, free;
    const double keep = app.play.time;
    for (double t = 0.0; t < app.walk.duration; t += 1.0 / 30.0) {
      app.play.time = t;
      Pose q;
      app.walk.Sample(t, &q);
      std::vector<Eigen::Matrix4d> with_ik, without;
      app.CharacterPose(q, &with_ik);
      BonePose bp;
      RetargetPose(app.character, app.walk.skeleton, q, &bp);
      CharacterWorld(app.character, bp, &without);
      for (int f = 0; f < 2; ++f) {
        const int toe = app.character.bone_of[f == 0 ? 4 : 8];
        held[f].push_back(with_ik[toe].block<3, 1>(0, 3) /
                          app.BodyScale());  // at the mannequin's size
        free[f].push_back(without[toe].block<3, 1>(0, 3) /
                          app.BodyScale());  // at the mannequin's size
      }
    }
    app.play.time = keep;
    const double a = MeasureToeSkating(held, 30.0).mean, b = MeasureToeSkating(free, 30.0).mean;
    std::printf("  live rig skating: %.1f cm/s with its IK, %.1f without\n", a, b);
    EXPECT_LT(a, 0.8 * b);
  }
  nlohmann::json s = nlohmann::json::parse(app.StateJson(glm::mat4(1.0f), 1280, 720));
  EXPECT_EQ(s["character"]["mapped"], kNumJoints);
  EXPECT_NEAR(s["joints"][0][1].get<double>(), drawn.position[0].y(), 1e-9);

  // Exports: the character as .glb and .bvh; .gltf is refused with the reason.
  std::snprintf(app.export_form.file, sizeof app.export_form.file, "%s/walk.glb", dir.c_str());
  app.Export();
  WaitForWorker(&app);
  EXPECT_NE(app.status.find("exported"), std::string::npos) << app.status;
  Character back;
  ASSERT_TRUE(LoadCharacter(dir + "/walk.glb", WalkBodyOf(app.model), nullptr, &back, &err)) << err;
  EXPECT_NEAR(back.scale, app.BodyScale(), 1e-9);
  app.export_form.format = 2;
  std::snprintf(app.export_form.file, sizeof app.export_form.file, "%s/walk.bvh", dir.c_str());
  app.Export();
  WaitForWorker(&app);
  EXPECT_NE(app.status.find("exported"), std::string::npos) << app.status;
  std::ifstream bvh(dir + "/walk.bvh");
  std::string first;
  std::getline(bvh, first);
  EXPECT_EQ(first, "HIERARCHY");
  app.export_form.format = 1;
  std::snprintf(app.export_form.file, sizeof app.export_form.file, "%s/walk.gltf", dir.c_str());
  app.Export();
  WaitForWorker(&app);
  EXPECT_NE(app.status.find("exported"), std::string::npos) << app.status;
  EXPECT_TRUE(std::filesystem::exists(dir + "/walk.bin"));
  ASSERT_TRUE(LoadCharacter(dir + "/walk.gltf", WalkBodyOf(app.model), nullptr, &back, &err))
      << err;

  // A file that is not a character leaves the one walking.
  const double scale = app.BodyScale();
  EXPECT_FALSE(app.LoadCharacterFile(kModel, &err));
  EXPECT_NE(err.find(kModel), std::string::npos) << err;
  EXPECT_TRUE(app.has_character);
  EXPECT_EQ(app.BodyScale(), scale);
  // Back to the mannequin, still at the same place.
  const double arc_char = app.walk.ArcAt(app.play.time) * app.BodyScale();
  app.UnloadCharacter();
  EXPECT_FALSE(app.has_character);
  EXPECT_EQ(app.BodyScale(), 1.0);
  ASSERT_TRUE(app.walk_ok);
  EXPECT_NEAR(app.walk.ArcAt(app.play.time), arc_char, 0.05);
  s = nlohmann::json::parse(app.StateJson(glm::mat4(1.0f), 1280, 720));
  EXPECT_TRUE(s["character"].is_null());
}

// Issue 12, bug 8: the start-up message "restored the unsaved path" was overwritten at once by
// "order sliders ready"; Clear left the old pelvis trail on the ground.
TEST(ViewerApp, MessagesStayTogetherAndClearTakesTheTrail) {
  App app;
  app.Message("restored the unsaved path (3 points)");
  app.Message("order sliders ready");
  EXPECT_NE(app.status.find("restored the unsaved path"), std::string::npos) << app.status;
  EXPECT_NE(app.status.find("order sliders ready"), std::string::npos) << app.status;
  EXPECT_LT(app.status.find("restored"), app.status.find("order sliders")) << "newest last";
  app.Message("c");
  app.Message("c");  // the same again: one line
  EXPECT_EQ(app.status.find("c  |  c"), std::string::npos) << app.status;
  for (const char* m : {"a", "b", "c"}) app.Message(m);
  EXPECT_EQ(app.status, "a  |  b  |  c") << "three at most";
  EXPECT_EQ(app.log.size(), 7u) << "the log keeps them all";
  std::this_thread::sleep_for(std::chrono::milliseconds(4200));
  app.Message("later");
  EXPECT_EQ(app.status, "later") << "older than a few seconds: gone from the status line";

  std::string err;
  ASSERT_TRUE(app.LoadModel(kModel, &err)) << err;
  BezierPath p;
  ASSERT_TRUE(PathPreset("line", &p));
  app.SetPath(p);
  for (int i = 0; i < 60; ++i) app.Update(1.0 / 30.0);
  ASSERT_GT(app.display.trail.size(), 5u);
  app.ClearPath();
  EXPECT_TRUE(app.doc.path.points.empty());
  EXPECT_TRUE(app.display.trail.empty());
  app.Undo();  // and the path comes back with Undo
  EXPECT_EQ(app.doc.path.points.size(), p.points.size());
  WaitForWorker(&app);
}

// Issue 12, bug 6: a slider moved while the worker runs a long order change was disabled and its
// drag cut short. Now a released slider's order waits for the worker (the latest per subsystem)
// and is applied when it is free.
TEST(ViewerApp, OrderRequestsWaitForTheWorkerLatestWins) {
  App app;
  std::string err;
  ASSERT_TRUE(app.LoadModel(kModel, &err)) << err;
  WaitForWorker(&app);
  ASSERT_TRUE(app.live.idents_ready);
  app.SetPath(Preset("line"));
  const int left = 1, right = 2;
  ASSERT_EQ(app.model.subsystems[left].name, "left_leg");
  ASSERT_EQ(app.model.subsystems[right].name, "right_leg");
  const int top = MaxOrder(app, left);  // seconds on the worker
  app.RequestOrder(left, top);
  ASSERT_TRUE(app.worker.busy());
  app.RequestOrder(right, 12);
  app.RequestOrder(right, 14);  // the latest wins
  EXPECT_EQ(app.live.queued_orders.size(), 1u);
  EXPECT_EQ(app.live.queued_orders[right], 14);
  EXPECT_NE(app.status.find("queued"), std::string::npos) << app.status;
  const nlohmann::json s = nlohmann::json::parse(app.StateJson(glm::mat4(1.0f), 1280, 720));
  EXPECT_EQ(s["queued_orders"]["right_leg"], 14);
  WaitForWorker(&app);
  app.Update(0.0);  // the worker is free: the queue is applied
  EXPECT_TRUE(app.live.queued_orders.empty());
  EXPECT_EQ(app.model.subsystems[left].order(), top);
  EXPECT_EQ(app.model.subsystems[right].order(), 14);
  EXPECT_TRUE(app.walk_ok);
}

// Issue 12, bug 9: orders that break the walk said nothing (the oscillator at 20 folded the legs).
// The walk's own checks say so, "Reset orders" brings the model's back with no warning left, and
// "Suggested orders" sets each subsystem's suggested order. A walk whose feet never plant is named.
TEST(ViewerApp, OrdersThatBreakTheWalkAreNamedAndReset) {
  App app;
  std::string err;
  ASSERT_TRUE(app.LoadModel(kModel, &err)) << err;
  WaitForWorker(&app);
  ASSERT_TRUE(app.live.idents_ready);
  app.SetPath(Preset("line"));
  EXPECT_TRUE(app.walk_warnings.empty()) << app.walk_warnings.front();
  std::map<std::string, int> before;
  for (const Subsystem& s : app.model.subsystems) before[s.name] = s.order();
  for (int s = 0; s < static_cast<int>(app.model.subsystems.size()); ++s) app.SetOrder(s, 1);
  ASSERT_TRUE(app.walk_ok);
  // (Every order at 1 still walks with this model: its phase inputs carry the gait.)
  for (const std::string& w : app.walk_warnings) std::printf("  all orders 1: %s\n", w.c_str());
  app.ResetOrders();
  WaitForWorker(&app);
  app.Update(0.0);
  for (const Subsystem& s : app.model.subsystems) EXPECT_EQ(s.order(), before[s.name]) << s.name;
  EXPECT_TRUE(app.walk_warnings.empty());
  // The sliders' far ends, each subsystem in turn (the model's own orders elsewhere): with the
  // previous default model the oscillator at 20 folded the legs; this one walks at every one of
  // them (its poles are held inside 0.7), so the checks are also shown to name walks broken by
  // hand: legs folded, a joint turned far from anything walked, feet that never plant.
  for (int s = static_cast<int>(app.model.subsystems.size()) - 1; s >= 0; --s) {
    for (const int order : {MaxOrder(app, s), 20, 1}) {
      if (order < 1 || order > MaxOrder(app, s)) continue;
      app.SetOrder(s, order);
      ASSERT_TRUE(app.walk_ok) << app.model.subsystems[s].name << " at " << order;
      for (const std::string& w : app.walk_warnings)
        std::printf("  %s at %d: %s\n", app.model.subsystems[s].name.c_str(), order, w.c_str());
    }
    app.SetOrder(s, before[app.model.subsystems[s].name]);
  }
  EXPECT_TRUE(app.walk_warnings.empty());
  const Walk walked = app.walk;
  auto named = [&](const char* what) {
    app.CheckWalk();
    const nlohmann::json s = nlohmann::json::parse(app.StateJson(glm::mat4(1.0f), 1280, 720));
    EXPECT_EQ(s["walk_warnings"].size(), app.walk_warnings.size());
    const bool found = std::any_of(app.walk_warnings.begin(), app.walk_warnings.end(),
                                   [&](const std::string& w) { return w.find(what) != std::string::npos; });
    for (const std::string& w : app.walk_warnings) std::printf("  %s\n", w.c_str());
    app.walk = walked;
    return found;
  };
  // Legs folded: the pelvis walks a fifth lower.
  for (WalkKey& k : app.walk.keys) k.pose.root.y() *= 0.8;
  EXPECT_TRUE(named("the legs fold"));
  // A knee bent back 90 degrees.
  for (WalkKey& k : app.walk.keys)
    k.pose.local[2] = k.pose.local[2] * Eigen::AngleAxisd(1.6, Eigen::Vector3d::UnitX());
  EXPECT_TRUE(named("from its mean pose"));
  app.CheckWalk();
  EXPECT_TRUE(app.walk_warnings.empty()) << app.walk_warnings.front();
  // A walk whose feet never plant: stepping stopped.
  Walk glide = app.walk;
  for (WalkKey& k : app.walk.keys) k.contact = {false, false};
  app.CheckWalk();
  ASSERT_FALSE(app.walk_warnings.empty());
  EXPECT_NE(app.walk_warnings.front().find("stepping stopped"), std::string::npos)
      << app.walk_warnings.front();
  app.walk = glide;
  app.SuggestedOrders();
  WaitForWorker(&app);
  app.Update(0.0);
  for (const Subsystem& sub : app.model.subsystems)
    if (sub.suggested_order >= 1) {
      EXPECT_EQ(sub.order(), sub.suggested_order) << sub.name;
    }
}

}  // namespace
}  // namespace stride::viewer

namespace stride::viewer {
namespace {

// Issue 11: steering. From a path's walk the walker goes on where the keys say, from where it is
// (the pose does not jump), walks, turns, stops, and the state JSON says where it is.
TEST(ViewerApp, SteeringWithKeysFromWhereTheWalkerIs) {
  App app;
  std::string err;
  ASSERT_TRUE(app.LoadModel(kModel, &err)) << err;
  WaitForWorker(&app);  // the order sliders' factorisations
  app.autosave_file.clear();
  app.SetPath(Preset("line"));
  ASSERT_TRUE(app.walk_ok);
  app.play.fixed_step = 1.0 / 30;
  for (int i = 0; i < 120; ++i) app.Update(1.0 / 30);  // 4 s along the line
  Pose before;
  ASSERT_TRUE(app.CurrentPose(&before));
  ASSERT_TRUE(app.StartSteering(&err)) << err;
  ASSERT_TRUE(app.steer.on);
  Pose after;
  ASSERT_TRUE(app.CurrentPose(&after));
  EXPECT_LT((after.root - before.root).norm(), 1e-9) << "the fade starts from the path's walk";
  // Walking already, it goes on walking straight ahead (+z on the line) with no key held.
  App::SteerKeys none;
  auto run = [&](const App::SteerKeys& keys, double seconds) {
    Pose last;
    app.CurrentPose(&last);
    double most = 0.0;
    for (int i = 0; i < static_cast<int>(seconds * 30); ++i) {
      app.Steer(keys, 1.0 / 30);
      app.Update(1.0 / 30);
      Pose p;
      EXPECT_TRUE(app.CurrentPose(&p));
      most = std::max(most, (p.root - last.root).norm());
      last = p;
    }
    return most;  // the hips' largest move in a frame
  };
  const double cruising = run(none, 3.0);
  nlohmann::json s = nlohmann::json::parse(app.StateJson(glm::mat4(1.0f), 1280, 720));
  ASSERT_TRUE(s["steering"].is_object());
  EXPECT_NEAR(s["steering"]["speed"].get<double>(), 1.3, 0.05);
  EXPECT_EQ(s["characters"], 1);
  ASSERT_EQ(s["crowd"].size(), 1u);
  const double z0 = s["crowd"][0][1].get<double>();
  EXPECT_GT(z0, 5.0) << "went on from 4 s along the line";
  // Hold Right for 1.5 s: the walker turns right (toward -x), smoothly.
  App::SteerKeys right;
  right.right = true;
  const double turning = run(right, 1.5);
  run(none, 2.5);
  s = nlohmann::json::parse(app.StateJson(glm::mat4(1.0f), 1280, 720));
  const double heading = s["heading"].get<double>();
  EXPECT_LT(heading, -0.8) << "turned right";
  EXPECT_LT(turning, 1.5 * cruising) << "no jump while turning";
  EXPECT_GT(s["steering"]["track_points"].get<int>(), 10);
  EXPECT_GT(s["footprints"].get<int>(), 6);
  // Down until it stops: it stands where it stopped.
  App::SteerKeys down;
  down.down = true;
  run(down, 2.0);
  run(none, 3.0);
  s = nlohmann::json::parse(app.StateJson(glm::mat4(1.0f), 1280, 720));
  EXPECT_EQ(s["steering"]["asked_speed"].get<double>(), 0.0);
  EXPECT_NEAR(s["steering"]["walk_weight"].get<double>(), 0.0, 1e-9);
  const auto x = s["crowd"][0];
  run(none, 1.0);
  s = nlohmann::json::parse(app.StateJson(glm::mat4(1.0f), 1280, 720));
  EXPECT_NEAR(s["crowd"][0][0].get<double>(), x[0].get<double>(), 1e-6);
  EXPECT_NEAR(s["crowd"][0][1].get<double>(), x[1].get<double>(), 1e-6);
  // Up starts it again, at the speed slider's speed.
  App::SteerKeys up;
  up.up = true;
  run(up, 0.1);
  run(none, 3.0);
  EXPECT_NEAR(app.steer.state.speed, 1.3, 0.1);
  // An order change restarts the stream where the walker is, cross-faded.
  ASSERT_TRUE(app.CurrentPose(&before));
  app.SetOrder(1, app.model.subsystems[1].order() - 1);
  EXPECT_TRUE(app.steer.on);
  EXPECT_TRUE(app.fading);
  ASSERT_TRUE(app.CurrentPose(&after));
  EXPECT_LT((after.root - before.root).norm(), 1e-9);
  // The export is what was walked.
  const std::string dir = ::testing::TempDir() + "/stride_steer_test";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  std::snprintf(app.export_form.file, sizeof app.export_form.file, "%s/steered.bvh", dir.c_str());
  app.export_form.format = 2;
  app.Export();
  WaitForWorker(&app);
  EXPECT_NE(app.status.find("exported"), std::string::npos) << app.status;
  RawBvh back;
  ASSERT_TRUE(LoadBvh(dir + "/steered.bvh", &back, &err)) << err;
  // From the recording's first key (steering began about 4 s into the path's walk), not from 0.
  const double recorded = app.walk.duration - app.walk.keys.front().time;
  EXPECT_GT(app.walk.keys.front().time, 3.0);
  EXPECT_NEAR(back.frame_count(), recorded * app.export_form.fps, 2.0);
  // Back to the path: from its start.
  app.StopSteering();
  EXPECT_FALSE(app.steer.on);
  ASSERT_TRUE(app.walk_ok);
  EXPECT_EQ(app.play.time, 0.0);
}

}  // namespace
}  // namespace stride::viewer

namespace stride::viewer {
namespace {

// Issue 11's wander mode: the others wander a disk about the path without walking through each
// other or through the walker (who follows the path and gives way to no one).
TEST(ViewerApp, AWanderingCrowdKeepsClearOfItselfAndOfTheWalker) {
  App app;
  std::string err;
  ASSERT_TRUE(app.LoadModel(kModel, &err)) << err;
  app.autosave_file.clear();
  app.SetPath(Preset("circle"));
  app.play.fixed_step = 1.0 / 30;
  app.crowd.wander = true;
  app.SetCrowd(25);
  ASSERT_TRUE(app.crowd.ok) << app.crowd.error;
  ASSERT_EQ(app.CrowdOthers(), 24);
  auto state = [&] { return nlohmann::json::parse(app.StateJson(glm::mat4(1.0f), 1280, 720)); };
  nlohmann::json s = state();
  EXPECT_EQ(s["characters"], 25);
  EXPECT_EQ(s["crowd_mode"], "wander");
  // How far each walks (its hips, horizontally): a wanderer may come back near where it began.
  std::vector<Eigen::Vector3f> last;
  std::vector<double> walked(24, 0.0);
  for (int i = 0; i < 24; ++i) last.push_back(app.CrowdJoint(i, 0));
  for (int k = 0; k < 40 * 30; ++k) {  // 40 s
    app.Update(1.0 / 30);
    for (int i = 0; i < 24; ++i) {
      const Eigen::Vector3f now = app.CrowdJoint(i, 0);
      walked[i] += std::hypot(now.x() - last[i].x(), now.z() - last[i].z());
      last[i] = now;
    }
  }
  EXPECT_GE(app.crowd.wanderers.closest(), kBodyWidth);
  EXPECT_GE(app.crowd.wanderers.closest_to_obstacle(), kBodyWidth)
      << "a wanderer walked through the walker";
  EXPECT_LT(app.crowd.wanderers.closest_to_obstacle(), 5.0) << "the walker was among them";
  for (int i = 0; i < 24; ++i) EXPECT_GT(walked[i], 10.0) << "wanderer " << i << " stayed put";
  s = state();
  ASSERT_EQ(s["crowd"].size(), 25u);
  EXPECT_GE(s["crowd_closest"]["walkers"].get<double>(), kBodyWidth);
  // Steered through them at a walking pace (Up tapped: the speed slider's 1.3 m/s), turning now
  // and then (the track ahead is their obstacle): still clear.
  ASSERT_TRUE(app.StartSteering(&err)) << err;
  App::SteerKeys keys;
  for (int k = 0; k < 20 * 30; ++k) {
    keys.up = k < 3;
    keys.left = (k / 90) % 2 == 1;
    app.Steer(keys, 1.0 / 30);
    app.Update(1.0 / 30);
  }
  EXPECT_GE(app.crowd.wanderers.closest_to_obstacle(), kBodyWidth)
      << "a wanderer walked through the steered walker";
  std::printf("steered through 24 wanderers for 20 s: closest hips %.2f m from the walker\n",
              app.crowd.wanderers.closest_to_obstacle());
  EXPECT_GE(app.crowd.wanderers.closest(), kBodyWidth);
  app.StopSteering();
  // More than the planner keeps up with: clamped, and said.
  app.SetCrowd(5000);
  EXPECT_EQ(app.CrowdOthers(), App::kMaxWander);
  EXPECT_NE(app.log.back().find("wander"), std::string::npos) << app.log.back();
  // Back to lanes.
  app.crowd.wander = false;
  app.SetCrowd(10);
  EXPECT_EQ(app.CrowdOthers(), 9);
  EXPECT_EQ(state()["crowd_mode"], "lanes");
}

// Issue 11: a crowd on paths of its own. The drawn path is added to the crowd's paths twice
// (a circle, then a line far from it): character i walks path i mod 2, each at its own speed
// within the spread, and the state says so.
TEST(ViewerApp, ACrowdWalksPathsOfItsOwn) {
  App app;
  std::string err;
  ASSERT_TRUE(app.LoadModel(kModel, &err)) << err;
  app.autosave_file.clear();
  app.play.fixed_step = 1.0 / 30;
  app.crowd.own_paths = true;
  app.SetCrowd(9);
  EXPECT_FALSE(app.crowd.ok) << "no paths of its own yet";
  EXPECT_NE(app.crowd.error.find("--crowd-path"), std::string::npos) << app.crowd.error;
  app.SetPath(Preset("circle"));
  app.AddCrowdPath();
  BezierPath line = Preset("line");
  for (PathPoint& p : line.points) {
    p.anchor.x() += 20.0;
    p.handle_in.x() += 20.0;
    p.handle_out.x() += 20.0;
  }
  app.SetPath(line);
  app.AddCrowdPath();
  app.crowd.lanes = 1;
  app.crowd.speed_spread = 0.2f;
  app.SetCrowd(9);
  ASSERT_TRUE(app.crowd.ok) << app.crowd.error;
  auto state = [&] { return nlohmann::json::parse(app.StateJson(glm::mat4(1.0f), 1280, 720)); };
  EXPECT_EQ(state()["crowd_mode"], "paths");
  EXPECT_EQ(state()["crowd_paths"], 2);
  ASSERT_EQ(app.crowd.batch.count(), 8);
  double slowest = 1e9, fastest = 0.0;
  for (int i = 0; i < 8; ++i) {
    slowest = std::min(slowest, app.crowd.batch.speed(i));
    fastest = std::max(fastest, app.crowd.batch.speed(i));
  }
  EXPECT_NEAR(slowest, app.synth.speed * 0.8, 0.02);
  EXPECT_NEAR(fastest, app.synth.speed * 1.2, 0.02);
  for (int f = 0; f < 90; ++f) app.Update(1.0 / 30);
  const nlohmann::json s = state();
  ASSERT_EQ(s["crowd"].size(), 9u);
  for (int i = 0; i < 8; ++i) {
    const double x = s["crowd"][i + 1][0].get<double>(), z = s["crowd"][i + 1][1].get<double>();
    if (i % 2 == 0) {
      EXPECT_NEAR(std::hypot(x, z), 3.0, 0.2) << "character " << i << " walks the circle";
    } else {
      EXPECT_NEAR(x, line.points.front().anchor.x(), 0.2) << "character " << i << " walks the line";
    }
  }
  // Back to lanes: the walker's path again.
  app.crowd.own_paths = false;
  app.SetCrowd(9);
  EXPECT_EQ(state()["crowd_mode"], "lanes");
}

// Issue 11: a crowd around the path. The state JSON lists every character (the walker first),
// the crowd walks, follows a path edit once the drag has ended, and its count is clamped.
TEST(ViewerApp, ACrowdWalksAroundThePathAndFollowsItsEdits) {
  App app;
  std::string err;
  ASSERT_TRUE(app.LoadModel(kModel, &err)) << err;
  app.autosave_file.clear();
  app.SetPath(Preset("circle"));
  app.play.fixed_step = 1.0 / 30;
  app.SetCrowd(40);
  ASSERT_TRUE(app.crowd.ok) << app.crowd.error;
  EXPECT_EQ(app.crowd.batch.count(), 39);
  auto state = [&] { return nlohmann::json::parse(app.StateJson(glm::mat4(1.0f), 1280, 720)); };
  nlohmann::json s = state();
  EXPECT_EQ(s["characters"], 40);
  ASSERT_EQ(s["crowd"].size(), 40u);
  // The middle lane's first character (lanes 0 1 2 3 4 to the path's right to left) walks on the
  // path itself: about 2.6 m in two seconds (its hips sway a few centimetres about it).
  ASSERT_EQ(app.crowd.lanes_used, 5);
  double walked = 0.0;
  for (int i = 0; i < 60; ++i) {
    const Eigen::Vector3f a = app.crowd.batch.JointPosition(2, 0);
    app.Update(1.0 / 30);
    const Eigen::Vector3f b = app.crowd.batch.JointPosition(2, 0);
    walked += std::hypot(b.x() - a.x(), b.z() - a.z());
  }
  EXPECT_NEAR(walked, 2.0 * app.synth.speed, 0.3) << "walked two seconds at its speed";
  s = state();
  // Every character near the circle (radius 3 m about (0, 0)), in its lane.
  for (size_t i = 1; i < s["crowd"].size(); ++i) {
    const double r = std::hypot(s["crowd"][i][0].get<double>(), s["crowd"][i][1].get<double>());
    EXPECT_LT(std::abs(r - 3.0), 0.5 * (app.crowd.lanes_used - 1) * app.crowd.lane_spacing + 0.3)
        << "character " << i;
  }
  // A drag moves the path: the crowd is rebuilt once the drag has ended, not at every move.
  BezierPath moved_path = app.doc.path;
  for (PathPoint& p : moved_path.points) {
    p.anchor.x() += 20.0;
    p.handle_in.x() += 20.0;
    p.handle_out.x() += 20.0;
  }
  app.DragPath(moved_path);
  app.Update(1.0 / 30);
  EXPECT_LT(state()["crowd"][1][0].get<double>(), 10.0) << "rebuilt during the drag";
  app.EndDrag();
  app.Update(1.0 / 30);
  s = state();
  for (size_t i = 1; i < s["crowd"].size(); ++i)
    EXPECT_GT(s["crowd"][i][0].get<double>(), 15.0) << "character " << i << " on the moved path";
  // One character: the walker alone; the count is clamped.
  app.SetCrowd(1);
  EXPECT_FALSE(app.crowd.ok);
  EXPECT_EQ(state()["characters"], 1);
  app.SetCrowd(-5);
  EXPECT_EQ(app.crowd.count, 1);
  app.SetCrowd(App::kMaxCrowd + 100);
  EXPECT_EQ(app.crowd.count, App::kMaxCrowd);
  EXPECT_TRUE(app.crowd.ok);
  EXPECT_EQ(state()["crowd"].size(), static_cast<size_t>(App::kMaxCrowd));
  // An empty path: no crowd, a message, no crash.
  app.SetPath(BezierPath());
  app.Update(1.0 / 30);
  EXPECT_FALSE(app.crowd.ok);
  EXPECT_EQ(state()["characters"], 0);
}

}  // namespace
}  // namespace stride::viewer

namespace stride::viewer {
namespace {

// Issue 11: a gamepad's left stick steers as the keys do: forward sets the speed by how far it is
// pushed, sideways turns, back slows to a stop; inside its dead zone it changes nothing.
TEST(ViewerApp, AGamepadStickSteers) {
  App app;
  std::string err;
  ASSERT_TRUE(app.LoadModel(kModel, &err)) << err;
  app.autosave_file.clear();
  app.SetPath(Preset("line"));
  ASSERT_TRUE(app.StartSteering(&err)) << err;
  EXPECT_EQ(app.steer.control.speed, 0.0) << "standing at the line's start";
  App::SteerKeys stick;
  stick.stick_y = 0.1;  // the dead zone
  app.Steer(stick, 1.0 / 60);
  EXPECT_EQ(app.steer.control.speed, 0.0);
  stick.stick_y = 1.0;  // all the way forward: the fastest walk
  app.Steer(stick, 1.0 / 60);
  EXPECT_NEAR(app.steer.control.speed, app.steer.loco.max_speed, 1e-9);
  stick.stick_y = 0.6;
  app.Steer(stick, 1.0 / 60);
  EXPECT_GT(app.steer.control.speed, app.steer.loco.min_speed);
  EXPECT_LT(app.steer.control.speed, app.steer.loco.max_speed);
  // Right: the asked heading turns right (decreases), at most 70 degrees from the walker's.
  const double before = app.steer.control.heading;
  stick.stick_x = 1.0;
  app.Steer(stick, 0.5);
  EXPECT_NEAR(app.steer.control.heading, before - App::Steering::kTurnRate * 0.5, 1e-9);
  app.Steer(stick, 10.0);
  EXPECT_NEAR(app.steer.control.heading, app.steer.state.heading - 1.22, 1e-9);
  // Pulled back: slower, then a stop.
  stick = App::SteerKeys();
  stick.stick_y = -1.0;
  for (int i = 0; i < 300 && app.steer.control.speed > 0.0; ++i) app.Steer(stick, 1.0 / 60);
  EXPECT_EQ(app.steer.control.speed, 0.0);
}

}  // namespace
}  // namespace stride::viewer

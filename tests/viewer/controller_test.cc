// The viewer's input controller without a window (issue 11): every path-editing gesture, the
// camera's mouse, the keys and the steering keys, driven by synthetic input frames as a person's
// mouse and keyboard would give them.
#include "controller.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "app.h"
#include "test_data.h"

namespace stride::viewer {
namespace {

const std::string kModel = std::string(STRIDE_SOURCE_DIR) + "/assets/default_model.json";

// An app with the line preset (two points, (0, 0) to (0, 10)), seen from above, and the input of
// one frame after another.
class ControllerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string err;
    ASSERT_TRUE(app.LoadModel(kModel, &err)) << err;
    app.autosave_file = ::testing::TempDir() + "/stride_controller_test_autosave.json";
    BezierPath line;
    ASSERT_TRUE(PathPreset("line", &line));
    app.SetPath(line, false);
    app.display.camera.target = glm::vec3(0.0f, 0.0f, 5.0f);
    app.display.camera.yaw = 0.0f;
    app.display.camera.pitch = 1.2f;
    app.display.camera.distance = 16.0f;
  }
  glm::mat4 Vp() const {
    return app.display.camera.Projection(1280.0f / 720.0f) * app.display.camera.View();
  }
  // The screen point of a ground point (x, z).
  glm::vec2 Screen(const Eigen::Vector2d& g) const {
    glm::vec2 s;
    EXPECT_TRUE(Project(Vp(), glm::vec3(g.x(), 0.0f, g.y()), view, &s));
    return s;
  }
  // The ground point under a screen point.
  Eigen::Vector2d Ground(const glm::vec2& s) const {
    Eigen::Vector2d g;
    EXPECT_TRUE(GroundHit(Vp(), s.x, s.y, view, &g));
    return g;
  }
  // One frame: the cursor at `at`, the buttons and keys as given.
  InputResult Frame(const glm::vec2& at, bool left, bool right = false, std::vector<Key> keys = {},
                    bool shift = false, bool alt = false, bool ctrl = false) {
    InputFrame in;
    in.x = at.x;
    in.y = at.y;
    in.left = left;
    in.right = right;
    in.shift = shift;
    in.alt = alt;
    in.ctrl = ctrl;
    in.pressed = std::move(keys);
    in.dt = 1.0 / 60;
    return controller.Frame(app, in, Vp(), view, 720.0f);
  }
  // A click: press, release.
  void Click(const glm::vec2& at, bool shift = false) {
    Frame(at, true, false, {}, shift);
    Frame(at, false, false, {}, shift);
  }
  // A left drag from `a` to `b` in `steps` moves.
  void Drag(const glm::vec2& a, const glm::vec2& b, int steps = 8, bool alt = false) {
    Frame(a, true, false, {}, false, alt);
    for (int i = 1; i <= steps; ++i)
      Frame(a + (b - a) * (float(i) / steps), true, false, {}, false, alt);
    Frame(b, false, false, {}, false, alt);
  }
  App app;
  Controller controller;
  ViewRect view{0, 0, 1280, 720};
};

TEST_F(ControllerTest, AClickOnTheGroundAddsAPointThere) {
  const glm::vec2 at(900.0f, 300.0f);
  const Eigen::Vector2d ground = Ground(at);
  Click(at);
  ASSERT_EQ(app.doc.path.points.size(), 3u);
  EXPECT_LT((app.doc.path.points.back().anchor - ground).norm(), 1e-6);
  EXPECT_EQ(app.doc.selected, 2);
  EXPECT_EQ(app.doc.undo.size(), 1u);
  // Over the panels a click does nothing.
  InputFrame in;
  in.x = 100;
  in.y = 300;
  in.left = true;
  in.over_ui = true;
  controller.Frame(app, in, Vp(), view, 720.0f);
  in.left = false;
  controller.Frame(app, in, Vp(), view, 720.0f);
  EXPECT_EQ(app.doc.path.points.size(), 3u);
}

TEST_F(ControllerTest, DraggingAnAnchorMovesItAndAutosavesOnceWhenItEnds) {
  const Eigen::Vector2d from = app.doc.path.points[1].anchor;  // (0, 10)
  const glm::vec2 a = Screen(from), b = a + glm::vec2(120.0f, 40.0f);
  const Eigen::Vector2d to = Ground(b);
  const long saves = app.doc.autosaves;
  Drag(a, b, 10);
  EXPECT_LT((app.doc.path.points[1].anchor - to).norm(), 1e-3) << "the anchor follows the mouse";
  EXPECT_EQ(app.doc.undo.size(), 1u) << "one undo step per drag";
  EXPECT_EQ(app.doc.autosaves, saves + 1) << "autosaved once, when the drag ended";
  EXPECT_FALSE(app.dragging);
  ASSERT_TRUE(app.walk_ok);
  // Undo (Ctrl+Z) puts it back, redo (Ctrl+Y) moves it again.
  Frame(b, false, false, {Key::kZ}, false, false, true);
  EXPECT_LT((app.doc.path.points[1].anchor - from).norm(), 1e-9);
  Frame(b, false, false, {Key::kY}, false, false, true);
  EXPECT_LT((app.doc.path.points[1].anchor - to).norm(), 1e-3);
  // A click on a point without a move selects it and records nothing.
  const size_t undo = app.doc.undo.size();
  Click(Screen(app.doc.path.points[0].anchor));
  EXPECT_EQ(app.doc.selected, 0);
  EXPECT_EQ(app.doc.undo.size(), undo);
}

TEST_F(ControllerTest, AHandleDragKeepsTheTangentAndAltBreaksItIntoACorner) {
  // A third point: the line's end becomes a middle point with a handle either side.
  Click(glm::vec2(900.0f, 250.0f));
  ASSERT_EQ(app.doc.path.points.size(), 3u);
  PathPoint& p = app.doc.path.points[1];
  ASSERT_GT((p.handle_in - p.anchor).norm(), 0.5);
  const double out_length = (p.handle_out - p.anchor).norm();
  const glm::vec2 a = Screen(p.handle_in), b = a + glm::vec2(60.0f, 0.0f);
  Drag(a, b);
  const PathPoint& q = app.doc.path.points[1];
  EXPECT_LT((q.handle_in - Ground(b)).norm(), 1e-3);
  // Smooth: the other handle turned with it, its length kept.
  const Eigen::Vector2d in_dir = (q.anchor - q.handle_in).normalized();
  EXPECT_NEAR((q.handle_out - q.anchor).norm(), out_length, 1e-6);
  ASSERT_GT(out_length, 1e-6);
  EXPECT_GT((q.handle_out - q.anchor).normalized().dot(in_dir), 0.999999);
  EXPECT_FALSE(q.corner);
  // Alt: a corner, the other handle stays where it is.
  const Eigen::Vector2d other = q.handle_out;
  const glm::vec2 c = Screen(q.handle_in), d = c + glm::vec2(0.0f, 50.0f);
  Drag(c, d, 8, true);
  EXPECT_TRUE(app.doc.path.points[1].corner);
  EXPECT_LT((app.doc.path.points[1].handle_out - other).norm(), 1e-9);
}

TEST_F(ControllerTest, RightClickDeletesARightDragOrbitsAndDeleteRemovesTheSelection) {
  Click(glm::vec2(900.0f, 300.0f));  // a third point
  ASSERT_EQ(app.doc.path.points.size(), 3u);
  // A right drag orbits (no point deleted), a right click on a point deletes it.
  const float yaw = app.display.camera.yaw;
  const glm::vec2 at = Screen(app.doc.path.points[2].anchor);
  Frame(at, false, true);
  Frame(at + glm::vec2(80.0f, 0.0f), false, true);
  Frame(at + glm::vec2(80.0f, 0.0f), false, false);
  EXPECT_NE(app.display.camera.yaw, yaw);
  EXPECT_EQ(app.doc.path.points.size(), 3u);
  app.display.camera.yaw = yaw;
  Frame(at, false, true);
  Frame(at, false, false);
  EXPECT_EQ(app.doc.path.points.size(), 2u);
  // Delete with a selection.
  app.doc.selected = 1;
  Frame(glm::vec2(640.0f, 360.0f), false, false, {Key::kDelete});
  EXPECT_EQ(app.doc.path.points.size(), 1u);
  EXPECT_EQ(app.doc.selected, -1);
  // Delete typed into a text field does nothing.
  app.doc.selected = 0;
  InputFrame typing;
  typing.pressed = {Key::kDelete, Key::kF};
  typing.typing = true;
  const bool follow = app.display.camera.follow;
  controller.Frame(app, typing, Vp(), view, 720.0f);
  EXPECT_EQ(app.doc.path.points.size(), 1u);
  EXPECT_EQ(app.display.camera.follow, follow);
}

TEST_F(ControllerTest, ShiftClickOnThePathInsertsAPointThere) {
  const glm::vec2 at = Screen(Eigen::Vector2d(0.0, 4.0));
  Click(at, true);
  ASSERT_EQ(app.doc.path.points.size(), 3u);
  EXPECT_LT((app.doc.path.points[1].anchor - Eigen::Vector2d(0.0, 4.0)).norm(), 0.05);
  EXPECT_EQ(app.doc.selected, 1);
}

TEST_F(ControllerTest, KeysPlayPauseCamerasFramesDumpQuitAndSteering) {
  const glm::vec2 c(640.0f, 360.0f);
  const bool playing = app.play.playing;
  Frame(c, false, false, {Key::kSpace});
  EXPECT_NE(app.play.playing, playing);
  app.play.time = 1.0;
  Frame(c, false, false, {Key::kPeriod});
  EXPECT_NEAR(app.play.time, 1.0 + 1.0 / 30, 1e-9);
  EXPECT_FALSE(app.play.playing);
  Frame(c, false, false, {Key::k3});
  EXPECT_GT(app.display.camera.pitch, 1.4f) << "from above";
  EXPECT_TRUE(app.display.camera.follow);
  EXPECT_TRUE(Frame(c, false, false, {Key::kF2}).dump_state);
  EXPECT_FALSE(Frame(c, false, false, {Key::kQ}).quit) << "Q alone does not quit";
  EXPECT_TRUE(Frame(c, false, false, {Key::kQ}, false, false, true).quit);
  // G steers; Up held walks; clicks do not edit the path meanwhile; G again: the path.
  Frame(c, false, false, {Key::kG});
  ASSERT_TRUE(app.steer.on);
  InputFrame up;
  up.steer.up = true;
  up.dt = 1.0 / 60;
  controller.Frame(app, up, Vp(), view, 720.0f);
  EXPECT_GT(app.steer.control.speed, 1.0);
  const size_t points = app.doc.path.points.size();
  Click(glm::vec2(900.0f, 300.0f));
  EXPECT_EQ(app.doc.path.points.size(), points);
  Frame(c, false, false, {Key::kG});
  EXPECT_FALSE(app.steer.on);
}

}  // namespace
}  // namespace stride::viewer

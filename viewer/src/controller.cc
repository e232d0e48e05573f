#include "controller.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "stride/engine/bezier_path.h"

namespace stride::viewer {

bool Project(const glm::mat4& vp, const glm::vec3& p, const ViewRect& v, glm::vec2* out) {
  const glm::vec4 c = vp * glm::vec4(p, 1.0f);
  if (c.w <= 1e-6f) return false;
  *out = glm::vec2(v.x + (c.x / c.w * 0.5f + 0.5f) * v.w,
                   v.y + (1.0f - (c.y / c.w * 0.5f + 0.5f)) * v.h);
  return true;
}

bool GroundHit(const glm::mat4& vp, double mx, double my, const ViewRect& v, Eigen::Vector2d* hit) {
  const glm::mat4 inv = glm::inverse(vp);
  const float x = static_cast<float>(2.0 * (mx - v.x) / v.w - 1.0),
              y = static_cast<float>(1.0 - 2.0 * (my - v.y) / v.h);
  glm::vec4 a = inv * glm::vec4(x, y, -1.0f, 1.0f), b = inv * glm::vec4(x, y, 1.0f, 1.0f);
  a /= a.w;
  b /= b.w;
  const glm::vec3 d = glm::vec3(b - a);
  if (std::abs(d.y) < 1e-6f) return false;
  const float t = -a.y / d.y;
  if (t < 0) return false;
  const glm::vec3 p = glm::vec3(a) + t * d;
  if (std::abs(p.x) > 5000 || std::abs(p.z) > 5000) return false;
  *hit = Eigen::Vector2d(p.x, p.z);
  return true;
}

bool Controller::Pick(const App& app, const glm::mat4& vp, const ViewRect& view, double px,
                      double py, float radius, int* point, Drag::Kind* kind) const {
  float best = radius;
  *point = -1;
  for (size_t i = 0; i < app.doc.path.points.size(); ++i) {
    const PathPoint& p = app.doc.path.points[i];
    const std::pair<const Eigen::Vector2d*, Drag::Kind> cands[3] = {
        {&p.anchor, Drag::kAnchor},
        {&p.handle_in, Drag::kHandleIn},
        {&p.handle_out, Drag::kHandleOut}};
    for (const auto& [v, k] : cands) {
      if (k != Drag::kAnchor && !app.display.show_handles) continue;
      glm::vec2 s;
      if (!Project(vp, glm::vec3(v->x(), 0, v->y()), view, &s)) continue;
      const float d = glm::length(s - glm::vec2(px, py));
      if (d < best || (k == Drag::kAnchor && d <= best + 1e-3f && *kind != Drag::kAnchor)) {
        best = d;
        *point = static_cast<int>(i);
        *kind = k;
      }
    }
  }
  return *point >= 0;
}

InputResult Controller::Frame(App& app, const InputFrame& in, const glm::mat4& vp,
                              const ViewRect& view, float fb_height) {
  InputResult result;
  auto pressed = [&](Key k) {
    return std::find(in.pressed.begin(), in.pressed.end(), k) != in.pressed.end();
  };
  // Keys. (main polls every key every frame, typing or not: a key press typed into a text field
  // is consumed there and does not act when the field is left.)
  const bool view_keys = !in.typing && !in.ctrl;
  if (pressed(Key::kQ) && in.ctrl) result.quit = true;
  if (pressed(Key::kZ) && in.ctrl && !in.typing) in.shift ? app.Redo() : app.Undo();
  if (pressed(Key::kY) && in.ctrl && !in.typing) app.Redo();
  if (pressed(Key::kS) && in.ctrl && !in.typing) {
    std::string err;
    app.Message(SavePath(app.doc.path, app.doc.file, &err) ? std::string("saved ") + app.doc.file
                                                           : "save failed: " + err);
  }
  if (pressed(Key::kSpace) && !in.typing) app.play.playing = !app.play.playing;
  if (pressed(Key::kF) && view_keys) app.display.camera.follow = !app.display.camera.follow;
  if (pressed(Key::k1) && view_keys) app.SetCameraView(App::CameraView::kSide);
  if (pressed(Key::k2) && view_keys) app.SetCameraView(App::CameraView::kFront);
  if (pressed(Key::k3) && view_keys) app.SetCameraView(App::CameraView::kTop);
  if (pressed(Key::kPeriod) && view_keys) app.StepFrame(1);
  if (pressed(Key::kComma) && view_keys) app.StepFrame(-1);
  if (pressed(Key::kDelete) && !in.typing && app.doc.selected >= 0)
    app.DeletePoint(app.doc.selected);
  result.dump_state = pressed(Key::kF2);
  if (pressed(Key::kG) && view_keys) {
    std::string err;
    if (app.steer.on)
      app.StopSteering();
    else if (!app.StartSteering(&err))
      app.Message("cannot steer: " + err);
  }
  if (app.steer.on) {
    App::SteerKeys keys = in.steer;
    if (in.typing || in.ctrl) keys.up = keys.down = keys.left = keys.right = false;
    app.Steer(keys, in.dt);
  }

  // Mouse.
  const double px = in.x, py = in.y;
  const double pick_scale = in.pixel_scale > 0 ? in.pixel_scale : 1.0;
  auto pick = [&](int* point, Drag::Kind* kind) {
    return Pick(app, vp, view, px, py, static_cast<float>(12.0 * pick_scale), point, kind);
  };
  if (!in.over_ui && in.left && !prev_left_ && !app.steer.on) {  // steering: no path to edit
    int point;
    Drag::Kind kind = Drag::kNone;
    if (pick(&point, &kind)) {
      drag_ = Drag{kind, point, px, py, px, py, false};
      app.doc.selected = point;
      app.doc.undo.push_back(app.doc.path);  // one undo step per drag
      app.doc.redo.clear();
    } else {
      Eigen::Vector2d hit;
      // Shift+click on the path inserts a point there (within about 15 pixels).
      const double metres_per_pixel = 2.0 * app.display.camera.distance *
                                      std::tan(0.5 * app.display.camera.fov_y) /
                                      std::max(view.h, 1);
      if (in.shift && GroundHit(vp, px, py, view, &hit) &&
          app.InsertPointAt(hit, 15.0 * pick_scale * metres_per_pixel)) {
        // inserted and selected
      } else if (GroundHit(vp, px, py, view, &hit)) {
        BezierPath p = app.doc.path;
        PathPoint np;
        np.anchor = np.handle_in = np.handle_out = hit;
        p.points.push_back(np);
        const int n = static_cast<int>(p.points.size());
        AutoHandles(&p, n - 1);
        if (n >= 2) AutoHandles(&p, n - 2);
        if (p.closed && n >= 3) AutoHandles(&p, 0);
        app.doc.selected = n - 1;
        app.SetPath(p);
      }
    }
  }
  const bool dragging_point = drag_.kind == Drag::kAnchor || drag_.kind == Drag::kHandleIn ||
                              drag_.kind == Drag::kHandleOut;
  // (Also on the frame of the release: a last move and the release may arrive together.)
  if ((in.left || prev_left_) && dragging_point) {
    Eigen::Vector2d hit;
    if ((px != drag_.x || py != drag_.y) && GroundHit(vp, px, py, view, &hit) &&
        drag_.point < static_cast<int>(app.doc.path.points.size())) {
      BezierPath p = app.doc.path;
      PathPoint& q = p.points[drag_.point];
      if (drag_.kind == Drag::kAnchor) {
        const Eigen::Vector2d d = hit - q.anchor;
        q.anchor += d;
        q.handle_in += d;
        q.handle_out += d;
      } else {
        Eigen::Vector2d& moved = drag_.kind == Drag::kHandleIn ? q.handle_in : q.handle_out;
        Eigen::Vector2d& other = drag_.kind == Drag::kHandleIn ? q.handle_out : q.handle_in;
        moved = hit;
        if (in.alt) q.corner = true;
        if (!q.corner) {
          const Eigen::Vector2d dir = q.anchor - moved;
          if (dir.norm() > 1e-9) other = q.anchor + dir.normalized() * (other - q.anchor).norm();
        }
      }
      app.DragPath(p);
      drag_.moved = true;
    }
    drag_.x = px;
    drag_.y = py;
  }
  if (!in.left && prev_left_ && dragging_point) {
    if (!drag_.moved && !app.doc.undo.empty()) app.doc.undo.pop_back();  // a click, not an edit
    if (drag_.moved) app.EndDrag();  // the edit has ended: autosaved now, once
    drag_.kind = Drag::kNone;
  }
  // Right: click on a point deletes it; drag orbits (Shift: pans). Middle drag pans.
  if (!in.over_ui && in.right && !prev_right_)
    drag_ = Drag{in.shift ? Drag::kPan : Drag::kOrbit, -1, px, py, px, py, false};
  if (!in.over_ui && in.middle && !prev_middle_)
    drag_ = Drag{Drag::kPan, -1, px, py, px, py, false};
  if ((in.right || in.middle) && (drag_.kind == Drag::kOrbit || drag_.kind == Drag::kPan)) {
    const float dx = static_cast<float>(px - drag_.x), dy = static_cast<float>(py - drag_.y);
    if (std::abs(px - drag_.start_x) + std::abs(py - drag_.start_y) > 3) drag_.moved = true;
    if (drag_.kind == Drag::kOrbit)
      app.display.camera.Orbit(dx, dy);
    else
      app.display.camera.Pan(dx, dy, fb_height);
    drag_.x = px;
    drag_.y = py;
  }
  if (!in.right && prev_right_ && drag_.kind == Drag::kOrbit && !drag_.moved) {
    int point;
    Drag::Kind kind = Drag::kNone;
    if (pick(&point, &kind) && kind == Drag::kAnchor) app.DeletePoint(point);
  }
  if (!in.right && !in.middle && (drag_.kind == Drag::kOrbit || drag_.kind == Drag::kPan))
    drag_.kind = Drag::kNone;
  prev_left_ = in.left;
  prev_right_ = in.right;
  prev_middle_ = in.middle;
  if (!in.over_ui && in.scroll != 0.0) app.display.camera.Zoom(static_cast<float>(in.scroll));
  return result;
}

}  // namespace stride::viewer

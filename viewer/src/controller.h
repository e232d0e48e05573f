// The viewer's input controller, GL-free: what the keys, the mouse and a gamepad do to the app in
// one frame. main fills an InputFrame from GLFW each frame; tests fill it by hand (a click, a drag,
// an Alt-drag, a right click, a key) and check what the app became.
#ifndef STRIDE_VIEWER_CONTROLLER_H_
#define STRIDE_VIEWER_CONTROLLER_H_

#include <Eigen/Core>
#include <glm/glm.hpp>
#include <vector>

#include "app.h"

namespace stride::viewer {

// The 3D view's rectangle in framebuffer pixels, top-left origin.
struct ViewRect {
  int x = 0, y = 0, w = 1, h = 1;
};

// Screen position (framebuffer pixels, top-left origin) of a world point; false behind the camera.
bool Project(const glm::mat4& view_proj, const glm::vec3& p, const ViewRect& view, glm::vec2* out);

// The ground point (x, z) under a screen point; false when the ray misses the ground.
bool GroundHit(const glm::mat4& view_proj, double x, double y, const ViewRect& view,
               Eigen::Vector2d* hit);

// The keys the viewer acts on when pressed (edges, not held).
enum class Key { kQ, kZ, kY, kS, kSpace, kF, k1, k2, k3, kPeriod, kComma, kDelete, kF2, kG };

// One frame's input.
struct InputFrame {
  double x = 0.0, y = 0.0;                           // the cursor, framebuffer pixels
  bool left = false, right = false, middle = false;  // buttons held
  bool ctrl = false, shift = false, alt = false;
  bool typing = false;       // a text field has the keyboard
  bool over_ui = false;      // the cursor is over the panels (or a widget is held)
  double scroll = 0.0;       // wheel steps this frame
  std::vector<Key> pressed;  // keys pressed this frame
  App::SteerKeys steer;      // held: Up/W, Down/S, Left/A, Right/D, and the gamepad's stick
  double dt = 0.0;           // seconds this frame (the steering's keys act over it)
  double pixel_scale = 1.0;  // framebuffer pixels per window unit (HiDPI): the pick radius
};

// What main must do after a frame's input.
struct InputResult {
  bool quit = false;        // Ctrl+Q
  bool dump_state = false;  // F2 (after the frame is drawn)
};

class Controller {
 public:
  // Keys first, then the mouse: picking and dragging points and handles, adding and inserting
  // points, deleting one, orbit, pan and zoom. `fb_height`: the framebuffer's height (panning).
  InputResult Frame(App& app, const InputFrame& in, const glm::mat4& view_proj,
                    const ViewRect& view, float fb_height);

 private:
  struct Drag {
    enum Kind { kNone, kAnchor, kHandleIn, kHandleOut, kOrbit, kPan } kind = kNone;
    int point = -1;
    double x = 0, y = 0, start_x = 0, start_y = 0;
    bool moved = false;
  };
  // The anchor or handle within `radius` pixels of (x, y), anchors first.
  bool Pick(const App& app, const glm::mat4& vp, const ViewRect& view, double x, double y,
            float radius, int* point, Drag::Kind* kind) const;
  Drag drag_;
  bool prev_left_ = false, prev_right_ = false, prev_middle_ = false;
};

}  // namespace stride::viewer

#endif  // STRIDE_VIEWER_CONTROLLER_H_

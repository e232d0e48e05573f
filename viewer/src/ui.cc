#include "ui.h"

#include <imgui.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>

namespace stride::viewer {

namespace {

void Record(std::map<std::string, WidgetRect>* widgets, const std::string& name) {
  const ImVec2 a = ImGui::GetItemRectMin(), b = ImGui::GetItemRectMax();
  (*widgets)[name] = {a.x, a.y, b.x, b.y};
}

// Singular values (log10) as bars with the chosen order marked.
void SingularValuePlot(const Subsystem& s, int suggested) {
  const Eigen::VectorXd& sv = s.singular_values;
  const int n = std::min<int>(static_cast<int>(sv.size()), 40);
  ImDrawList* dl = ImGui::GetWindowDrawList();
  const ImVec2 p = ImGui::GetCursorScreenPos();
  const float w = ImGui::GetContentRegionAvail().x, h = 90.0f;
  dl->AddRectFilled(p, ImVec2(p.x + w, p.y + h), IM_COL32(30, 32, 36, 255));
  if (n > 0 && sv[0] > 0) {
    const double top = std::log10(sv[0]);
    const double bottom = std::log10(std::max(sv[n - 1], sv[0] * 1e-6));
    const float bw = w / n;
    for (int i = 0; i < n; ++i) {
      const double v = std::log10(std::max(sv[i], 1e-300));
      const float f = static_cast<float>((v - bottom) / std::max(top - bottom, 1e-9));
      const ImU32 col = i < s.order() ? IM_COL32(90, 160, 240, 255) : IM_COL32(110, 110, 120, 255);
      dl->AddRectFilled(ImVec2(p.x + i * bw + 1, p.y + h - 4 - f * (h - 8)),
                        ImVec2(p.x + (i + 1) * bw - 1, p.y + h - 4), col);
    }
    const float x = p.x + s.order() * bw;
    dl->AddLine(ImVec2(x, p.y), ImVec2(x, p.y + h), IM_COL32(250, 200, 60, 255), 2.0f);
    const float xs = p.x + suggested * bw;
    dl->AddLine(ImVec2(xs, p.y), ImVec2(xs, p.y + h), IM_COL32(120, 220, 120, 160), 1.0f);
  }
  ImGui::Dummy(ImVec2(w, h));
  ImGui::TextDisabled("singular values (log), chosen order (yellow), suggested (green)");
}

// Poles of A against the unit circle.
void PolePlot(const Subsystem& s, float max_radius) {
  ImDrawList* dl = ImGui::GetWindowDrawList();
  const ImVec2 p = ImGui::GetCursorScreenPos();
  const float size = std::min(ImGui::GetContentRegionAvail().x, 160.0f);
  const ImVec2 c(p.x + size / 2, p.y + size / 2);
  const float r = size * 0.42f;
  dl->AddRectFilled(p, ImVec2(p.x + size, p.y + size), IM_COL32(30, 32, 36, 255));
  dl->AddLine(ImVec2(p.x, c.y), ImVec2(p.x + size, c.y), IM_COL32(70, 70, 80, 255));
  dl->AddLine(ImVec2(c.x, p.y), ImVec2(c.x, p.y + size), IM_COL32(70, 70, 80, 255));
  dl->AddCircle(c, r, IM_COL32(200, 200, 210, 255), 64);
  if (max_radius < 1.0f) dl->AddCircle(c, r * max_radius, IM_COL32(120, 120, 60, 200), 64);
  if (s.order() > 0 && s.model.A.allFinite()) {
    Eigen::EigenSolver<Eigen::MatrixXd> es(s.model.A, false);
    for (Eigen::Index i = 0; i < es.eigenvalues().size(); ++i) {
      const std::complex<double> l = es.eigenvalues()[i];
      dl->AddCircleFilled(
          ImVec2(c.x + r * static_cast<float>(l.real()), c.y - r * static_cast<float>(l.imag())),
          3.0f, IM_COL32(250, 120, 80, 255));
    }
  }
  ImGui::Dummy(ImVec2(size, size));
  ImGui::TextDisabled("poles, unit circle (white), radius limit (olive)");
}

void SignalPlot(const LiveIdent& live) {
  const int n = static_cast<int>(live.plot_true.size());
  ImDrawList* dl = ImGui::GetWindowDrawList();
  const ImVec2 p = ImGui::GetCursorScreenPos();
  const float w = ImGui::GetContentRegionAvail().x, h = 110.0f;
  dl->AddRectFilled(p, ImVec2(p.x + w, p.y + h), IM_COL32(30, 32, 36, 255));
  if (n >= 2) {
    float lo = 1e30f, hi = -1e30f;
    for (int i = 0; i < n; ++i) {
      lo = std::min({lo, live.plot_true[i], live.plot_model[i]});
      hi = std::max({hi, live.plot_true[i], live.plot_model[i]});
    }
    if (hi - lo < 1e-3f) hi = lo + 1e-3f;
    auto pt = [&](int i, float v) {
      return ImVec2(p.x + w * i / (n - 1), p.y + h - 4 - (v - lo) / (hi - lo) * (h - 8));
    };
    for (int i = 1; i < n; ++i) {
      dl->AddLine(pt(i - 1, live.plot_true[i - 1]), pt(i, live.plot_true[i]),
                  IM_COL32(230, 230, 230, 255));
      dl->AddLine(pt(i - 1, live.plot_model[i - 1]), pt(i, live.plot_model[i]),
                  IM_COL32(90, 170, 250, 255));
    }
    char range[64];
    std::snprintf(range, sizeof range, "%.1f .. %.1f", lo, hi);
    dl->AddText(ImVec2(p.x + 4, p.y + 2), IM_COL32(180, 180, 180, 255), range);
  }
  ImGui::Dummy(ImVec2(w, h));
  ImGui::TextDisabled("true (white) vs model (blue), warm-up 0.5 s then free simulation");
}

// What the Path panel's user asked for this frame (ApplyPathAsks carries it out on the App).
struct PathAsks {
  bool set_closed = false, closed = false;
  bool clear = false, undo = false, redo = false, delete_point = false;
  bool move_anchor = false;
  Eigen::Vector2d anchor = Eigen::Vector2d::Zero();
  bool set_point_speed = false;
  double point_speed = 0.0;  // 0: the walk's speed
  bool load_preset = false, save = false, open = false;
};

// The Path panel, a function of the document alone (its selection, preset, file name and point
// speed slider are the document's own): `speeds` is the point speed slider's range, `walk_speed`
// a point's speed when it first gets its own, `walk_error` shown when not empty.
PathAsks PathPanel(Document& doc, std::pair<double, double> speeds, double walk_speed,
                   const std::string& walk_error, std::map<std::string, WidgetRect>* widgets) {
  PathAsks asks;
  const bool open = ImGui::CollapsingHeader("Path", ImGuiTreeNodeFlags_DefaultOpen);
  Record(widgets, "header:Path");
  if (!open) return asks;
  ImGui::TextWrapped(
      "Click the ground to add a point (Shift+click on the path: insert one there); drag points "
      "and handles (Alt: break the handle into a corner); right-click or Delete removes the "
      "selected point. Arrows show the way, a green ring the start.");
  ImGui::Text("%zu points, %s", doc.path.points.size(), doc.path.closed ? "closed" : "open");
  bool closed = doc.path.closed;
  if (ImGui::Checkbox("closed", &closed)) {
    asks.set_closed = true;
    asks.closed = closed;
  }
  Record(widgets, "closed");
  ImGui::SameLine();
  asks.clear = ImGui::Button("Clear");
  Record(widgets, "clear");
  ImGui::SameLine();
  ImGui::BeginDisabled(doc.undo.empty());
  asks.undo = ImGui::Button("Undo");
  ImGui::EndDisabled();
  Record(widgets, "undo");
  ImGui::SameLine();
  ImGui::BeginDisabled(doc.redo.empty());
  asks.redo = ImGui::Button("Redo");
  ImGui::EndDisabled();
  Record(widgets, "redo");
  ImGui::SameLine();
  ImGui::BeginDisabled(doc.selected < 0);
  asks.delete_point = ImGui::Button("Delete point");
  ImGui::EndDisabled();
  if (doc.selected >= 0 && doc.selected < static_cast<int>(doc.path.points.size())) {
    // The selected point's place, typed in metres (applied on Enter or when the field is left).
    const Eigen::Vector2d& a = doc.path.points[doc.selected].anchor;
    float xz[2] = {static_cast<float>(a.x()), static_cast<float>(a.y())};
    ImGui::SetNextItemWidth(200);
    ImGui::InputFloat2("point x, z (m)", xz, "%.3f");
    Record(widgets, "point_xz");
    if (ImGui::IsItemDeactivatedAfterEdit()) {
      asks.move_anchor = true;
      asks.anchor =
          Eigen::Vector2d(std::clamp<double>(xz[0], -kMaxPathCoordinate, kMaxPathCoordinate),
                          std::clamp<double>(xz[1], -kMaxPathCoordinate, kMaxPathCoordinate));
    }
    // Its own walking speed (eased along the segments either side), or the walk's.
    const double own_speed = doc.path.points[doc.selected].speed;
    bool own = own_speed > 0.0;
    if (ImGui::Checkbox("own speed", &own)) {
      asks.set_point_speed = true;
      asks.point_speed = own ? walk_speed : 0.0;
    }
    Record(widgets, "point_own_speed");
    if (own) {
      ImGui::SameLine();
      if (!doc.point_speed_active) doc.point_speed_edit = static_cast<float>(own_speed);
      ImGui::SetNextItemWidth(120);
      ImGui::SliderFloat("m/s##point", &doc.point_speed_edit, static_cast<float>(speeds.first),
                         static_cast<float>(speeds.second), "%.2f");
      doc.point_speed_active = ImGui::IsItemActive();
      // Applied when the slider is let go: one undo step and one walk for the whole drag.
      if (ImGui::IsItemDeactivatedAfterEdit()) {
        asks.set_point_speed = true;
        asks.point_speed = doc.point_speed_edit;
      }
      Record(widgets, "point_speed");
    }
  }
  const auto& names = PathPresetNames();
  std::vector<const char*> items;
  for (const std::string& n : names) items.push_back(n.c_str());
  ImGui::SetNextItemWidth(140);
  ImGui::Combo("##preset", &doc.preset, items.data(), static_cast<int>(items.size()));
  ImGui::SameLine();
  asks.load_preset = ImGui::Button("Load preset");
  Record(widgets, "load_preset");
  ImGui::SetNextItemWidth(200);
  ImGui::InputText("##pathfile", doc.file, sizeof doc.file);
  ImGui::SameLine();
  asks.save = ImGui::Button("Save");
  ImGui::SameLine();
  asks.open = ImGui::Button("Open");
  if (!walk_error.empty()) {  // wrapped: a long message is read whole at any panel width
    ImGui::PushStyleColor(ImGuiCol_Text, ImVec4(1, 0.6f, 0.3f, 1));
    ImGui::TextWrapped("%s", walk_error.c_str());
    ImGui::PopStyleColor();
  }
  return asks;
}

void ApplyPathAsks(App& app, const PathAsks& asks) {
  if (asks.set_closed) {
    BezierPath p = app.doc.path;
    p.closed = asks.closed;
    app.SetPath(p);
  }
  if (asks.clear) app.ClearPath();
  if (asks.undo) app.Undo();
  if (asks.redo) app.Redo();
  if (asks.delete_point) app.DeletePoint(app.doc.selected);
  if (asks.move_anchor) app.MoveAnchor(app.doc.selected, asks.anchor);
  if (asks.set_point_speed) app.SetPointSpeed(app.doc.selected, asks.point_speed);
  if (asks.load_preset) {
    BezierPath p;
    if (PathPreset(PathPresetNames()[app.doc.preset], &p)) {
      app.SetPath(p);
      app.FramePath();
    }
  }
  if (asks.save) {
    std::string err;
    app.Message(SavePath(app.doc.path, app.doc.file, &err) ? std::string("saved ") + app.doc.file
                                                           : "save failed: " + err);
  }
  if (asks.open) {
    BezierPath p;
    std::string err;
    if (LoadPath(app.doc.file, &p, &err)) {
      app.SetPath(p);
      app.Message(std::string("opened ") + app.doc.file);
    } else {
      app.Message("open failed: " + err);
    }
  }
}

// What the Playback panel shows of the walk (the App fills it).
struct PlaybackView {
  bool walk_ok = false, steering = false;
  double start = 0.0, duration = 0.0;  // the time slider's range (a stream's recording starts on)
  double speed = 1.3, min_speed = 0.5, max_speed = 2.0;  // the speed slider
  double curve_accel = 0.0;                              // 0: no slowing in curves
  char summary[320] = "";  // the walk in a line or two (no allocation in the frame)
};

// What the Playback panel's user asked for (ApplyPlaybackAsks carries it out).
struct PlaybackAsks {
  bool restart = false, steer_changed = false, steer = false;
  int frames = 0;   // frames to step, back (< 0) or on
  int camera = -1;  // an App::CameraView
  bool set_time = false, set_speed = false, set_curve = false;
  double time = 0.0, speed = 0.0, curve_accel = 0.0;
};

// The Playback panel, a function of the playback (play, loop, rate are its own) and the camera's
// follow flag.
PlaybackAsks PlaybackPanel(Playback& play, bool& follow, const PlaybackView& view,
                           std::map<std::string, WidgetRect>* widgets) {
  PlaybackAsks asks;
  const bool open = ImGui::CollapsingHeader("Playback", ImGuiTreeNodeFlags_DefaultOpen);
  Record(widgets, "header:Playback");
  if (!open) return asks;
  if (ImGui::Button(play.playing ? "Pause" : "Play")) play.playing = !play.playing;
  Record(widgets, "play");
  ImGui::SameLine();
  asks.restart = ImGui::Button("Restart");
  ImGui::SameLine();
  ImGui::Checkbox("loop", &play.loop);
  ImGui::SameLine();
  if (ImGui::Button("<")) asks.frames = -1;
  Record(widgets, "frame_back");
  ImGui::SameLine();
  if (ImGui::Button(">")) asks.frames = 1;
  Record(widgets, "frame_forward");
  ImGui::SameLine();
  ImGui::TextDisabled("frame (, .)");
  bool steering = view.steering;
  if (ImGui::Checkbox("steer with the keys", &steering)) {
    asks.steer_changed = true;
    asks.steer = steering;
  }
  Record(widgets, "steer");
  ImGui::SameLine();
  ImGui::TextDisabled(view.steering ? "arrows/WASD, G: path" : "(G)");
  ImGui::Text("camera:");
  const std::pair<const char*, App::CameraView> views[] = {{"side", App::CameraView::kSide},
                                                           {"front", App::CameraView::kFront},
                                                           {"top", App::CameraView::kTop}};
  for (const auto& [name, v] : views) {
    ImGui::SameLine();
    if (ImGui::Button(name)) asks.camera = static_cast<int>(v);
    Record(widgets, std::string("camera_") + name);
  }
  ImGui::SameLine();
  ImGui::Checkbox("follow", &follow);
  ImGui::SameLine();
  ImGui::TextDisabled("(1 2 3 F)");
  float t = static_cast<float>(play.time);
  const float t0 = static_cast<float>(view.start);
  const float d = view.walk_ok ? static_cast<float>(view.duration) : 0.0f;
  if (ImGui::SliderFloat("time (s)", &t, t0, std::max(d, t0 + 0.01f), "%.2f")) {
    asks.set_time = true;
    asks.time = t;
  }
  Record(widgets, "time");
  float rate = static_cast<float>(play.rate);
  if (ImGui::SliderFloat("playback rate", &rate, 0.0f, 4.0f, "%.2fx")) play.rate = rate;
  float speed = static_cast<float>(view.speed);
  if (ImGui::SliderFloat("speed m/s", &speed, static_cast<float>(view.min_speed),
                         static_cast<float>(view.max_speed), "%.2f")) {
    asks.set_speed = true;
    asks.speed = speed;
  }
  Record(widgets, "speed");
  // Slowing down in curves: the lateral acceleration a curve may ask (1 m/s^2 walks a 2 m
  // radius at 1.41 m/s).
  bool slow = view.curve_accel > 0.0;
  if (ImGui::Checkbox("slow in curves", &slow)) {
    asks.set_curve = true;
    asks.curve_accel = slow ? 1.0 : 0.0;
  }
  Record(widgets, "slow_in_curves");
  if (slow) {
    ImGui::SameLine();
    float a = static_cast<float>(view.curve_accel);
    ImGui::SetNextItemWidth(120);
    if (ImGui::SliderFloat("m/s2##curve", &a, 0.3f, 3.0f, "%.2f")) {
      asks.set_curve = true;
      asks.curve_accel = std::clamp<double>(a, 0.3, 3.0);
    }
    Record(widgets, "curve_accel");
  }
  if (view.summary[0] != '\0') ImGui::TextUnformatted(view.summary);
  return asks;
}

PlaybackView PlaybackViewOf(const App& app) {
  PlaybackView v;
  v.walk_ok = app.walk_ok;
  v.steering = app.steer.on;
  v.duration = app.walk_ok ? app.walk.duration : 0.0;
  // (A steered walk's recording starts where steering did, and drops keys older than it keeps;
  // so does a closed path's stream, past twenty minutes.)
  v.start = app.walk_ok && !app.walk.keys.empty() && (app.steer.on || app.path_stream.on)
                ? app.walk.keys.front().time
                : 0.0;
  v.speed = app.synth.speed;
  v.min_speed = app.model.cadence.min_speed;
  v.max_speed = app.model.cadence.max_speed;
  v.curve_accel = app.synth.curve_accel;
  // Appends a formatted line to the summary.
  auto add = [&v](const char* format, auto... args) {
    size_t used = std::strlen(v.summary);
    if (used > 0 && used + 1 < sizeof v.summary) v.summary[used++] = '\n';
    std::snprintf(v.summary + used, sizeof v.summary - used, format, args...);
  };
  if (app.walk_ok && !app.steer.on && app.walk.max_speed > app.walk.min_speed)
    add("speed %.2f to %.2f m/s along the path; now %.2f, cadence %.2f strides/s",
        app.walk.min_speed * app.BodyScale(), app.walk.max_speed * app.BodyScale(),
        app.WalkSpeedNow(),
        app.model.cadence.StrideFrequency(app.WalkSpeedNow() / app.BodyScale()));
  if (app.walk_ok && app.steer.on)
    add("steering: %.2f m/s (asked %.2f), %.1f m walked; cadence %.2f strides/s",
        app.steer.state.speed * app.BodyScale(), app.steer.control.speed * app.BodyScale(),
        app.walk.distance * app.BodyScale(), app.walk.stride_hz);
  else if (app.walk_ok && app.path_stream.on)
    add("round and round, for ever; cadence %.2f strides/s", app.walk.stride_hz);
  else if (app.walk_ok)
    add("%.1f m, %.1f s; cadence %.2f strides/s", app.walk.distance, app.walk.duration,
        app.walk.stride_hz);
  return v;
}

void ApplyPlaybackAsks(App& app, const PlaybackAsks& asks) {
  if (asks.restart) app.Restart();
  if (asks.frames != 0) app.StepFrame(asks.frames);
  if (asks.steer_changed) {
    std::string err;
    if (!asks.steer)
      app.StopSteering();
    else if (!app.StartSteering(&err))
      app.Message("cannot steer: " + err);
  }
  if (asks.camera >= 0) app.SetCameraView(static_cast<App::CameraView>(asks.camera));
  if (asks.set_time) {
    app.play.time = asks.time;
    app.fading = false;
    app.display.trail.clear();
  }
  if (asks.set_speed) {
    app.synth.speed = asks.speed;
    if (app.steer.on) {  // the speed asked of the steered walker
      app.steer.control.speed = app.SynthesisOptions().speed;
      app.steer.control.heading = app.steer.state.heading;
    } else {
      app.Resynthesize();
    }
  }
  if (asks.set_curve) {
    app.synth.curve_accel = asks.curve_accel;
    app.Resynthesize();
  }
}

// What the Model orders panel's user asked for (ApplyModelAsks carries it out).
struct ModelAsks {
  int order_subsystem = -1, order = 0;  // an order change, applied when the slider is let go
  bool reset = false, suggested = false;
};

// The Model orders panel, a function of the live identification (its slider edits, queue and
// plotted subsystem are its own) and the model it shows: `max_orders` per subsystem, the model's
// file and the walk's warnings shown.
ModelAsks ModelPanel(LiveIdent& live, const WalkModel& model, const std::vector<int>& max_orders,
                     const std::string& model_file, const std::vector<std::string>& warnings,
                     std::map<std::string, WidgetRect>* widgets) {
  ModelAsks asks;
  const bool open = ImGui::CollapsingHeader("Model orders", ImGuiTreeNodeFlags_DefaultOpen);
  Record(widgets, "header:Model orders");
  if (!open) return asks;
  ImGui::TextWrapped("%s", model_file.c_str());
  if (!live.has_pack) {
    ImGui::TextColored(ImVec4(1, 0.6f, 0.3f, 1), "no training pack: order sliders off");
  } else if (!live.idents_ready) {
    ImGui::TextDisabled("preparing factorisations...");
  }
  // The sliders stay live while the worker runs: a change applies when the slider is released
  // (or a typed order is entered), queued behind the worker's job if it is busy.
  ImGui::BeginDisabled(!live.idents_ready);
  for (int i = 0; i < static_cast<int>(model.subsystems.size()); ++i) {
    const Subsystem& s = model.subsystems[i];
    const auto editing = live.order_edit.find(i);
    const auto queued = live.queued_orders.find(i);
    int n = editing != live.order_edit.end()     ? editing->second
            : queued != live.queued_orders.end() ? queued->second
                                                 : s.order();
    ImGui::SetNextItemWidth(160);
    char label[64];
    std::snprintf(label, sizeof label, "%s##order", s.name.c_str());
    ImGui::PushID(i);
    if (ImGui::SliderInt(label, &n, 1, max_orders[i], "order %d")) live.order_edit[i] = n;
    if (ImGui::IsItemDeactivated()) {
      const auto it = live.order_edit.find(i);
      if (it != live.order_edit.end()) {
        if (it->second != s.order()) {
          asks.order_subsystem = i;
          asks.order = it->second;
        } else {
          live.queued_orders.erase(i);  // back to the order it has: nothing to wait for
        }
        live.order_edit.erase(it);
      }
    }
    Record(widgets, "order:" + s.name);
    ImGui::SameLine();
    if (ImGui::RadioButton("##plot", live.plot_subsystem == i)) {
      live.plot_subsystem = i;
      live.plot_signal = 0;
      live.plot_dirty = true;
    }
    ImGui::PopID();
  }
  asks.reset = ImGui::Button("Reset orders");
  Record(widgets, "reset_orders");
  ImGui::SameLine();
  asks.suggested = ImGui::Button("Suggested orders");
  Record(widgets, "suggested_orders");
  ImGui::EndDisabled();
  for (const std::string& w : warnings) {
    ImGui::PushStyleColor(ImGuiCol_Text, ImVec4(1.0f, 0.55f, 0.3f, 1.0f));
    ImGui::TextWrapped("%s", w.c_str());
    ImGui::PopStyleColor();
  }
  ImGui::TextDisabled("the dot picks the subsystem shown under 'Model details'");
  return asks;
}

void ApplyModelAsks(App& app, const ModelAsks& asks) {
  if (asks.order_subsystem >= 0) app.RequestOrder(asks.order_subsystem, asks.order);
  if (asks.reset) app.ResetOrders();
  if (asks.suggested) app.SuggestedOrders();
}

// What the Model details panel's user asked for (ApplyModelDetailsAsks carries it out).
struct ModelDetailsAsks {
  bool score = false, realpha = false, refit = false, replot = false;
};

// The Model details panel, a function of the live identification (the alpha, rate and cutoff
// inputs and the plot's picks are its own) and the model it shows; `busy`: the worker is running.
ModelDetailsAsks ModelDetailsPanel(LiveIdent& live, const WalkModel& model, bool busy,
                                   std::map<std::string, WidgetRect>* widgets) {
  ModelDetailsAsks asks;
  const bool open = ImGui::CollapsingHeader("Model details");
  Record(widgets, "header:Model details");
  if (!open || model.subsystems.empty()) return asks;
  const int ps = std::clamp(live.plot_subsystem, 0, static_cast<int>(model.subsystems.size()) - 1);
  const Subsystem& s = model.subsystems[ps];
  auto figure = [&s](const char* name) {
    const auto it = s.held_out.find(name);
    return it == s.held_out.end() ? std::nan("") : it->second;
  };
  ImGui::Separator();
  ImGui::TextWrapped("%s: order %d, alpha %d, suggested %d", s.name.c_str(), s.order(), s.alpha,
                     s.suggested_order);
  if (s.held_out.count("fit_measured") > 0) {
    ImGui::TextWrapped("held out (measured inputs): fit %.1f %% (B=0 %.1f %%)",
                       figure("fit_measured"), figure("fit_b0_measured"));
    if (s.held_out.count("angle_err_measured_deg") > 0)
      ImGui::TextWrapped("joint error %.1f deg (mean pose %.1f deg)",
                         figure("angle_err_measured_deg"), figure("mean_pose_err_deg"));
    if (s.held_out.count("angle_err_cascade_deg") > 0)
      ImGui::TextWrapped("in the cascade: %.1f deg", figure("angle_err_cascade_deg"));
  } else {
    ImGui::TextDisabled("held out: not scored at this order yet");
  }
  ImGui::BeginDisabled(!live.has_pack || busy);
  asks.score = ImGui::Button("Score held out (leave one subject out)");
  ImGui::EndDisabled();
  Record(widgets, "score_held_out");
  SingularValuePlot(s, s.suggested_order);
  PolePlot(s, s.kind == SubsystemKind::kOscillator
                  ? 1.0f
                  : static_cast<float>(model.options.PoleRadius(s.name)));
  // alpha, rate and cutoff: heavier, on the worker thread.
  if (live.alpha_input_for != ps) {  // another subsystem shown, or re-identified: its own alpha
    live.alpha_input = s.alpha;
    live.alpha_input_for = ps;
  }
  ImGui::SetNextItemWidth(100);
  ImGui::InputInt("alpha", &live.alpha_input);
  live.alpha_input = std::clamp(live.alpha_input, 2, 60);
  ImGui::SameLine();
  ImGui::BeginDisabled(!live.has_pack || busy);
  asks.realpha = ImGui::Button("Re-identify");
  ImGui::EndDisabled();
  Record(widgets, "alpha_apply");
  if (live.rate_input <= 0) {  // after a model load: the model's own
    live.rate_input = static_cast<float>(model.options.rate_hz);
    live.cutoff_input = static_cast<float>(model.options.path_cutoff_hz);
  }
  ImGui::SetNextItemWidth(120);
  ImGui::SliderFloat("rate (Hz)", &live.rate_input, 10.0f, 60.0f, "%.0f");
  ImGui::SetNextItemWidth(120);
  ImGui::SliderFloat("path cutoff (Hz)", &live.cutoff_input, 0.1f, 1.0f, "%.2f");
  ImGui::BeginDisabled(busy);
  asks.refit = ImGui::Button("Refit from the clips");
  ImGui::EndDisabled();
  ImGui::TextDisabled("(rate and cutoff re-sample the clips: needs the mocap)");
  // True vs model on a training clip.
  if (live.has_pack && !live.pack.clips.empty()) {
    std::vector<const char*> clips;
    for (const SampledClip& c : live.pack.clips) clips.push_back(c.name.c_str());
    ImGui::SetNextItemWidth(100);
    if (ImGui::Combo("clip", &live.plot_clip, clips.data(), static_cast<int>(clips.size())))
      live.plot_dirty = true;
    ImGui::SameLine();
    ImGui::SetNextItemWidth(140);
    const int signals =
        s.kind == SubsystemKind::kOscillator ? 3 : 3 * static_cast<int>(s.joints.size());
    std::string label;
    if (s.kind == SubsystemKind::kOscillator) {
      label = std::string("sway ") + "xyz"[std::clamp(live.plot_signal, 0, 2)] + " (cm)";
    } else {
      const int j =
          s.joints[std::clamp(live.plot_signal / 3, 0, static_cast<int>(s.joints.size()) - 1)];
      label = std::string(kJointNames[j]) + " " + "xyz"[live.plot_signal % 3] + " (deg)";
    }
    if (ImGui::SliderInt("signal", &live.plot_signal, 0, signals - 1, label.c_str()))
      live.plot_dirty = true;
    asks.replot = live.plot_dirty;
    SignalPlot(live);
  }
  return asks;
}

void ApplyModelDetailsAsks(App& app, const ModelDetailsAsks& asks) {
  if (app.model.subsystems.empty()) return;
  const int ps =
      std::clamp(app.live.plot_subsystem, 0, static_cast<int>(app.model.subsystems.size()) - 1);
  if (asks.score) app.ScoreHeldOut(ps);
  if (asks.realpha) app.SetAlpha(ps, app.live.alpha_input);
  if (asks.refit) app.Refit(app.live.rate_input, app.live.cutoff_input);
  if (asks.replot) app.UpdatePlot();  // drawn from the next frame
}

// The Display part's own controls: draw mode, overlays, follow camera, footprints, screenshot and
// frame recording. Returns what to tell the person ("" for nothing).
std::string DisplayControls(Display& d, bool* foot_lock,
                            std::map<std::string, WidgetRect>* widgets) {
  std::string message;
  int mode = static_cast<int>(d.show);
  ImGui::RadioButton("mesh", &mode, 0);
  ImGui::SameLine();
  ImGui::RadioButton("skeleton", &mode, 1);
  ImGui::SameLine();
  ImGui::RadioButton("both", &mode, 2);
  d.show = static_cast<ShowMode>(mode);
  ImGui::Checkbox("foot locking", foot_lock);
  ImGui::SameLine();
  ImGui::Checkbox("contacts", &d.show_contacts);
  ImGui::Checkbox("pelvis trail", &d.show_trail);
  ImGui::SameLine();
  ImGui::Checkbox("path handles", &d.show_handles);
  ImGui::SameLine();
  ImGui::Checkbox("follow camera", &d.camera.follow);
  Record(widgets, "follow");
  ImGui::Checkbox("footprints", &d.show_footprints);
  Record(widgets, "footprints");
  ImGui::SameLine();
  if (ImGui::Button("Screenshot")) d.screenshot_request = true;
  Record(widgets, "screenshot");
  ImGui::SameLine();
  if (ImGui::Button(d.recording ? "Stop recording" : "Record frames")) {
    d.recording = !d.recording;
    if (d.recording) {
      d.recorded_frames = 0;
      message = std::string("recording every frame to ") + d.record_dir + "/frame_NNNNN.png";
    } else {
      message = std::to_string(d.recorded_frames) + " frames in " + d.record_dir +
                "; a video: ffmpeg -framerate 60 -i " + d.record_dir +
                "/frame_%05d.png -pix_fmt yuv420p walk.mp4";
    }
  }
  Record(widgets, "record");
  ImGui::SetNextItemWidth(200);
  ImGui::InputText("frames folder", d.record_dir, sizeof d.record_dir);
  return message;
}

// What the Display panel's user asked for, beyond its own controls (ApplyDisplayAsks).
struct DisplayAsks {
  bool foot_lock_changed = false, foot_lock = true, frame_path = false;
  std::string message;  // what to tell the person
};

// The frame's figures the Display panel shows.
struct FrameFigures {
  double frame_ms = 0.0, pose_us = 0.0, synth_us = 0.0;
  double reident_compute_ms = 0.0, reident_ms = -1.0;  // the last order change (< 0: none yet)
};

// The Display panel, a function of the Display part (DisplayControls) with the walk's foot
// locking and the frame's figures.
DisplayAsks DisplayPanel(Display& display, bool foot_lock, const FrameFigures& figures,
                         std::map<std::string, WidgetRect>* widgets) {
  DisplayAsks asks;
  const bool open = ImGui::CollapsingHeader("Display");
  Record(widgets, "header:Display");
  if (!open) return asks;
  bool lock = foot_lock;
  asks.message = DisplayControls(display, &lock, widgets);
  asks.foot_lock_changed = lock != foot_lock;
  asks.foot_lock = lock;
  ImGui::Text("%.1f fps, %.2f ms/frame; pose %.0f us; last synthesis %.1f ms",
              figures.frame_ms > 0 ? 1000.0 / figures.frame_ms : 0.0, figures.frame_ms,
              figures.pose_us, figures.synth_us / 1000.0);
  asks.frame_path = ImGui::Button("Frame the path");
  if (figures.reident_ms >= 0)
    ImGui::Text("order change: %.2f ms to re-identify, %.1f ms to the first new frame",
                figures.reident_compute_ms, figures.reident_ms);
  return asks;
}

void ApplyDisplayAsks(App& app, const DisplayAsks& asks) {
  if (asks.foot_lock_changed) {
    app.synth.foot_lock = asks.foot_lock;
    app.walk.foot_lock = asks.foot_lock;
    app.fade_from.foot_lock = asks.foot_lock;
  }
  if (!asks.message.empty()) app.Message(asks.message);
  if (asks.frame_path) app.FramePath();
}

// What the Files panel's user asked for (ApplyFilesAsks carries it out).
struct FilesAsks {
  bool load_model = false, load_character = false, mannequin = false;
  bool load_clip = false, hide_clip = false;
  std::string picked_clip;  // a clip picked from the mocap folder's list (its file name)
};

// The Files panel, a function of the Files form (the typed files, the clip's units, the listed
// clips) and the clip ghost's placement; `mocap_dir` is listed when it changes.
FilesAsks FilesPanel(FilesForm& form, App::ClipGhost& ghost, const std::string& mocap_dir,
                     bool has_character, bool has_clip,
                     std::map<std::string, WidgetRect>* widgets) {
  FilesAsks asks;
  const bool open = ImGui::CollapsingHeader("Files");
  Record(widgets, "header:Files");
  if (!open) return asks;
  ImGui::SetNextItemWidth(220);
  ImGui::InputText("##model", form.model, sizeof form.model);
  ImGui::SameLine();
  asks.load_model = ImGui::Button("Load model");
  ImGui::SetNextItemWidth(220);
  ImGui::InputText("##character", form.character, sizeof form.character);
  Record(widgets, "character_file");
  ImGui::SameLine();
  asks.load_character = ImGui::Button("Load character");
  Record(widgets, "load_character");
  if (has_character) {
    ImGui::SameLine();
    asks.mannequin = ImGui::Button("Mannequin");
  }
  // The clips in the mocap folder, to pick from (or a path typed below).
  if (form.clips_dir != mocap_dir) {
    form.clips_dir = mocap_dir;
    form.clips.clear();
    std::error_code ec;
    for (const auto& e : std::filesystem::directory_iterator(mocap_dir, ec))
      if (e.path().extension() == ".bvh") form.clips.push_back(e.path().filename().string());
    std::sort(form.clips.begin(), form.clips.end());
  }
  ImGui::SetNextItemWidth(220);
  if (ImGui::BeginCombo("##cliplist",
                        form.clips.empty() ? "(no .bvh in the mocap folder)" : "mocap clips ...")) {
    for (const std::string& c : form.clips)
      if (ImGui::Selectable(c.c_str())) asks.picked_clip = c;
    ImGui::EndCombo();
  }
  Record(widgets, "clip_list");
  ImGui::SetNextItemWidth(220);
  ImGui::InputText("##clip", form.clip, sizeof form.clip);
  ImGui::SameLine();
  asks.load_clip = ImGui::Button("Load BVH");
  ImGui::SetNextItemWidth(90);
  ImGui::InputFloat("clip: metres per unit (0 = detect)", &form.clip_unit_scale, 0.0f, 0.0f,
                    "%.6f");
  form.clip_unit_scale = std::clamp(form.clip_unit_scale, 0.0f, 10.0f);
  if (has_clip) {
    ImGui::SameLine();
    asks.hide_clip = ImGui::Button("Hide clip");
    ImGui::Checkbox("clip with the walker (stride-matched)", &ghost.aligned);
    ImGui::SetNextItemWidth(140);
    ImGui::SliderFloat("clip beside (m, 0 = over)", &ghost.offset, -3.0f, 3.0f, "%.2f");
    ghost.offset = std::clamp(ghost.offset, -10.0f, 10.0f);
  }
  return asks;
}

void ApplyFilesAsks(App& app, const FilesAsks& asks) {
  FilesForm& form = app.files;
  if (asks.load_model) {
    std::string err;
    if (app.LoadModel(form.model, &err))
      app.Message(std::string("loaded ") + form.model);
    else
      app.Message("model not loaded (the previous one stays): " + err);
  }
  if (asks.load_character) {
    std::string err;
    if (app.LoadCharacterFile(form.character, &err)) {
      char what[160];
      std::snprintf(what, sizeof what, " (%d of 23 joints by the %s names, legs %.2f x)",
                    app.character.mapped(), app.character.scheme.c_str(), app.character.scale);
      app.Message(std::string("walking ") + form.character + what);
    } else {
      app.Message("character not loaded: " + err);
    }
  }
  if (asks.mannequin) {
    app.UnloadCharacter();
    app.Message("walking the mannequin");
  }
  if (!asks.picked_clip.empty()) {
    std::snprintf(form.clip, sizeof form.clip, "%s/%s", app.mocap_dir.c_str(),
                  asks.picked_clip.c_str());
    std::string err;
    app.Message(app.LoadClipFile(form.clip, &err)
                    ? std::string("playing ") + asks.picked_clip + " beside the walker"
                    : "clip not loaded: " + err);
  }
  if (asks.load_clip) {
    std::string err;
    if (app.LoadClipFile(form.clip, &err)) {
      char units[96];
      std::snprintf(units, sizeof units, " (%.6g m per unit, %s)", app.clip.unit_scale,
                    form.clip_unit_scale > 0 ? "as set" : "read off its skeleton");
      app.Message(std::string("playing ") + form.clip + " beside the walk" + units);
    } else {
      app.Message("clip not loaded: " + err);
    }
  }
  if (asks.hide_clip) app.has_clip = false;
}

// What the Crowd panel's user asked for (ApplyCrowdAsks carries it out).
struct CrowdAsks {
  bool rebuild = false, add_path = false;
};

// Issue 11: the Crowd panel, a function of the crowd's part (its count, mode, lanes, paths,
// speeds, what it drew and its figures).
CrowdAsks CrowdPanel(App::Crowd& crowd, std::map<std::string, WidgetRect>* widgets) {
  CrowdAsks asks;
  const bool open = ImGui::CollapsingHeader("Crowd");
  Record(widgets, "header:Crowd");
  if (!open) return asks;
  int n = crowd.count;
  if (ImGui::SliderInt("characters", &n, 1, App::kMaxCrowd, "%d", ImGuiSliderFlags_Logarithmic))
    crowd.count = std::clamp(n, 1, App::kMaxCrowd);
  Record(widgets, "crowd_count");
  // Rebuilt when the slider is let go (ten thousand characters take a moment).
  if (ImGui::IsItemDeactivatedAfterEdit()) asks.rebuild = true;
  // Lanes along the path, wandering a region about it without walking through each other, or
  // paths of their own.
  int mode = crowd.wander ? 1 : crowd.own_paths ? 2 : 0;
  const bool lanes_picked = ImGui::RadioButton("lanes", &mode, 0);
  Record(widgets, "crowd_lanes");
  ImGui::SameLine();
  const bool wander_picked = ImGui::RadioButton("wander", &mode, 1);
  Record(widgets, "crowd_wander");
  ImGui::SameLine();
  const bool paths_picked = ImGui::RadioButton("own paths", &mode, 2);
  Record(widgets, "crowd_own_paths");
  const int was = crowd.wander ? 1 : crowd.own_paths ? 2 : 0;
  if ((lanes_picked || wander_picked || paths_picked) && mode != was) {
    crowd.wander = mode == 1;
    crowd.own_paths = mode == 2;
    asks.rebuild = true;
  }
  if (crowd.wander) {
    if (ImGui::SliderFloat("m2 each", &crowd.wander_area, 2.5f, 50.0f, "%.1f"))
      crowd.dirty = crowd.count > 1;
    if (crowd.ok)
      ImGui::Text("closest hips: %.2f m apart, %.2f m from the walker", crowd.wanderers.closest(),
                  crowd.wanderers.closest_to_obstacle());
  } else {
    if (crowd.own_paths) {
      const int paths = static_cast<int>(crowd.paths.size());
      ImGui::Text("%d path%s of its own", paths, paths == 1 ? "" : "s");
      asks.add_path = ImGui::Button("add the drawn path");
      Record(widgets, "crowd_add_path");
      ImGui::SameLine();
      if (ImGui::Button("forget them")) {
        crowd.paths.clear();
        crowd.dirty = crowd.count > 1;
      }
      Record(widgets, "crowd_forget_paths");
    }
    if (ImGui::SliderInt(crowd.own_paths ? "lanes each" : "lanes",
                         crowd.own_paths ? &crowd.path_lanes : &crowd.lanes, 1, 20))
      crowd.dirty = crowd.count > 1;
    if (ImGui::SliderFloat("lane spacing m", &crowd.lane_spacing, 0.5f, 3.0f, "%.2f"))
      crowd.dirty = crowd.count > 1;
    if (ImGui::SliderFloat("speeds +-", &crowd.speed_spread, 0.0f, 0.4f, "%.2f"))
      crowd.dirty = crowd.count > 1;
    Record(widgets, "crowd_speed_spread");
  }
  ImGui::SliderFloat("far beyond m", &crowd.far_metres, 2.0f, 100.0f, "%.0f");
  if (crowd.ok && !crowd.wander && !crowd.own_paths && crowd.lanes_used != crowd.lanes)
    ImGui::TextDisabled("%d lanes: a metre along a lane for each", crowd.lanes_used);
  if (crowd.ok)
    ImGui::TextWrapped("drawn: %d near, %d far (low-poly); step %.2f ms, draw %.2f ms",
                       crowd.drawn_near, crowd.drawn_far, crowd.step_us / 1000.0,
                       crowd.draw_us / 1000.0);
  else if (!crowd.error.empty())
    ImGui::TextWrapped("%s", crowd.error.c_str());
  return asks;
}

void ApplyCrowdAsks(App& app, const CrowdAsks& asks) {
  if (asks.add_path) app.AddCrowdPath();
  if (asks.rebuild) app.SetCrowd(app.crowd.count);
}

// The last messages, newest first (the status line shows the latest few).
void MessagesPanel(const std::vector<std::string>& log,
                   std::map<std::string, WidgetRect>* widgets) {
  const bool open = ImGui::CollapsingHeader("Messages");
  Record(widgets, "header:Messages");
  if (!open) return;
  const int n = static_cast<int>(log.size());
  for (int i = n - 1; i >= std::max(0, n - 20); --i) ImGui::TextWrapped("%s", log[i].c_str());
}

// The export form alone: true when "Export the walk" is pressed (and `can_export`).
bool ExportPanel(ExportForm& form, bool can_export, std::map<std::string, WidgetRect>* widgets) {
  const bool open = ImGui::CollapsingHeader("Export", ImGuiTreeNodeFlags_DefaultOpen);
  Record(widgets, "header:Export");
  if (!open) return false;
  const char* formats[] = {".glb", ".gltf + .bin", ".bvh"};
  ImGui::SetNextItemWidth(120);
  if (ImGui::Combo("format", &form.format, formats, 3)) {
    std::string f = form.file;
    const size_t dot = f.find_last_of('.');
    if (dot != std::string::npos) f.resize(dot);
    f += form.format == 0 ? ".glb" : form.format == 1 ? ".gltf" : ".bvh";
    std::snprintf(form.file, sizeof form.file, "%s", f.c_str());
  }
  ImGui::SetNextItemWidth(240);
  ImGui::InputText("file", form.file, sizeof form.file);
  ImGui::SetNextItemWidth(120);
  ImGui::SliderFloat("fps", &form.fps, 10.0f, 120.0f, "%.0f");
  ImGui::SetNextItemWidth(120);
  ImGui::InputFloat("duration (s, 0: the walk)", &form.duration, 1.0f, 10.0f, "%.1f");
  form.duration = std::clamp(form.duration, 0.0f, 3600.0f);
  ImGui::Checkbox("in place (root motion on a Root joint)", &form.in_place);
  ImGui::BeginDisabled(!can_export);
  const bool pressed = ImGui::Button("Export the walk");  // (not "Export": the header's ID)
  ImGui::EndDisabled();
  Record(widgets, "export");
  return pressed && can_export;
}

}  // namespace

float PanelWidth(int width) { return std::min(420.0f, std::max(160.0f, width * 0.34f)); }

void DrawPanels(App& app, int width, int height) {
  app.widgets.clear();
  const float panel_w = PanelWidth(width);
  app.widgets["panel"] = {0, 0, panel_w, static_cast<float>(height)};
  ImGui::SetNextWindowPos(ImVec2(0, 0), ImGuiCond_Always);
  ImGui::SetNextWindowSize(ImVec2(panel_w, std::max(40.0f, height - kStatusHeight)),
                           ImGuiCond_Always);
  ImGui::Begin("Stride", nullptr,
               ImGuiWindowFlags_NoMove | ImGuiWindowFlags_NoResize | ImGuiWindowFlags_NoCollapse);
  // The panels are functions of the App's parts; what their user asks for is carried out after.
  ApplyPathAsks(app, PathPanel(app.doc,
                               {app.model.cadence.min_speed * app.BodyScale(),
                                app.model.cadence.max_speed * app.BodyScale()},
                               app.synth.speed, app.walk_ok ? "" : app.walk_error, &app.widgets));
  ApplyPlaybackAsks(
      app, PlaybackPanel(app.play, app.display.camera.follow, PlaybackViewOf(app), &app.widgets));
  std::vector<int>& max_orders = app.max_orders_scratch;
  max_orders.resize(app.model.subsystems.size());
  for (size_t i = 0; i < max_orders.size(); ++i) max_orders[i] = MaxOrder(app, static_cast<int>(i));
  ApplyModelAsks(app, ModelPanel(app.live, app.model, max_orders, app.model_file, app.walk_warnings,
                                 &app.widgets));
  if (ExportPanel(app.export_form, !app.worker.busy() && app.walk_ok, &app.widgets)) app.Export();
  const FrameFigures figures{app.frame_ms, app.pose_us, app.synth_us,
                             app.live.last_reident_compute_ms, app.live.reident_ms};
  ApplyDisplayAsks(app, DisplayPanel(app.display, app.synth.foot_lock, figures, &app.widgets));
  ApplyCrowdAsks(app, CrowdPanel(app.crowd, &app.widgets));
  ApplyModelDetailsAsks(app,
                        ModelDetailsPanel(app.live, app.model, app.worker.busy(), &app.widgets));
  ApplyFilesAsks(app, FilesPanel(app.files, app.ghost, app.mocap_dir, app.has_character,
                                 app.has_clip, &app.widgets));
  MessagesPanel(app.log, &app.widgets);
  ImGui::End();
  // Status line.
  ImGui::SetNextWindowPos(ImVec2(0, std::max(0.0f, height - kStatusHeight)), ImGuiCond_Always);
  ImGui::SetNextWindowSize(ImVec2(static_cast<float>(width), kStatusHeight), ImGuiCond_Always);
  ImGui::Begin(
      "status", nullptr,
      ImGuiWindowFlags_NoDecoration | ImGuiWindowFlags_NoMove | ImGuiWindowFlags_NoSavedSettings);
  if (app.worker.busy()) {
    ImGui::ProgressBar(static_cast<float>(app.worker.progress()), ImVec2(160, 0));
    ImGui::SameLine();
    ImGui::Text("%s", app.worker.label().c_str());
    ImGui::SameLine();
  }
  if (!app.warning.empty()) {
    ImGui::TextColored(ImVec4(1.0f, 0.55f, 0.3f, 1.0f), "%s", app.warning.c_str());
    ImGui::SameLine();
    ImGui::TextUnformatted("|");
    ImGui::SameLine();
  }
  ImGui::TextUnformatted(app.status.c_str());
  ImGui::End();
}

}  // namespace stride::viewer

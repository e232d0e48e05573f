#include "app.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "stride/engine/atomic_file.h"
#include "stride/engine/exp_map.h"
#include "stride/engine/foot_plant.h"
#include "stride/engine/gait_inputs.h"
#include "stride/engine/gait_metrics.h"
#include "stride/engine/model_file.h"
#include "stride/engine/smooth_step.h"
#include "stride/engine/walk_export.h"
#include "stride/ident/evaluate.h"
#include "stride/ident/signals.h"
#include "stride/ident/training_pack.h"

namespace stride::viewer {

namespace {

using Clock = std::chrono::steady_clock;

std::string PackFor(const std::string& model_file) {
  std::string base = model_file;
  if (base.size() > 5 && base.substr(base.size() - 5) == ".json") base.resize(base.size() - 5);
  return base + ".pack";
}

double Us(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::micro>(b - a).count();
}

}  // namespace

namespace {

// `s` with every byte that is not part of a well-formed UTF-8 sequence replaced by '?' (an error
// message can quote a binary file).
std::string ValidUtf8(const std::string& s) {
  std::string out;
  out.reserve(s.size());
  for (size_t i = 0; i < s.size();) {
    const unsigned char c = static_cast<unsigned char>(s[i]);
    const int len = c < 0x80           ? 1
                    : (c >> 5) == 0x6  ? 2
                    : (c >> 4) == 0xE  ? 3
                    : (c >> 3) == 0x1E ? 4
                                       : 0;
    bool ok = len > 0 && i + len <= s.size() && !(len == 2 && c < 0xC2);
    for (int k = 1; ok && k < len; ++k) ok = (static_cast<unsigned char>(s[i + k]) & 0xC0) == 0x80;
    if (ok && len == 1 && c < 0x20 && c != '\t') ok = false;  // control bytes
    if (ok) {
      out.append(s, i, len);
      i += len;
    } else {
      out += '?';
      ++i;
    }
  }
  return out;
}

}  // namespace

void App::Message(const std::string& raw) {
  const std::string m = ValidUtf8(raw);
  if (echo_messages) std::fprintf(stderr, "stride-viewer: %s\n", m.c_str());
  log.push_back(m);
  if (log.size() > 200) log.erase(log.begin());
  const auto now = std::chrono::steady_clock::now();
  if (!recent.empty() && recent.back().first == m)  // the same again: one line, refreshed
    recent.pop_back();
  recent.emplace_back(m, now);
  while (recent.size() > 3 ||
         (recent.size() > 1 && now - recent.front().second > std::chrono::seconds(4)))
    recent.erase(recent.begin());
  status.clear();
  for (const auto& r : recent) status += (status.empty() ? "" : "  |  ") + r.first;
}

void App::ClearPath() {
  SetPath(BezierPath());
  display.trail.clear();
}

int MaxOrder(const App& app, int s) {
  if (app.live.idents_ready && s < static_cast<int>(app.live.idents.size()))
    return app.live.idents[s].factorisation.MaxOrder();
  const Subsystem& sub = app.model.subsystems[s];
  return std::max(sub.order(), sub.alpha * sub.model.outputs());
}

bool App::LoadModel(const std::string& file, std::string* error) {
  WalkModel m;
  if (!LoadWalkModel(file, &m, error)) return false;
  if (worker.busy()) {
    *error = "wait for the running job (" + worker.label() + ") to finish";
    return false;
  }
  model = std::move(m);
  model_file = file;
  live.original_orders.clear();
  live.original_held_out.clear();
  for (const Subsystem& s : model.subsystems) {
    live.original_orders[s.name] = s.order();
    live.original_held_out[s.name] = s.held_out;
  }
  mesh = BuildMannequin(model.skeleton);
  mesh_dirty = true;
  crowd.near_mesh = BuildMannequin(model.skeleton, 0.3);
  crowd.far_mesh = BuildMannequin(model.skeleton, 0.15);
  crowd.meshes_dirty = true;
  live.alpha_input_for = -1;
  live.rate_input = 0.0f;
  live.idents.clear();
  live.idents_ready = false;
  live.has_pack = false;
  pack_file = PackFor(file);
  std::string pack_error;
  TrainingData d;
  if (std::filesystem::exists(pack_file) && LoadTrainingPack(pack_file, &d, &pack_error)) {
    live.pack = std::move(d);
    live.has_pack = true;
    PrepareIdents();
  } else if (std::filesystem::exists(pack_file)) {
    Message(pack_error + ": order sliders are off (`stride fit --pack` writes a pack)");
  } else {
    Message("no training pack beside the model (" + pack_file +
            "): order sliders are off; `stride fit --pack` writes one");
  }
  live.plot_dirty = true;
  Resynthesize();
  return true;
}

void App::PrepareIdents() {
  const TrainingData* data = &live.pack;
  const ModelOptions options = model.options;
  std::vector<std::pair<std::string, int>> subs;
  for (const Subsystem& s : model.subsystems) subs.push_back({s.name, s.alpha});
  worker.Start("preparing factorisations", [this, data, options, subs](std::atomic<double>* p) {
    auto out = std::make_shared<std::vector<SubsystemIdent>>();
    for (size_t i = 0; i < subs.size(); ++i) {
      out->push_back(PrepareSubsystem(*data, options, subs[i].first, subs[i].second));
      *p = static_cast<double>(i + 1) / subs.size();
    }
    return std::function<void()>([this, out] {
      live.idents = std::move(*out);
      live.idents_ready = true;
      Message("order sliders ready (factorisations from " + pack_file + ")");
    });
  });
}

void App::SetPath(const BezierPath& p, bool record) {
  if (record) {
    warning.clear();  // the person is editing: the start-up warning has been seen
    doc.undo.push_back(doc.path);
    if (doc.undo.size() > 200) doc.undo.erase(doc.undo.begin());
    doc.redo.clear();
  }
  doc.path = p;
  if (doc.selected >= static_cast<int>(doc.path.points.size())) doc.selected = -1;
  PathChanged();
}

void App::Undo() { Restore(&doc.undo, &doc.redo); }

void App::Redo() { Restore(&doc.redo, &doc.undo); }

void App::Restore(std::vector<BezierPath>* from, std::vector<BezierPath>* to) {
  if (from->empty()) return;
  to->push_back(doc.path);
  doc.path = from->back();
  from->pop_back();
  doc.selected = -1;
  PathChanged();
}

void App::PathChanged(bool save) {
  ArcLengthPath arc;
  std::string err;
  doc.polyline.clear();
  if (arc.Build(doc.path, &err)) doc.polyline = arc.polyline();
  if (!steer.on) Resynthesize();  // a steered walker does not follow the path
  if (save) Autosave();
}

void App::DragPath(const BezierPath& p) {
  dragging = true;
  doc.path = p;
  if (doc.selected >= static_cast<int>(doc.path.points.size())) doc.selected = -1;
  PathChanged(false);
}

void App::EndDrag() {
  dragging = false;
  Autosave();
}

void App::DeletePoint(int i) {
  if (i < 0 || i >= static_cast<int>(doc.path.points.size())) return;
  BezierPath p = doc.path;
  p.points.erase(p.points.begin() + i);
  doc.selected = -1;
  SetPath(p);
}

BezierPath App::SynthesisPath() const {
  BezierPath p = doc.path;
  const double s = BodyScale();
  if (s != 1.0) {
    for (PathPoint& q : p.points) {
      q.anchor /= s;
      q.handle_in /= s;
      q.handle_out /= s;
      q.speed /= s;
    }
  }
  return p;
}

SynthOptions App::SynthesisOptions() const {
  SynthOptions o = synth;
  o.speed /= BodyScale();
  o.curve_accel /= BodyScale();  // v^2 * curvature on the shrunk path
  o.speed_accel /= BodyScale();
  return o;
}

bool App::LoadCharacterFile(const std::string& file, std::string* error) {
  Character c;
  CharacterMesh mesh;
  if (!LoadCharacter(file, WalkBodyOf(model), nullptr, &c, error) ||
      !LoadCharacterMesh(c, &mesh, error))
    return false;
  if (mesh.skin_bones.size() > static_cast<size_t>(kMaxDrawnJoints)) {
    *error = file + ": " + std::to_string(mesh.skin_bones.size()) +
             " skin joints; the viewer draws up to " + std::to_string(kMaxDrawnJoints) +
             " (stride synth --character exports it)";
    return false;
  }
  character = std::move(c);
  character_mesh = std::move(mesh);
  has_character = true;
  character_mesh_dirty = true;
  for (const std::string& n : character.notes) Message(file + ": " + n);
  for (const std::string& n : character_mesh.notes) Message(file + ": " + n);
  display.trail.clear();
  Resynthesize();
  return true;
}

void App::UnloadCharacter() {
  if (!has_character) return;
  has_character = false;
  display.trail.clear();
  Resynthesize();
}

void App::CharacterPose(const Pose& pose, std::vector<Eigen::Matrix4d>* world) const {
  BonePose bones;
  RetargetPose(character, walk.skeleton, pose, &bones);
  CharacterWorld(character, bones, world);
  // The rig's own feet held by its leg IK where the walk's locks hold the mannequin's, on its toes
  // (grown with the rig), the new walk's only, faded in with it.
  if (!walk_ok) return;
  std::array<double, 2> weight;
  std::array<Eigen::Vector3d, 2> plant;
  walk.SampleLocks(play.time, &weight, &plant);
  for (int f = 0; f < 2; ++f) weight[f] *= fading ? fade_blend : 1.0;
  HoldRigFeetOnPose(character, walk.skeleton, pose, walk.toe_floor, weight, &bones, world);
}

void App::DrawnJoints(const Pose& pose, WorldPose* world,
                      std::vector<Eigen::Matrix4d>* bones_out) const {
  ForwardKinematics(walk.skeleton, pose, world);
  if (!has_character) return;
  std::vector<Eigen::Matrix4d> own;
  std::vector<Eigen::Matrix4d>& bones = bones_out != nullptr ? *bones_out : own;
  CharacterPose(pose, &bones);
  for (int j = 0; j < kNumJoints; ++j) {
    const int b = character.bone_of[j];
    world->position[j] = b >= 0 ? Eigen::Vector3d(bones[b].block<3, 1>(0, 3))
                                : world->position[std::max(0, kJointParents[j])];
  }
}

void App::Resynthesize() {
  const auto t0 = Clock::now();
  if (crowd.count > 1) crowd.dirty = true;  // the crowd walks the new path or model too
  if (steer.on) {  // the model or the body changed: the stream starts again where it is
    std::string err;
    if (!RestartStream(true, &err)) {
      walk_ok = false;
      fading = false;
      walk_error = err;
    }
    synth_us = Us(t0, Clock::now());
    return;
  }
  const bool had_walk = walk_ok;
  const double old_time = play.time;
  // Arcs are kept at the drawn path's scale when the body (and so the walk's scale) changes.
  const double rescale = walk_scale / BodyScale();
  double old_arc = walk_ok ? walk.ArcAt(play.time) * rescale : 0.0;
  walk_start_arc *= rescale;
  // A closed path's stream that has walked a while: the new one starts at the key at or before
  // the walker (its gait step kept, no blend from standing), so that an edit never re-walks
  // what went before.
  if (doc.path.closed && path_stream.on && walk_ok && rescale == 1.0 && !walk.keys.empty() &&
      play.time > PathStream::kRebase) {
    int k = std::max(walk.NearestKey(play.time), 0);
    if (k > 0 && walk.keys[k].time > play.time) --k;
    walk_start_arc += walk.keys[k].arc;
    walk_start_step += path_stream.trimmed + k;
    continued = true;
    old_arc -= walk.keys[k].arc;
  }
  // A closed path whose lap changed length: the start and the walker keep their share of the lap
  // (the arc walked so far would put them elsewhere on the new lap, laps later).
  if (doc.path.closed) {
    ArcLengthPath lap;
    const double length = lap.Build(SynthesisPath(), nullptr) ? lap.length() : 0.0;
    if (path_stream.lap > 0.0 && length > 0.0 && rescale == 1.0 && length != path_stream.lap) {
      walk_start_arc = std::fmod(walk_start_arc, path_stream.lap) * length / path_stream.lap;
      old_arc *= length / path_stream.lap;
    }
    path_stream.lap = length;
  } else {
    path_stream.lap = 0.0;
  }
  if (walk_ok && rescale == 1.0) {
    if (!walk.uniform_steps && walk.keys.size() > 512) {
      // A long recording (a stream's): only the keys the fade can reach.
      fade_from.keys.clear();
      const Walk& from = walk;
      fade_from.skeleton = from.skeleton;
      fade_from.toe_floor = from.toe_floor;
      fade_from.ankle_floor = from.ankle_floor;
      fade_from.foot_lock = from.foot_lock;
      fade_from.uniform_steps = false;
      for (const WalkKey& key : from.keys)
        if (key.time > play.time - 1.0 && key.time < play.time + fade_length + 2.0)
          fade_from.keys.push_back(key);
      fade_from.duration = fade_from.keys.empty() ? 0.0 : fade_from.keys.back().time;
    } else {
      fade_from = walk;
    }
    fade_offset = 0.0;
    fading = true;
    fade_elapsed = 0.0;
    fade_blend = 0.0;
  }
  if (rescale != 1.0) fading = false;  // another body: no cross-fade between the two
  walk_scale = BodyScale();
  SynthOptions o = SynthesisOptions();
  if (doc.path.closed) {
    // Laps for ever, streamed from where the last stream was re-based (the state dump's synth_*
    // fields say from where).
    o.duration = 0.0;
    o.stop_at_end = false;
    o.start_arc = walk_start_arc;
    o.start_step = walk_start_step;
    o.stand_at_ends = !continued;
  } else {
    walk_start_arc = 0.0;
    walk_start_step = 0;
    continued = false;
    path_stream.on = false;
  }
  Walk w;
  std::string err;
  if (doc.path.closed) {
    if (StartPathStream(o, &err)) {
      walk_ok = true;
      walk_error.clear();
      for (const std::string& m : walk.messages) Message(m);
    } else {
      walk_ok = false;
      fading = false;
      walk_error = err;
    }
  } else if (SynthesizeWalk(model, SynthesisPath(), o, &w, &err)) {
    walk = std::move(w);
    walk_ok = true;
    walk_error.clear();
    AnalyzeWalk();
    for (const std::string& m : walk.messages) Message(m);
  } else {
    walk_ok = false;
    fading = false;
    walk_error = err;
  }
  synth_us = Us(t0, Clock::now());
  if (walk_ok) play.time = std::min(play.time, walk.duration);
  // The new walk goes on from where the character is along the path, not from the same time: at
  // another speed the same time is elsewhere (1.3 to 1.9 m/s at t = 4 s moved the hips 2.1 m).
  // The old walk fades out from where it was.
  if (had_walk && walk_ok) {
    play.time = std::min(walk.TimeAtArc(old_arc), walk.duration);
    fade_offset = old_time - play.time;
  }
  CheckWalk();
}

void App::SetOrder(int s, int n) {
  if (!live.idents_ready || s < 0 || s >= static_cast<int>(live.idents.size())) return;
  if (n < 1 || n > live.idents[s].factorisation.MaxOrder()) {
    Message("order " + std::to_string(n) + " is outside 1.." +
            std::to_string(live.idents[s].factorisation.MaxOrder()) + " for " +
            live.idents[s].subsystem.name);
    return;
  }
  const auto t0 = Clock::now();
  auto apply = [this, s, n, t0](SubsystemIdent&& ident, double compute_ms) {
    live.idents[s] = std::move(ident);
    Subsystem& sub = model.subsystems[s];
    sub = live.idents[s].subsystem;
    sub.held_out = n == live.original_orders[sub.name] ? live.original_held_out[sub.name]
                                                       : std::map<std::string, double>{};
    live.last_reident_compute_ms = compute_ms;
    live.reident_start = t0;
    live.reident_pending = true;
    live.plot_dirty = true;
    Resynthesize();
  };
  if (n <= kSyncOrderLimit) {
    // Small orders re-identify at once (tens of milliseconds): drawn in this very frame.
    SubsystemIdent copy = live.idents[s];
    IdentifyOrder(&copy, model.options, n);
    apply(std::move(copy), Us(t0, Clock::now()) / 1000.0);
    return;
  }
  // Large orders take up to seconds: on the worker thread, while the UI keeps drawing.
  auto ident = std::make_shared<SubsystemIdent>(live.idents[s]);
  const ModelOptions options = model.options;
  const bool started =
      worker.Start("order " + std::to_string(n) + " for " + ident->subsystem.name,
                   [ident, options, n, t0, apply](std::atomic<double>* p) {
                     IdentifyOrder(ident.get(), options, n, [p](double f) { *p = f; });
                     *p = 1.0;
                     const double ms = Us(t0, Clock::now()) / 1000.0;
                     return std::function<void()>(
                         [ident, ms, apply]() mutable { apply(std::move(*ident), ms); });
                   });
  if (!started) Message("busy: " + worker.label() + " (order change not applied)");
}

void App::RequestOrder(int s, int n) {
  if (worker.busy()) {
    live.queued_orders[s] = n;
    if (s >= 0 && s < static_cast<int>(model.subsystems.size()))
      Message("order " + std::to_string(n) + " for " + model.subsystems[s].name +
              ": queued behind " + worker.label());
    return;
  }
  SetOrder(s, n);
}

void App::ResetOrders() {
  for (int s = 0; s < static_cast<int>(model.subsystems.size()); ++s) {
    const auto it = live.original_orders.find(model.subsystems[s].name);
    if (it != live.original_orders.end() && it->second != model.subsystems[s].order())
      RequestOrder(s, it->second);
  }
}

void App::SuggestedOrders() {
  for (int s = 0; s < static_cast<int>(model.subsystems.size()); ++s) {
    const int n = model.subsystems[s].suggested_order;
    if (n >= 1 && n <= MaxOrder(*this, s) && n != model.subsystems[s].order()) RequestOrder(s, n);
  }
}

void App::CheckWalk() {
  walk_warnings.clear();
  if (!walk_ok || walk.keys.size() < 8 || steer.on) return;
  // The walking part (past the blends from and to standing).
  double walking_s = 0.0, height_sum = 0.0, expected = 0.0;
  int walking = 0;
  std::array<int, 2> onsets{0, 0};
  double worst_turn = 0.0;
  int worst_joint = -1;
  Pose stand;  // the joints' mean: how far a walk strays from what the model was fitted on
  MeanPose(model, &stand);
  for (size_t k = 1; k < walk.keys.size(); ++k) {
    const WalkKey& key = walk.keys[k];
    if (key.walk_weight < 0.99) continue;
    ++walking;
    const double dt = key.time - walk.keys[k - 1].time;
    walking_s += dt;
    // Strides expected at the speed walked there (a path's own speeds change the cadence).
    if (dt > 0)
      expected += model.cadence.StrideFrequency((key.arc - walk.keys[k - 1].arc) / dt) * dt;
    height_sum += key.pose.root.y();
    for (int f = 0; f < 2; ++f)
      if (key.contact[f] && !walk.keys[k - 1].contact[f]) ++onsets[f];
    for (int j = 1; j < kNumJoints; ++j) {
      const double turn = key.pose.local[j].angularDistance(stand.local[j]);
      if (turn > worst_turn) {
        worst_turn = turn;
        worst_joint = j;
      }
    }
  }
  if (walking < 8 || walking_s < 1.0) return;
  for (int f = 0; f < 2; ++f) {
    if (onsets[f] < 0.5 * expected) {
      char m[200];
      std::snprintf(
          m, sizeof m,
          "stepping stopped: the %s foot plants %d times in %.1f s of walking (about %.0f "
          "expected); the figure glides",
          f == 0 ? "left" : "right", onsets[f], walking_s, expected);
      walk_warnings.push_back(m);
      break;
    }
  }
  const double h0 = NominalPelvisHeight(model), h = height_sum / walking;
  if (h < 0.9 * h0) {
    char m[160];
    std::snprintf(m, sizeof m,
                  "the pelvis walks at %.0f cm, %.0f cm in the training clips: the legs fold",
                  100 * h, 100 * h0);
    walk_warnings.push_back(m);
  }
  // (The default model's walks turn a joint at most about 40 degrees from the mean pose.)
  constexpr double kFarTurn = 75.0 * 3.14159265358979 / 180.0;
  if (worst_turn > kFarTurn && worst_joint > 0) {
    char m[160];
    std::snprintf(m, sizeof m, "%s turns %.0f degrees from its mean pose (far outside the clips)",
                  kJointNames[worst_joint], worst_turn * 180.0 / 3.14159265358979);
    walk_warnings.push_back(m);
  }
}

void App::SetAlpha(int s, int alpha) {
  if (!live.has_pack || s < 0 || s >= static_cast<int>(model.subsystems.size())) return;
  const TrainingData* data = &live.pack;
  const ModelOptions options = model.options;
  const std::string name = model.subsystems[s].name;
  const int order = model.subsystems[s].order();
  const bool started = worker.Start(
      "alpha " + std::to_string(alpha) + " for " + name,
      [this, data, options, name, alpha, order, s](std::atomic<double>* p) {
        auto ident =
            std::make_shared<SubsystemIdent>(PrepareSubsystem(*data, options, name, alpha));
        *p = 0.8;
        const int n = std::clamp(order, 1, ident->factorisation.MaxOrder());
        IdentifyOrder(ident.get(), options, n);
        *p = 1.0;
        return std::function<void()>([this, ident, s, alpha, name] {
          if (s >= static_cast<int>(live.idents.size())) return;
          live.idents[s] = std::move(*ident);
          model.subsystems[s] = live.idents[s].subsystem;
          live.alpha_input_for = -1;  // show the alpha the data allowed
          Message(name + ": re-identified with alpha " +
                  std::to_string(live.idents[s].subsystem.alpha) +
                  (live.idents[s].subsystem.alpha != alpha ? " (capped by the data)" : ""));
          live.plot_dirty = true;
          Resynthesize();
        });
      });
  if (!started) Message("busy: " + worker.label());
}

void App::ScoreHeldOut(int s) {
  if (!live.has_pack || s < 0 || s >= static_cast<int>(model.subsystems.size())) return;
  const TrainingData* data = &live.pack;
  auto base = std::make_shared<WalkModel>(model);
  const std::string name = model.subsystems[s].name;
  const int alpha = model.subsystems[s].alpha, order = model.subsystems[s].order();
  const bool started = worker.Start(
      "held-out scoring of " + name,
      [this, data, base, name, alpha, order, s](std::atomic<double>* p) {
        std::vector<std::string> subjects;
        for (const SampledClip& c : data->clips)
          if (std::find(subjects.begin(), subjects.end(), c.subject) == subjects.end())
            subjects.push_back(c.subject);
        Evaluation eval;
        for (size_t f = 0; f < subjects.size(); ++f) {
          // Trained on the other subjects (their mirrors too), scored on this one's clips as
          // recorded, as `stride fit` does.
          const TrainingData train = SubjectClips(*data, subjects[f], false);
          const TrainingData test = SubjectClips(*data, subjects[f], true, true);
          WalkModel fold = *base;
          fold.options = OptionsFor(base->options, train);
          SubsystemIdent ident = PrepareSubsystem(train, fold.options, name, alpha);
          IdentifyOrder(&ident, fold.options, std::min(order, ident.factorisation.MaxOrder()));
          *fold.Find(name) = ident.subsystem;
          eval.Add(Evaluate(fold, test.clips, test.fs).clips);
          *p = static_cast<double>(f + 1) / subjects.size();
        }
        const Scores sc = eval.subsystems[name].measured;
        const double mean_pose = eval.subsystems[name].cascade.mean_pose_err_deg;
        return std::function<void()>([this, s, name, order, sc, mean_pose, n = subjects.size()] {
          Subsystem& sub = model.subsystems[s];
          if (sub.name != name || sub.order() != order) return;  // changed meanwhile
          sub.held_out = {
              {"fit_measured", sc.fit}, {"fit_b0_measured", sc.fit_b0}, {"frames", sc.frames}};
          if (std::isfinite(sc.angle_err_deg)) {
            sub.held_out["angle_err_measured_deg"] = sc.angle_err_deg;
            sub.held_out["mean_pose_err_deg"] = mean_pose;
          }
          char buf[200];
          std::snprintf(buf, sizeof buf,
                        "%s at order %d, %zu folds: held-out fit %.1f %% (B=0 %.1f %%)",
                        name.c_str(), order, n, sc.fit, sc.fit_b0);
          Message(buf);
        });
      });
  if (!started) Message("busy: " + worker.label());
}

void App::Refit(double rate_hz, double cutoff_hz) {
  std::vector<std::string> files;
  for (const std::string& c : model.clips) files.push_back(mocap_dir + "/" + c + ".bvh");
  for (const std::string& f : files) {
    if (!std::filesystem::exists(f)) {
      Message("rate and cutoff changes re-sample the training clips; " + f +
              " is missing (pass --mocap DIR)");
      return;
    }
  }
  FitOptions fo;
  fo.model = model.options;
  fo.model.rate_hz = rate_hz;
  fo.model.path_cutoff_hz = cutoff_hz;
  fo.held_out = false;
  for (const Subsystem& s : model.subsystems) {
    fo.orders[s.name] = s.order();
    fo.alphas[s.name] = s.alpha;
  }
  const bool started = worker.Start("refitting from the clips", [this, files,
                                                                 fo](std::atomic<double>* p) {
    std::vector<Clip> clips;
    for (size_t i = 0; i < files.size(); ++i) {
      Clip c;
      std::string err;
      if (!LoadClip(files[i], JointMap::Cmu(), fo.model.unit_scale, &c, &err))
        throw std::runtime_error(err);
      clips.push_back(std::move(c));
      *p = 0.3 * (i + 1) / files.size();
    }
    FitOptions o = fo;
    o.progress = [p](double f, const std::string&) { *p = 0.3 + 0.5 * f; };
    auto m = std::make_shared<WalkModel>(FitWalkModel(clips, o, nullptr));
    auto d = std::make_shared<TrainingData>(PrepareTrainingData(clips, fo.model));
    *p = 1.0;
    return std::function<void()>([this, m, d] {
      const std::string keep_file = model_file;
      model = std::move(*m);
      live.pack = std::move(*d);
      live.has_pack = true;
      for (const Subsystem& s : model.subsystems) live.original_held_out[s.name].clear();
      Message("refitted at " + std::to_string(model.options.rate_hz).substr(0, 5) + " Hz, cutoff " +
              std::to_string(model.options.path_cutoff_hz).substr(0, 5) + " Hz");
      live.idents_ready = false;
      live.plot_dirty = true;
      Resynthesize();
      PrepareIdents();
    });
  });
  if (!started) Message("busy: " + worker.label());
}

bool App::LoadClipFile(const std::string& file, std::string* error) {
  Clip c;
  // The clip's unit: as set in the Files panel, or read off its skeleton (a CMU clip, a BVH that
  // Stride or Blender wrote in centimetres or metres).
  if (!LoadClip(file, JointMap::Cmu(), files.clip_unit_scale > 0 ? files.clip_unit_scale : 0.0, &c,
                error))
    return false;
  if (c.frames.empty()) {
    *error = file + ": no frames";
    return false;
  }
  clip = std::move(c);
  has_clip = true;
  clip_mesh = BuildMannequin(clip.skeleton);
  clip_mesh_dirty = true;
  PrepareClipGhost();
  return true;
}

namespace {

// Times of a foot's contact onsets: where it starts to be planted.
std::vector<double> Onsets(const std::vector<FootLock>& locks, double dt) {
  std::vector<double> out;
  for (size_t k = 1; k < locks.size(); ++k)
    if (locks[k].contact && !locks[k - 1].contact) out.push_back(k * dt);
  return out;
}

// The stride index at time t: piecewise-linear through (i, times[i]), extrapolated with `period`
// outside.
double StrideAt(const std::vector<double>& times, double period, double t) {
  if (times.empty()) return t / period;
  if (t < times.front()) return (t - times.front()) / period;
  if (t >= times.back()) return (times.size() - 1) + (t - times.back()) / period;
  const size_t j = std::upper_bound(times.begin(), times.end(), t) - times.begin() - 1;
  return j + (t - times[j]) / std::max(times[j + 1] - times[j], 1e-9);
}

}  // namespace

void App::PrepareClipGhost() {
  const size_t n = clip.frames.size();
  const double dt = clip.frame_time > 0 ? clip.frame_time : 1.0 / 120.0;
  // Left-foot contacts by the planner the walk uses, on the clip's own toes and floor.
  std::vector<LegSample> legs(n);
  std::vector<double> toe_heights(n);
  WorldPose world;
  double walked = 0.0;
  for (size_t k = 0; k < n; ++k) {
    ForwardKinematics(clip.skeleton, clip.frames[k], &world);
    legs[k] = {world.position[kLeftToeJoint - 3], world.position[kLeftToeJoint - 1],
               world.position[kLeftToeJoint]};
    toe_heights[k] = legs[k].toe.y();
    if (k > 0) {
      const Eigen::Vector3d d = clip.frames[k].root - clip.frames[k - 1].root;
      walked += std::hypot(d.x(), d.z());
    }
  }
  const double speed = n > 1 ? walked / ((n - 1) * dt) : 0.0;
  const double floor = n > 0 ? Percentile(toe_heights, 0.05) : 0.0;
  const double leg = clip.skeleton.offsets[kLeftToeJoint - 2].norm() +
                     clip.skeleton.offsets[kLeftToeJoint - 1].norm();
  ghost.onsets = Onsets(PlanFootLocks(legs, 1.05 * leg, dt, speed, floor), dt);
  // The ground track: the pelvis averaged over one of its strides (which cancels the sway), and
  // the heading of its direction of travel.
  double stride = 1.1;
  if (ghost.onsets.size() >= 2)
    stride = (ghost.onsets.back() - ghost.onsets.front()) / (ghost.onsets.size() - 1);
  const int half = std::max(1, static_cast<int>(std::lround(0.5 * stride / dt)));
  ghost.ground.assign(n, Eigen::Vector2d::Zero());
  for (size_t k = 0; k < n; ++k) {
    const int r = std::min({half, static_cast<int>(k), static_cast<int>(n - 1 - k)});
    Eigen::Vector2d sum = Eigen::Vector2d::Zero();
    for (int i = -r; i <= r; ++i) {
      const Eigen::Vector3d& p = clip.frames[k + i].root;
      sum += Eigen::Vector2d(p.x(), p.z());
    }
    ghost.ground[k] = sum / (2 * r + 1);
  }
  ghost.heading.assign(n, 0.0);
  const int lag = std::max(1, static_cast<int>(std::lround(0.25 / dt)));
  double heading = 0.0;
  size_t first_moving = n;
  for (size_t k = 0; k < n; ++k) {
    const size_t a = k >= static_cast<size_t>(lag) ? k - lag : 0, b = std::min(n - 1, k + lag);
    const Eigen::Vector2d d = ghost.ground[b] - ghost.ground[a];
    if (d.norm() > 0.05 * (b - a) * dt) {  // moving at 5 cm/s or more: it heads where it goes
      heading = std::atan2(d.x(), d.y());
      first_moving = std::min(first_moving, k);
    }
    ghost.heading[k] = heading;
  }
  // Frames before it first moved take its first heading.
  for (size_t k = 0; k < first_moving && first_moving < n; ++k)
    ghost.heading[k] = ghost.heading[first_moving];
}

void App::AnalyzeWalk() {
  walk_onsets.clear();
  footprints.clear();
  for (size_t k = 1; k < walk.keys.size(); ++k) {
    const WalkKey& key = walk.keys[k];
    const WalkKey& before = walk.keys[k - 1];
    if (key.contact[0] && !before.contact[0]) walk_onsets.push_back(key.time);
    for (int f = 0; f < 2; ++f) {
      // A plant: held on the floor (not a foot stepped through the air), at a place other than
      // the last print of that foot.
      if (!key.contact[f] || key.lock_target[f].y() > walk.toe_floor + 1e-9) continue;
      const Eigen::Vector3d at = BodyScale() * key.lock_target[f];
      bool same = false;
      for (auto it = footprints.rbegin(); it != footprints.rend(); ++it) {
        if (it->foot != f) continue;
        same = (it->at - at).norm() < 1e-6;
        break;
      }
      if (!same) footprints.push_back({at, f, key.time, key.heading});
    }
  }
}

void App::SetCameraView(CameraView view) {
  Pose p;
  double heading = 0.0;
  Eigen::Vector3d root(0.0, 0.9, 0.0);
  if (CurrentPose(&p)) {
    Eigen::Vector3d ground;
    walk.SampleGround(play.time, &ground, &heading);
    root = BodyScale() * p.root;
  }
  display.camera.target =
      glm::vec3(static_cast<float>(root.x()), static_cast<float>(0.9 * BodyScale()),
                static_cast<float>(root.z()));
  display.camera.distance = static_cast<float>(4.5 * BodyScale());
  // The eye is at target + distance * (cos(pitch) sin(yaw), sin(pitch), cos(pitch) cos(yaw)).
  switch (view) {
    case CameraView::kSide:  // the walker's left, (cos h, 0, -sin h)
      display.camera.yaw = static_cast<float>(std::atan2(std::cos(heading), -std::sin(heading)));
      display.camera.pitch = 0.12f;
      break;
    case CameraView::kFront:  // ahead of it, (sin h, 0, cos h)
      display.camera.yaw = static_cast<float>(heading);
      display.camera.pitch = 0.12f;
      break;
    case CameraView::kTop:  // above, walking up the screen
      display.camera.yaw = static_cast<float>(heading + 3.14159265358979);
      display.camera.pitch = 1.5f;
      display.camera.distance = static_cast<float>(7.0 * BodyScale());
      break;
  }
  display.camera.follow = true;
}

void App::StepFrame(int frames) {
  play.playing = false;
  const double end = walk_ok ? walk.duration : 0.0;
  play.time = std::clamp(play.time + frames / 30.0, 0.0, end);
}

bool App::InsertPointAt(const Eigen::Vector2d& ground, double tolerance) {
  int segment = -1;
  double t = 0.0, distance = 0.0;
  if (!NearestOnPath(doc.path, ground, &segment, &t, &distance) || distance > tolerance)
    return false;
  BezierPath p = doc.path;
  const int at = InsertPoint(&p, segment, std::clamp(t, 0.02, 0.98));
  if (at < 0) return false;
  SetPath(p);
  doc.selected = at;
  Message("point inserted on the path");
  return true;
}

void App::MoveAnchor(int i, const Eigen::Vector2d& to) {
  if (i < 0 || i >= static_cast<int>(doc.path.points.size()) || !to.allFinite()) return;
  BezierPath p = doc.path;
  PathPoint& q = p.points[i];
  const Eigen::Vector2d d = to - q.anchor;
  q.anchor += d;
  q.handle_in += d;
  q.handle_out += d;
  SetPath(p);
}

void App::SetPointSpeed(int i, double speed) {
  if (i < 0 || i >= static_cast<int>(doc.path.points.size()) || !std::isfinite(speed)) return;
  BezierPath p = doc.path;
  p.points[i].speed = std::clamp(speed, 0.0, kMaxPointSpeed);
  if (p.points[i].speed == doc.path.points[i].speed) return;
  SetPath(p);
}

double App::WalkSpeedNow() const {
  if (!walk_ok) return 0.0;
  if (steer.on) return steer.state.speed * BodyScale();
  constexpr double kHalf = 0.25;  // seconds either side
  const double a = std::max(0.0, play.time - kHalf), b = std::min(walk.duration, play.time + kHalf);
  return b > a ? BodyScale() * (walk.ArcAt(b) - walk.ArcAt(a)) / (b - a) : 0.0;
}

double App::ClipTime(double t) const {
  const double length = clip.duration();
  if (!(length > 0)) return 0.0;
  if (!ghost.aligned || ghost.onsets.size() < 2 || !walk_ok) {
    const double r = std::fmod(t, length);
    return r < 0 ? r + length : r;
  }
  // The walker's stride index now, and the same stride fraction in one of the clip's strides.
  const double period = walk.stride_hz > 0 ? 1.0 / walk.stride_hz : 1.0;
  const double s = StrideAt(walk_onsets, period, t);
  const double strides = static_cast<double>(ghost.onsets.size() - 1);
  double sigma = std::fmod(s, strides);
  if (sigma < 0) sigma += strides;
  const size_t i = std::min(static_cast<size_t>(sigma), ghost.onsets.size() - 2);
  return ghost.onsets[i] + (sigma - i) * (ghost.onsets[i + 1] - ghost.onsets[i]);
}

void App::Export() {
  if (!walk_ok) {
    Message("export: no walk (" + walk_error + ")");
    return;
  }
  const std::string file = export_form.file;
  const int format = export_form.format;
  const double fps = export_form.fps;
  const bool in_place = export_form.in_place;
  if (has_character && in_place)
    Message("export: in place is not supported on your own character yet; root motion kept");
  auto w = std::make_shared<Walk>(walk);
  // A steered walk's recording starts where steering did (and drops its oldest keys): the
  // export starts at its first key, not with a still pose from time 0 up to it.
  if (steer.on && !w->keys.empty()) {
    const double t0 = w->keys.front().time;
    for (WalkKey& k : w->keys) k.time -= t0;
    w->duration -= t0;
  }
  auto mc = std::make_shared<WalkModel>(model);  // the UI may change the model meanwhile
  // Steered, the export is what was walked (the recording), whatever the duration field says; a
  // closed path's walk for ever is exported for the duration asked, or one lap.
  const double duration = steer.on ? 0.0 : export_form.duration;
  const bool bake = !steer.on && (duration > 0 || path_stream.on);
  // The character as it is now (a later load does not change this export).
  std::shared_ptr<const Character> ch =
      has_character ? std::make_shared<Character>(character) : nullptr;
  const BezierPath p = SynthesisPath();
  const SynthOptions so = SynthesisOptions();
  const bool started = worker.Start("export " + file, [=](std::atomic<double>* progress) {
    std::string err;
    Walk walk_copy;
    const Walk* src = w.get();
    if (bake) {  // another length than the one on screen
      SynthOptions o = so;
      o.duration = duration;
      if (!SynthesizeWalk(*mc, p, o, &walk_copy, &err))
        return std::function<void()>([this, err] { Message("export failed: " + err); });
      src = &walk_copy;
    }
    *progress = 0.3;
    AnimationClip clip_out;
    clip_out.generator = "Stride " STRIDE_VERSION " viewer";
    bool ok = SampleWalk(*src, fps, in_place && format != 2 && !ch, &clip_out, &err);
    clip_out.generator = "Stride " STRIDE_VERSION " viewer";
    *progress = 0.6;
    if (ok && ch) {
      CharacterClip rig;
      RetargetClip(*ch, clip_out, so.foot_lock, &rig);
      ok = format == 2 ? ExportCharacterBvh(*ch, rig, file, &err)
                       : ExportCharacterGltf(*ch, rig, file, &err);
    } else if (ok) {
      ok = format == 2 ? ExportBvh(clip_out, file, &err)
                       : ExportGltf(clip_out, BuildMannequin(clip_out.skeleton), file, &err);
    }
    *progress = 1.0;
    const std::string abs = std::filesystem::absolute(file).string();
    return std::function<void()>(
        [this, ok, err, abs] { Message(ok ? "exported " + abs : "export failed: " + err); });
  });
  if (!started) Message("busy: " + worker.label());
}

void App::Restart() {
  display.trail.clear();
  if (steer.on) {
    std::string err;
    fading = false;
    if (!RestartStream(false, &err)) Message("steering: " + err);
    return;
  }
  play.time = 0.0;
  if (continued || walk_start_arc != 0.0 || path_stream.trimmed > 0) {
    walk_start_arc = 0.0;
    walk_start_step = 0;
    continued = false;
    path_stream.on = false;  // from the path's start, standing
    Resynthesize();
  }
  fading = false;
}

void App::Update(double dt) {
  worker.Poll();
  const std::string err = worker.TakeError();
  if (!err.empty()) Message("failed: " + err);
  // Queued order changes, the oldest subsystem first, once the worker is free.
  while (!worker.busy() && !live.queued_orders.empty()) {
    const auto [s, n] = *live.queued_orders.begin();
    live.queued_orders.erase(live.queued_orders.begin());
    SetOrder(s, n);
  }
  const double step = play.fixed_step > 0 ? play.fixed_step : dt;
  if (crowd.dirty && !dragging) SetCrowd(crowd.count);
  if (crowd.ok && play.playing && crowd.wander) {
    const auto t0 = Clock::now();
    SetWalkerObstacle(crowd.wanderers.time());
    crowd.wanderers.Advance(std::min(step * play.rate, 0.25));  // a long frame is not a leap
    crowd.step_us = Us(t0, Clock::now());
    if (frame > 30) {
      crowd.step_ms_sum += crowd.step_us / 1000.0;
      crowd.draw_ms_sum += crowd.draw_us / 1000.0;
      ++crowd.timed_frames;
    }
  } else if (crowd.ok && play.playing) {
    const auto t0 = Clock::now();
    // Each character by its own model steps, at most a few a frame (a frame that took long does
    // not make the next longer).
    crowd.batch.Advance(step * play.rate, 4);
    crowd.step_us = Us(t0, Clock::now());
    if (frame > 30) {  // as the frame times: past the first frames
      crowd.step_ms_sum += crowd.step_us / 1000.0;
      crowd.draw_ms_sum += crowd.draw_us / 1000.0;  // the last frame's draw
      ++crowd.timed_frames;
    }
  }
  if (!walk_ok) return;
  if (steer.on) {
    if (play.playing) play.time += step * play.rate;
    AdvanceStream();
  } else if (play.playing) {
    play.time += step * play.rate;
    if (path_stream.on) {
      AdvancePathStream();  // a closed path: the stream keeps a minute ahead, for ever
    } else if (play.time > walk.duration) {
      if (play.loop) {
        play.time = doc.path.closed ? std::fmod(play.time, walk.duration) : 0.0;
        display.trail.clear();
        fading = false;
      } else {
        play.time = walk.duration;
      }
    }
    if (play.time < 0) play.time = 0;
  }
  if (fading) {
    fade_elapsed += play.fixed_step > 0 ? play.fixed_step : dt;
    const double w = std::clamp(fade_elapsed / std::max(fade_length, 1e-6), 0.0, 1.0);
    fade_blend = SmoothStep(w);
    if (w >= 1.0) fading = false;
  }
  Pose p;
  if (CurrentPose(&p)) {
    const Eigen::Vector3d root = p.root * BodyScale();
    if (display.trail.empty() || (display.trail.back() - root).norm() > 0.02)
      display.trail.push_back(root);
    if (display.trail.size() > 600) display.trail.erase(display.trail.begin());
  }
}

bool App::CurrentPose(Pose* pose) const {
  if (!walk_ok) return false;
  walk.Sample(play.time, pose);
  if (fading && fade_from.steps() > 0) {
    const double s = fade_blend;
    Pose old;
    fade_from.Sample(play.time + fade_offset, &old);
    for (int j = 0; j < kNumJoints; ++j) pose->local[j] = old.local[j].slerp(s, pose->local[j]);
    pose->root = (1 - s) * old.root + s * pose->root;
  }
  return true;
}

bool App::ClipPose(Pose* pose) const {
  if (!has_clip || clip.frames.empty()) return false;
  const double tau = ClipTime(play.time);
  const int last = static_cast<int>(clip.frames.size()) - 1;
  const double f = clip.frame_time > 0 ? tau / clip.frame_time : 0.0;
  const int i = std::clamp(static_cast<int>(std::floor(f)), 0, last), j = std::min(i + 1, last);
  const double a = std::clamp(f - i, 0.0, 1.0);
  for (int k = 0; k < kNumJoints; ++k)
    pose->local[k] = clip.frames[i].local[k].slerp(a, clip.frames[j].local[k]);
  pose->root = (1 - a) * clip.frames[i].root + a * clip.frames[j].root;
  if (!ghost.aligned || !walk_ok || ghost.ground.size() != clip.frames.size()) {
    pose->root.x() += ghost.offset;
    return true;
  }
  // From the clip's ground frame (its track and heading) to the walker's, beside it.
  const Eigen::Vector2d g = (1 - a) * ghost.ground[i] + a * ghost.ground[j];
  const Eigen::Quaterniond from = QuatFromYaw(-ghost.heading[i]);
  Eigen::Vector3d ground;
  double heading = 0.0;
  walk.SampleGround(play.time, &ground, &heading);
  const Eigen::Quaterniond to = QuatFromYaw(heading);
  const Eigen::Vector3d relative = from * (pose->root - Eigen::Vector3d(g.x(), 0.0, g.y()));
  pose->root = BodyScale() * ground + to * (relative + Eigen::Vector3d(ghost.offset, 0.0, 0.0));
  pose->local[0] = (to * from * pose->local[0]).normalized();
  return true;
}

std::string App::StateJson(const glm::mat4& vp, int width, int height) const {
  using nlohmann::json;
  json cps = json::array(), handles = json::array(), speeds = json::array();
  for (const PathPoint& p : doc.path.points) {
    cps.push_back({p.anchor.x(), p.anchor.y()});
    speeds.push_back(p.speed);
    handles.push_back({{p.handle_in.x(), p.handle_in.y()}, {p.handle_out.x(), p.handle_out.y()}});
  }
  json orders = json::object(), alphas = json::object(), max_orders = json::object();
  for (size_t i = 0; i < model.subsystems.size(); ++i) {
    const Subsystem& s = model.subsystems[i];
    orders[s.name] = s.order();
    alphas[s.name] = s.alpha;
    max_orders[s.name] = MaxOrder(*this, static_cast<int>(i));
  }
  json m = json::array();
  for (int c = 0; c < 4; ++c)
    for (int r = 0; r < 4; ++r) m.push_back(vp[c][r]);  // column-major
  json widget_json = json::object();
  for (const auto& [name, r] : widgets) widget_json[name] = {r.x0, r.y0, r.x1, r.y1};
  json joints = json::array();
  Pose p;
  if (has_drawn_pose) p = drawn_pose;
  json queued_json = json::object();
  for (const auto& [sub, n] : live.queued_orders)
    if (sub >= 0 && sub < static_cast<int>(model.subsystems.size()))
      queued_json[model.subsystems[sub].name] = n;
  json character_json = nullptr;
  if (has_character) {
    character_json = {
        {"file", character.file},
        {"scheme", character.scheme},
        {"mapped", character.mapped()},
        {"bones", character.bones.size()},
        {"skin_joints", character_mesh.skin_bones.size()},
        {"triangles", character_mesh.geometry.triangles()},
        {"scale", character.scale},
        {"color", {character_mesh.color.x(), character_mesh.color.y(), character_mesh.color.z()}}};
  }
  double heading = 0.0;
  int prints = 0;
  json crowd_json = json::array();  // every character's root on the ground and its heading
  if (walk_ok) {
    Eigen::Vector3d ground;
    walk.SampleGround(play.time, &ground, &heading);
    for (const Footprint& f : footprints) prints += f.time <= play.time;
    crowd_json.push_back({BodyScale() * ground.x(), BodyScale() * ground.z(), heading});
  }
  if (crowd.ok) {
    for (int i = 0; i < CrowdOthers(); ++i) {
      const Eigen::Vector3f r = CrowdJoint(i, 0);
      crowd_json.push_back({r.x(), r.z(), CrowdHeading(i)});
    }
  }
  json steer_json = nullptr;
  if (steer.on) {
    steer_json = {
        {"asked_speed", steer.control.speed * BodyScale()},
        {"asked_heading", steer.control.heading},
        {"speed", steer.state.speed * BodyScale()},
        {"heading", steer.state.heading},
        {"walk_weight", walk.keys.empty() ? 0.0 : walk.keys.back().walk_weight},
        {"track_points", steer.track.size()},
        {"recorded_seconds", walk.keys.empty() ? 0.0 : walk.duration - walk.keys.front().time}};
  }
  json clip_json = nullptr;
  Pose clip_pose;
  if (ClipPose(&clip_pose)) {
    clip_json = {{"name", clip.name},
                 {"aligned", ghost.aligned},
                 {"offset", ghost.offset},
                 {"time", ClipTime(play.time)},
                 {"root", {clip_pose.root.x(), clip_pose.root.y(), clip_pose.root.z()}}};
  }
  if (has_drawn_pose || CurrentPose(&p)) {
    WorldPose w;
    DrawnJoints(p, &w);
    for (int j = 0; j < kNumJoints; ++j)
      joints.push_back({w.position[j].x(), w.position[j].y(), w.position[j].z()});
  }
  json j = {
      {"path",
       {{"control_points", cps},
        {"handles", handles},
        {"speeds", speeds},
        {"closed", doc.path.closed}}},
      {"orders", orders},
      {"clip", clip_json},
      {"alphas", alphas},
      {"max_orders", max_orders},
      {"frame", frame},
      {"time", play.time},
      {"playing", play.playing},
      {"heading", heading},
      {"steering", steer_json},
      {"characters", crowd_json.size()},
      {"crowd", crowd_json},
      {"crowd_mode", CrowdMode()},
      {"crowd_paths", crowd.paths.size()},
      {"crowd_closest", crowd.ok && crowd.wander
                            ? json{{"walkers", crowd.wanderers.closest()},
                                   {"walker", crowd.wanderers.closest_to_obstacle()}}
                            : json(nullptr)},
      {"crowd_drawn",
       {{"near", crowd.drawn_near},
        {"far", crowd.drawn_far},
        {"step_ms", crowd.step_us / 1000.0},
        {"draw_ms", crowd.draw_us / 1000.0}}},
      {"footprints", display.show_footprints ? prints : 0},
      {"fading", fading},
      {"fade_blend", fade_blend},
      {"speed", synth.speed},
      {"curve_accel", synth.curve_accel},
      {"walk_speed",
       {{"min", walk_ok ? walk.min_speed * BodyScale() : 0.0},
        {"max", walk_ok ? walk.max_speed * BodyScale() : 0.0},
        {"now", WalkSpeedNow()}}},
      {"synth_duration", doc.path.closed ? 0.0 : synth.duration},
      {"synth_stream", path_stream.on},
      {"synth_start_step", walk_start_step},
      {"synth_start_arc", walk_start_arc},
      {"synth_continued", continued},
      {"foot_lock", synth.foot_lock},
      {"queued_orders", queued_json},
      {"walk_warnings", walk_warnings},
      {"worker",
       {{"busy", worker.busy()}, {"label", worker.label()}, {"progress", worker.progress()}}},
      {"export",
       {{"file", std::string(export_form.file)},
        {"format", export_form.format},
        {"fps", export_form.fps},
        {"in_place", export_form.in_place}}},
      {"walk_ok", walk_ok},
      {"walk_error", walk_error},
      {"model_file", model_file},
      {"idents_ready", live.idents_ready},
      {"window", {{"width", width}, {"height", height}}},
      {"view", {view_rect.x0, view_rect.y0, view_rect.x1, view_rect.y1}},
      {"view_proj", m},
      {"camera",
       {{"yaw", display.camera.yaw},
        {"pitch", display.camera.pitch},
        {"distance", display.camera.distance},
        {"target", {display.camera.target.x, display.camera.target.y, display.camera.target.z}},
        {"follow", display.camera.follow}}},
      {"joints", joints},
      {"character", character_json},
      {"widgets", widget_json},
      {"stats",
       {{"frame_ms", frame_ms},
        {"mean_frame_ms", frame_ms_count > 0 ? frame_ms_sum / frame_ms_count : -1.0},
        {"frames_timed", frame_ms_count},
        {"synth_us", synth_us},
        {"pose_us", pose_us},
        {"render_state_changes", render_state_changes},
        {"render_draws", render_draws},
        {"reident_to_frame_ms", live.reident_ms},
        {"reident_compute_ms", live.last_reident_compute_ms},
        // The crowd's share of a frame, over the frames timed: its model steps (cascade,
        // FK, skinning matrices) and its draw (culling, the matrices' upload, the two
        // instanced draws as the CPU sees them).
        {"crowd_step_ms", crowd.timed_frames > 0 ? crowd.step_ms_sum / crowd.timed_frames : 0.0},
        {"crowd_draw_ms", crowd.timed_frames > 0 ? crowd.draw_ms_sum / crowd.timed_frames : 0.0}}},
      {"status", status},
      {"warning", warning},
      {"log", log}};
  // Whatever a string still holds (a file name typed in), the JSON stays valid UTF-8.
  return j.dump(1, ' ', false, nlohmann::json::error_handler_t::replace) + "\n";
}

bool App::DumpState(const std::string& file, const glm::mat4& vp, int width, int height,
                    std::string* error) const {
  return WriteFileAtomic(file, StateJson(vp, width, height), error);
}

bool App::RestoreAutosave(BezierPath* restored) {
  std::error_code ec;
  if (autosave_file.empty() || !std::filesystem::exists(autosave_file, ec)) return false;
  std::string err;
  if (LoadPath(autosave_file, restored, &err)) {
    Message("restored the unsaved path from " + autosave_file);
    return true;
  }
  // Keep the bad file for the person to look at, under a name the next start will not read.
  std::string aside = autosave_file + ".bad";
  for (int i = 2; std::filesystem::exists(aside, ec) && i < 1000; ++i)
    aside = autosave_file + ".bad" + std::to_string(i);
  std::filesystem::rename(autosave_file, aside, ec);
  *restored = BezierPath();
  Message("the autosaved path could not be read (" + err + "); " +
          (ec ? "it could not be moved aside either (" + ec.message() + ")" : "kept as " + aside) +
          "; starting with an empty path");
  warning = status;
  return false;
}

void App::Autosave() {
  if (autosave_file.empty()) return;
  std::error_code ec;
  std::filesystem::create_directories(std::filesystem::path(autosave_file).parent_path(), ec);
  std::string err;
  if (!SavePath(doc.path, autosave_file, &err))
    Message("autosave failed: " + err);
  else
    ++doc.autosaves;
}

void App::FramePath() {
  if (doc.path.points.empty()) return;
  Eigen::Vector2d lo = doc.path.points[0].anchor, hi = lo;
  for (const PathPoint& p : doc.path.points) {
    lo = lo.cwiseMin(p.anchor);
    hi = hi.cwiseMax(p.anchor);
  }
  const Eigen::Vector2d c = 0.5 * (lo + hi);
  display.camera.target = glm::vec3(static_cast<float>(c.x()), 0.5f, static_cast<float>(c.y()));
  display.camera.distance =
      std::clamp(static_cast<float>((hi - lo).norm()) * 1.1f + 3.0f, 4.0f, 80.0f);
}

void App::UpdatePlot() {
  live.plot_dirty = false;
  live.plot_true.clear();
  live.plot_model.clear();
  if (!live.has_pack || live.pack.clips.empty()) return;
  live.plot_subsystem =
      std::clamp(live.plot_subsystem, 0, static_cast<int>(model.subsystems.size()) - 1);
  live.plot_clip = std::clamp(live.plot_clip, 0, static_cast<int>(live.pack.clips.size()) - 1);
  const Subsystem& s = model.subsystems[live.plot_subsystem];
  Eigen::MatrixXd u, y;
  SubsystemData(live.pack.clips[live.plot_clip], model.options, s.kind, s.joints, nullptr, nullptr,
                &u, &y);
  if (y.rows() < 4) return;
  live.plot_signal = std::clamp(live.plot_signal, 0, static_cast<int>(y.cols()) - 1);
  const int warm = WarmUpSamples(live.pack.clips[live.plot_clip], live.pack.fs);
  const Eigen::MatrixXd yhat = Predict(s, u, y, warm, false);
  const double scale = s.kind == SubsystemKind::kOscillator ? 100.0 : 57.29577951308232;
  for (Eigen::Index t = 0; t < y.rows(); ++t) {
    live.plot_true.push_back(static_cast<float>(scale * y(t, live.plot_signal)));
    live.plot_model.push_back(static_cast<float>(scale * yhat(t, live.plot_signal)));
  }
}

}  // namespace stride::viewer

namespace stride::viewer {

bool App::RestartStream(bool from_walker, std::string* error) {
  LocomotionModel loco;
  if (!BuildLocomotion(model, &loco, error)) return false;
  Eigen::Vector2d ground = steer.origin;
  double heading = steer.origin_heading;
  bool walking = false;
  const double rescale = walk_scale / BodyScale();  // another body: the same place, drawn
  double speed = SynthesisOptions().speed;
  if (from_walker && walk_ok && !walk.keys.empty()) {
    Eigen::Vector3d g;
    walk.SampleGround(play.time, &g, &heading);
    ground = rescale * Eigen::Vector2d(g.x(), g.z());
    walking = walk.keys[walk.NearestKey(play.time)].walk_weight > 0.5;  // walking or standing then
    if (steer.on) speed = steer.state.speed * rescale;
  }
  if (from_walker && walk_ok && rescale == 1.0 && !walk.keys.empty()) {
    fade_from = walk;
    fade_offset = 0.0;
    fading = true;
    fade_elapsed = 0.0;
    fade_blend = 0.0;
  } else {
    fading = false;
  }
  if (!from_walker) play.time = walk_ok && !walk.keys.empty() ? walk.keys.back().time : play.time;
  Walk recording;
  CharacterState state;
  if (!StartCharacter(loco, ground, heading, speed, walking, StreamOptions(), play.time, &state,
                      &recording, error))
    return false;
  steer.loco = loco;
  steer.state = std::move(state);
  walk = std::move(recording);
  walk_scale = BodyScale();
  walk_ok = true;
  walk_error.clear();
  steer.control.heading = heading;
  steer.control.speed = walking ? steer.state.speed : 0.0;
  steer.analyzed_until = -1.0;
  footprints.clear();
  walk_onsets.clear();
  AdvanceStream();
  return true;
}

void App::SetCrowd(int count) {
  crowd.count = std::clamp(count, 1, kMaxCrowd);
  crowd.dirty = false;
  crowd.ok = false;
  crowd.error.clear();
  crowd.drawn_near = crowd.drawn_far = 0;
  crowd.step_ms_sum = crowd.draw_ms_sum = 0.0;
  crowd.timed_frames = 0;
  if (crowd.count <= 1) return;
  if (crowd.wander) {
    if (crowd.count - 1 > kMaxWander) {
      Message("crowd: " + std::to_string(crowd.count - 1) +
              " wandering characters plan their way " + "too slowly to be shown as they walk; " +
              std::to_string(kMaxWander) + " wander");
      crowd.count = kMaxWander + 1;
    }
    crowd.wander_source = model;
    if (!BuildLocomotion(crowd.wander_source, &crowd.wander_model, &crowd.error)) {
      Message("crowd: " + crowd.error);
      return;
    }
    WanderOptions o;
    // The region: a disk about the middle of the path, crowd.wander_area square metres each.
    Eigen::Vector2d lo = Eigen::Vector2d::Zero(), hi = Eigen::Vector2d::Zero();
    for (size_t i = 0; i < doc.path.points.size(); ++i) {
      lo = i == 0 ? doc.path.points[i].anchor : lo.cwiseMin(doc.path.points[i].anchor);
      hi = i == 0 ? doc.path.points[i].anchor : hi.cwiseMax(doc.path.points[i].anchor);
    }
    o.center = 0.5 * (lo + hi);
    o.radius =
        std::max(2.0, std::sqrt((crowd.count - 1) * std::clamp(crowd.wander_area, 2.5f, 50.0f) /
                                3.14159265358979323846));
    o.speed = synth.speed;
    SetWalkerObstacle(0.0);  // none starts on the walker's way (the crowd's clock starts at 0)
    if (!crowd.wanderers.Init(crowd.wander_model, crowd.count - 1, o, &crowd.error)) {
      Message("crowd: " + crowd.error);
      return;
    }
    crowd.ok = true;
    return;
  }
  CrowdLayout layout;
  layout.lanes = std::clamp(crowd.lanes, 1, 100);
  layout.lane_spacing = crowd.lane_spacing;
  layout.speed_spread = std::clamp(crowd.speed_spread, 0.0f, 0.4f);
  if (crowd.own_paths) {
    if (crowd.paths.empty()) {
      crowd.error =
          "the crowd has no paths of its own yet: add the drawn path (Crowd > add the drawn "
          "path), or start with --crowd-path FILE";
      Message("crowd: " + crowd.error);
      return;
    }
    std::vector<double> lengths;
    for (const BezierPath& p : crowd.paths) {
      ArcLengthPath arc;
      lengths.push_back(arc.Build(p, &crowd.error) ? arc.length() : 0.0);
    }
    layout.lanes = std::clamp(crowd.path_lanes, 1, 100);
    crowd.lanes_used = layout.lanes;
    const std::vector<CrowdMember> members =
        SpreadCrowd(lengths, crowd.count - 1, synth.speed, layout,
                    std::max(1, model.options.samples_per_stride));
    if (!crowd.batch.Init(model, crowd.paths, members, &crowd.error)) {
      Message("crowd: " + crowd.error);
      return;
    }
    crowd.ok = true;
    return;
  }
  // More lanes when the path is too short for the crowd: a metre at least between two characters
  // of one lane.
  ArcLengthPath arc;
  if (arc.Build(doc.path, &crowd.error) && arc.length() > 0.0)
    layout.lanes =
        std::max(layout.lanes, static_cast<int>(std::ceil((crowd.count - 1) * 1.0 / arc.length())));
  crowd.lanes_used = std::min(layout.lanes, 1000);
  // The others of the crowd: the walker is the first character.
  if (!crowd.batch.Init(model, doc.path, crowd.count - 1, synth.speed, &crowd.error, layout)) {
    Message("crowd: " + crowd.error);
    return;
  }
  crowd.ok = true;
}

void App::AddCrowdPath() {
  crowd.paths.push_back(doc.path);
  crowd.own_paths = true;
  crowd.wander = false;
  Message("crowd: " + std::to_string(crowd.paths.size()) + " paths of its own");
  if (crowd.count > 1) SetCrowd(crowd.count);
}

void App::SetWalkerObstacle(double now) {
  // The walker, who does not give way, as an obstacle: its ground over the next 4 s.
  std::vector<TrackPoint>& track = crowd.walker_track;
  track.clear();
  if (walk_ok) {
    if (steer.on) {
      // Where it is drawn now, then the track ahead, which starts where the cascade is (the
      // stream's look ahead, a few tenths of a second later in walk time).
      Eigen::Vector3d g;
      double heading;
      walk.SampleGround(play.time, &g, &heading);
      track.push_back({now, BodyScale() * Eigen::Vector2d(g.x(), g.z())});
      const double ahead = std::max(0.0, steer.state.time - play.time);
      for (size_t k = 0; k < steer.track.size(); ++k) {
        const double t = now + ahead + 0.1 * static_cast<double>(k);
        if (t > track.back().time) track.push_back({t, BodyScale() * steer.track[k]});
      }
    } else {
      for (int k = 0; k <= 40; ++k) {
        Eigen::Vector3d g;
        double heading;
        walk.SampleGround(play.time + 0.1 * k, &g, &heading);
        track.push_back({now + 0.1 * k, BodyScale() * Eigen::Vector2d(g.x(), g.z())});
      }
    }
  }
  crowd.obstacles.assign(track.empty() ? 0 : 1, track);
  crowd.wanderers.SetObstacles(crowd.obstacles);
}

int App::CrowdOthers() const {
  if (!crowd.ok) return 0;
  return crowd.wander ? crowd.wanderers.count() : crowd.batch.count();
}

Eigen::Vector3f App::CrowdJoint(int i, int j) const {
  return crowd.wander ? crowd.wanderers.JointPosition(i, j) : crowd.batch.JointPosition(i, j);
}

double App::CrowdHeading(int i) const {
  return crowd.wander ? crowd.wanderers.Heading(i) : crowd.batch.Heading(i);
}

bool App::StartSteering(std::string* error) {
  if (steer.on) return true;
  steer.origin = Eigen::Vector2d::Zero();
  steer.origin_heading = 0.0;
  if (walk_ok && !walk.keys.empty()) {
    Eigen::Vector3d g;
    walk.SampleGround(play.time, &g, &steer.origin_heading);
    steer.origin = Eigen::Vector2d(g.x(), g.z());
  }
  if (!RestartStream(true, error)) return false;
  steer.on = true;
  display.camera.follow = true;
  display.trail.clear();
  Message("steering: Up/W walks and speeds up, Left/Right (A/D) turn, Down/S slows to a stop");
  return true;
}

void App::StopSteering() {
  if (!steer.on) return;
  steer.on = false;
  steer.track.clear();
  walk_start_arc = 0.0;
  walk_start_step = 0;
  continued = false;
  walk_ok = false;  // the recording is not a path's walk: no fade from it, the path from its start
  Resynthesize();
  play.time = 0.0;
  fading = false;
  display.trail.clear();
  Message("following the path");
}

void App::Steer(const SteerKeys& k, double dt) {
  if (!steer.on || !(dt > 0.0)) return;
  SteerControl& c = steer.control;
  const double lo = steer.loco.min_speed, hi = steer.loco.max_speed;
  const double own = steer.state.heading;
  const bool stopped = c.speed < lo;
  const double stick_forward = std::clamp(k.stick_y, -1.0, 1.0);
  constexpr double kDeadZone = 0.2;
  if (k.up) {
    if (stopped) {
      c.speed = std::clamp(SynthesisOptions().speed, lo, hi);
      c.heading = own;
    } else {
      c.speed = std::min(hi, c.speed + Steering::kSpeedUp * dt);
    }
  } else if (stick_forward > kDeadZone) {
    if (stopped) c.heading = own;
    c.speed =
        lo + (hi - lo) * std::clamp((stick_forward - kDeadZone) / (1.0 - kDeadZone), 0.0, 1.0);
  }
  if ((k.down || stick_forward < -kDeadZone) && !stopped) {
    c.speed -= Steering::kSlowDown * dt;
    if (c.speed < lo) c.speed = 0.0;
  }
  double turn = (k.left ? 1.0 : 0.0) - (k.right ? 1.0 : 0.0);
  if (std::abs(k.stick_x) > kDeadZone) turn -= k.stick_x;
  // Within 70 degrees of where the walker heads (letting go ends the turn soon); the turn added
  // after the wrap, so that a long frame cannot wrap it round to the other side.
  const double ahead =
      WrapAngle(c.heading - own) + Steering::kTurnRate * std::clamp(turn, -1.0, 1.0) * dt;
  c.heading = own + std::clamp(ahead, -1.22, 1.22);
}

void App::AdvanceStream() {
  if (!steer.on || !walk_ok) return;
  // The recording covers the playback time (the cascade is a look ahead further on).
  for (int guard = 0; (walk.keys.empty() || walk.duration < play.time) && guard < 100000; ++guard)
    Step(steer.loco, &steer.state, steer.control, &walk);
  // A walk for ever keeps its last twenty minutes.
  if (!walk.keys.empty() && walk.duration - walk.keys.front().time > 1.1 * Steering::kKeptSeconds) {
    const double from = walk.duration - Steering::kKeptSeconds;
    auto it = std::lower_bound(walk.keys.begin(), walk.keys.end(), from,
                               [](const WalkKey& key, double t) { return key.time < t; });
    walk.keys.erase(walk.keys.begin(), it);
    steer.analyzed_until = -1.0;
  }
  PredictTrack(steer.loco, steer.state, steer.control, 3.0, 0.1, &steer.track);
  if (steer.analyzed_until < 0.0 || walk.duration >= steer.analyzed_until + 0.25) {
    AnalyzeWalk();
    steer.analyzed_until = walk.duration;
  }
}

bool App::StartPathStream(const SynthOptions& o, std::string* error) {
  path_stream.on = false;
  if (!BuildLocomotion(model, &path_stream.loco, error)) return false;
  std::vector<std::string> notes;
  if (!path_stream.follower.Build(path_stream.loco, SynthesisPath(), o, error, &notes))
    return false;
  Walk recording;
  if (!StartOnPath(path_stream.loco, path_stream.follower, StreamOptions(), o.start_step,
                   &path_stream.state, &recording, error))
    return false;
  recording.foot_lock = o.foot_lock;
  recording.messages = std::move(notes);
  walk = std::move(recording);
  path_stream.on = true;
  path_stream.trimmed = 0;
  path_stream.analyzed_until = -1.0;
  path_stream.reported.fill(false);
  walk_ok = true;
  path_stream.starting = true;
  AdvancePathStream();
  path_stream.starting = false;
  return true;
}

void App::AdvancePathStream() {
  if (!path_stream.on || !walk_ok) return;
  const double until = play.time + PathStream::kAhead;
  for (int guard = 0; (walk.keys.size() < 2 || walk.duration < until) && guard < 400000; ++guard)
    StepPath(path_stream.loco, path_stream.follower, &path_stream.state, &walk);
  walk.model_resets = path_stream.state.cascade.resets();
  // A subsystem that blew up is named once per stream, as a baked walk names it.
  for (size_t i = 0; i < path_stream.reported.size(); ++i) {
    const int resets = path_stream.state.cascade.resets(i);
    if (resets == 0 || path_stream.reported[i]) continue;
    path_stream.reported[i] = true;
    const std::string m =
        SubsystemNames()[i] + ": its state blew up or was not a number in " +
        std::to_string(resets) +
        " step(s) of the walk so far (an unstable model or a NaN input); reset to "
        "its reference state each time";
    if (path_stream.starting)
      walk.messages.push_back(m);  // said with the new walk's other messages
    else
      Message(m);
  }
  // The last twenty minutes behind playback are kept.
  if (!walk.keys.empty() && play.time - walk.keys.front().time > 1.1 * PathStream::kKept) {
    const double from = play.time - PathStream::kKept;
    auto it = std::lower_bound(walk.keys.begin(), walk.keys.end(), from,
                               [](const WalkKey& key, double t) { return key.time < t; });
    path_stream.trimmed += it - walk.keys.begin();
    walk.keys.erase(walk.keys.begin(), it);
    path_stream.analyzed_until = -1.0;
  }
  if (path_stream.analyzed_until < 0.0 || walk.duration >= path_stream.analyzed_until + 1.0) {
    AnalyzeWalk();
    path_stream.analyzed_until = walk.duration;
  }
}

}  // namespace stride::viewer

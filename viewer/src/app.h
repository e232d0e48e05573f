// The viewer's state and everything it does that is not drawing: the path and its edits (with
// undo/redo and autosave), the walk and its playback, live re-identification, the mocap clip
// played beside the walk, exports, and the state dump the tests read. A plain struct owned by
// main; the panels (ui.cc) and the renderer work on it.
#ifndef STRIDE_VIEWER_APP_H_
#define STRIDE_VIEWER_APP_H_

#include <array>
#include <chrono>
#include <map>
#include <string>
#include <vector>

#include "camera.h"
#include "stride/engine/batch_synthesizer.h"
#include "stride/engine/bezier_path.h"
#include "stride/engine/character.h"
#include "stride/engine/locomotion.h"
#include "stride/engine/mannequin.h"
#include "stride/engine/synthesizer.h"
#include "stride/engine/walk_model.h"
#include "stride/engine/wander.h"
#include "stride/ident/clip.h"
#include "stride/ident/walk_fit.h"
#include "worker.h"

namespace stride::viewer {

// Order changes up to this order re-identify on the UI thread (drawn in the same frame); larger
// ones run on the worker thread.
inline constexpr int kSyncOrderLimit = 30;
// The most skin joints a character drawn in the viewer may have (shaders/skinned.vert's u_joints).
inline constexpr int kMaxDrawnJoints = 128;

enum class ShowMode { kMesh = 0, kSkeleton = 1, kBoth = 2 };

// A screen rectangle of a widget, for the state dump (tests click on them).
struct WidgetRect {
  float x0 = 0, y0 = 0, x1 = 0, y1 = 0;
};

// The app's plain parts, each what one concern keeps (the panels read and set them; App's
// operations keep them consistent with the walk).

// The document: the path being edited, its drawn polyline (the arc-length table's points), its
// edit history and selection, the path file and preset named in the UI.
struct Document {
  BezierPath path;
  std::vector<Eigen::Vector2d> polyline;
  std::vector<BezierPath> undo, redo;
  int selected = -1;              // selected anchor
  float point_speed_edit = 0.0f;  // the selected point's speed slider while it is dragged
  bool point_speed_active = false;
  long autosaves = 0;  // autosave files written
  char file[512] = "path.json";
  int preset = 0;
};

// Playback: walk time (seconds), whether it runs, looping, its rate.
struct Playback {
  double time = 0.0;
  bool playing = true, loop = true;
  double rate = 1.0;
  double fixed_step = 0.0;  // > 0: every frame advances this much (headless runs)
};

// What is shown and how: the camera, the draw mode and overlays, the pelvis trail, screenshot
// and recording requests from the panels (served by main after the frame is drawn: one PNG,
// stride_screenshot_N.png, or every frame into record_dir, frame_00000.png ...).
struct Display {
  Camera camera;
  ShowMode show = ShowMode::kMesh;
  bool show_contacts = true, show_trail = true, show_handles = true, show_footprints = true;
  std::vector<Eigen::Vector3d> trail;
  bool screenshot_request = false;
  int screenshots_taken = 0;
  bool recording = false;
  long recorded_frames = 0;
  char record_dir[512] = "stride_frames";
};

// The export form.
struct ExportForm {
  int format = 0;  // 0 .glb, 1 .gltf, 2 .bvh
  char file[512] = "walk.glb";
  float fps = 30.0f, duration = 0.0f;
  bool in_place = false;
};

// The Files form: a model, a rig and a clip typed or picked in the UI, the clip's units, and the
// clips listed from the mocap folder.
struct FilesForm {
  char model[512] = "", character[512] = "", clip[512] = "";
  float clip_unit_scale = 0.0f;    // metres per BVH unit of a loaded clip; 0: detected
  std::vector<std::string> clips;  // the .bvh files in the mocap folder
  std::string clips_dir;           // the folder they were listed from
};

// Live identification: the training pack, each subsystem's stored factorisation, the model
// file's own orders and figures, order requests waiting for the worker, the Model panels' inputs
// and plots, and how long the last order change took to reach the screen.
struct LiveIdent {
  TrainingData pack;
  bool has_pack = false;
  std::vector<SubsystemIdent> idents;  // one per subsystem, in model order, once prepared
  bool idents_ready = false;
  std::map<std::string, int> original_orders;
  std::map<std::string, std::map<std::string, double>> original_held_out;
  std::map<int, int> queued_orders;  // subsystem -> order waiting for the worker
  std::map<int, int> order_edit;     // subsystem -> the slider's value while it is being moved
  // Model details inputs: alpha for the shown subsystem, and the refit's rate and cutoff.
  int alpha_input = 0, alpha_input_for = -1;
  float rate_input = 0.0f, cutoff_input = 0.0f;
  // Model panel selections (plots).
  int plot_subsystem = 1, plot_clip = 0, plot_signal = 0;
  std::vector<float> plot_true, plot_model;
  bool plot_dirty = true;
  double reident_ms = -1.0;  // last order change: slider move to the first frame with the model
  std::chrono::steady_clock::time_point reident_start;
  bool reident_pending = false;
  double last_reident_compute_ms = 0.0;
};

struct App {
  App() = default;
  App(const App&) = delete;
  App& operator=(const App&) = delete;
  // The worker's job reads the app's model and pack: it ends before any member goes.
  ~App() { worker.Join(); }

  // Files.
  std::string model_file, pack_file, mocap_dir, shader_dir, autosave_file, dump_state_file;
  std::string screenshot_file;

  // The parts.
  Document doc;
  Playback play;
  Display display;
  ExportForm export_form;
  LiveIdent live;
  FilesForm files;

  // The model.
  WalkModel model;
  SkinnedMesh mesh;
  bool mesh_dirty = true;

  // The walk.
  SynthOptions synth;
  Walk walk;
  bool walk_ok = false;
  std::string walk_error;
  Walk fade_from;               // the walk before the last change, cross-faded out
  double fade_offset = 0.0;     // fade_from is sampled at time + fade_offset
  double walk_start_arc = 0.0;  // closed paths: where the current stretch of laps began
  long walk_start_step = 0;     // and the model steps walked before it (the gait phase)
  bool continued = false;       // the current walk continues an earlier one (no blend in)
  bool fading = false;
  // The fade advances by each frame's time step (also while paused; the fixed step in headless
  // runs), once per frame in Update: every pose of one frame (drawn, dumped, trailed) is the same.
  double fade_elapsed = 0.0;  // seconds into the fade
  double fade_blend = 1.0;    // weight of the current walk in this frame's pose
  double fade_length = 0.35;  // seconds

  // Steering (issue 11): the walker goes where the keys or a gamepad say instead of along the
  // path. The walk is then the stream's recording (engine/locomotion.h), growing as it walks: it
  // plays, dumps, draws its footprints and exports as a path's walk does.
  struct Steering {
    bool on = false;
    LocomotionModel loco;
    CharacterState state;
    SteerControl control;
    std::vector<Eigen::Vector2d> track;  // the track ahead (drawn): from the newest key, 3 s
    Eigen::Vector2d origin = Eigen::Vector2d::Zero();  // where steering began (Restart)
    double origin_heading = 0.0;
    double analyzed_until = -1.0;  // the footprints are refreshed every quarter second of walk
    static constexpr double kTurnRate = 1.5;      // rad/s while Left or Right is held
    static constexpr double kSpeedUp = 0.5;       // m/s per second while Up is held
    static constexpr double kSlowDown = 0.8;      // m/s per second while Down is held
    static constexpr double kKeptSeconds = 1200;  // of recording (older keys are dropped)
  } steer;
  // What steers this frame: keys held (forward, back, left, right) and a gamepad's left stick
  // (x to the right, y forward, each -1..1; 0 when there is none).
  struct SteerKeys {
    bool up = false, down = false, left = false, right = false;
    double stick_x = 0.0, stick_y = 0.0;
  };
  // Starts steering from where the walker is now (its place, heading and gait): the path's walk
  // fades into the steered one. False, with `error`, when the model cannot be streamed.
  bool StartSteering(std::string* error);
  // Back to the path, from its start.
  void StopSteering();
  // The control from the keys held for `dt` seconds: Up starts walking (at the speed slider's
  // speed) and speeds up, Down slows and, under the slowest walking speed, stops; Left and Right
  // turn the asked heading (kept within 70 degrees of the walker's own, so that letting go
  // stops the turn soon). The stick sets speed by how far forward it is and turns by its x.
  void Steer(const SteerKeys& keys, double dt);

  // A closed path's walk (issue 11): the stream walks it for ever, one model step at a time
  // (PathFollower, StepPath), kept a minute ahead of playback, instead of baked one-minute
  // stretches; `walk` is its recording (its last twenty minutes kept). An edit, an order or a body
  // change starts a new stream, from where the walker is once it has walked a while.
  struct PathStream {
    bool on = false;
    LocomotionModel loco;
    PathFollower follower;  // points into loco: built in place
    CharacterState state;
    long trimmed = 0;  // keys dropped from the recording's start
    double lap = 0.0;  // the lap's length the start arc was measured on (synthesis scale)
    double analyzed_until = -1.0;
    std::array<bool, 7> reported{};  // a subsystem's blow-ups named (SubsystemNames() order)
    bool starting = false;
    static constexpr double kAhead = 60.0;   // seconds of walk made ahead of playback
    static constexpr double kRebase = 30.0;  // past this, a new stream starts at the walker
    static constexpr double kKept = 1200.0;  // seconds of recording kept behind playback
  } path_stream;

  // A crowd (issue 11): the walker and count - 1 mannequins more in lanes around the drawn path,
  // spread along it and over the gait cycle, stepped together (BatchSynthesizer: steady walking,
  // one matrix-matrix product per subsystem and step) and drawn instanced (main).
  struct Crowd {
    int count = 1;  // characters on screen, the walker included: 1 to kMaxCrowd
    int lanes = 5;
    int lanes_used = 0;  // more when the path is short for the crowd (a metre along a lane each)
    float lane_spacing = 0.9f;
    BatchSynthesizer batch;
    // Wandering a region around the path instead of walking lanes: each its own streamed walker
    // keeping clear of the others and of the walker (WanderCrowd).
    bool wander = false;
    float wander_area = 5.0f;  // m^2 of the region per character
    WalkModel wander_source;   // the model they walk by, as it was when they were made
    LocomotionModel wander_model;
    WanderCrowd wanderers;
    // On paths of their own instead (the drawn path added to them, or --crowd-path): character
    // i on path i mod P, `path_lanes` lanes around each, speeds spread about the walker's.
    bool own_paths = false;
    std::vector<BezierPath> paths;
    int path_lanes = 1;         // lanes around each of them
    float speed_spread = 0.0f;  // 0 .. 0.4: each character's speed within +-this of the walker's
    std::vector<TrackPoint> walker_track;  // scratch: the walker's ground ahead, each frame
    std::vector<std::vector<TrackPoint>> obstacles;
    bool ok = false;
    bool dirty = false;  // the path or the model changed: rebuilt when no drag is going on
    std::string error;
    // The crowd's mannequins: near (2.6k triangles) and far from the eye (460): the walker's has
    // 17k.
    SkinnedMesh near_mesh, far_mesh;
    bool meshes_dirty = false;
    float far_metres = 8.0f;  // beyond this from the eye a character is drawn with far_mesh
    // Drawn last frame (main fills them, culled to the view): near and far instances, and the
    // matrices they were drawn with (kept, so that a frame allocates nothing once they have grown).
    int drawn_near = 0, drawn_far = 0;
    std::vector<Eigen::Matrix4f> near_joints, far_joints;
    double step_us = 0.0, draw_us = 0.0;          // the last frame's crowd stepping and drawing
    double step_ms_sum = 0.0, draw_ms_sum = 0.0;  // over timed_frames (the state's stats)
    long timed_frames = 0;
  } crowd;
  static constexpr int kMaxCrowd = 10000;
  static constexpr int kMaxWander = 500;  // each plans its way: beyond this, not in real time
  // The characters of the crowd other than the walker (lanes or wandering): their number, hips
  // and headings.
  int CrowdOthers() const;
  // The walker's ground ahead, for the wanderers to keep clear of; `now` on the crowd's clock.
  void SetWalkerObstacle(double now);
  Eigen::Vector3f CrowdJoint(int i, int j) const;
  double CrowdHeading(int i) const;
  // Sets the number of characters (clamped to 1..kMaxCrowd) and builds the crowd on the drawn
  // path (or its own paths) at the speed slider's speed; 1: the walker alone.
  void SetCrowd(int count);
  // The drawn path becomes one of the crowd's own paths (and the crowd walks its own paths).
  void AddCrowdPath();
  const char* CrowdMode() const {
    return crowd.wander ? "wander" : crowd.own_paths ? "paths" : "lanes";
  }
  bool dragging = false;  // a drag is moving the path (DragPath .. EndDrag)

  // A mocap clip played beside the walk.
  Clip clip;
  bool has_clip = false;
  SkinnedMesh clip_mesh;
  bool clip_mesh_dirty = false;
  // Issue 12, bug 4: the clip is drawn as a ghost of the walker, beside it (`offset` metres to its
  // left: by default a metre to its right, behind it in the side view from its left; 0: over it),
  // heading where it heads, and phase-matched: each of the walker's strides (left-foot contact to
  // the next) plays one of the clip's strides, so that their feet land together. Not `aligned`:
  // the clip at its own recorded place, `offset` to the side along +x.
  struct ClipGhost {
    bool aligned = true;
    float offset = -1.0f;
    // The clip's own ground track (its pelvis averaged over one stride) and heading per frame, and
    // its left foot's contact onsets (seconds).
    std::vector<Eigen::Vector2d> ground;
    std::vector<double> heading, onsets;
  } ghost;
  std::vector<double> walk_onsets;  // the walk's left-foot contact onsets (seconds)
  // The clip's time shown with walk time t (aligned: the stride-matched time).
  double ClipTime(double t) const;
  void PrepareClipGhost();
  // After each synthesis: the walk's left-foot onsets and its footprints.
  void AnalyzeWalk();

  // Footprints: where each foot was planted (the walk's plants, scaled to the body), from when.
  struct Footprint {
    Eigen::Vector3d at = Eigen::Vector3d::Zero();
    int foot = 0;
    double time = 0.0;
    double heading = 0.0;  // the walk's heading then (radians)
  };
  std::vector<Footprint> footprints;

  // Camera presets around the walker where it is now (its heading): from its left side, from
  // ahead, from above; each follows it.
  enum class CameraView { kSide, kFront, kTop };
  void SetCameraView(CameraView view);
  // Pauses and steps playback by `frames` frames of 1/30 s (negative: back).
  void StepFrame(int frames);
  // Inserts an anchor on the path where it passes within `tolerance` metres of `ground`
  // (splitting that segment, the shape kept) and selects it; false when the path is not there.
  bool InsertPointAt(const Eigen::Vector2d& ground, double tolerance);
  // Moves anchor i (and its handles with it) to `to`.
  void MoveAnchor(int i, const Eigen::Vector2d& to);
  // Point i's own walking speed, m/s as shown (0: the walk's speed); one undo step.
  void SetPointSpeed(int i, double speed);
  // The walker's ground speed now, m/s as shown (a path's own speeds and curves change it).
  double WalkSpeedNow() const;
  // Where F2 writes the state (and its picture, FILE.png): --dump-state's file, or
  // stride_state.json in the working directory.
  std::string DumpFile() const {
    return dump_state_file.empty() ? "stride_state.json" : dump_state_file;
  }

  // The user's own character, drawn instead of the mannequin when loaded: the walk is made on the
  // path shrunk by its leg ratio (and at speed / ratio), then retargeted and grown back, as
  // `stride synth --character` does; exports write it (.glb or .bvh).
  Character character;
  bool has_character = false;
  CharacterMesh character_mesh;
  bool character_mesh_dirty = false;
  double walk_scale = 1.0;  // the body scale the current walk was made at
  double BodyScale() const { return has_character ? character.scale : 1.0; }
  // The path and options the walk is synthesized with (the drawn ones, shrunk by BodyScale()).
  BezierPath SynthesisPath() const;
  SynthOptions SynthesisOptions() const;
  // Loads a rigged humanoid (.glb/.gltf): on failure the previous body stays and the error is
  // returned. The place along the path is kept.
  bool LoadCharacterFile(const std::string& file, std::string* error);
  void UnloadCharacter();
  // The character's bones' world matrices for a walk pose (CurrentPose's).
  void CharacterPose(const Pose& pose, std::vector<Eigen::Matrix4d>* world) const;
  // World positions of the 23 joints as drawn: the mannequin's, or the character's mapped bones
  // (an unmapped joint at its parent's).
  // `bones`, when given, receives the character's bone matrices (CharacterPose's), so that a
  // frame retargets once.
  void DrawnJoints(const Pose& pose, WorldPose* world,
                   std::vector<Eigen::Matrix4d>* bones = nullptr) const;

  // Stats.
  long frame = 0;
  double frame_ms = 0.0, synth_us = 0.0, pose_us = 0.0;
  int render_state_changes = 0;  // the last frame's: once per run of draws of one pass
  int render_draws = 0;          // and its draw calls
  double frame_ms_sum = 0.0;     // over the frames after the first 30
  long frame_ms_count = 0;

  // The pose of the last frame drawn (main sets it): what the state JSON reports, so that its
  // joints are those of the picture written beside it.
  Pose drawn_pose;
  bool has_drawn_pose = false;

  // Messages for the status line and the log; also written to stderr ("stride-viewer: ...") when
  // echo_messages (the viewer's main sets it; tests leave it off).
  std::vector<std::string> log;
  bool echo_messages = false;
  std::string status;
  // A problem the person must see even after later messages (a bad autosave moved aside): shown
  // before the status in the status line until the next path edit.
  std::string warning;
  // The status line shows the messages of the last few seconds together (at most three, newest
  // last), so that one does not hide another that came just before it ("restored the unsaved
  // path", then "order sliders ready"); every message stays in `log` (the Messages panel).
  void Message(const std::string& m);
  std::vector<std::pair<std::string, std::chrono::steady_clock::time_point>> recent;
  // Clear: an empty path, and the pelvis trail of the old one goes with it.
  void ClearPath();

  Worker worker;
  std::map<std::string, WidgetRect> widgets;  // filled by the panels each frame
  WidgetRect view_rect;                       // the 3D view, framebuffer pixels

  // --- operations ---
  // Loads a model (and the training pack beside it, MODEL minus .json plus .pack). On failure the
  // previous model stays and the error is returned.
  bool LoadModel(const std::string& file, std::string* error);
  // Prepares every subsystem's factorisation from the pack on the worker thread.
  void PrepareIdents();
  // Replaces the path (recording the old one for undo unless `record` is false), re-synthesizes,
  // autosaves.
  void SetPath(const BezierPath& p, bool record = true);
  // A drag's move: the path and the walk follow at once, nothing is recorded or autosaved (the
  // drag's start recorded the undo step); EndDrag autosaves the edit once it has ended, so that
  // a drag does not write (and fsync) the autosave at every mouse move.
  void DragPath(const BezierPath& p);
  // Deletes anchor i (an undo step; the selection is cleared); nothing for an index out of range.
  void DeletePoint(int i);
  void EndDrag();
  void Undo();
  void Redo();
  // Re-synthesizes the walk for the current path, model and options; the old walk is cross-faded
  // out so that the character never jumps. Playback time is kept.
  void Resynthesize();
  // Order slider moved: re-identify that subsystem from the stored factorisation (no new LQ).
  void SetOrder(int subsystem, int order);
  // An order slider released (or a typed order entered): applied at once, or, while the worker is
  // busy, queued (the latest request per subsystem) and applied when it is free (Update).
  void RequestOrder(int subsystem, int order);
  // Every subsystem back to the model file's orders / to the orders its singular values suggest.
  void ResetOrders();
  void SuggestedOrders();
  // The walk's own checks after each synthesis (issue 12, bug 9): stepping stopped, the pelvis far
  // below its height in the training clips, a joint turned far from its mean pose. Shown under
  // the order sliders; empty when the walk looks like walking.
  std::vector<std::string> walk_warnings;
  std::vector<int> max_orders_scratch;  // the Model panel's slider ranges, each frame
  void CheckWalk();
  // Heavier changes on the worker thread: alpha of one subsystem (from the pack), rate or cutoff
  // (from the clips).
  void SetAlpha(int subsystem, int alpha);
  // Leave-one-subject-out figures of one subsystem at its current order and alpha (measured
  // inputs), from the training pack, on the worker thread; they replace its held-out figures.
  void ScoreHeldOut(int subsystem);
  void Refit(double rate_hz, double cutoff_hz);
  bool LoadClipFile(const std::string& file, std::string* error);
  void Export();
  // Back to the start of the path, standing (steering: where steering began).
  void Restart();
  // Advances playback by dt seconds of wall time; on a closed path the walk goes round for ever.
  void Update(double dt);
  // The pose shown now (cross-fade included); false when there is no walk.
  bool CurrentPose(Pose* pose) const;
  bool ClipPose(Pose* pose) const;
  // The state JSON: path, orders, frame and more (see README).
  std::string StateJson(const glm::mat4& view_proj, int width, int height) const;
  bool DumpState(const std::string& file, const glm::mat4& view_proj, int width, int height,
                 std::string* error) const;
  void Autosave();
  // The path kept in autosave_file at start-up: true with `path` and a status message when it
  // reads; false when there is none. A file that does not read is reported in the status line and
  // moved aside (renamed FILE.bad, or FILE.bad2 ... if that exists), and `path` is left empty, so
  // one bad save never locks anyone out of the viewer.
  bool RestoreAutosave(BezierPath* path);
  void UpdatePlot();
  // Points the camera at the middle of the path, far enough to see all of it.
  void FramePath();

 private:
  void Restore(std::vector<BezierPath>* from, std::vector<BezierPath>* to);
  // Steering: a new stream from where the walker is (the model or the body changed), the old
  // recording cross-faded out; or from `at` standing.
  bool RestartStream(bool from_walker, std::string* error);
  // Steps the stream until its recording covers the playback time; the track ahead, footprints.
  void AdvanceStream();
  // A closed path's stream: started with `o` (false with `error`), or stepped a minute ahead of
  // playback, its old keys dropped, its footprints refreshed.
  bool StartPathStream(const SynthOptions& o, std::string* error);
  void AdvancePathStream();
  // After any change of the path: polyline, walk, autosave.
  void PathChanged(bool save = true);
};

// The subsystem's largest order the data allows (from its factorisation, or alpha * outputs).
int MaxOrder(const App& app, int subsystem);

}  // namespace stride::viewer

#endif  // STRIDE_VIEWER_APP_H_

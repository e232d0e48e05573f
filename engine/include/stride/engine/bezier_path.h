// Composite cubic Bezier paths on the ground plane (x, z), their arc-length parameterisation, the
// versioned path file, and the built-in presets. The path plays the role of the main path X-bar of
// the paper: the pelvis follows it, and the oscillator adds the sway around it.
#ifndef STRIDE_ENGINE_BEZIER_PATH_H_
#define STRIDE_ENGINE_BEZIER_PATH_H_

#include <Eigen/Core>
#include <string>
#include <vector>

namespace stride {

inline constexpr int kPathFileVersion = 1;

// One anchor with its two tangent handles (absolute ground positions, metres). A smooth point
// keeps its handles collinear (C1 where the handle lengths match); a corner breaks them apart.
struct PathPoint {
  Eigen::Vector2d anchor = Eigen::Vector2d::Zero();
  Eigen::Vector2d handle_in = Eigen::Vector2d::Zero();   // towards the previous anchor
  Eigen::Vector2d handle_out = Eigen::Vector2d::Zero();  // towards the next anchor
  bool corner = false;
  // Walking speed at this anchor, m/s, eased along the segments either side (SpeedProfile);
  // 0: the walk's own speed.
  double speed = 0.0;
};

// The editable path. Ground coordinates are (x, z) of a Y-up world.
struct BezierPath {
  std::vector<PathPoint> points;
  bool closed = false;
  int segments() const;
  // Segment i as its four control points.
  void Segment(int i, Eigen::Vector2d p[4]) const;
};

// Largest coordinate accepted, metres; largest anchor speed, m/s.
inline constexpr double kMaxPointSpeed = 10.0;
inline constexpr double kMaxPathCoordinate = 10000.0;
// Shortest path that can be walked, metres.
inline constexpr double kMinPathLength = 0.05;

// True when the path can be walked: at least two anchors, finite coordinates within
// kMaxPathCoordinate, anchor speeds in [0, kMaxPointSpeed], and a length of at least
// kMinPathLength. `why` says what is wrong.
bool ValidatePath(const BezierPath& path, std::string* why);

// A smooth path through `anchors` (Catmull-Rom tangents turned into Bezier handles).
BezierPath SmoothPathThrough(const std::vector<Eigen::Vector2d>& anchors, bool closed);

// Recomputes the handles of point i from its neighbours (as SmoothPathThrough does).
void AutoHandles(BezierPath* path, int i);

// The point of the path nearest to `x`: its segment, parameter in [0, 1] and distance (each
// segment sampled at 64 points, then refined). False for a path without segments.
bool NearestOnPath(const BezierPath& path, const Eigen::Vector2d& x, int* segment, double* t,
                   double* distance);

// Inserts an anchor on segment `segment` at parameter t in (0, 1), splitting its cubic (de
// Casteljau) so that the path keeps its shape; returns the new point's index (-1 when segment or
// t is out of range).
int InsertPoint(BezierPath* path, int segment, double t);

// Names of the presets: line, circle, s-curve, figure-eight.
const std::vector<std::string>& PathPresetNames();
// A preset by name; false if there is no such preset.
bool PathPreset(const std::string& name, BezierPath* path);

// Where the path is at one arc length.
struct PathSample {
  Eigen::Vector2d position = Eigen::Vector2d::Zero();
  Eigen::Vector2d tangent = Eigen::Vector2d::UnitY();  // unit, ground plane
  double heading = 0.0;  // yaw of the tangent: atan2(tangent.x, tangent.z), radians
};

// Arc-length table of a validated path. Immutable; Sample never allocates.
class ArcLengthPath {
 public:
  ArcLengthPath() = default;
  // Builds the table; returns false (and stays empty) when the path fails ValidatePath.
  bool Build(const BezierPath& path, std::string* why);
  double length() const { return length_; }
  bool closed() const { return closed_; }
  bool empty() const { return s_.empty(); }
  // The sample at arc length s: clamped to [0, length] on an open path, wrapped on a closed one.
  // Headings are continuous along the table (no jump of 2*pi within one lap).
  PathSample Sample(double s) const;
  // Curvature (rad/m, left turns positive) averaged over [s - h, s + h]: the heading's change
  // over that stretch divided by its length (h > 0; clamped at an open path's ends).
  double Curvature(double s, double h) const;
  // Arc length at each anchor (path.points order; a closed path's first is 0, and its lap ends
  // at length()).
  const std::vector<double>& anchor_arcs() const { return anchor_s_; }
  // Polyline of the path for drawing (the table's points).
  const std::vector<Eigen::Vector2d>& polyline() const { return points_; }

 private:
  std::vector<double> s_;                  // cumulative arc length at each table point
  std::vector<Eigen::Vector2d> points_;    // positions
  std::vector<Eigen::Vector2d> tangents_;  // unit tangents
  std::vector<double> headings_;           // unwrapped yaw
  std::vector<double> anchor_s_;           // arc length at each anchor
  double length_ = 0.0;
  bool closed_ = false;
};

// The path as a walker follows it: position and heading averaged over a Gaussian window of arc
// length (sigma metres), the way the clips' main path and heading are low-passed, so that a
// corner is turned over a couple of steps, cutting it a little, instead of in one. Open paths go
// on straight beyond their ends for the average, so the ends stay where they are. Built once on
// a 5 cm grid (one lap of a closed path); Sample interpolates and never allocates (a default
// sample before Build or for an empty arc).
class FollowedPath {
 public:
  void Build(const ArcLengthPath& arc, double sigma);
  PathSample Sample(double s) const;
  // The followed heading's rate of change along the arc (rad/m, left turns positive): times the
  // speed, the turn rate a walker on it has, the quantity the clips' turn rate is (the derivative
  // of their low-passed heading). Smooth through a corner. Never allocates.
  double Curvature(double s) const;
  // Metres the followed point moves per metre of the path (1 on a straight, under 1 where a
  // corner is cut): times the walking speed, the walker's speed over the ground, the quantity the
  // clips' speed is (the speed of their low-passed path). Never allocates.
  double SpeedFactor(double s) const;

 private:
  static constexpr double kStep = 0.05;
  double length_ = 0.0, step_ = 0.0, lap_turn_ = 0.0;
  bool closed_ = false;
  std::vector<Eigen::Vector2d> position_;
  std::vector<double> heading_, curvature_, speed_factor_;
  double Interpolated(const std::vector<double>& table, double s) const;
};

// Path files: JSON {"format": "stride-path", "version": 1, "closed": bool, "points": [{"anchor":
// [x, z], "in": [x, z], "out": [x, z], "corner": bool, "speed": m/s}, ...]} ("speed" optional:
// absent or 0, the walk's own). Errors name the file, the line and what was expected.
bool ParsePath(const std::string& text, const std::string& source, BezierPath* path,
               std::string* error);
bool LoadPath(const std::string& filename, BezierPath* path, std::string* error);
std::string PathToJson(const BezierPath& path);
// Atomic write (temporary file, then rename).
bool SavePath(const BezierPath& path, const std::string& filename, std::string* error);

}  // namespace stride

#endif  // STRIDE_ENGINE_BEZIER_PATH_H_

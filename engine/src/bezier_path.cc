#include "stride/engine/bezier_path.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>

#include "json_error.h"
#include "stride/engine/atomic_file.h"

namespace stride {

namespace {

using nlohmann::json;
constexpr double kPi = 3.14159265358979323846;

Eigen::Vector2d Bezier(const Eigen::Vector2d p[4], double t) {
  const double u = 1.0 - t;
  return u * u * u * p[0] + 3.0 * u * u * t * p[1] + 3.0 * u * t * t * p[2] + t * t * t * p[3];
}

bool Finite(const Eigen::Vector2d& v) { return std::isfinite(v.x()) && std::isfinite(v.y()); }

bool ReadPoint(const json& j, const std::string& where, Eigen::Vector2d* v, std::string* why) {
  if (!j.is_array() || j.size() != 2 || !j[0].is_number() || !j[1].is_number()) {
    *why = where + ": expected [x, z] (two numbers)";
    return false;
  }
  *v = Eigen::Vector2d(j[0].get<double>(), j[1].get<double>());
  return true;
}

// A smooth closed or open path from a parametric curve: n anchors, Hermite tangents as handles.
template <typename F, typename D>
BezierPath FromParametric(F f, D df, int n, double t0, double t1, bool closed) {
  BezierPath path;
  path.closed = closed;
  const int count = closed ? n : n + 1;
  const double dt = (t1 - t0) / n;
  for (int i = 0; i < count; ++i) {
    const double t = t0 + i * dt;
    PathPoint p;
    p.anchor = f(t);
    const Eigen::Vector2d d = df(t) * (dt / 3.0);
    p.handle_in = p.anchor - d;
    p.handle_out = p.anchor + d;
    path.points.push_back(p);
  }
  return path;
}

}  // namespace

int BezierPath::segments() const {
  const int n = static_cast<int>(points.size());
  if (n < 2) return 0;
  return closed ? n : n - 1;
}

void BezierPath::Segment(int i, Eigen::Vector2d p[4]) const {
  const int n = static_cast<int>(points.size());
  const PathPoint& a = points[i % n];
  const PathPoint& b = points[(i + 1) % n];
  p[0] = a.anchor;
  p[1] = a.handle_out;
  p[2] = b.handle_in;
  p[3] = b.anchor;
}

namespace {

Eigen::Vector2d CubicAt(const Eigen::Vector2d p[4], double t) {
  const double u = 1.0 - t;
  return u * u * u * p[0] + 3.0 * u * u * t * p[1] + 3.0 * u * t * t * p[2] + t * t * t * p[3];
}

}  // namespace

bool NearestOnPath(const BezierPath& path, const Eigen::Vector2d& x, int* segment, double* t,
                   double* distance) {
  const int n = path.segments();
  if (n <= 0) return false;
  double best = std::numeric_limits<double>::infinity();
  for (int i = 0; i < n; ++i) {
    Eigen::Vector2d p[4];
    path.Segment(i, p);
    constexpr int kSamples = 64;
    int k_best = -1;
    double d_best = std::numeric_limits<double>::infinity();
    for (int k = 0; k <= kSamples; ++k) {
      const double d = (CubicAt(p, double(k) / kSamples) - x).norm();
      if (d < d_best) {
        d_best = d;
        k_best = k;
      }
    }
    // Refined by halving the step around the best sample.
    double tt = double(k_best) / kSamples;
    for (double h = 0.5 / kSamples; h > 1e-7; h *= 0.5) {
      for (double c : {tt - h, tt + h}) {
        if (c < 0.0 || c > 1.0) continue;
        const double d = (CubicAt(p, c) - x).norm();
        if (d < d_best) {
          d_best = d;
          tt = c;
        }
      }
    }
    if (d_best < best) {
      best = d_best;
      *segment = i;
      *t = tt;
    }
  }
  *distance = best;
  return std::isfinite(best);
}

int InsertPoint(BezierPath* path, int segment, double t) {
  if (segment < 0 || segment >= path->segments() || !(t > 0.0 && t < 1.0)) return -1;
  Eigen::Vector2d p[4];
  path->Segment(segment, p);
  const auto lerp = [t](const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    return ((1.0 - t) * a + t * b).eval();
  };
  const Eigen::Vector2d q0 = lerp(p[0], p[1]), q1 = lerp(p[1], p[2]), q2 = lerp(p[2], p[3]);
  const Eigen::Vector2d r0 = lerp(q0, q1), r1 = lerp(q1, q2);
  const int n = static_cast<int>(path->points.size());
  path->points[segment].handle_out = q0;
  path->points[(segment + 1) % n].handle_in = q2;
  PathPoint inserted;
  inserted.anchor = lerp(r0, r1);
  inserted.handle_in = r0;
  inserted.handle_out = r1;
  // Between two anchors with their own speeds, the speed there (0, the walk's, otherwise).
  const double sa = path->points[segment].speed, sb = path->points[(segment + 1) % n].speed;
  if (sa > 0.0 && sb > 0.0) inserted.speed = (1.0 - t) * sa + t * sb;
  path->points.insert(path->points.begin() + segment + 1, inserted);
  return segment + 1;
}

bool ValidatePath(const BezierPath& path, std::string* why) {
  std::string dummy;
  if (why == nullptr) why = &dummy;
  if (path.points.size() < 2) {
    *why = "a path needs at least two points (it has " + std::to_string(path.points.size()) + ")";
    return false;
  }
  for (size_t i = 0; i < path.points.size(); ++i) {
    const PathPoint& p = path.points[i];
    for (const Eigen::Vector2d* v : {&p.anchor, &p.handle_in, &p.handle_out}) {
      if (!Finite(*v)) {
        *why = "point " + std::to_string(i) + " has a coordinate that is not a finite number";
        return false;
      }
      if (v->cwiseAbs().maxCoeff() > kMaxPathCoordinate) {
        *why = "point " + std::to_string(i) + " lies beyond " +
               std::to_string(static_cast<int>(kMaxPathCoordinate)) + " m of the origin";
        return false;
      }
    }
    if (!(p.speed >= 0.0 && p.speed <= kMaxPointSpeed)) {
      *why = "point " + std::to_string(i) + " has speed " + std::to_string(p.speed) +
             " m/s; expected 0 (the walk's) to " +
             std::to_string(static_cast<int>(kMaxPointSpeed)) + " m/s";
      return false;
    }
  }
  // Length by a coarse polyline (the arc-length table refines it).
  double length = 0.0;
  Eigen::Vector2d seg[4];
  for (int i = 0; i < path.segments(); ++i) {
    path.Segment(i, seg);
    Eigen::Vector2d prev = seg[0];
    for (int k = 1; k <= 16; ++k) {
      const Eigen::Vector2d q = Bezier(seg, k / 16.0);
      length += (q - prev).norm();
      prev = q;
    }
  }
  if (!(length >= kMinPathLength)) {
    *why = "the path is too short to walk (" + std::to_string(length) + " m; the least is " +
           std::to_string(kMinPathLength) + " m): are its points all at the same place?";
    return false;
  }
  return true;
}

void AutoHandles(BezierPath* path, int i) {
  const int n = static_cast<int>(path->points.size());
  if (n < 2 || i < 0 || i >= n) return;
  PathPoint& p = path->points[i];
  const bool has_prev = path->closed || i > 0;
  const bool has_next = path->closed || i + 1 < n;
  const Eigen::Vector2d prev = has_prev ? path->points[(i + n - 1) % n].anchor : p.anchor;
  const Eigen::Vector2d next = has_next ? path->points[(i + 1) % n].anchor : p.anchor;
  Eigen::Vector2d dir = next - prev;
  if (dir.norm() < 1e-12) dir = Eigen::Vector2d::UnitY();
  dir.normalize();
  const double in_len = (p.anchor - prev).norm() / 3.0;
  const double out_len = (next - p.anchor).norm() / 3.0;
  p.handle_in = p.anchor - dir * in_len;
  p.handle_out = p.anchor + dir * out_len;
  p.corner = false;
}

BezierPath SmoothPathThrough(const std::vector<Eigen::Vector2d>& anchors, bool closed) {
  BezierPath path;
  path.closed = closed;
  for (const Eigen::Vector2d& a : anchors) {
    PathPoint p;
    p.anchor = a;
    p.handle_in = p.handle_out = a;
    path.points.push_back(p);
  }
  for (int i = 0; i < static_cast<int>(anchors.size()); ++i) AutoHandles(&path, i);
  return path;
}

const std::vector<std::string>& PathPresetNames() {
  static const std::vector<std::string> names = {"line", "circle", "s-curve", "figure-eight"};
  return names;
}

bool PathPreset(const std::string& name, BezierPath* path) {
  if (name == "line") {
    // 10 m straight ahead along +z.
    *path = SmoothPathThrough({{0.0, 0.0}, {0.0, 10.0}}, false);
  } else if (name == "circle") {
    // Radius 3 m, counter-clockwise seen from above, starting at (3, 0) heading +z.
    // Eight arcs with the exact handle length of a circular arc (4/3 tan(theta/4) r).
    const double k = 4.0 / 3.0 * std::tan(2 * kPi / 8 / 4) / (2 * kPi / 8);
    *path = FromParametric(
        [](double t) { return Eigen::Vector2d(3 * std::cos(t), 3 * std::sin(t)); },
        [k](double t) { return Eigen::Vector2d(-9 * k * std::sin(t), 9 * k * std::cos(t)); }, 8,
        0.0, 2 * kPi, true);
  } else if (name == "s-curve") {
    // About 10 m: two bends of 1.2 m to either side over 9 m.
    *path = FromParametric(
        [](double t) { return Eigen::Vector2d(1.2 * std::sin(2 * kPi * t / 9.0), t); },
        [](double t) {
          return Eigen::Vector2d(1.2 * 2 * kPi / 9.0 * std::cos(2 * kPi * t / 9.0), 1.0);
        },
        6, 0.0, 9.0, false);
  } else if (name == "figure-eight") {
    // A lemniscate of Gerono, 8 m by 4 m.
    *path = FromParametric(
        [](double t) { return Eigen::Vector2d(4 * std::sin(t), 2 * std::sin(2 * t)); },
        [](double t) { return Eigen::Vector2d(4 * std::cos(t), 4 * std::cos(2 * t)); }, 12, 0.0,
        2 * kPi, true);
  } else {
    return false;
  }
  return true;
}

bool ArcLengthPath::Build(const BezierPath& path, std::string* why) {
  s_.clear();
  points_.clear();
  tangents_.clear();
  headings_.clear();
  anchor_s_.clear();
  length_ = 0.0;
  closed_ = path.closed;
  if (!ValidatePath(path, why)) return false;
  Eigen::Vector2d seg[4];
  std::vector<size_t> anchor_index;  // table point of each segment's first anchor
  for (int i = 0; i < path.segments(); ++i) {
    path.Segment(i, seg);
    anchor_index.push_back(points_.empty() ? 0 : points_.size() - 1);
    const double hull =
        (seg[1] - seg[0]).norm() + (seg[2] - seg[1]).norm() + (seg[3] - seg[2]).norm();
    const int steps = std::clamp(static_cast<int>(std::ceil(hull / 0.01)), 8, 4096);
    for (int k = (i == 0 ? 0 : 1); k <= steps; ++k) {
      const Eigen::Vector2d q = Bezier(seg, static_cast<double>(k) / steps);
      // Repeated points (coincident anchors or handles) add nothing.
      if (!points_.empty() && (q - points_.back()).norm() < 1e-9) continue;
      points_.push_back(q);
    }
  }
  if (closed_ && points_.size() > 1 && (points_.front() - points_.back()).norm() < 1e-9)
    points_.pop_back();
  if (closed_) points_.push_back(points_.front());
  const size_t n = points_.size();
  s_.resize(n);
  tangents_.resize(n);
  headings_.resize(n);
  s_[0] = 0.0;
  for (size_t i = 1; i < n; ++i) s_[i] = s_[i - 1] + (points_[i] - points_[i - 1]).norm();
  length_ = s_.back();
  for (size_t idx : anchor_index) anchor_s_.push_back(s_[std::min(idx, n - 1)]);
  if (!closed_) anchor_s_.push_back(length_);
  for (size_t i = 0; i < n; ++i) {
    const size_t a = i > 0 ? i - 1 : (closed_ ? n - 2 : 0);
    const size_t b = i + 1 < n ? i + 1 : (closed_ ? 1 : n - 1);
    Eigen::Vector2d t = points_[b] - points_[a];
    if (t.norm() < 1e-12) t = i > 0 ? tangents_[i - 1] : Eigen::Vector2d::UnitY();
    tangents_[i] = t.normalized();
    double h = std::atan2(tangents_[i].x(), tangents_[i].y());
    if (i > 0) h += 2 * kPi * std::round((headings_[i - 1] - h) / (2 * kPi));
    headings_[i] = h;
  }
  return true;
}

PathSample ArcLengthPath::Sample(double s) const {
  PathSample out;
  if (s_.empty()) return out;
  double turns = 0.0;
  if (closed_) {
    const double lap = std::floor(s / length_);
    turns = lap * (headings_.back() - headings_.front());
    s -= lap * length_;
  }
  if (!std::isfinite(s)) s = 0.0;
  s = std::clamp(s, 0.0, length_);
  const size_t i = static_cast<size_t>(
      std::clamp<std::ptrdiff_t>(std::upper_bound(s_.begin(), s_.end(), s) - s_.begin() - 1, 0,
                                 static_cast<std::ptrdiff_t>(s_.size()) - 2));
  const double span = s_[i + 1] - s_[i];
  const double a = span > 0 ? std::clamp((s - s_[i]) / span, 0.0, 1.0) : 0.0;
  out.position = (1 - a) * points_[i] + a * points_[i + 1];
  Eigen::Vector2d t = (1 - a) * tangents_[i] + a * tangents_[i + 1];
  out.tangent = t.norm() > 1e-12 ? Eigen::Vector2d(t.normalized()) : tangents_[i];
  out.heading = (1 - a) * headings_[i] + a * headings_[i + 1] + turns;
  return out;
}

double ArcLengthPath::Curvature(double s, double h) const {
  if (s_.empty() || !(h > 0.0) || !std::isfinite(s)) return 0.0;
  double a = s - h, b = s + h;
  if (!closed_) {
    a = std::clamp(a, 0.0, length_);
    b = std::clamp(b, 0.0, length_);
  }
  if (b - a < 1e-9) return 0.0;
  return (Sample(b).heading - Sample(a).heading) / (b - a);
}

void FollowedPath::Build(const ArcLengthPath& arc, double sigma) {
  position_.clear();
  heading_.clear();
  curvature_.clear();
  speed_factor_.clear();
  length_ = arc.length();
  closed_ = arc.closed();
  lap_turn_ = closed_ ? arc.Sample(length_).heading - arc.Sample(0.0).heading : 0.0;
  if (arc.empty() || !(length_ > 0.0)) return;
  const int n = std::max(2, static_cast<int>(std::ceil(length_ / kStep)) + 1);
  step_ = length_ / (n - 1);
  const int half = sigma > 0.0 ? static_cast<int>(std::ceil(3.0 * sigma / step_)) : 0;
  std::vector<double> g(2 * half + 1);
  double gsum = 0.0;
  for (int j = -half; j <= half; ++j) {
    const double x = j * step_;
    g[j + half] = half > 0 ? std::exp(-0.5 * x * x / (sigma * sigma)) : 1.0;
    gsum += g[j + half];
  }
  // The path sampled once at every step of the window's reach (each arc-length look-up is a
  // search: doing it per window tap made a 7 km path take seconds, found by the path fuzzer),
  // then averaged. Open paths go on straight beyond their ends, so that the ends stay.
  const int m = n + 2 * half;
  std::vector<Eigen::Vector2d> pos(m);
  std::vector<double> head(m);
  for (int k = 0; k < m; ++k) {
    const double at = (k - half) * step_;
    PathSample p = arc.Sample(at);
    if (!closed_ && (at < 0.0 || at > length_))
      p.position += (at < 0.0 ? at : at - length_) * p.tangent;
    pos[k] = p.position;
    head[k] = p.heading;
  }
  for (double& w : g) w /= gsum;
  position_.assign(n, Eigen::Vector2d::Zero());
  heading_.assign(n, 0.0);
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j <= 2 * half; ++j) {
      position_[i] += g[j] * pos[i + j];
      heading_[i] += g[j] * head[i + j];
    }
  }
  // Central differences of the heading on the grid (a closed path's wrap round its seam with the
  // lap's turn; an open one's ends one-sided).
  auto heading_at = [this, n](int j) {
    if (closed_) {
      if (j < 0) return heading_[j + n - 1] - lap_turn_;
      if (j > n - 1) return heading_[j - (n - 1)] + lap_turn_;
    }
    return heading_[std::clamp(j, 0, n - 1)];
  };
  // The same for the position (a closed path's grid point n - 1 is its first again).
  auto position_at = [this, n](int j) {
    if (closed_) return position_[(j % (n - 1) + (n - 1)) % (n - 1)];
    return position_[std::clamp(j, 0, n - 1)];
  };
  curvature_.assign(n, 0.0);
  speed_factor_.assign(n, 1.0);
  for (int i = 0; i < n; ++i) {
    const int lo = closed_ ? i - 1 : std::max(i - 1, 0);
    const int hi = closed_ ? i + 1 : std::min(i + 1, n - 1);
    curvature_[i] = (heading_at(hi) - heading_at(lo)) / ((hi - lo) * step_);
    speed_factor_[i] = (position_at(hi) - position_at(lo)).norm() / ((hi - lo) * step_);
  }
}

double FollowedPath::Interpolated(const std::vector<double>& table, double s) const {
  if (closed_) s -= std::floor(s / length_) * length_;
  const double f = std::clamp(s, 0.0, length_) / step_;
  const int i = std::clamp(static_cast<int>(f), 0, static_cast<int>(table.size()) - 2);
  const double a = std::clamp(f - i, 0.0, 1.0);
  return (1 - a) * table[i] + a * table[i + 1];
}

double FollowedPath::Curvature(double s) const {
  if (curvature_.size() < 2 || !std::isfinite(s)) return 0.0;
  return Interpolated(curvature_, s);
}

double FollowedPath::SpeedFactor(double s) const {
  if (speed_factor_.size() < 2 || !std::isfinite(s)) return 1.0;
  return Interpolated(speed_factor_, s);
}

PathSample FollowedPath::Sample(double s) const {
  if (position_.empty()) return PathSample();
  double turns = 0.0;
  if (closed_) {
    const double lap = std::floor(s / length_);
    turns = lap * lap_turn_;
    s -= lap * length_;
  }
  if (!std::isfinite(s)) s = 0.0;
  const double f = std::clamp(s, 0.0, length_) / step_;
  const int i = std::clamp(static_cast<int>(f), 0, static_cast<int>(position_.size()) - 2);
  const double a = std::clamp(f - i, 0.0, 1.0);
  PathSample out;
  out.position = (1 - a) * position_[i] + a * position_[i + 1];
  out.heading = (1 - a) * heading_[i] + a * heading_[i + 1] + turns;
  out.tangent = Eigen::Vector2d(std::sin(out.heading), std::cos(out.heading));
  return out;
}

bool ParsePath(const std::string& text, const std::string& source, BezierPath* path,
               std::string* error) {
  json j;
  try {
    j = json::parse(text);
  } catch (const json::exception& e) {
    *error = internal::JsonError(source, text, e);
    return false;
  }
  auto fail = [&](const std::string& what) {
    *error = source + ": " + what;
    return false;
  };
  if (!j.is_object()) return fail("expected a JSON object with \"format\": \"stride-path\"");
  if (!j.contains("format") || j["format"] != "stride-path")
    return fail("expected \"format\": \"stride-path\"");
  if (!j.contains("version") || !j["version"].is_number_integer())
    return fail("expected an integer \"version\"");
  if (j["version"].get<long long>() != kPathFileVersion)
    return fail("path file version " + j["version"].dump() + " is not supported (this is " +
                std::to_string(kPathFileVersion) + ")");
  BezierPath p;
  if (j.contains("closed")) {
    if (!j["closed"].is_boolean()) return fail("\"closed\": expected true or false");
    p.closed = j["closed"].get<bool>();
  }
  if (!j.contains("points") || !j["points"].is_array())
    return fail("expected \"points\": an array of {\"anchor\": [x, z], ...}");
  if (j["points"].size() > 100000) return fail("too many points (more than 100000)");
  std::string why;
  for (size_t i = 0; i < j["points"].size(); ++i) {
    const json& q = j["points"][i];
    const std::string where = "points[" + std::to_string(i) + "]";
    if (!q.is_object() || !q.contains("anchor")) return fail(where + ": expected an \"anchor\"");
    PathPoint pt;
    if (!ReadPoint(q["anchor"], where + ".anchor", &pt.anchor, &why)) return fail(why);
    pt.handle_in = pt.handle_out = pt.anchor;
    if (q.contains("in") && !ReadPoint(q["in"], where + ".in", &pt.handle_in, &why))
      return fail(why);
    if (q.contains("out") && !ReadPoint(q["out"], where + ".out", &pt.handle_out, &why))
      return fail(why);
    if (q.contains("corner")) {
      if (!q["corner"].is_boolean()) return fail(where + ".corner: expected true or false");
      pt.corner = q["corner"].get<bool>();
    }
    if (q.contains("speed")) {
      const json& v = q["speed"];
      if (!v.is_number() || !(v.get<double>() >= 0.0 && v.get<double>() <= kMaxPointSpeed))
        return fail(where + ".speed: expected a walking speed in m/s from 0 (the walk's) to " +
                    std::to_string(static_cast<int>(kMaxPointSpeed)) + ", got " + v.dump());
      pt.speed = v.get<double>();
    }
    p.points.push_back(pt);
  }
  // Points given without handles get smooth ones.
  for (size_t i = 0; i < p.points.size(); ++i) {
    const json& q = j["points"][i];
    if (!q.contains("in") && !q.contains("out")) AutoHandles(&p, static_cast<int>(i));
  }
  *path = std::move(p);
  return true;
}

bool LoadPath(const std::string& filename, BezierPath* path, std::string* error) {
  std::string text;
  if (!ReadFile(filename, &text, error)) return false;
  return ParsePath(text, filename, path, error);
}

std::string PathToJson(const BezierPath& path) {
  json points = json::array();
  for (const PathPoint& p : path.points) {
    json q = {{"anchor", {p.anchor.x(), p.anchor.y()}},
              {"in", {p.handle_in.x(), p.handle_in.y()}},
              {"out", {p.handle_out.x(), p.handle_out.y()}},
              {"corner", p.corner}};
    if (p.speed > 0.0) q["speed"] = p.speed;  // the walk's own speed is not written
    points.push_back(q);
  }
  json j = {{"format", "stride-path"},
            {"version", kPathFileVersion},
            {"closed", path.closed},
            {"points", points}};
  return j.dump(1) + "\n";
}

bool SavePath(const BezierPath& path, const std::string& filename, std::string* error) {
  return WriteFileAtomic(filename, PathToJson(path), error);
}

}  // namespace stride

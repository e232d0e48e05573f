#include "stride/ident/gait_report.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "stride/engine/bezier_path.h"
#include "stride/engine/synthesizer.h"

namespace stride {

namespace {

constexpr double kFps = 30.0;

// Steady part of a walk sampled at kFps (the blends at both ends left out).
std::vector<Pose> SteadyFrames(const Walk& w, bool locked) {
  std::vector<Pose> frames;
  double start = 0.0, end = w.duration;
  for (const WalkKey& k : w.keys) {
    if (k.walk_weight >= 0.999) {
      start = k.time;
      break;
    }
  }
  for (auto it = w.keys.rbegin(); it != w.keys.rend(); ++it) {
    if (it->walk_weight >= 0.999) {
      end = it->time;
      break;
    }
  }
  Pose p;
  for (double t = start; t <= end; t += 1.0 / kFps) {
    locked ? w.Sample(t, &p) : w.SampleUnlocked(t, &p);
    frames.push_back(p);
  }
  return frames;
}

struct ClipMeasure {
  std::string name;
  GaitMeasures g;
};

}  // namespace

bool GaitRealism(const WalkModel& model, const std::vector<Clip>& clips, double long_walk_s,
                 RealismReport* report, std::string* error) {
  if (clips.empty()) {
    *error = "no mocap clips to compare with";
    return false;
  }
  RealismReport r;
  std::vector<ClipMeasure> measured;
  for (const Clip& c : clips) {
    ClipMeasure m;
    m.name = c.name;
    m.g = MeasureGait(c.skeleton, c.frames, 1.0 / c.frame_time, model.toe_floor_height);
    r.mocap_skating.left += m.g.skating.left / clips.size();
    r.mocap_skating.right += m.g.skating.right / clips.size();
    r.mocap_skating.mean += m.g.skating.mean / clips.size();
    measured.push_back(m);
  }
  const double lo = model.cadence.min_speed, hi = model.cadence.max_speed;
  const double speeds[3] = {lo + 0.15 * (hi - lo), 0.5 * (lo + hi), hi - 0.15 * (hi - lo)};
  for (const char* path_name : {"line", "circle"}) {
    for (double v : speeds) {
      RealismCase rc;
      rc.path = path_name;
      rc.speed = v;
      rc.expected_stride_hz = model.cadence.StrideFrequency(v);
      BezierPath path;
      SynthOptions o;
      o.speed = v;
      if (rc.path == "line") {
        path = SmoothPathThrough({Eigen::Vector2d(0, 0), Eigen::Vector2d(0, 40)}, false);
      } else {
        PathPreset("circle", &path);
        o.duration = 60.0;
      }
      Walk w;
      if (!SynthesizeWalk(model, path, o, &w, error)) return false;
      rc.locked = MeasureGait(w.skeleton, SteadyFrames(w, true), kFps, w.toe_floor);
      rc.unlocked = MeasureGait(w.skeleton, SteadyFrames(w, false), kFps, w.toe_floor);
      // Mocap at a similar speed: clips within 0.2 m/s, at least the three nearest.
      std::vector<const ClipMeasure*> near;
      for (const ClipMeasure& m : measured)
        if (std::abs(m.g.speed - v) <= 0.2) near.push_back(&m);
      if (near.size() < 3) {
        near.clear();
        std::vector<const ClipMeasure*> all;
        for (const ClipMeasure& m : measured) all.push_back(&m);
        std::sort(all.begin(), all.end(), [&](auto* a, auto* b) {
          return std::abs(a->g.speed - v) < std::abs(b->g.speed - v);
        });
        all.resize(std::min<size_t>(3, all.size()));
        near = all;
      }
      for (const ClipMeasure* m : near) {
        const double k = 1.0 / near.size();
        rc.mocap_clips.push_back(m->name);
        rc.mocap.stride_hz += k * m->g.stride_hz;
        for (size_t i = 0; i < rc.mocap.range_deg.size(); ++i)
          rc.mocap.range_deg[i] += k * m->g.range_deg[i];
        rc.mocap.left_right_phase += k * m->g.left_right_phase;
        rc.mocap.skating.mean += k * m->g.skating.mean;
        rc.mocap.penetration_cm = std::max(rc.mocap.penetration_cm, m->g.penetration_cm);
        rc.mocap.speed += k * m->g.speed;
      }
      r.cases.push_back(rc);
    }
  }
  if (long_walk_s > 0) {
    BezierPath circle;
    PathPreset("circle", &circle);
    SynthOptions o;
    o.speed = 0.5 * (lo + hi);
    o.duration = long_walk_s;
    Walk w;
    if (!SynthesizeWalk(model, circle, o, &w, error)) return false;
    std::vector<Pose> keys;
    for (const WalkKey& k : w.keys) {
      if (k.walk_weight >= 0.999) keys.push_back(k.pose);
    }
    r.hour_seconds = long_walk_s;
    r.hour_drift = AmplitudeDrift(keys, 1.0 / w.step_seconds, 60.0, &r.hour_worst);
  }
  *report = std::move(r);
  return true;
}

std::vector<std::string> RealismReport::Failures() const {
  std::vector<std::string> f;
  char buf[256];
  for (const RealismCase& c : cases) {
    char at[64];
    std::snprintf(at, sizeof at, " at %.2f m/s: ", c.speed);
    const std::string where = c.path + at;
    const double cad = std::abs(c.locked.stride_hz / c.expected_stride_hz - 1.0);
    if (!(cad <= 0.10)) {
      std::snprintf(buf, sizeof buf, "cadence %.3f Hz is %.0f%% off the clips' %.3f Hz",
                    c.locked.stride_hz, 100 * cad, c.expected_stride_hz);
      f.push_back(where + buf);
    }
    for (size_t i = 0; i < c.locked.range_deg.size(); ++i) {
      const double ratio = c.locked.range_deg[i] / c.mocap.range_deg[i];
      if (!(ratio >= 0.75 && ratio <= 1.25)) {
        std::snprintf(buf, sizeof buf, "%s range %.1f deg vs mocap %.1f deg (%+.0f%%)",
                      kRangeNames[i], c.locked.range_deg[i], c.mocap.range_deg[i],
                      100 * (ratio - 1));
        f.push_back(where + buf);
      }
    }
    if (!(std::abs(c.locked.left_right_phase - 0.5) <= 0.05)) {
      std::snprintf(buf, sizeof buf, "left/right phase %.3f (0.5 +- 0.05)",
                    c.locked.left_right_phase);
      f.push_back(where + buf);
    }
    if (!(c.locked.skating.mean <= mocap_skating.mean)) {
      std::snprintf(buf, sizeof buf, "foot skating %.1f cm/s is worse than the mocap's %.1f",
                    c.locked.skating.mean, mocap_skating.mean);
      f.push_back(where + buf);
    }
    if (!(c.locked.penetration_cm <= 1.0)) {
      std::snprintf(buf, sizeof buf, "a foot goes %.1f cm below the ground",
                    c.locked.penetration_cm);
      f.push_back(where + buf);
    }
  }
  if (hour_drift >= 0 && !(hour_drift <= 0.10)) {
    std::snprintf(buf, sizeof buf, "amplitude drift over %.0f s: %.1f%% (%s)", hour_seconds,
                  100 * hour_drift, hour_worst.c_str());
    f.push_back(buf);
  }
  return f;
}

void RealismReport::Print(std::ostream& out) const {
  char line[512];
  out << "Gait realism: synthesized walk (foot locking on / off) beside the mocap at a similar "
         "speed\n";
  std::snprintf(line, sizeof line,
                "%-7s %5s | %-17s | %-23s %-23s %-23s %-23s %-23s | %-11s | %-16s | %s\n", "path",
                "m/s", "stride Hz (clips)", "hip flex deg", "knee flex", "ankle flex",
                "shoulder swing", "elbow flex", "L/R phase", "skating cm/s", "below ground cm");
  out << line;
  for (const RealismCase& c : cases) {
    std::string ranges;
    for (size_t i = 0; i < c.locked.range_deg.size(); ++i) {
      char r[64];
      std::snprintf(r, sizeof r, "%5.1f/%5.1f (mo %5.1f)  ", c.locked.range_deg[i],
                    c.unlocked.range_deg[i], c.mocap.range_deg[i]);
      ranges += r;
    }
    std::snprintf(
        line, sizeof line,
        "%-7s %5.2f | %5.3f (%5.3f)     | %s| %4.2f (mo %4.2f) | %4.1f/%4.1f (mo %4.1f) | "
        "%3.1f/%3.1f (mo %3.1f)\n",
        c.path.c_str(), c.speed, c.locked.stride_hz, c.expected_stride_hz, ranges.c_str(),
        c.locked.left_right_phase, c.mocap.left_right_phase, c.locked.skating.mean,
        c.unlocked.skating.mean, c.mocap.skating.mean, c.locked.penetration_cm,
        c.unlocked.penetration_cm, c.mocap.penetration_cm);
    out << line;
  }
  std::snprintf(line, sizeof line,
                "mocap foot skating, all clips: %.1f cm/s (left %.1f, right %.1f)\n",
                mocap_skating.mean, mocap_skating.left, mocap_skating.right);
  out << line;
  if (hour_drift >= 0) {
    std::snprintf(line, sizeof line,
                  "amplitude drift over %.0f s on the circle: %.1f%% at most (%s), bound 10%%\n",
                  hour_seconds, 100 * hour_drift, hour_worst.c_str());
    out << line;
  }
  const std::vector<std::string> f = Failures();
  if (f.empty()) {
    out << "all bounds of DESIGN.md section 4 hold\n";
  } else {
    out << f.size() << " bound(s) missed:\n";
    for (const std::string& s : f) out << "  " << s << "\n";
  }
}

}  // namespace stride

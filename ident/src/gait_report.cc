#include "stride/ident/gait_report.h"

#include <algorithm>
#include <array>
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
  // The clips' spread of support, stance, heel heights and step width.
  {
    SupportSpread& sp = r.mocap_support;
    auto fields = [](SupportMeasures& x) {
      return std::array<double*, 7>{&x.stance_left,    &x.stance_right,      &x.flight,
                                    &x.double_support, &x.heel_peak_left_cm, &x.heel_peak_right_cm,
                                    &x.step_width_cm};
    };
    const auto lo = fields(sp.min), hi = fields(sp.max), mean = fields(sp.mean);
    for (size_t k = 0; k < lo.size(); ++k) {
      *lo[k] = 1e300;
      *hi[k] = -1e300;
    }
    for (ClipMeasure& m : measured) {
      const auto v = fields(m.g.support);
      for (size_t k = 0; k < v.size(); ++k) {
        *lo[k] = std::min(*lo[k], *v[k]);
        *hi[k] = std::max(*hi[k], *v[k]);
        *mean[k] += *v[k] / measured.size();
      }
      sp.published_skating += m.g.published_skating / measured.size();
    }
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
        rc.mocap.published_skating += k * m->g.published_skating;
        rc.mocap.support.stance_left += k * m->g.support.stance_left;
        rc.mocap.support.stance_right += k * m->g.support.stance_right;
        rc.mocap.support.flight += k * m->g.support.flight;
        rc.mocap.support.double_support += k * m->g.support.double_support;
        rc.mocap.support.heel_peak_left_cm += k * m->g.support.heel_peak_left_cm;
        rc.mocap.support.heel_peak_right_cm += k * m->g.support.heel_peak_right_cm;
        rc.mocap.support.step_width_cm += k * m->g.support.step_width_cm;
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
    // Support: always a foot down, each foot's stance within the clips' range and the feet alike,
    // heel heights within the clips' spread (DESIGN.md section 4; issue 8).
    const SupportMeasures& su = c.locked.support;
    const SupportSpread& ms = mocap_support;
    // No more flight than the clips' most (the detector's own noise: they always have a foot down).
    if (!(su.flight <= std::max(ms.max.flight, 0.01))) {
      std::snprintf(buf, sizeof buf,
                    "no foot supports %.0f%% of the time (flight; clips %.0f-%.0f%%)",
                    100 * su.flight, 100 * ms.min.flight, 100 * ms.max.flight);
      f.push_back(where + buf);
    }
    const double stance_lo = std::min(ms.min.stance_left, ms.min.stance_right);
    const double stance_hi = std::max(ms.max.stance_left, ms.max.stance_right);
    for (double st : {su.stance_left, su.stance_right}) {
      if (!(st >= stance_lo && st <= stance_hi)) {
        std::snprintf(buf, sizeof buf, "a foot supports %.0f%% of the time (clips %.0f-%.0f%%)",
                      100 * st, 100 * stance_lo, 100 * stance_hi);
        f.push_back(where + buf);
      }
    }
    if (!(std::abs(su.stance_left - su.stance_right) <= 0.10)) {
      std::snprintf(buf, sizeof buf, "stance left %.0f%% vs right %.0f%% (within 10 points)",
                    100 * su.stance_left, 100 * su.stance_right);
      f.push_back(where + buf);
    }
    const double heel_lo = std::min(ms.min.heel_peak_left_cm, ms.min.heel_peak_right_cm);
    const double heel_hi = std::max(ms.max.heel_peak_left_cm, ms.max.heel_peak_right_cm);
    for (double h : {su.heel_peak_left_cm, su.heel_peak_right_cm}) {
      if (!(h >= heel_lo && h <= heel_hi)) {
        std::snprintf(buf, sizeof buf, "peak heel height %.1f cm (clips %.1f-%.1f cm)", h, heel_lo,
                      heel_hi);
        f.push_back(where + buf);
      }
    }
    if (!(c.locked.published_skating <= ms.published_skating)) {
      std::snprintf(buf, sizeof buf,
                    "foot skating (Ling et al. 2020) %.4f cm/frame is worse than the clips' %.4f",
                    c.locked.published_skating, ms.published_skating);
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
  // Support, feet and skating as published.
  out << "\nSupport and feet (locked; mocap at a similar speed in brackets): stance share "
         "left/right,"
         " flight, double support, peak heel height cm left/right, step width cm, foot skating "
         "(Ling et al. 2020) cm/frame\n";
  for (const RealismCase& c : cases) {
    const SupportMeasures& a = c.locked.support;
    const SupportMeasures& b = c.mocap.support;
    std::snprintf(
        line, sizeof line,
        "%-7s %5.2f | stance %2.0f/%2.0f%% (%2.0f/%2.0f) | flight %2.0f%% (%2.0f) | double "
        "%2.0f%% (%2.0f) | heel %4.1f/%4.1f (%4.1f/%4.1f) | width %4.1f (%4.1f) | "
        "skating %.3f (%.3f)\n",
        c.path.c_str(), c.speed, 100 * a.stance_left, 100 * a.stance_right, 100 * b.stance_left,
        100 * b.stance_right, 100 * a.flight, 100 * b.flight, 100 * a.double_support,
        100 * b.double_support, a.heel_peak_left_cm, a.heel_peak_right_cm, b.heel_peak_left_cm,
        b.heel_peak_right_cm, a.step_width_cm, b.step_width_cm, c.locked.published_skating,
        c.mocap.published_skating);
    out << line;
  }
  const SupportSpread& ms = mocap_support;
  std::snprintf(
      line, sizeof line,
      "clips' spread: stance %.0f-%.0f%%, flight %.0f-%.0f%%, double support %.0f-%.0f%%, "
      "heel %.1f-%.1f cm, step width %.1f-%.1f cm, skating (Ling et al.) %.3f cm/frame\n",
      100 * std::min(ms.min.stance_left, ms.min.stance_right),
      100 * std::max(ms.max.stance_left, ms.max.stance_right), 100 * ms.min.flight,
      100 * ms.max.flight, 100 * ms.min.double_support, 100 * ms.max.double_support,
      std::min(ms.min.heel_peak_left_cm, ms.min.heel_peak_right_cm),
      std::max(ms.max.heel_peak_left_cm, ms.max.heel_peak_right_cm), ms.min.step_width_cm,
      ms.max.step_width_cm, ms.published_skating);
  out << line;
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

#include "stride/engine/gait_metrics.h"

#include <algorithm>
#include <cmath>

#include "stride/engine/exp_map.h"

namespace stride {

namespace {

constexpr double kRadToDeg = 57.29577951308232;
constexpr int kToes[2] = {kLeftToeJoint, kRightToeJoint};

// Angle between two vectors, degrees.
double Between(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return kRadToDeg * std::atan2(a.cross(b).norm(), a.dot(b));
}

// Forward swing of a bone vector in the pelvis' heading frame (sagittal plane), degrees.
double Swing(const Eigen::Vector3d& v, const Eigen::Quaterniond& pelvis) {
  const Eigen::Vector3d fwd3 = pelvis * Eigen::Vector3d::UnitZ();
  const double yaw = std::atan2(fwd3.x(), fwd3.z());
  const Eigen::Vector3d h = QuatFromYaw(-yaw) * v;  // into the heading frame
  return kRadToDeg * std::atan2(h.z(), -h.y());
}

// Lag (in samples, 0..period-1) maximising the correlation of a(t) and b(t + lag).
double BestLag(const std::vector<double>& a, const std::vector<double>& b, int lo, int hi) {
  const int n = static_cast<int>(a.size());
  std::vector<double> corr;
  for (int lag = lo; lag <= hi; ++lag) {
    double s = 0.0;
    int count = 0;
    for (int t = 0; t + lag < n; ++t) {
      s += a[t] * b[t + lag];
      ++count;
    }
    if (count < n / 3) break;
    corr.push_back(s / count);
  }
  if (corr.empty()) return lo;
  const double top = *std::max_element(corr.begin(), corr.end());
  // The first local maximum within 90 % of the highest (not a multiple of the period).
  for (size_t i = 0; i < corr.size(); ++i) {
    const bool peak =
        (i == 0 || corr[i] >= corr[i - 1]) && (i + 1 == corr.size() || corr[i] >= corr[i + 1]);
    if (peak && corr[i] >= 0.9 * top) {
      // Parabolic refinement around the peak.
      if (i > 0 && i + 1 < corr.size()) {
        const double den = corr[i - 1] - 2 * corr[i] + corr[i + 1];
        if (std::abs(den) > 1e-300) return lo + i + 0.5 * (corr[i - 1] - corr[i + 1]) / den;
      }
      return lo + static_cast<double>(i);
    }
  }
  return lo;
}

std::vector<double> Centered(std::vector<double> v) {
  double m = 0.0;
  for (double x : v) m += x / v.size();
  for (double& x : v) x -= m;
  return v;
}

}  // namespace

double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  const size_t k = std::min(v.size() - 1, static_cast<size_t>(q * v.size()));
  std::nth_element(v.begin(), v.begin() + k, v.end());
  return v[k];
}

FootSkating MeasureFootSkating(const Skeleton& skeleton, const std::vector<Pose>& frames,
                               double fs) {
  const double leg = LegLength(skeleton);
  const double scale = leg > 1e-6 ? kReferenceLegLength / leg : 1.0;
  std::array<std::vector<Eigen::Vector3d>, 2> toe;
  WorldPose world;
  for (const Pose& p : frames) {
    ForwardKinematics(skeleton, p, &world);
    for (int f = 0; f < 2; ++f) toe[f].push_back(world.position[kToes[f]] * scale);
  }
  return MeasureToeSkating(toe, fs);
}

FootSkating MeasureToeSkating(const std::array<std::vector<Eigen::Vector3d>, 2>& toe, double fs) {
  FootSkating out;
  const int n = static_cast<int>(std::min(toe[0].size(), toe[1].size()));
  if (n < 3 || !(fs > 0)) return out;
  double per_foot[2] = {0.0, 0.0};
  for (int f = 0; f < 2; ++f) {
    std::vector<double> h(n);
    for (int i = 0; i < n; ++i) h[i] = toe[f][i].y();
    const double floor = Percentile(h, 0.05);
    double sum = 0.0;
    int count = 0;
    for (int i = 1; i + 1 < n; ++i) {
      if (h[i] > floor + kContactHeight) continue;
      const Eigen::Vector3d d = (toe[f][i + 1] - toe[f][i - 1]) * (fs / 2.0);
      sum += std::hypot(d.x(), d.z());
      ++count;
    }
    per_foot[f] = count > 0 ? 100.0 * sum / count : 0.0;
  }
  out.left = per_foot[0];
  out.right = per_foot[1];
  out.mean = 0.5 * (out.left + out.right);
  return out;
}

namespace {

// World positions of the toes and ankles (left toe, right toe, left ankle, right ankle) of every
// frame, with the skeleton scaled to the reference leg length.
std::array<std::vector<Eigen::Vector3d>, 4> FootJoints(const Skeleton& skeleton,
                                                       const std::vector<Pose>& frames) {
  const double leg = LegLength(skeleton);
  const double scale = leg > 1e-6 ? kReferenceLegLength / leg : 1.0;
  std::array<std::vector<Eigen::Vector3d>, 4> out;
  WorldPose world;
  for (const Pose& p : frames) {
    ForwardKinematics(skeleton, p, &world);
    for (int f = 0; f < 2; ++f) {
      out[f].push_back(world.position[kToes[f]] * scale);
      out[2 + f].push_back(world.position[kToes[f] - 1] * scale);
    }
  }
  return out;
}

}  // namespace

SupportMeasures MeasureSupport(const Skeleton& skeleton, const std::vector<Pose>& frames,
                               double fs) {
  SupportMeasures out;
  const int n = static_cast<int>(frames.size());
  if (n < 3 || !(fs > 0)) return out;
  const auto joints = FootJoints(skeleton, frames);
  const int half = std::max(1, static_cast<int>(std::lround(kSupportWindow * fs)));
  // Per joint and frame: near its local floor and slow.
  std::array<std::vector<char>, 4> low;
  for (int j = 0; j < 4; ++j) {
    low[j].assign(n, 0);
    for (int i = 0; i < n; ++i) {
      double floor = 1e300;
      for (int k = std::max(0, i - half); k <= std::min(n - 1, i + half); ++k)
        floor = std::min(floor, joints[j][k].y());
      const int a = std::max(0, i - 1), b = std::min(n - 1, i + 1);
      const Eigen::Vector3d d = (joints[j][b] - joints[j][a]) * (fs / std::max(1, b - a));
      low[j][i] =
          joints[j][i].y() < floor + kSupportHeight && std::hypot(d.x(), d.z()) < kSupportSpeed;
    }
  }
  double width_sum = 0.0;
  int width_count = 0;
  int stance[2] = {0, 0}, flight = 0, both = 0;
  for (int i = 0; i < n; ++i) {
    const bool l = low[0][i] || low[2][i], r = low[1][i] || low[3][i];
    stance[0] += l;
    stance[1] += r;
    flight += !l && !r;
    both += l && r;
    if (l && r) {
      // Lateral distance of the ankles, across the direction the pelvis travels.
      const Eigen::Vector3d d = joints[3][i] - joints[2][i];
      const int a = std::max(0, i - half), b = std::min(n - 1, i + half);
      Eigen::Vector3d fwd = frames[b].root - frames[a].root;
      fwd.y() = 0.0;
      if (fwd.norm() > 1e-6) {
        fwd.normalize();
        width_sum += std::abs(d.x() * fwd.z() - d.z() * fwd.x());
        ++width_count;
      }
    }
  }
  out.stance_left = static_cast<double>(stance[0]) / n;
  out.stance_right = static_cast<double>(stance[1]) / n;
  out.flight = static_cast<double>(flight) / n;
  out.double_support = static_cast<double>(both) / n;
  out.step_width_cm = width_count > 0 ? 100.0 * width_sum / width_count : 0.0;
  // Heel (ankle) peaks: the highest point of each swing, between two supports of that foot.
  for (int f = 0; f < 2; ++f) {
    const std::vector<Eigen::Vector3d>& ankle = joints[2 + f];
    std::vector<double> h(n);
    for (int i = 0; i < n; ++i) h[i] = ankle[i].y();
    const double floor = Percentile(h, 0.05);
    double sum = 0.0, peak = -1.0;
    int count = 0;
    bool seen_support = false;
    for (int i = 0; i < n; ++i) {
      const bool sup = low[f][i] || low[2 + f][i];
      if (sup) {
        if (seen_support && peak >= 0.0) {
          sum += peak;
          ++count;
        }
        seen_support = true;
        peak = -1.0;
      } else if (seen_support) {
        peak = std::max(peak, h[i] - floor);
      }
    }
    (f == 0 ? out.heel_peak_left_cm : out.heel_peak_right_cm) =
        count > 0 ? 100.0 * sum / count : 0.0;
  }
  return out;
}

double PublishedFootSkating(const Skeleton& skeleton, const std::vector<Pose>& frames, double fs) {
  constexpr double kH = 0.033, kRate = 30.0;
  const int n = static_cast<int>(frames.size());
  if (n < 2 || !(fs > 0)) return 0.0;
  const auto joints = FootJoints(skeleton, frames);
  const double step = fs / kRate;  // native frames per 30 Hz frame
  double sum = 0.0;
  int count = 0;
  for (int j = 0; j < 4; ++j) {
    auto at = [&](double pos) {
      const int i = std::min(n - 2, static_cast<int>(pos));
      const double a = std::clamp(pos - i, 0.0, 1.0);
      return Eigen::Vector3d((1 - a) * joints[j][i] + a * joints[j][i + 1]);
    };
    for (double pos = step; pos <= n - 1; pos += step) {
      const Eigen::Vector3d p = at(pos), q = at(pos - step);
      const double height = p.y();  // above the floor, y = 0
      const double d = 100.0 * std::hypot(p.x() - q.x(), p.z() - q.z());
      sum += height < kH ? d * (2.0 - std::pow(2.0, std::max(0.0, height) / kH)) : 0.0;
      ++count;
    }
  }
  return count > 0 ? sum / count : 0.0;
}

GaitMeasures MeasureGait(const Skeleton& skeleton, const std::vector<Pose>& frames, double fs,
                         double toe_floor) {
  GaitMeasures g;
  const int n = static_cast<int>(frames.size());
  if (n < 8 || !(fs > 0)) return g;
  // Joints: hips 1/5, knees 2/6, ankles 3/7, toes 4/8, shoulders (arm) 16/20, elbows 17/21,
  // hands 18/22.
  const int hip[2] = {1, 5}, knee[2] = {2, 6}, ankle[2] = {3, 7}, toe[2] = {4, 8};
  const int arm[2] = {16, 20}, elbow[2] = {17, 21}, hand[2] = {18, 22};
  std::array<std::vector<double>, 2> hip_s, knee_a, ankle_a, shoulder_s, elbow_a;
  WorldPose w;
  double lowest = 1e300, travelled = 0.0;
  Eigen::Vector3d prev_root = frames[0].root;
  for (const Pose& p : frames) {
    ForwardKinematics(skeleton, p, &w);
    for (int s = 0; s < 2; ++s) {
      const Eigen::Vector3d thigh = w.position[knee[s]] - w.position[hip[s]];
      const Eigen::Vector3d shank = w.position[ankle[s]] - w.position[knee[s]];
      const Eigen::Vector3d foot = w.position[toe[s]] - w.position[ankle[s]];
      const Eigen::Vector3d upper = w.position[elbow[s]] - w.position[arm[s]];
      const Eigen::Vector3d fore = w.position[hand[s]] - w.position[elbow[s]];
      hip_s[s].push_back(Swing(thigh, w.rotation[0]));
      knee_a[s].push_back(Between(thigh, shank));
      ankle_a[s].push_back(Between(shank, foot));
      shoulder_s[s].push_back(Swing(upper, w.rotation[0]));
      elbow_a[s].push_back(Between(upper, fore));
      lowest = std::min(lowest, w.position[toe[s]].y());
    }
    travelled += std::hypot(p.root.x() - prev_root.x(), p.root.z() - prev_root.z());
    prev_root = p.root;
  }
  g.speed = travelled / ((n - 1) / fs);
  auto range = [](const std::vector<double>& v) {
    return Percentile(v, 0.95) - Percentile(v, 0.05);
  };
  const std::array<std::vector<double>, 2>* sets[5] = {&hip_s, &knee_a, &ankle_a, &shoulder_s,
                                                       &elbow_a};
  for (int r = 0; r < 5; ++r) g.range_deg[r] = 0.5 * (range((*sets[r])[0]) + range((*sets[r])[1]));
  // Cadence: the autocorrelation peak of the left hip swing between 0.6 and 2.2 s.
  const std::vector<double> left = Centered(hip_s[0]), right = Centered(hip_s[1]);
  const int lo = std::max(2, static_cast<int>(0.6 * fs));
  const int hi = std::min(n / 2, static_cast<int>(2.2 * fs));
  if (hi > lo) {
    const double period = BestLag(left, left, lo, hi);
    g.stride_hz = fs / period;
    const double lag = BestLag(left, right, 0, static_cast<int>(period));
    g.left_right_phase = std::fmod(lag / period, 1.0);
  }
  g.skating = MeasureFootSkating(skeleton, frames, fs);
  g.support = MeasureSupport(skeleton, frames, fs);
  g.published_skating = PublishedFootSkating(skeleton, frames, fs);
  g.penetration_cm = std::max(0.0, 100.0 * (toe_floor - lowest));
  return g;
}

double AmplitudeDrift(const std::vector<Pose>& frames, double fs, double window_s,
                      std::string* worst) {
  const int win = static_cast<int>(window_s * fs);
  const int n = static_cast<int>(frames.size());
  if (win < 4 || n < 2 * win) return 0.0;
  const int windows = n / win;
  // Per window, per joint angle: standard deviation.
  std::vector<std::array<double, 3 * kNumJoints>> sd(windows);
  for (int wi = 0; wi < windows; ++wi) {
    std::array<double, 3 * kNumJoints> sum{}, sq{};
    std::array<Eigen::Vector3d, kNumJoints> prev;
    for (int i = wi * win; i < (wi + 1) * win; ++i) {
      for (int j = 1; j < kNumJoints; ++j) {  // the pelvis' yaw follows the path: leave it out
        Eigen::Vector3d v = ExpMapFromQuat(frames[i].local[j]);
        if (i > wi * win) v = ContinuousExpMap(v, prev[j]);
        prev[j] = v;
        for (int c = 0; c < 3; ++c) {
          sum[3 * j + c] += v[c];
          sq[3 * j + c] += v[c] * v[c];
        }
      }
    }
    for (int k = 0; k < 3 * kNumJoints; ++k) {
      const double m = sum[k] / win;
      sd[wi][k] = std::sqrt(std::max(0.0, sq[k] / win - m * m));
    }
  }
  double drift = 0.0;
  for (int k = 3; k < 3 * kNumJoints; ++k) {
    if (sd[0][k] * kRadToDeg < 0.5) continue;
    for (int wi = 1; wi < windows; ++wi) {
      const double d = std::abs(sd[wi][k] - sd[0][k]) / sd[0][k];
      if (d > drift) {
        drift = d;
        if (worst) *worst = std::string(kJointNames[k / 3]) + " axis " + "xyz"[k % 3];
      }
    }
  }
  return drift;
}

}  // namespace stride

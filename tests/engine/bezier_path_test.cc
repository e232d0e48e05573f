#include "stride/engine/bezier_path.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <limits>

#include "stride/engine/speed_profile.h"
#include "test_paths.h"

namespace stride {
namespace {

constexpr double kPi = 3.14159265358979323846;

ArcLengthPath Built(const BezierPath& p) {
  ArcLengthPath a;
  std::string why;
  EXPECT_TRUE(a.Build(p, &why)) << why;
  return a;
}

TEST(BezierPath, PresetsHaveTheirDocumentedSizes) {
  BezierPath p;
  ASSERT_TRUE(PathPreset("line", &p));
  EXPECT_NEAR(Built(p).length(), 10.0, 1e-3);
  ASSERT_TRUE(PathPreset("circle", &p));
  EXPECT_TRUE(p.closed);
  EXPECT_NEAR(Built(p).length(), 2 * kPi * 3.0, 0.01);
  // Every point of the circle lies within 2 mm of radius 3.
  const ArcLengthPath c = Built(p);
  for (double s = 0; s < c.length(); s += 0.1) EXPECT_NEAR(c.Sample(s).position.norm(), 3.0, 2e-3);
  ASSERT_TRUE(PathPreset("s-curve", &p));
  EXPECT_GT(Built(p).length(), 9.5);
  EXPECT_LT(Built(p).length(), 10.5);
  ASSERT_TRUE(PathPreset("figure-eight", &p));
  const ArcLengthPath e = Built(p);
  Eigen::Vector2d lo(1e9, 1e9), hi(-1e9, -1e9);
  for (double s = 0; s < e.length(); s += 0.05) {
    lo = lo.cwiseMin(e.Sample(s).position);
    hi = hi.cwiseMax(e.Sample(s).position);
  }
  EXPECT_NEAR(hi.x() - lo.x(), 8.0, 0.05);
  EXPECT_NEAR(hi.y() - lo.y(), 4.0, 0.05);
  EXPECT_FALSE(PathPreset("spiral", &p));
}

TEST(BezierPath, ArcLengthIsUniformAndTangentsAreUnit) {
  BezierPath p;
  ASSERT_TRUE(PathPreset("s-curve", &p));
  const ArcLengthPath a = Built(p);
  const double ds = 0.01;
  for (double s = 0; s + ds < a.length(); s += 0.37) {
    const PathSample x = a.Sample(s), y = a.Sample(s + ds);
    EXPECT_NEAR((y.position - x.position).norm(), ds, 1e-4) << "at s = " << s;
    EXPECT_NEAR(x.tangent.norm(), 1.0, 1e-9);
    EXPECT_NEAR(
        x.heading,
        std::atan2(x.tangent.x(), x.tangent.y()) +
            2 * kPi *
                std::round((x.heading - std::atan2(x.tangent.x(), x.tangent.y())) / (2 * kPi)),
        1e-6);
  }
}

TEST(BezierPath, ClosedPathsWrapAndTheHeadingKeepsTurning) {
  BezierPath p;
  ASSERT_TRUE(PathPreset("circle", &p));
  const ArcLengthPath a = Built(p);
  const double L = a.length();
  EXPECT_NEAR((a.Sample(0.3).position - a.Sample(0.3 + 2 * L).position).norm(), 0.0, 1e-9);
  // Counter-clockwise seen from above (+y): heading decreases by 2 pi per lap.
  EXPECT_NEAR(std::abs(a.Sample(L + 0.3).heading - a.Sample(0.3).heading), 2 * kPi, 1e-6);
  // No jump in heading anywhere over three laps.
  double prev = a.Sample(0).heading;
  for (double s = 0.01; s < 3 * L; s += 0.01) {
    const double h = a.Sample(s).heading;
    EXPECT_LT(std::abs(h - prev), 0.05) << "at s = " << s;
    prev = h;
  }
  // Open paths clamp.
  ASSERT_TRUE(PathPreset("line", &p));
  const ArcLengthPath l = Built(p);
  EXPECT_NEAR(l.Sample(1e6).position.y(), 10.0, 1e-9);
  EXPECT_NEAR(l.Sample(-5).position.y(), 0.0, 1e-9);
}

// The followed path's curvature is the rate of its heading: smooth through a corner (the turn
// rate a walker's SP model reads, as the clips' is the derivative of their low-passed heading),
// adding up to the corner's turn, and 1/R round a circle, across a closed path's seam too.
TEST(FollowedPath, CurvatureIsTheHeadingsRateAndSmoothThroughACorner) {
  BezierPath p = testing::CornerPath();
  const ArcLengthPath arc = Built(p);
  FollowedPath f;
  f.Build(arc, 0.3);
  double turned = 0.0, peak = 0.0, largest_change = 0.0, prev = f.Curvature(0.0);
  const double ds = 0.01;
  for (double s = ds; s < arc.length(); s += ds) {
    const double k = f.Curvature(s);
    turned += k * ds;
    peak = std::max(peak, std::abs(k));
    largest_change = std::max(largest_change, std::abs(k - prev));
    prev = k;
  }
  EXPECT_NEAR(std::abs(turned), kPi / 2, 0.02) << "the corner's quarter turn";
  // A Gaussian of sigma 0.3 m spreads the turn: its peak is (pi / 2) / (sigma sqrt(2 pi)).
  EXPECT_NEAR(peak, kPi / 2 / (0.3 * std::sqrt(2 * kPi)), 0.1 * peak);
  // The bell's steepest slope is peak 0.61 / sigma: 0.04 of the peak per cm; a step would be all.
  EXPECT_LT(largest_change, 0.05 * peak) << "no step in the turn rate over 1 cm";
  EXPECT_NEAR(f.Curvature(1.0), 0.0, 1e-9) << "straight before the corner";
  // Round a circle, its curvature everywhere and across the seam.
  ASSERT_TRUE(PathPreset("circle", &p));
  const ArcLengthPath circle = Built(p);
  f.Build(circle, 0.3);
  const double radius = circle.length() / (2 * kPi);
  for (double s : {0.0, 0.5, circle.length() - 0.01, circle.length() + 0.2, -0.3})
    EXPECT_NEAR(std::abs(f.Curvature(s)), 1.0 / radius, 0.05 / radius) << "s = " << s;
  EXPECT_EQ(FollowedPath().Curvature(1.0), 0.0) << "before Build";
}

// The followed point's speed per metre of the path: 1 on the straights, under 1 where the corner
// is cut, and its integral the followed path's own length (a walker's speed over the ground, the
// clips' speed, is the path's speed times it); round a circle, the Gaussian's shrink of the radius.
TEST(FollowedPath, SpeedFactorIsTheFollowedPointsSpeedAndDipsWhereACornerIsCut) {
  BezierPath p = testing::CornerPath();
  const ArcLengthPath arc = Built(p);
  FollowedPath f;
  f.Build(arc, 0.3);
  const double ds = 0.01;
  double integral = 0.0, followed_length = 0.0, lowest = 1e9;
  for (double s = 0.0; s + ds <= arc.length() + 1e-9; s += ds) {
    integral += 0.5 * (f.SpeedFactor(s) + f.SpeedFactor(s + ds)) * ds;
    followed_length += (f.Sample(s + ds).position - f.Sample(s).position).norm();
    lowest = std::min(lowest, f.SpeedFactor(s));
  }
  EXPECT_NEAR(integral, followed_length, 2e-3 * followed_length);
  EXPECT_LT(followed_length, arc.length() - 0.05) << "the corner is cut";
  EXPECT_LT(lowest, 0.9) << "the followed point slows where it cuts the corner";
  EXPECT_GT(lowest, 0.4);
  EXPECT_NEAR(f.SpeedFactor(1.0), 1.0, 1e-9) << "straight before the corner";
  EXPECT_NEAR(f.SpeedFactor(arc.length() - 1.0), 1.0, 1e-9) << "and after it";
  ASSERT_TRUE(PathPreset("circle", &p));
  const ArcLengthPath circle = Built(p);
  f.Build(circle, 0.3);
  const double radius = circle.length() / (2 * kPi);
  const double shrink = std::exp(-0.5 * 0.3 * 0.3 / (radius * radius));
  for (double s : {0.0, 0.5, circle.length() - 0.01, circle.length() + 0.2, -0.3})
    EXPECT_NEAR(f.SpeedFactor(s), shrink, 0.01) << "s = " << s;
  EXPECT_EQ(FollowedPath().SpeedFactor(1.0), 1.0) << "before Build";
}

TEST(BezierPath, APointInsertedOnASegmentKeepsTheShape) {
  for (const char* name : {"s-curve", "circle"}) {
    BezierPath p;
    ASSERT_TRUE(PathPreset(name, &p));
    ArcLengthPath before;
    std::string err;
    ASSERT_TRUE(before.Build(p, &err)) << err;
    // The point nearest to one on the path is that point.
    const Eigen::Vector2d on = before.Sample(0.37 * before.length()).position;
    int segment = -1;
    double t = 0.0, distance = 1.0;
    ASSERT_TRUE(NearestOnPath(p, on, &segment, &t, &distance));
    EXPECT_LT(distance, 1e-4) << name;  // the arc-length table is a fine polyline
    BezierPath q = p;
    const int at = InsertPoint(&q, segment, t);
    ASSERT_EQ(at, segment + 1) << name;
    EXPECT_EQ(q.points.size(), p.points.size() + 1);
    EXPECT_LT((q.points[at].anchor - on).norm(), 1e-4) << name;
    ArcLengthPath after;
    ASSERT_TRUE(after.Build(q, &err)) << err;
    EXPECT_NEAR(after.length(), before.length(), 1e-3 * before.length()) << name;
    for (double f = 0.0; f <= 1.0; f += 0.05) {
      const Eigen::Vector2d x = after.Sample(f * after.length()).position;
      double d;
      ASSERT_TRUE(NearestOnPath(p, x, &segment, &t, &d));
      EXPECT_LT(d, 2e-3) << name << " at " << f;
    }
  }
  BezierPath p;
  ASSERT_TRUE(PathPreset("line", &p));
  EXPECT_EQ(InsertPoint(&p, 5, 0.5), -1);
  EXPECT_EQ(InsertPoint(&p, 0, 1.0), -1);
  EXPECT_EQ(p.points.size(), 2u);
}

TEST(BezierPath, DegeneratePathsGetClearErrors) {
  ArcLengthPath a;
  std::string why;
  BezierPath empty;
  EXPECT_FALSE(a.Build(empty, &why));
  EXPECT_NE(why.find("at least two points"), std::string::npos) << why;
  EXPECT_FALSE(a.Build(SmoothPathThrough({{1, 1}}, false), &why));
  EXPECT_FALSE(a.Build(SmoothPathThrough({{1, 1}, {1, 1}, {1, 1}}, false), &why));
  EXPECT_NE(why.find("too short"), std::string::npos) << why;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(a.Build(SmoothPathThrough({{0, 0}, {nan, 1}}, false), &why));
  EXPECT_NE(why.find("finite"), std::string::npos) << why;
  EXPECT_FALSE(a.Build(SmoothPathThrough({{0, 0}, {1e9, 1}}, false), &why));
  EXPECT_NE(why.find("beyond"), std::string::npos) << why;
  EXPECT_TRUE(a.empty());
  // Repeated points inside a path are harmless: no NaN anywhere.
  ASSERT_TRUE(a.Build(SmoothPathThrough({{0, 0}, {0, 0}, {1, 1}, {1, 1}, {2, 0}}, false), &why))
      << why;
  for (double s = -1; s < a.length() + 1; s += 0.01) {
    const PathSample x = a.Sample(s);
    EXPECT_TRUE(x.position.allFinite() && x.tangent.allFinite() && std::isfinite(x.heading));
  }
  // A degenerate table samples to a finite default.
  ArcLengthPath none;
  EXPECT_TRUE(none.Sample(1.0).position.allFinite());
}

TEST(BezierPath, FileRoundTripAndErrors) {
  BezierPath p;
  ASSERT_TRUE(PathPreset("figure-eight", &p));
  p.points[2].corner = true;
  BezierPath q;
  std::string err;
  ASSERT_TRUE(ParsePath(PathToJson(p), "mem", &q, &err)) << err;
  ASSERT_EQ(q.points.size(), p.points.size());
  EXPECT_EQ(q.closed, p.closed);
  EXPECT_TRUE(q.points[2].corner);
  for (size_t i = 0; i < p.points.size(); ++i) {
    EXPECT_EQ(q.points[i].anchor, p.points[i].anchor);
    EXPECT_EQ(q.points[i].handle_out, p.points[i].handle_out);
  }
  EXPECT_FALSE(ParsePath("{\"format\": \"stride-path\",\n \"version\": 1,\n \"points\": [1, }",
                         "broken.json", &q, &err));
  EXPECT_NE(err.find("broken.json:3"), std::string::npos) << err;
  EXPECT_FALSE(ParsePath("{\"format\": \"other\"}", "f.json", &q, &err));
  EXPECT_NE(err.find("stride-path"), std::string::npos) << err;
  EXPECT_FALSE(ParsePath("{\"format\": \"stride-path\", \"version\": 9, \"points\": []}", "f.json",
                         &q, &err));
  EXPECT_NE(err.find("version"), std::string::npos) << err;
  EXPECT_FALSE(ParsePath(
      "{\"format\": \"stride-path\", \"version\": 1, \"points\": [{\"anchor\": [0, \"a\"]}]}",
      "f.json", &q, &err));
  EXPECT_NE(err.find("points[0].anchor"), std::string::npos) << err;
  // A number a double cannot hold is an error with the file and line, not an exception (issue 9:
  // stride synth aborted, and the viewer at every start when it was the autosave).
  EXPECT_FALSE(
      ParsePath("{\"format\": \"stride-path\", \"version\": 1,\n \"points\": [{\"anchor\": "
                "[0, 0]},\n {\"anchor\": [1e400, 5]}]}",
                "big.json", &q, &err));
  EXPECT_NE(err.find("big.json:3"), std::string::npos) << err;
  EXPECT_NE(err.find("1e400"), std::string::npos) << err;
  // Anchors alone get smooth handles.
  ASSERT_TRUE(
      ParsePath("{\"format\": \"stride-path\", \"version\": 1, \"points\": [{\"anchor\": "
                "[0, 0]}, {\"anchor\": [0, 3]}, {\"anchor\": [2, 5]}]}",
                "f.json", &q, &err))
      << err;
  EXPECT_GT((q.points[1].handle_out - q.points[1].anchor).norm(), 0.1);
  // Saving into a missing folder fails and leaves nothing.
  const std::string bad = "/nonexistent-dir/p.json";
  EXPECT_FALSE(SavePath(p, bad, &err));
  EXPECT_FALSE(std::filesystem::exists(bad));
  const std::string good = ::testing::TempDir() + "/stride_path_test.json";
  ASSERT_TRUE(SavePath(p, good, &err)) << err;
  ASSERT_TRUE(LoadPath(good, &q, &err)) << err;
  EXPECT_EQ(q.points.size(), p.points.size());
  EXPECT_FALSE(LoadPath("/nonexistent-dir/none.json", &q, &err));
}

TEST(BezierPath, PointSpeedsRoundTripAndBadOnesAreNamed) {
  BezierPath p;
  ASSERT_TRUE(PathPreset("s-curve", &p));
  // The walk's own speed (0) is not written: files without speeds stay as they were.
  EXPECT_EQ(PathToJson(p).find("speed"), std::string::npos);
  p.points[1].speed = 1.6;
  BezierPath q;
  std::string err;
  ASSERT_TRUE(ParsePath(PathToJson(p), "mem", &q, &err)) << err;
  EXPECT_EQ(q.points[1].speed, 1.6);
  EXPECT_EQ(q.points[0].speed, 0.0);
  for (const char* bad : {"-1", "\"fast\"", "11", "null"}) {
    const std::string text =
        std::string("{\"format\": \"stride-path\", \"version\": 1, \"points\": ") +
        "[{\"anchor\": [0, 0]}, {\"anchor\": [0, 3], \"speed\": " + bad + "}]}";
    EXPECT_FALSE(ParsePath(text, "f.json", &q, &err)) << bad;
    EXPECT_NE(err.find("f.json: points[1].speed"), std::string::npos) << err;
  }
  p.points[1].speed = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(ValidatePath(p, &err));
  EXPECT_NE(err.find("point 1 has speed"), std::string::npos) << err;
  // A point inserted between two with their own speeds gets the speed between them.
  BezierPath line = SmoothPathThrough({{0, 0}, {0, 4}}, false);
  line.points[0].speed = 1.0;
  line.points[1].speed = 1.6;
  const int i = InsertPoint(&line, 0, 0.5);
  ASSERT_EQ(i, 1);
  EXPECT_NEAR(line.points[1].speed, 1.3, 1e-12);
}

TEST(BezierPath, AnchorArcsMarkEachAnchor) {
  const BezierPath open = SmoothPathThrough({{0, 0}, {0, 2}, {0, 5}}, false);
  const ArcLengthPath a = Built(open);
  ASSERT_EQ(a.anchor_arcs().size(), 3u);
  EXPECT_NEAR(a.anchor_arcs()[0], 0.0, 1e-9);
  EXPECT_NEAR(a.anchor_arcs()[1], 2.0, 1e-3);
  EXPECT_NEAR(a.anchor_arcs()[2], 5.0, 1e-3);
  BezierPath circle;
  ASSERT_TRUE(PathPreset("circle", &circle));
  const ArcLengthPath c = Built(circle);
  ASSERT_EQ(c.anchor_arcs().size(), circle.points.size());
  EXPECT_EQ(c.anchor_arcs()[0], 0.0);
  for (size_t k = 0; k < circle.points.size(); ++k)
    EXPECT_LT((c.Sample(c.anchor_arcs()[k]).position - circle.points[k].anchor).norm(), 1e-6);
}

SpeedOptions Speeds(double speed, double lateral) {
  SpeedOptions o;
  o.speed = speed;
  o.min_speed = 0.88;
  o.max_speed = 1.9;
  o.lateral_accel = lateral;
  o.accel = 0.5;
  return o;
}

TEST(SpeedProfile, AnchorSpeedsAreReachedAndChangeNoFasterThanTheAcceleration) {
  BezierPath p = SmoothPathThrough({{0, 0}, {0, 6}, {0, 12}, {0, 18}}, false);
  p.points[0].speed = p.points[1].speed = 1.0;
  p.points[2].speed = p.points[3].speed = 1.7;
  const ArcLengthPath a = Built(p);
  SpeedProfile prof;
  prof.Build(p, a, Speeds(1.3, 0.0));
  ASSERT_FALSE(prof.constant());
  EXPECT_NEAR(prof.At(0.0), 1.0, 1e-9);
  EXPECT_NEAR(prof.At(3.0), 1.0, 1e-9);
  EXPECT_NEAR(prof.At(18.0), 1.7, 1e-9);
  EXPECT_NEAR(prof.min(), 1.0, 1e-9);
  EXPECT_NEAR(prof.max(), 1.7, 1e-9);
  // |d(v^2)/ds| <= 2 a: the speed changes by at most a per second of walking.
  double worst = 0.0;
  for (double s = 0.0; s + 0.05 <= a.length(); s += 0.05) {
    const double v0 = prof.At(s), v1 = prof.At(s + 0.05);
    worst = std::max(worst, std::abs(v1 * v1 - v0 * v0) / (2 * 0.05));
  }
  EXPECT_LE(worst, 0.5 + 1e-6);
  EXPECT_GT(worst, 0.2);  // it does change, over the middle segment
  // The walking clock and its inverse agree; walking time is the integral of 1/v.
  for (double s : {0.0, 1.0, 7.5, 12.0, 17.9}) EXPECT_NEAR(prof.ArcAfter(prof.TimeTo(s)), s, 1e-6);
  EXPECT_NEAR(prof.TimeTo(3.0), 3.0, 1e-3);
  EXPECT_LT(prof.TimeTo(18.0), 18.0 / 1.0);
  EXPECT_GT(prof.TimeTo(18.0), 18.0 / 1.7);
  // No anchor speeds and no slowing: one speed, clamped.
  BezierPath plain = SmoothPathThrough({{0, 0}, {0, 6}}, false);
  prof.Build(plain, Built(plain), Speeds(3.0, 0.0));
  EXPECT_TRUE(prof.constant());
  EXPECT_EQ(prof.At(2.0), 1.9);
  EXPECT_NEAR(prof.ArcAfter(2.0), 3.8, 1e-12);
}

TEST(SpeedProfile, CurvesAreWalkedSlowerAndAClosedPathsLapsAddUp) {
  BezierPath p;
  ASSERT_TRUE(PathPreset("figure-eight", &p));
  const ArcLengthPath a = Built(p);
  SpeedProfile prof;
  prof.Build(p, a, Speeds(1.6, 1.0));
  ASSERT_FALSE(prof.constant());
  double straight = 0.0, curved = 1e9, worst_lateral = 0.0;
  for (double s = 0.0; s < a.length(); s += 0.05) {
    const double k = std::abs(a.Curvature(s, 0.4));
    const double v = prof.At(s);
    if (v > 0.88 + 1e-9) worst_lateral = std::max(worst_lateral, v * v * k);
    if (k < 0.05) straight = std::max(straight, v);
    if (k > 0.5) curved = std::min(curved, v);
  }
  EXPECT_LE(worst_lateral, 1.01);  // 1 on the 5 cm grid, interpolated between
  EXPECT_LT(curved, straight - 0.2) << "curved " << curved << ", straight " << straight;
  // The seam of the lap is as smooth as the rest; laps add their walking time.
  EXPECT_NEAR(prof.At(0.0), prof.At(a.length()), 1e-9);
  EXPECT_NEAR(prof.TimeTo(a.length() + 1.0), prof.TimeTo(a.length()) + prof.TimeTo(1.0), 1e-9);
  EXPECT_NEAR(prof.ArcAfter(prof.TimeTo(2.5 * a.length())), 2.5 * a.length(), 1e-6);
}

}  // namespace
}  // namespace stride

#include "stride/engine/wander.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "test_data.h"

namespace stride {
namespace {

const LocomotionModel& Loco() {
  static const LocomotionModel loco = [] {
    LocomotionModel m;
    std::string err;
    EXPECT_TRUE(BuildLocomotion(testing::DefaultModel(), &m, &err)) << err;
    return m;
  }();
  return loco;
}

// What a run of the crowd did, frame by frame at 30 fps.
struct CrowdRun {
  double seconds = 0.0;
  std::vector<double> walked;  // metres each walker's hips went
  std::vector<int> held[2];    // frames each walker's left / right foot was locked
  double farthest = 0.0;       // from the region's centre
  int frames = 0;
};

CrowdRun Wander(WanderCrowd* crowd, double seconds,
                const std::vector<TrackPoint>* obstacle = nullptr) {
  CrowdRun r;
  const int n = crowd->count();
  r.walked.assign(n, 0.0);
  for (auto& h : r.held) h.assign(n, 0);
  std::vector<Eigen::Vector3d> last(n);
  for (int i = 0; i < n; ++i) last[i] = crowd->pose(i).root;
  for (double t = 0.0; t < seconds; t += 1.0 / 30) {
    if (obstacle != nullptr) crowd->SetObstacles({*obstacle});
    crowd->Advance(1.0 / 30);
    ++r.frames;
    for (int i = 0; i < n; ++i) {
      const Eigen::Vector3d& p = crowd->pose(i).root;
      r.walked[i] += std::hypot(p.x() - last[i].x(), p.z() - last[i].z());
      last[i] = p;
      r.farthest =
          std::max(r.farthest, (Eigen::Vector2d(p.x(), p.z()) - crowd->options().center).norm());
      std::array<double, 2> w;
      std::array<Eigen::Vector3d, 2> target;
      crowd->recording(i).SampleLocks(crowd->time(), &w, &target);
      for (int f = 0; f < 2; ++f) r.held[f][i] += w[f] >= 0.99;
    }
  }
  r.seconds = seconds;
  return r;
}

TEST(Wander, ACrowdWandersWithoutWalkingThroughEachOther) {
  WanderOptions o;
  o.radius = 5.5;  // 24 walkers on 95 m^2: one per 4 m^2
  WanderCrowd crowd;
  std::string err;
  ASSERT_TRUE(crowd.Init(Loco(), 24, o, &err)) << err;
  const CrowdRun r = Wander(&crowd, 60.0);
  EXPECT_GE(crowd.closest(), kBodyWidth)
      << "two walkers' hips came " << crowd.closest() << " m apart";
  double slowest = 1e9;
  for (int i = 0; i < crowd.count(); ++i) slowest = std::min(slowest, r.walked[i] / r.seconds);
  EXPECT_GT(slowest, 0.5) << "a walker hardly walked (m/s over the minute)";
  EXPECT_LT(r.farthest, o.radius + 1.5);
  // The feet keep planting: each walker's two feet held on two fifths of the frames together,
  // each foot on a sixth at least. (The crowd's right feet hold less than its left: 12 % fewer
  // frames over the 24 walkers, with this model and the one before; one walker's right foot 20 % of the
  // time, its left 31 %. A walk on a line holds both alike.)
  for (int i = 0; i < crowd.count(); ++i) {
    EXPECT_GT(r.held[0][i] + r.held[1][i], 2 * r.frames / 5) << "walker " << i;
    for (int f = 0; f < 2; ++f)
      EXPECT_GT(r.held[f][i], r.frames / 6) << "walker " << i << " foot " << f;
  }
  std::printf(
      "24 walkers, 60 s: closest hips %.2f m, slowest walker %.2f m/s, %ld plans (%ld "
      "blocked)\n",
      crowd.closest(), slowest, crowd.plans(), crowd.blocked_plans());
}

TEST(Wander, WalkersKeepClearOfAnObstaclesTrack) {
  WanderOptions o;
  o.radius = 5.0;
  o.seed = 7;
  // Something walking straight through the region at 1.3 m/s, back and forth; no walker starts
  // on its way.
  std::vector<TrackPoint> track;
  for (double t = 0.0; t <= 40.0; t += 0.1) {
    const double s = std::fmod(1.3 * t, 20.0);
    track.push_back({t, Eigen::Vector2d(0.3, s < 10.0 ? s - 5.0 : 15.0 - s)});
  }
  WanderCrowd crowd;
  crowd.SetObstacles({track});
  std::string err;
  ASSERT_TRUE(crowd.Init(Loco(), 16, o, &err)) << err;
  for (int i = 0; i < crowd.count(); ++i) {
    const Eigen::Vector3d& p = crowd.pose(i).root;
    for (const TrackPoint& q : track)
      ASSERT_GE(std::hypot(p.x() - q.ground.x(), p.z() - q.ground.y()), 1.1) << "walker " << i;
  }
  Wander(&crowd, 40.0, &track);
  EXPECT_GE(crowd.closest_to_obstacle(), kBodyWidth);
  EXPECT_GE(crowd.closest(), kBodyWidth);
}

TEST(Wander, TheSameSeedWandersTheSameWay) {
  WanderOptions o;
  o.radius = 4.0;
  WanderCrowd a, b;
  std::string err;
  ASSERT_TRUE(a.Init(Loco(), 6, o, &err)) << err;
  ASSERT_TRUE(b.Init(Loco(), 6, o, &err)) << err;
  for (int k = 0; k < 90; ++k) {
    a.Advance(1.0 / 30);
    b.Advance(1.0 / 30);
  }
  for (int i = 0; i < 6; ++i) EXPECT_EQ(a.pose(i).root, b.pose(i).root);
  o.seed = 2;
  ASSERT_TRUE(b.Init(Loco(), 6, o, &err)) << err;
  EXPECT_NE(a.Goal(0), b.Goal(0));
}

TEST(Wander, BadOptionsAndATooSmallRegionAreRefused) {
  WanderCrowd crowd;
  std::string err;
  WanderOptions o;
  o.radius = 1.0;
  EXPECT_FALSE(crowd.Init(Loco(), 40, o, &err));
  EXPECT_NE(err.find("no room for 40 walkers"), std::string::npos) << err;
  o = WanderOptions();
  o.horizon = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(crowd.Init(Loco(), 4, o, &err));
  EXPECT_NE(err.find("horizon"), std::string::npos) << err;
  EXPECT_FALSE(crowd.Init(Loco(), 0, WanderOptions(), &err));
  LocomotionModel none;
  EXPECT_FALSE(crowd.Init(none, 4, WanderOptions(), &err));
  // Advancing by nonsense moves nothing and breaks nothing.
  ASSERT_TRUE(crowd.Init(Loco(), 3, WanderOptions(), &err)) << err;
  const double t = crowd.time();
  crowd.Advance(std::numeric_limits<double>::quiet_NaN());
  crowd.Advance(-5.0);
  EXPECT_EQ(crowd.time(), t);
  EXPECT_TRUE(crowd.pose(0).root.allFinite());
}

}  // namespace
}  // namespace stride

#include "stride/engine/exp_map.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace stride {
namespace {

constexpr double kPi = 3.14159265358979323846;

TEST(ExpMapTest, RoundTripNearZero) {
  for (double a : {0.0, 1e-12, 1e-9, 1e-7, 1e-4}) {
    const Eigen::Vector3d v = a * Eigen::Vector3d(0.3, -0.5, 0.81).normalized();
    const Eigen::Vector3d back = ExpMapFromQuat(QuatFromExpMap(v));
    EXPECT_LT((back - v).norm(), 1e-15 + 1e-12 * a) << a;
  }
}

TEST(ExpMapTest, RoundTripNearPi) {
  const Eigen::Vector3d axis = Eigen::Vector3d(1, 2, -0.5).normalized();
  for (double a : {kPi - 1e-3, kPi - 1e-6, kPi - 1e-9}) {
    const Eigen::Vector3d back = ExpMapFromQuat(QuatFromExpMap(a * axis));
    EXPECT_LT((back - a * axis).norm(), 1e-7) << a;
  }
  // Exactly pi: either axis direction is the same rotation.
  const Eigen::Vector3d back = ExpMapFromQuat(QuatFromExpMap(kPi * axis));
  EXPECT_NEAR(back.norm(), kPi, 1e-9);
  EXPECT_NEAR(std::abs(back.normalized().dot(axis)), 1.0, 1e-9);
}

TEST(ExpMapTest, RandomRoundTripAgreesWithEigenAngleAxis) {
  std::mt19937 rng(1);
  std::normal_distribution<double> g;
  for (int i = 0; i < 1000; ++i) {
    Eigen::Quaterniond q(g(rng), g(rng), g(rng), g(rng));
    q.normalize();
    const Eigen::Vector3d v = ExpMapFromQuat(q);
    const Eigen::AngleAxisd aa(q);
    EXPECT_NEAR(v.norm(), aa.angle() > kPi ? 2 * kPi - aa.angle() : aa.angle(), 1e-9);
    EXPECT_LT(GeodesicAngle(QuatFromExpMap(v), q), 1e-9);
  }
}

TEST(ExpMapTest, ContinuityThroughPi) {
  // A rotation about a fixed axis sweeping from 0.9 pi to 1.1 pi: the raw log map jumps at pi,
  // the continuous one keeps growing.
  const Eigen::Vector3d axis = Eigen::Vector3d(0, 1, 0);
  Eigen::Vector3d prev = 0.9 * kPi * axis;
  for (double a = 0.9 * kPi; a <= 1.1 * kPi; a += 0.01) {
    const Eigen::Quaterniond q(Eigen::AngleAxisd(a, axis));
    const Eigen::Vector3d v = ContinuousExpMap(ExpMapFromQuat(q), prev);
    EXPECT_LT((v - prev).norm(), 0.02) << a;
    EXPECT_NEAR(v.dot(axis), a, 1e-9);
    EXPECT_LT(GeodesicAngle(QuatFromExpMap(v), q), 1e-9);
    prev = v;
  }
}

TEST(ExpMapTest, GeodesicAngle) {
  const Eigen::Quaterniond a(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitX()));
  const Eigen::Quaterniond b(Eigen::AngleAxisd(-0.2, Eigen::Vector3d::UnitX()));
  EXPECT_NEAR(GeodesicAngle(a, b), 0.5, 1e-12);
  Eigen::Quaterniond minus_b = b;
  minus_b.coeffs() *= -1.0;  // same rotation
  EXPECT_NEAR(GeodesicAngle(a, minus_b), 0.5, 1e-12);
}

}  // namespace
}  // namespace stride

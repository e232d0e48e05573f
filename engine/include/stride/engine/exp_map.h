// The exponential map of rotations (rotation vector v = angle * unit axis), its inverse, and the
// time-continuity rule of Grassia 1998 that keeps a sampled rotation-vector signal free of jumps.
#ifndef STRIDE_ENGINE_EXP_MAP_H_
#define STRIDE_ENGINE_EXP_MAP_H_

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace stride {

// Rotation vector (radians, |v| in [0, pi]) of a unit quaternion. Near the identity it uses the
// first-order series, so the result is exact to double precision for tiny angles.
Eigen::Vector3d ExpMapFromQuat(const Eigen::Quaterniond& q);

// Unit quaternion of a rotation vector of any length (|v| may exceed pi).
Eigen::Quaterniond QuatFromExpMap(const Eigen::Vector3d& v);

// Rotation by psi radians about +y (the heading of a Y-up world: +z turns toward +x).
Eigen::Quaterniond QuatFromYaw(double psi);

// Among the rotation vectors equivalent to v (v + 2*pi*k*v/|v| for integer k), the one closest
// to `previous`. Use it frame after frame to keep a signal continuous through |v| = pi.
Eigen::Vector3d ContinuousExpMap(const Eigen::Vector3d& v, const Eigen::Vector3d& previous);

// Geodesic angle between two rotations, radians in [0, pi].
double GeodesicAngle(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b);

// An angle wrapped into [-pi, pi), radians.
double WrapAngle(double radians);

}  // namespace stride

#endif  // STRIDE_ENGINE_EXP_MAP_H_

#include "stride/engine/mannequin.h"

#include <algorithm>
#include <cmath>

#include "stride/engine/smooth_step.h"

namespace stride {

namespace {

constexpr double kPi = 3.14159265358979323846;

// One body of revolution from p0 to p1 (extended by elliptic caps), radii r0 -> r1, cross-section
// stretched by `depth` along the second frame axis; driven by `joint`, blended with `parent` near
// p0 and with `child` near p1 (-1: no blend).
struct Body {
  Eigen::Vector3d p0, p1;
  double r0, r1, depth;
  int joint, parent, child;
};

void AddBody(const Body& b, double detail, SkinnedMesh* mesh) {
  Eigen::Vector3d d = b.p1 - b.p0;
  double len = d.norm();
  if (len < 1e-6) {
    d = Eigen::Vector3d::UnitY();
    len = 0.0;
  } else {
    d /= len;
  }
  // Cross-section frame: e1 lateral-ish, e2 completes it.
  Eigen::Vector3d ref = std::abs(d.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  Eigen::Vector3d e1 = (ref - d * d.dot(ref)).normalized();
  Eigen::Vector3d e2 = d.cross(e1);
  // Under a detail of 0.3, a far character's: down to four sides, one ring per cap, none between.
  const bool far = detail < 0.3;
  const int sides = std::max(far ? 4 : 8, static_cast<int>(std::lround(20 * detail)));
  const int cap = std::max(far ? 1 : 3, static_cast<int>(std::lround(6 * detail)));
  const int mid = std::max(far ? 1 : 2, static_cast<int>(std::lround(8 * detail)));
  const double e0 = 0.8 * b.r0, e1len = 0.8 * b.r1;
  const double blend = std::max(1e-3, std::min(0.35 * len + 1e-3, 1.2 * std::max(b.r0, b.r1)));
  // Rings: (axial coordinate s, radius).
  std::vector<std::pair<double, double>> rings;
  for (int i = 1; i <= cap; ++i) {  // start cap, from the pole outwards
    const double a = 0.5 * kPi * i / cap;
    rings.push_back({-e0 * std::cos(a), b.r0 * std::sin(a)});
  }
  for (int i = 1; i < mid; ++i) {
    const double t = static_cast<double>(i) / mid;
    rings.push_back({t * len, (1 - t) * b.r0 + t * b.r1});
  }
  for (int i = cap; i >= 1; --i) {
    const double a = 0.5 * kPi * i / cap;
    rings.push_back({len + e1len * std::cos(a), b.r1 * std::sin(a)});
  }
  const uint32_t base = static_cast<uint32_t>(mesh->positions.size());
  auto add_vertex = [&](double s, const Eigen::Vector3d& p) {
    mesh->positions.push_back(p.cast<float>());
    mesh->normals.push_back(Eigen::Vector3f::Zero());
    // Influences: own joint, parent near p0, child near p1.
    double wp = b.parent >= 0 ? 0.5 * (1.0 - SmoothStep(s / blend)) : 0.0;
    double wc = b.child >= 0 ? 0.5 * SmoothStep((s - (len - blend)) / blend) : 0.0;
    if (len < 1e-6) wp = wc = 0.0;
    double wo = 1.0 - wp - wc;
    std::array<std::pair<double, int>, 3> inf = {
        {{wo, b.joint}, {wp, std::max(b.parent, 0)}, {wc, std::max(b.child, 0)}}};
    std::sort(inf.begin(), inf.end(), [](auto& x, auto& y) { return x.first > y.first; });
    std::array<uint16_t, 4> j{};
    Eigen::Vector4f w = Eigen::Vector4f::Zero();
    double sum = 0.0;
    for (int k = 0; k < 3; ++k) sum += inf[k].first;
    for (int k = 0; k < 3; ++k) {
      j[k] = static_cast<uint16_t>(inf[k].first > 0 ? inf[k].second : 0);
      w[k] = static_cast<float>(inf[k].first / sum);
    }
    // Exact sum of one in float.
    w[0] = 1.0f - w[1] - w[2] - w[3];
    mesh->joints.push_back(j);
    mesh->weights.push_back(w);
  };
  add_vertex(-e0, b.p0 - d * e0);  // start pole
  for (const auto& [s, r] : rings) {
    for (int k = 0; k < sides; ++k) {
      const double phi = 2 * kPi * k / sides;
      add_vertex(s, b.p0 + d * s + e1 * (r * std::cos(phi)) + e2 * (r * b.depth * std::sin(phi)));
    }
  }
  add_vertex(len + e1len, b.p0 + d * (len + e1len));  // end pole
  const uint32_t end_pole = static_cast<uint32_t>(mesh->positions.size() - 1);
  const int ring_count = static_cast<int>(rings.size());
  auto ring = [&](int r, int k) { return base + 1 + r * sides + (k % sides); };
  // Orientation: the frame (e1, e2, d) is right-handed, so increasing phi turns counter-clockwise
  // around d; outward-facing triangles go (r, k), (r, k+1), (r+1, k) ... seen from outside.
  for (int k = 0; k < sides; ++k) {
    mesh->indices.insert(mesh->indices.end(), {base, ring(0, k + 1), ring(0, k)});
  }
  for (int r = 0; r + 1 < ring_count; ++r) {
    for (int k = 0; k < sides; ++k) {
      mesh->indices.insert(mesh->indices.end(), {ring(r, k), ring(r, k + 1), ring(r + 1, k + 1)});
      mesh->indices.insert(mesh->indices.end(), {ring(r, k), ring(r + 1, k + 1), ring(r + 1, k)});
    }
  }
  for (int k = 0; k < sides; ++k) {
    mesh->indices.insert(mesh->indices.end(),
                         {ring(ring_count - 1, k), ring(ring_count - 1, k + 1), end_pole});
  }
}

}  // namespace

void BindPose(const Skeleton& skeleton, WorldPose* world) {
  Pose bind;
  for (auto& q : bind.local) q.setIdentity();
  ForwardKinematics(skeleton, bind, world);
}

SkinnedMesh BuildMannequin(const Skeleton& skeleton, double detail) {
  SkinnedMesh mesh;
  WorldPose bind;
  BindPose(skeleton, &bind);
  const auto& P = bind.position;
  auto end = [&](int j) { return EndSitePosition(skeleton, bind, j); };
  const double leg = std::max(0.3, LegLength(skeleton));
  const double s = leg / 0.92;  // radii scale with the body
  std::vector<Body> bodies;
  // Legs.
  for (int side = 0; side < 2; ++side) {
    const int up = side == 0 ? 1 : 5;
    bodies.push_back({P[up], P[up + 1], 0.075 * s, 0.052 * s, 1.0, up, 0, up + 1});
    bodies.push_back({P[up + 1], P[up + 2], 0.050 * s, 0.036 * s, 1.0, up + 1, up, up + 2});
    bodies.push_back({P[up + 2], P[up + 3], 0.038 * s, 0.032 * s, 0.8, up + 2, up + 1, up + 3});
    bodies.push_back({P[up + 3], end(up + 3), 0.032 * s, 0.026 * s, 0.7, up + 3, up + 2, -1});
  }
  // Pelvis, lower back, spine, chest.
  const Eigen::Vector3d hips_mid = 0.5 * (P[1] + P[5]);
  bodies.push_back({hips_mid + Eigen::Vector3d(0.5 * (P[1].x() - P[5].x()), 0, 0),
                    hips_mid - Eigen::Vector3d(0.5 * (P[1].x() - P[5].x()), 0, 0), 0.11 * s,
                    0.11 * s, 0.9, 0, -1, -1});
  bodies.push_back({P[0], P[10], 0.13 * s, 0.135 * s, 0.72, 9, 0, 10});
  bodies.push_back({P[10], P[11], 0.135 * s, 0.15 * s, 0.72, 10, 9, 11});
  const Eigen::Vector3d shoulders_mid = 0.5 * (P[16] + P[20]);
  bodies.push_back({P[11] - Eigen::Vector3d(0, 0.02, 0) * s, shoulders_mid, 0.155 * s, 0.12 * s,
                    0.7, 11, 10, -1});
  // Neck and head.
  bodies.push_back({P[12], P[13], 0.048 * s, 0.045 * s, 1.0, 12, 11, 13});
  bodies.push_back({P[13], P[14], 0.045 * s, 0.05 * s, 1.0, 13, 12, 14});
  bodies.push_back(
      {P[14] + (end(14) - P[14]) * 0.2, end(14), 0.085 * s, 0.085 * s, 1.05, 14, -1, -1});
  // Arms.
  for (int side = 0; side < 2; ++side) {
    const int sh = side == 0 ? 15 : 19;
    bodies.push_back({P[sh], P[sh + 1], 0.05 * s, 0.05 * s, 1.0, sh, 11, sh + 1});
    bodies.push_back({P[sh + 1], P[sh + 2], 0.046 * s, 0.038 * s, 1.0, sh + 1, sh, sh + 2});
    bodies.push_back({P[sh + 2], P[sh + 3], 0.037 * s, 0.03 * s, 1.0, sh + 2, sh + 1, sh + 3});
    Eigen::Vector3d dir = P[sh + 3] - P[sh + 2];
    dir = dir.norm() > 1e-6 ? Eigen::Vector3d(dir.normalized()) : Eigen::Vector3d::UnitX();
    bodies.push_back(
        {P[sh + 3], P[sh + 3] + dir * 0.11 * s, 0.03 * s, 0.022 * s, 0.45, sh + 3, sh + 2, -1});
  }
  for (const Body& b : bodies) AddBody(b, detail, &mesh);
  // Smooth normals from the triangles (each body is closed and smooth).
  for (size_t t = 0; t + 2 < mesh.indices.size(); t += 3) {
    const uint32_t a = mesh.indices[t], b = mesh.indices[t + 1], c = mesh.indices[t + 2];
    const Eigen::Vector3f n =
        (mesh.positions[b] - mesh.positions[a]).cross(mesh.positions[c] - mesh.positions[a]);
    mesh.normals[a] += n;
    mesh.normals[b] += n;
    mesh.normals[c] += n;
  }
  for (Eigen::Vector3f& n : mesh.normals) {
    const float len = n.norm();
    n = len > 1e-12f ? Eigen::Vector3f(n / len) : Eigen::Vector3f::UnitY();
  }
  for (int j = 0; j < kNumJoints; ++j) {
    Eigen::Matrix4f ibm = Eigen::Matrix4f::Identity();
    ibm.block<3, 1>(0, 3) = -P[j].cast<float>();
    mesh.inverse_bind[j] = ibm;
  }
  return mesh;
}

void SkinningMatrices(const SkinnedMesh& mesh, const WorldPose& world,
                      std::array<Eigen::Matrix4f, kNumJoints>* out) {
  for (int j = 0; j < kNumJoints; ++j) {
    Eigen::Matrix4f m = Eigen::Matrix4f::Identity();
    m.block<3, 3>(0, 0) = world.rotation[j].toRotationMatrix().cast<float>();
    m.block<3, 1>(0, 3) = world.position[j].cast<float>();
    (*out)[j] = m * mesh.inverse_bind[j];
  }
}

bool SkinVertices(const SkinnedMesh& mesh, const std::array<Eigen::Matrix4f, kNumJoints>& matrices,
                  std::vector<Eigen::Vector3f>* positions, std::vector<Eigen::Vector3f>* normals) {
  const size_t n = mesh.positions.size();
  if (positions->size() != n || normals->size() != n) return false;
  for (size_t v = 0; v < n; ++v) {
    Eigen::Matrix4f m = Eigen::Matrix4f::Zero();
    for (int k = 0; k < 4; ++k) {
      if (mesh.weights[v][k] != 0.0f) m += mesh.weights[v][k] * matrices[mesh.joints[v][k]];
    }
    (*positions)[v] = m.block<3, 3>(0, 0) * mesh.positions[v] + m.block<3, 1>(0, 3);
    (*normals)[v] = (m.block<3, 3>(0, 0) * mesh.normals[v]).normalized();
  }
  return true;
}

}  // namespace stride

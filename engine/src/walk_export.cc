#include "stride/engine/walk_export.h"

#include <tiny_gltf.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <functional>
#include <nlohmann/json.hpp>
#include <sstream>

#include "gltf_write.h"
#include "stride/engine/atomic_file.h"
#include "stride/engine/exp_map.h"

namespace stride {

namespace {

constexpr double kRadToDeg = 57.29577951308232;

bool EndsWith(const std::string& s, const std::string& suffix) {
  if (s.size() < suffix.size()) return false;
  std::string tail = s.substr(s.size() - suffix.size());
  for (char& c : tail) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return tail == suffix;
}

// Appends typed data to buffer 0 as its own view (4-byte aligned) and returns an accessor.
class GltfBuilder {
 public:
  explicit GltfBuilder(tinygltf::Model* m) : m_(m) {
    if (m_->buffers.empty()) m_->buffers.emplace_back();
  }
  int View(const void* data, size_t bytes, int target) {
    std::vector<unsigned char>& buf = m_->buffers[0].data;
    while (buf.size() % 4 != 0) buf.push_back(0);
    tinygltf::BufferView v;
    v.buffer = 0;
    v.byteOffset = buf.size();
    v.byteLength = bytes;
    if (target != 0) v.target = target;
    const unsigned char* p = static_cast<const unsigned char*>(data);
    buf.insert(buf.end(), p, p + bytes);
    m_->bufferViews.push_back(v);
    return static_cast<int>(m_->bufferViews.size() - 1);
  }
  int Accessor(int view, int component, int type, size_t count, std::vector<double> min = {},
               std::vector<double> max = {}, bool normalized = false) {
    tinygltf::Accessor a;
    a.bufferView = view;
    a.byteOffset = 0;
    a.componentType = component;
    a.type = type;
    a.count = count;
    a.minValues = std::move(min);
    a.maxValues = std::move(max);
    a.normalized = normalized;
    m_->accessors.push_back(a);
    return static_cast<int>(m_->accessors.size() - 1);
  }
  int Floats(const std::vector<float>& v, int type, int width, int target, bool bounds) {
    const int view = View(v.data(), v.size() * sizeof(float), target);
    const size_t count = v.size() / width;
    std::vector<double> lo, hi;
    if (bounds && count > 0) {
      lo.assign(width, 1e300);
      hi.assign(width, -1e300);
      for (size_t i = 0; i < count; ++i) {
        for (int k = 0; k < width; ++k) {
          lo[k] = std::min(lo[k], static_cast<double>(v[i * width + k]));
          hi[k] = std::max(hi[k], static_cast<double>(v[i * width + k]));
        }
      }
    }
    return Accessor(view, TINYGLTF_COMPONENT_TYPE_FLOAT, type, count, lo, hi);
  }

 private:
  tinygltf::Model* m_;
};

// Unit float quaternions (x, y, z, w) on one hemisphere from frame to frame.
void AppendQuats(const std::vector<Eigen::Quaterniond>& qs, std::vector<float>* out) {
  Eigen::Vector4d prev(0, 0, 0, 1);
  for (const Eigen::Quaterniond& q0 : qs) {
    Eigen::Vector4d q(q0.x(), q0.y(), q0.z(), q0.w());
    q.normalize();
    if (q.dot(prev) < 0) q = -q;
    prev = q;
    Eigen::Vector4f f = q.cast<float>();
    f /= f.norm();
    out->insert(out->end(), {f[0], f[1], f[2], f[3]});
  }
}

// Hips relative to the root motion (in-place), or the world pose.
void HipsTransform(const AnimationClip& clip, size_t i, Eigen::Vector3d* t, Eigen::Quaterniond* r) {
  const Pose& p = clip.frames[i];
  if (!clip.in_place()) {
    *t = p.root;
    *r = p.local[0];
    return;
  }
  const Eigen::Quaterniond inv = QuatFromYaw(clip.root_heading[i]).conjugate();
  *t = inv * (p.root - clip.root_position[i]);
  *r = inv * p.local[0];
}

bool BuildGltf(const AnimationClip& clip, const SkinnedMesh& mesh, tinygltf::Model* m,
               std::string* error) {
  if (clip.frames.empty()) {
    *error = "nothing to export: the walk has no frames";
    return false;
  }
  if (!(clip.fps > 0) || !std::isfinite(clip.fps)) {
    *error = "the export rate must be a positive number of frames per second";
    return false;
  }
  if (clip.in_place() && (clip.root_position.size() != clip.frames.size() ||
                          clip.root_heading.size() != clip.frames.size())) {
    *error = "in-place export: one root transform per frame is needed";
    return false;
  }
  for (const Pose& p : clip.frames) {
    if (!p.root.allFinite()) {
      *error = "the walk has a pose that is not finite";
      return false;
    }
  }
  m->asset.version = "2.0";
  m->asset.generator = clip.generator;
  GltfBuilder b(m);
  // Mesh.
  std::vector<float> pos, nrm, wts;
  std::vector<uint16_t> jts;
  for (int v = 0; v < mesh.vertices(); ++v) {
    pos.insert(pos.end(), mesh.positions[v].data(), mesh.positions[v].data() + 3);
    nrm.insert(nrm.end(), mesh.normals[v].data(), mesh.normals[v].data() + 3);
    wts.insert(wts.end(), mesh.weights[v].data(), mesh.weights[v].data() + 4);
    // Skin joint indices: the Root joint (in place) comes first.
    for (int k = 0; k < 4; ++k) {
      const bool used = mesh.weights[v][k] != 0.0f;
      jts.push_back(
          static_cast<uint16_t>(used ? mesh.joints[v][k] + (clip.in_place() ? 1 : 0) : 0));
    }
  }
  const int a_pos = b.Floats(pos, TINYGLTF_TYPE_VEC3, 3, TINYGLTF_TARGET_ARRAY_BUFFER, true);
  const int a_nrm = b.Floats(nrm, TINYGLTF_TYPE_VEC3, 3, TINYGLTF_TARGET_ARRAY_BUFFER, false);
  const int a_wts = b.Floats(wts, TINYGLTF_TYPE_VEC4, 4, TINYGLTF_TARGET_ARRAY_BUFFER, false);
  const int a_jts =
      b.Accessor(b.View(jts.data(), jts.size() * sizeof(uint16_t), TINYGLTF_TARGET_ARRAY_BUFFER),
                 TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT, TINYGLTF_TYPE_VEC4, mesh.vertices());
  const int a_idx =
      b.Accessor(b.View(mesh.indices.data(), mesh.indices.size() * sizeof(uint32_t),
                        TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER),
                 TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT, TINYGLTF_TYPE_SCALAR, mesh.indices.size());
  // Materials: the body, and the path line.
  tinygltf::Material body;
  body.name = "mannequin";
  body.pbrMetallicRoughness.baseColorFactor = {0.72, 0.76, 0.82, 1.0};
  body.pbrMetallicRoughness.metallicFactor = 0.0;
  body.pbrMetallicRoughness.roughnessFactor = 0.6;
  m->materials.push_back(body);
  tinygltf::Material line;
  line.name = "path";
  line.pbrMetallicRoughness.baseColorFactor = {0.95, 0.55, 0.1, 1.0};
  line.pbrMetallicRoughness.metallicFactor = 0.0;
  m->materials.push_back(line);

  tinygltf::Mesh gm;
  gm.name = "mannequin";
  tinygltf::Primitive prim;
  prim.attributes = {
      {"POSITION", a_pos}, {"NORMAL", a_nrm}, {"JOINTS_0", a_jts}, {"WEIGHTS_0", a_wts}};
  prim.indices = a_idx;
  prim.material = 0;
  prim.mode = TINYGLTF_MODE_TRIANGLES;
  gm.primitives.push_back(prim);
  m->meshes.push_back(gm);

  // Nodes: 0 the skinned mesh (a root without a transform), then the joints.
  tinygltf::Node mesh_node;
  mesh_node.name = "Mannequin";
  mesh_node.mesh = 0;
  mesh_node.skin = 0;
  m->nodes.push_back(mesh_node);
  const int first_joint = static_cast<int>(m->nodes.size());
  const int joint_count = kNumJoints + (clip.in_place() ? 1 : 0);
  const int shift = clip.in_place() ? 1 : 0;
  std::vector<int> skin_joints;
  if (clip.in_place()) {
    tinygltf::Node root;
    root.name = "Root";
    root.children = {first_joint + 1};
    m->nodes.push_back(root);
    skin_joints.push_back(first_joint);
  }
  Eigen::Vector3d hips_t;
  Eigen::Quaterniond hips_r;
  HipsTransform(clip, 0, &hips_t, &hips_r);
  for (int j = 0; j < kNumJoints; ++j) {
    tinygltf::Node n;
    n.name = kJointNames[j];
    const Eigen::Vector3d t = j == 0 ? hips_t : clip.skeleton.offsets[j];
    n.translation = {t.x(), t.y(), t.z()};
    for (int c = 0; c < kNumJoints; ++c) {
      if (kJointParents[c] == j) n.children.push_back(first_joint + shift + c);
    }
    m->nodes.push_back(n);
    skin_joints.push_back(first_joint + shift + j);
  }
  // Inverse bind matrices (column-major).
  std::vector<float> ibm;
  if (clip.in_place()) {
    const Eigen::Matrix4f id = Eigen::Matrix4f::Identity();
    ibm.insert(ibm.end(), id.data(), id.data() + 16);
  }
  for (int j = 0; j < kNumJoints; ++j)
    ibm.insert(ibm.end(), mesh.inverse_bind[j].data(), mesh.inverse_bind[j].data() + 16);
  tinygltf::Skin skin;
  skin.name = "skeleton";
  skin.joints = skin_joints;
  skin.skeleton = first_joint;
  skin.inverseBindMatrices =
      b.Accessor(b.View(ibm.data(), ibm.size() * sizeof(float), 0), TINYGLTF_COMPONENT_TYPE_FLOAT,
                 TINYGLTF_TYPE_MAT4, joint_count);
  m->skins.push_back(skin);

  // Animation: one time input; Hips (and Root) translation; every joint's rotation.
  const size_t nf = clip.frames.size();
  std::vector<float> times(nf);
  for (size_t i = 0; i < nf; ++i) times[i] = static_cast<float>(i / clip.fps);
  // Strictly increasing in float.
  for (size_t i = 1; i < nf; ++i) {
    if (!(times[i] > times[i - 1])) times[i] = std::nextafter(times[i - 1], 1e30f);
  }
  const int a_time = b.Floats(times, TINYGLTF_TYPE_SCALAR, 1, 0, true);
  tinygltf::Animation anim;
  anim.name = "walk";
  auto channel = [&](int node, const char* path, int output) {
    tinygltf::AnimationSampler s;
    s.input = a_time;
    s.output = output;
    s.interpolation = "LINEAR";
    anim.samplers.push_back(s);
    tinygltf::AnimationChannel c;
    c.sampler = static_cast<int>(anim.samplers.size() - 1);
    c.target_node = node;
    c.target_path = path;
    anim.channels.push_back(c);
  };
  if (clip.in_place()) {
    std::vector<float> rt;
    std::vector<Eigen::Quaterniond> rr;
    for (size_t i = 0; i < nf; ++i) {
      for (int k = 0; k < 3; ++k) rt.push_back(static_cast<float>(clip.root_position[i][k]));
      rr.push_back(QuatFromYaw(clip.root_heading[i]));
    }
    std::vector<float> rq;
    AppendQuats(rr, &rq);
    channel(first_joint, "translation", b.Floats(rt, TINYGLTF_TYPE_VEC3, 3, 0, false));
    channel(first_joint, "rotation", b.Floats(rq, TINYGLTF_TYPE_VEC4, 4, 0, false));
  }
  std::vector<float> ht;
  std::vector<Eigen::Quaterniond> qs[kNumJoints];
  for (size_t i = 0; i < nf; ++i) {
    HipsTransform(clip, i, &hips_t, &hips_r);
    for (int k = 0; k < 3; ++k) ht.push_back(static_cast<float>(hips_t[k]));
    qs[0].push_back(hips_r);
    for (int j = 1; j < kNumJoints; ++j) qs[j].push_back(clip.frames[i].local[j]);
  }
  channel(first_joint + shift, "translation", b.Floats(ht, TINYGLTF_TYPE_VEC3, 3, 0, false));
  for (int j = 0; j < kNumJoints; ++j) {
    std::vector<float> q;
    AppendQuats(qs[j], &q);
    channel(first_joint + shift + j, "rotation", b.Floats(q, TINYGLTF_TYPE_VEC4, 4, 0, false));
  }
  m->animations.push_back(anim);

  tinygltf::Scene scene;
  scene.name = "walk";
  scene.nodes = {0, first_joint};
  // The path as a line strip (an unskinned root node).
  if (clip.path.size() >= 2) {
    std::vector<float> pp;
    for (const Eigen::Vector3d& p : clip.path) {
      for (int k = 0; k < 3; ++k) pp.push_back(static_cast<float>(p[k]));
    }
    tinygltf::Mesh pm;
    pm.name = "path";
    tinygltf::Primitive lp;
    lp.attributes = {
        {"POSITION", b.Floats(pp, TINYGLTF_TYPE_VEC3, 3, TINYGLTF_TARGET_ARRAY_BUFFER, true)}};
    lp.mode = TINYGLTF_MODE_LINE_STRIP;
    lp.material = 1;
    pm.primitives.push_back(lp);
    m->meshes.push_back(pm);
    tinygltf::Node pn;
    pn.name = "Path";
    pn.mesh = static_cast<int>(m->meshes.size() - 1);
    m->nodes.push_back(pn);
    scene.nodes.push_back(static_cast<int>(m->nodes.size() - 1));
  }
  m->scenes.push_back(scene);
  m->defaultScene = 0;
  m->buffers[0].name = "walk";
  return true;
}

std::string BaseName(const std::string& path) {
  const size_t slash = path.find_last_of('/');
  return slash == std::string::npos ? path : path.substr(slash + 1);
}

}  // namespace

Eigen::Vector3d EulerZyx(const Eigen::Quaterniond& q, const Eigen::Vector3d& prev) {
  const Eigen::Matrix3d r = q.normalized().toRotationMatrix();
  // y in [-90, 90] solution.
  const double y = std::asin(std::clamp(-r(2, 0), -1.0, 1.0));
  double z, x;
  if (std::abs(r(2, 0)) < 0.999999) {
    z = std::atan2(r(1, 0), r(0, 0));
    x = std::atan2(r(2, 1), r(2, 2));
  } else {  // gimbal lock: keep z from the previous frame
    z = prev.z() / kRadToDeg;
    x = std::atan2(-r(1, 2), r(1, 1)) - (r(2, 0) < 0 ? -1 : 1) * z;
  }
  Eigen::Vector3d a(x * kRadToDeg, y * kRadToDeg, z * kRadToDeg);
  Eigen::Vector3d b(a.x() + 180.0, 180.0 - a.y(), a.z() + 180.0);  // the other solution
  auto unwrap = [&](Eigen::Vector3d v) {
    for (int k = 0; k < 3; ++k) v[k] += 360.0 * std::round((prev[k] - v[k]) / 360.0);
    return v;
  };
  a = unwrap(a);
  b = unwrap(b);
  return (a - prev).squaredNorm() <= (b - prev).squaredNorm() ? a : b;
}

bool SampleWalk(const Walk& walk, double fps, bool in_place, AnimationClip* clip,
                std::string* error) {
  if (!(fps > 0.0 && fps <= 1000.0)) {
    *error = "the export rate must be between 0 and 1000 frames per second";
    return false;
  }
  if (walk.keys.empty()) {
    *error = "the walk is empty";
    return false;
  }
  AnimationClip c;
  c.skeleton = walk.skeleton;
  c.fps = fps;
  const int n = walk.FrameCount(fps);
  c.frames.resize(n);
  for (int i = 0; i < n; ++i) {
    const double t = i / fps;
    walk.Sample(t, &c.frames[i]);
    if (in_place) {
      Eigen::Vector3d g;
      double h;
      walk.SampleGround(t, &g, &h);
      c.root_position.push_back(g);
      c.root_heading.push_back(h);
    }
  }
  for (const WalkKey& k : walk.keys) c.path.push_back(k.ground);
  *clip = std::move(c);
  return true;
}

bool CycleClip(const WalkModel& model, double speed, int strides, double fps, bool foot_lock,
               bool in_place, AnimationClip* clip, std::string* error, double* seam_deg) {
  if (strides < 1 || strides > 1000) {
    *error = "--cycle: the number of strides must be between 1 and 1000";
    return false;
  }
  if (!(fps > 0.0 && fps <= 1000.0)) {
    *error = "the export rate must be between 0 and 1000 frames per second";
    return false;
  }
  const double v = std::clamp(speed, model.cadence.min_speed, model.cadence.max_speed);
  double stride_hz = model.cadence.StrideFrequency(v);
  if (!(stride_hz > 0.2 && stride_hz < 5.0)) stride_hz = 0.9;
  const double period = strides / stride_hz;
  const double warm = 4.0;
  const double total = warm + period + 1.0;
  SynthOptions o;
  o.speed = speed;
  o.stand_at_ends = false;
  o.foot_lock = foot_lock;
  o.duration = total;
  const BezierPath line =
      SmoothPathThrough({Eigen::Vector2d(0, 0), Eigen::Vector2d(0, v * total + 2.0)}, false);
  Walk walk;
  if (!SynthesizeWalk(model, line, o, &walk, error)) return false;
  const int nf = std::max(1, static_cast<int>(std::lround(period * fps)));
  const double dt = period / nf;
  AnimationClip c;
  c.skeleton = walk.skeleton;
  c.fps = 1.0 / dt;
  c.frames.resize(nf + 1);
  Eigen::Vector3d g0;
  double h0;
  walk.SampleGround(warm, &g0, &h0);
  for (int i = 0; i <= nf; ++i) {
    const double t = warm + i * dt;
    walk.Sample(t, &c.frames[i]);
    c.frames[i].root -= g0;
    Eigen::Vector3d g;
    double h;
    walk.SampleGround(t, &g, &h);
    if (in_place) {
      c.root_position.push_back(g - g0);
      c.root_heading.push_back(h);
    }
    c.path.push_back(g - g0);
  }
  double seam = 0.0;
  for (int j = 0; j < kNumJoints; ++j)
    seam = std::max(seam, GeodesicAngle(c.frames[0].local[j], c.frames[nf].local[j]) * kRadToDeg);
  if (seam_deg) *seam_deg = seam;
  // Make the seam exact: same rotations, the pelvis at the same place relative to the ground.
  const Eigen::Vector3d advance = c.path[nf] - c.path[0];
  c.frames[nf].local = c.frames[0].local;
  c.frames[nf].root = c.frames[0].root + advance;
  if (in_place) c.root_heading[nf] = c.root_heading[0];
  c.loop = true;
  for (const std::string& m : walk.messages)
    if (m.rfind("speed", 0) == 0) *error = m;  // the clamp; the line is long enough by design
  *clip = std::move(c);
  return true;
}

bool ExportGltf(const AnimationClip& clip, const SkinnedMesh& mesh, const std::string& filename,
                std::string* error) {
  std::string dummy;
  if (error == nullptr) error = &dummy;
  const bool binary = EndsWith(filename, ".glb");
  if (!binary && !EndsWith(filename, ".gltf")) {
    *error = filename + ": the file name must end in .glb or .gltf";
    return false;
  }
  tinygltf::Model m;
  if (!BuildGltf(clip, mesh, &m, error)) {
    *error = filename + ": " + *error;
    return false;
  }
  return WriteGltfFile(&m, filename, error);
}

bool WriteGltfFile(tinygltf::Model* model, const std::string& filename, std::string* error) {
  tinygltf::Model& m = *model;
  const bool binary = EndsWith(filename, ".glb");
  if (!binary && !EndsWith(filename, ".gltf")) {
    *error = filename + ": the file name must end in .glb or .gltf";
    return false;
  }
  tinygltf::TinyGLTF writer;
  std::ostringstream out;
  if (binary) {
    if (!writer.WriteGltfSceneToStream(&m, out, false, true)) {
      *error = filename + ": tinygltf could not serialise the scene";
      return false;
    }
    return WriteFileAtomic(filename, out.str(), error);
  }
  // .gltf + .bin: serialise without the buffer bytes, then point the buffer at the .bin file.
  std::vector<unsigned char> bytes;
  bytes.swap(m.buffers[0].data);
  const bool ok = writer.WriteGltfSceneToStream(&m, out, true, false);
  if (!ok) {
    *error = filename + ": tinygltf could not serialise the scene";
    return false;
  }
  nlohmann::json j = nlohmann::json::parse(out.str(), nullptr, false);
  if (j.is_discarded() || !j.contains("buffers")) {
    *error = filename + ": internal error: tinygltf wrote unreadable JSON";
    return false;
  }
  std::string bin = filename.substr(0, filename.size() - 5) + ".bin";
  j["buffers"][0]["uri"] = BaseName(bin);
  j["buffers"][0]["byteLength"] = bytes.size();
  if (!WriteFileAtomic(bin, std::string(bytes.begin(), bytes.end()), error)) return false;
  if (!WriteFileAtomic(filename, j.dump(1) + "\n", error)) {
    std::remove(bin.c_str());
    return false;
  }
  return true;
}

std::string BvhText(const AnimationClip& clip) {
  constexpr double kCm = 100.0;
  std::ostringstream o;
  o.setf(std::ios::fixed);
  o.precision(6);
  std::vector<std::vector<int>> children(kNumJoints);
  for (int j = 1; j < kNumJoints; ++j) children[kJointParents[j]].push_back(j);
  std::function<void(int, int)> write = [&](int j, int depth) {
    const std::string pad(2 * depth, ' ');
    const Eigen::Vector3d off = (j == 0 ? Eigen::Vector3d::Zero() : clip.skeleton.offsets[j]) * kCm;
    o << pad << (j == 0 ? "ROOT " : "JOINT ") << kJointNames[j] << "\n" << pad << "{\n";
    o << pad << "  OFFSET " << off.x() << " " << off.y() << " " << off.z() << "\n";
    o << pad << "  CHANNELS "
      << (j == 0 ? "6 Xposition Yposition Zposition Zrotation Yrotation Xrotation"
                 : "3 Zrotation Yrotation Xrotation")
      << "\n";
    for (int c : children[j]) write(c, depth + 1);
    if (children[j].empty()) {
      const Eigen::Vector3d e = clip.skeleton.end_offsets[j] * kCm;
      o << pad << "  End Site\n" << pad << "  {\n";
      o << pad << "    OFFSET " << e.x() << " " << e.y() << " " << e.z() << "\n";
      o << pad << "  }\n";
    }
    o << pad << "}\n";
  };
  o << "HIERARCHY\n";
  write(0, 0);
  o << "MOTION\nFrames: " << clip.frames.size() << "\nFrame Time: ";
  o.precision(9);
  o << 1.0 / clip.fps << "\n";
  o.precision(6);
  std::array<Eigen::Vector3d, kNumJoints> prev;
  for (auto& p : prev) p.setZero();
  for (const Pose& p : clip.frames) {
    const Eigen::Vector3d r = p.root * kCm;
    o << r.x() << " " << r.y() << " " << r.z();
    for (int j = 0; j < kNumJoints; ++j) {
      prev[j] = EulerZyx(p.local[j], prev[j]);
      o << " " << prev[j].z() << " " << prev[j].y() << " " << prev[j].x();
    }
    o << "\n";
  }
  return o.str();
}

bool ExportBvh(const AnimationClip& clip, const std::string& filename, std::string* error) {
  if (clip.frames.empty() || !(clip.fps > 0)) {
    *error = filename + ": nothing to export (no frames or no frame rate)";
    return false;
  }
  return WriteFileAtomic(filename, BvhText(clip), error);
}

}  // namespace stride

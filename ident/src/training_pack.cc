#include "stride/ident/training_pack.h"

#include <cmath>
#include <cstdint>
#include <cstring>

#include "stride/engine/atomic_file.h"

namespace stride {

namespace {

constexpr char kMagic[8] = {'S', 'T', 'R', 'I', 'D', 'E', 'P', 'K'};

class Writer {
 public:
  void U32(uint32_t v) { Raw(&v, 4); }
  void F64(double v) { Raw(&v, 8); }
  void Str(const std::string& s) {
    U32(static_cast<uint32_t>(s.size()));
    Raw(s.data(), s.size());
  }
  void Mat(const Eigen::MatrixXd& m) {
    U32(static_cast<uint32_t>(m.rows()));
    U32(static_cast<uint32_t>(m.cols()));
    for (Eigen::Index i = 0; i < m.rows(); ++i)
      for (Eigen::Index j = 0; j < m.cols(); ++j) {
        const double f = m(i, j);
        Raw(&f, 8);
      }
  }
  void Vec(const std::vector<double>& v) {
    U32(static_cast<uint32_t>(v.size()));
    for (double x : v) F64(x);
  }
  std::string bytes;

 private:
  void Raw(const void* p, size_t n) { bytes.append(static_cast<const char*>(p), n); }
};

class Reader {
 public:
  explicit Reader(const std::string& b) : b_(b) {}
  bool ok = true;
  uint32_t U32() {
    uint32_t v = 0;
    Raw(&v, 4);
    return v;
  }
  double F64() {
    double v = 0;
    Raw(&v, 8);
    return v;
  }
  std::string Str() {
    const uint32_t n = U32();
    if (!Need(n)) return "";
    std::string s = b_.substr(pos_, n);
    pos_ += n;
    return s;
  }
  Eigen::MatrixXd Mat() {
    const uint32_t r = U32(), c = U32();
    // r * c * 8 can overflow 64 bits (found by pack_fuzzer): compare by division.
    const uint64_t cells_left = (b_.size() - pos_) / 8;
    if (!ok || (r != 0 && c > cells_left / r)) {
      ok = false;
      return {};
    }
    Eigen::MatrixXd m(r, c);
    for (uint32_t i = 0; i < r; ++i)
      for (uint32_t j = 0; j < c; ++j) {
        double f;
        Raw(&f, 8);
        m(i, j) = f;
      }
    return m;
  }
  std::vector<double> Vec() {
    const uint32_t n = U32();
    if (!ok || static_cast<uint64_t>(n) * 8 > b_.size() - pos_) {
      ok = false;
      return {};
    }
    std::vector<double> v(n);
    for (double& x : v) x = F64();
    return v;
  }
  bool AtEnd() const { return pos_ == b_.size(); }

 private:
  bool Need(size_t n) {
    if (!ok || n > b_.size() - pos_) ok = false;
    return ok;
  }
  void Raw(void* p, size_t n) {
    if (!Need(n)) {
      std::memset(p, 0, n);
      return;
    }
    std::memcpy(p, b_.data() + pos_, n);
    pos_ += n;
  }
  const std::string& b_;
  size_t pos_ = 0;
};

Eigen::MatrixXd Col(const Eigen::VectorXd& v) { return v; }

bool AllFinite(const std::vector<double>& v) {
  for (double x : v)
    if (!std::isfinite(x)) return false;
  return true;
}

}  // namespace

bool SaveTrainingPack(const TrainingData& data, const std::string& filename, std::string* error) {
  Writer w;
  w.bytes.append(kMagic, 8);
  w.U32(kTrainingPackVersion);
  w.F64(data.fs);
  w.Vec(data.stride_hz);
  w.Vec(data.speed);
  w.Vec(data.seconds);
  w.U32(static_cast<uint32_t>(data.clips.size()));
  for (const SampledClip& c : data.clips) {
    w.Str(c.name);
    w.Str(c.subject);
    w.Vec(c.positions);
    w.Mat(c.joints);
    w.Mat(c.velocity);
    w.Mat(c.sway);
    w.Mat(Col(c.height));
    w.Mat(Col(c.phase));
    w.Mat(Col(c.path_speed));
    w.Mat(Col(c.turn_rate));
    w.Vec(c.score_frames);
    w.Vec(c.score_samples);
    w.Mat(c.score_joints);
    w.Mat(c.score_sway);
  }
  return WriteFileAtomic(filename, w.bytes, error);
}

bool LoadTrainingPack(const std::string& filename, TrainingData* data, std::string* error) {
  std::string bytes;
  if (!ReadFile(filename, &bytes, error)) return false;
  return ParseTrainingPack(bytes, filename, data, error);
}

bool ParseTrainingPack(const std::string& bytes, const std::string& filename, TrainingData* data,
                       std::string* error) {
  if (bytes.size() < 12 || std::memcmp(bytes.data(), kMagic, 8) != 0) {
    *error = filename + ": not a Stride training pack (expected the bytes 'STRIDEPK' first)";
    return false;
  }
  Reader rd(bytes);
  rd.U32();
  rd.U32();  // the 8 magic bytes
  const uint32_t version = rd.U32();
  if (version != kTrainingPackVersion) {
    *error = filename + ": training pack version " + std::to_string(version) +
             " is not supported (expected " + std::to_string(kTrainingPackVersion) + ")";
    return false;
  }
  TrainingData d;
  d.fs = rd.F64();
  d.stride_hz = rd.Vec();
  d.speed = rd.Vec();
  d.seconds = rd.Vec();
  const uint32_t n = rd.U32();
  if (!rd.ok || n > 100000 || n != d.stride_hz.size() || n != d.speed.size() ||
      n != d.seconds.size()) {
    *error = filename + ": truncated or corrupt header (clip count)";
    return false;
  }
  for (uint32_t i = 0; i < n && rd.ok; ++i) {
    SampledClip c;
    c.name = rd.Str();
    c.subject = rd.Str();
    c.positions = rd.Vec();
    c.joints = rd.Mat();
    c.velocity = rd.Mat();
    c.sway = rd.Mat();
    const Eigen::MatrixXd height = rd.Mat(), phase = rd.Mat();
    const Eigen::MatrixXd path_speed = rd.Mat(), turn_rate = rd.Mat();
    if (!rd.ok) break;  // truncated: reported below (the matrices may be empty)
    if ((height.cols() != 1 || phase.cols() != 1 || path_speed.cols() != 1 ||
                  turn_rate.cols() != 1)) {
      *error = filename + ": clip " + std::to_string(i) +
               ": height, phase, speed and turn rate must be columns";
      return false;
    }
    c.height = height;
    c.phase = phase;
    c.path_speed = path_speed;
    c.turn_rate = turn_rate;
    c.score_frames = rd.Vec();
    c.score_samples = rd.Vec();
    c.score_joints = rd.Mat();
    c.score_sway = rd.Mat();
    const Eigen::Index t = c.joints.rows();
    if (rd.ok && (c.joints.cols() != 3 * kNumJoints || c.velocity.rows() != t ||
                  c.velocity.cols() != 3 || c.sway.rows() != t || c.height.rows() != t ||
                  c.phase.rows() != t || c.path_speed.rows() != t || c.turn_rate.rows() != t ||
                  static_cast<Eigen::Index>(c.positions.size()) != t || t < 2 ||
                  c.sway.cols() != 3 || c.score_samples.size() != c.score_frames.size() ||
                  c.score_joints.rows() != static_cast<Eigen::Index>(c.score_frames.size()) ||
                  c.score_joints.cols() != 3 * kNumJoints ||
                  c.score_sway.rows() != c.score_joints.rows() || c.score_sway.cols() != 3)) {
      *error = filename + ": clip " + std::to_string(i) + " (" + c.name + "): inconsistent sizes";
      return false;
    }
    if (rd.ok && !(AllFinite(c.positions) && c.joints.allFinite() && c.velocity.allFinite() &&
                   c.sway.allFinite() && c.height.allFinite() && c.phase.allFinite() &&
                   c.path_speed.allFinite() && c.turn_rate.allFinite() &&
                   AllFinite(c.score_frames) && AllFinite(c.score_samples) &&
                   c.score_joints.allFinite() && c.score_sway.allFinite())) {
      *error = filename + ": clip " + std::to_string(i) + " (" + c.name +
               "): expected finite numbers, found NaN or infinity";
      return false;
    }
    d.clips.push_back(std::move(c));
  }
  if (!rd.ok || !rd.AtEnd()) {
    *error = filename + ": truncated or corrupt (the data ends before, or runs past, its clips)";
    return false;
  }
  if (!(std::isfinite(d.fs) && d.fs > 0.0) || !AllFinite(d.stride_hz) || !AllFinite(d.speed) ||
      !AllFinite(d.seconds)) {
    *error = filename + ": expected a positive frame rate and finite clip figures in the header";
    return false;
  }
  *data = std::move(d);
  return true;
}

}  // namespace stride

#include "stride/engine/model_file.h"

#include <algorithm>
#include <map>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>

#include "stride/engine/atomic_file.h"
#include "json_error.h"

namespace stride {

namespace {

using nlohmann::json;

// A schema error: names the JSON location and what was expected.
struct SchemaError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

json MatrixJson(const Eigen::MatrixXd& m) {
  json rows = json::array();
  for (Eigen::Index i = 0; i < m.rows(); ++i) {
    json row = json::array();
    for (Eigen::Index j = 0; j < m.cols(); ++j) row.push_back(m(i, j));
    rows.push_back(std::move(row));
  }
  // Keep the column count for matrices with zero rows or columns.
  return json{{"rows", m.rows()}, {"cols", m.cols()}, {"data", rows}};
}

json VectorJson(const Eigen::VectorXd& v) {
  return json(std::vector<double>(v.data(), v.data() + v.size()));
}

const json& Field(const json& j, const std::string& key, const std::string& where) {
  if (!j.is_object() || !j.contains(key))
    throw SchemaError(where + ": missing field '" + key + "'");
  return j.at(key);
}

double Number(const json& j, const std::string& where) {
  if (!j.is_number()) throw SchemaError(where + ": expected a number");
  return j.get<double>();
}

int Integer(const json& j, const std::string& where) {
  if (!j.is_number_integer()) throw SchemaError(where + ": expected an integer");
  return j.get<int>();
}

std::string String(const json& j, const std::string& where) {
  if (!j.is_string()) throw SchemaError(where + ": expected a string");
  return j.get<std::string>();
}

Eigen::MatrixXd Matrix(const json& j, const std::string& where) {
  const int rows = Integer(Field(j, "rows", where), where + ".rows");
  const int cols = Integer(Field(j, "cols", where), where + ".cols");
  const json& data = Field(j, "data", where);
  if (rows < 0 || cols < 0 || rows > 100000 || cols > 100000 || !data.is_array() ||
      static_cast<int>(data.size()) != rows) {
    throw SchemaError(where + ": expected " + std::to_string(rows) + " rows of data");
  }
  // Check every row's length before allocating, so the size fields cannot ask for more memory
  // than the file actually holds (found by the model fuzzer).
  for (int i = 0; i < rows; ++i) {
    const json& row = data[i];
    if (!row.is_array() || static_cast<int>(row.size()) != cols) {
      throw SchemaError(where + ": row " + std::to_string(i) + ": expected " +
                        std::to_string(cols) + " numbers");
    }
  }
  Eigen::MatrixXd m(rows, cols);
  for (int i = 0; i < rows; ++i) {
    for (int k = 0; k < cols; ++k) m(i, k) = Number(data[i][k], where);
  }
  return m;
}

Eigen::VectorXd Vector(const json& j, const std::string& where) {
  if (!j.is_array()) throw SchemaError(where + ": expected an array of numbers");
  Eigen::VectorXd v(j.size());
  for (size_t i = 0; i < j.size(); ++i) v[i] = Number(j[i], where);
  return v;
}

Eigen::Vector3d Vector3(const json& j, const std::string& where) {
  const Eigen::VectorXd v = Vector(j, where);
  if (v.size() != 3) throw SchemaError(where + ": expected 3 numbers");
  return v;
}

const char* KindName(SubsystemKind k) {
  switch (k) {
    case SubsystemKind::kSp:
      return "sp";
    case SubsystemKind::kPelvisDriven:
      return "pelvis_driven";
    case SubsystemKind::kNeckDriven:
      return "neck_driven";
    case SubsystemKind::kOscillator:
      return "oscillator";
  }
  return "?";
}

SubsystemKind KindFromName(const std::string& s, const std::string& where) {
  for (SubsystemKind k : {SubsystemKind::kSp, SubsystemKind::kPelvisDriven,
                          SubsystemKind::kNeckDriven, SubsystemKind::kOscillator}) {
    if (s == KindName(k)) return k;
  }
  throw SchemaError(where + ": unknown kind '" + s + "'");
}

}  // namespace

std::string WalkModelToJson(const WalkModel& m) {
  json j;
  j["format"] = "stride-walk-model";
  j["version"] = m.version;
  j["program_version"] = m.program_version;
  j["clips"] = m.clips;
  // Skeleton: names, parents and offsets of the 23 joints.
  json joints = json::array();
  for (int i = 0; i < kNumJoints; ++i) {
    joints.push_back({{"name", kJointNames[i]},
                      {"parent", kJointParents[i]},
                      {"offset", VectorJson(m.skeleton.offsets[i])},
                      {"end_offset", VectorJson(m.skeleton.end_offsets[i])}});
  }
  j["skeleton"] = {{"units", "m"}, {"joints", joints}};
  const ModelOptions& o = m.options;
  j["options"] = {{"rate_hz", o.rate_hz},
                  {"samples_per_stride", o.samples_per_stride},
                  {"path_cutoff_hz", o.path_cutoff_hz},
                  {"phase_harmonics", o.phase_harmonics},
                  {"velocity_inputs", o.velocity_inputs},
                  {"max_pole_radius", o.max_pole_radius},
                  {"bd_method", o.bd_method},
                  {"bd_ridge", o.bd_ridge},
                  {"unit_scale", o.unit_scale},
                  {"speed_harmonics", o.speed_harmonics},
                  {"speed_min", o.speed_min},
                  {"speed_max", o.speed_max},
                  {"slow_margin", o.slow_margin},
                  {"subject_balance", o.subject_balance},
                  {"turn_input", o.turn_input},
                  {"turn_rate_limit", o.turn_rate_limit},
                  {"phase_lift", o.phase_lift},
                  {"trial_offsets", o.trial_offsets},
                  {"mirror_training", o.mirror_training},
                  {"warm_up_gain", o.warm_up_gain}};
  if (!o.pole_radius.empty()) j["options"]["pole_radius"] = o.pole_radius;
  if (!o.bd_ridges.empty()) j["options"]["bd_ridges"] = o.bd_ridges;
  j["cadence"] = {{"intercept", m.cadence.intercept},
                  {"slope", m.cadence.slope},
                  {"min_speed", m.cadence.min_speed},
                  {"max_speed", m.cadence.max_speed}};
  j["toe_floor_height"] = m.toe_floor_height;
  json subs = json::array();
  for (const Subsystem& s : m.subsystems) {
    subs.push_back({{"name", s.name},
                    {"kind", KindName(s.kind)},
                    {"joints", s.joints},
                    {"order", s.order()},
                    {"alpha", s.alpha},
                    {"suggested_order", s.suggested_order},
                    {"A", MatrixJson(s.model.A)},
                    {"B", MatrixJson(s.model.B)},
                    {"C", MatrixJson(s.model.C)},
                    {"D", MatrixJson(s.model.D)},
                    {"input_mean", VectorJson(s.input_mean)},
                    {"output_mean", VectorJson(s.output_mean)},
                    {"state_mean", VectorJson(s.state_mean)},
                    {"state_cov", MatrixJson(s.state_cov)},
                    {"bias_var", VectorJson(s.bias_var)},
                    {"noise_var", VectorJson(s.noise_var)},
                    {"singular_values", VectorJson(s.singular_values)},
                    {"radius_before", s.radius_before},
                    {"reference_state", VectorJson(s.reference_state)},
                    {"held_out", s.held_out}});
    if (s.phase_readout.size() > 0) subs.back()["phase_readout"] = MatrixJson(s.phase_readout);
    if (s.gain_var > 0.0) subs.back()["gain_var"] = s.gain_var;
  }
  j["subsystems"] = subs;
  return j.dump(1);
}

bool WalkModelFromJson(const std::string& text, const std::string& source, WalkModel* out,
                       std::string* error) {
  json j;
  try {
    j = json::parse(text);
  } catch (const json::exception& e) {
    if (error) *error = internal::JsonError(source, text, e);
    return false;
  }
  WalkModel m;
  try {
    if (!j.is_object() || !j.contains("format") || j["format"] != "stride-walk-model") {
      throw SchemaError("expected a Stride model file (field \"format\": \"stride-walk-model\")");
    }
    m.version = Integer(Field(j, "version", "file"), "version");
    if (m.version != kModelFileVersion) {
      throw SchemaError("version " + std::to_string(m.version) + " is not supported (expected " +
                        std::to_string(kModelFileVersion) + ")");
    }
    m.program_version = String(Field(j, "program_version", "file"), "program_version");
    for (const json& c : Field(j, "clips", "file")) m.clips.push_back(String(c, "clips"));
    const json& joints = Field(Field(j, "skeleton", "file"), "joints", "skeleton");
    if (!joints.is_array() || joints.size() != kNumJoints) {
      throw SchemaError("skeleton.joints: expected " + std::to_string(kNumJoints) + " joints");
    }
    for (int i = 0; i < kNumJoints; ++i) {
      const std::string w = "skeleton.joints[" + std::to_string(i) + "]";
      if (String(Field(joints[i], "name", w), w) != kJointNames[i] ||
          Integer(Field(joints[i], "parent", w), w) != kJointParents[i]) {
        throw SchemaError(w + ": expected joint " + kJointNames[i] + " with parent " +
                          std::to_string(kJointParents[i]));
      }
      m.skeleton.offsets[i] = Vector3(Field(joints[i], "offset", w), w + ".offset");
      m.skeleton.end_offsets[i] = Vector3(Field(joints[i], "end_offset", w), w + ".end_offset");
    }
    const json& o = Field(j, "options", "file");
    m.options.rate_hz = Number(Field(o, "rate_hz", "options"), "options.rate_hz");
    m.options.samples_per_stride = Integer(Field(o, "samples_per_stride", "options"), "options");
    m.options.path_cutoff_hz = Number(Field(o, "path_cutoff_hz", "options"), "options");
    m.options.phase_harmonics = Integer(Field(o, "phase_harmonics", "options"), "options");
    const json& vel = Field(o, "velocity_inputs", "options");
    if (!vel.is_boolean()) throw SchemaError("options.velocity_inputs: expected true or false");
    m.options.velocity_inputs = vel.get<bool>();
    m.options.max_pole_radius = Number(Field(o, "max_pole_radius", "options"), "options");
    m.options.bd_method = String(Field(o, "bd_method", "options"), "options.bd_method");
    m.options.unit_scale = Number(Field(o, "unit_scale", "options"), "options.unit_scale");
    // Added later: optional, absent means off.
    m.options.speed_harmonics = -1;
    m.options.bd_ridge = 1e-14;
    m.options.speed_min = m.options.speed_max = 0.0;
    m.options.slow_margin = 0.0;
    m.options.subject_balance = 0.0;
    m.options.turn_input = false;
    m.options.turn_rate_limit = 0.0;
    m.options.phase_lift = 0;
    m.options.trial_offsets = false;
    m.options.mirror_training = false;
    m.options.warm_up_gain = false;
    // Per driven subsystem: {"left_arm": 0.7, ...}, each value checked by `ok`.
    auto per_subsystem = [&o](const char* key, const char* what, const std::string& expects,
                              bool (*ok)(double)) {
      std::map<std::string, double> out;
      if (!o.contains(key)) return out;
      const std::string field = std::string("options.") + key;
      const json& values = o[key];
      if (!values.is_object())
        throw SchemaError(field + ": expected an object of subsystem names to " + what);
      for (const auto& [name, value] : values.items()) {
        const std::string where = field + "." + name;
        if (!IsDrivenSubsystem(name))
          throw SchemaError(where + ": expected a driven subsystem (sp, left_leg, right_leg, "
                            "spine, left_arm, right_arm)");
        const double v = Number(value, where);
        if (!ok(v)) throw SchemaError(where + ": expected " + expects);
        out[name] = v;
      }
      return out;
    };
    m.options.pole_radius = per_subsystem("pole_radius", "radii", "a radius in (0, 1)",
                                          [](double r) { return r > 0.0 && r < 1.0; });
    m.options.bd_ridges = per_subsystem("bd_ridges", "ridges", "a number in [0, 1)",
                                        [](double r) { return r >= 0.0 && r < 1.0; });
    if (o.contains("speed_harmonics"))
      m.options.speed_harmonics = Integer(o["speed_harmonics"], "options.speed_harmonics");
    if (o.contains("bd_ridge")) {
      m.options.bd_ridge = Number(o["bd_ridge"], "options.bd_ridge");
      if (!(m.options.bd_ridge >= 0.0 && m.options.bd_ridge < 1.0))
        throw SchemaError("options.bd_ridge: expected a number in [0, 1)");
    }
    if (o.contains("phase_lift"))
      m.options.phase_lift = Integer(o["phase_lift"], "options.phase_lift");
    if (o.contains("speed_min")) m.options.speed_min = Number(o["speed_min"], "options.speed_min");
    if (o.contains("speed_max")) m.options.speed_max = Number(o["speed_max"], "options.speed_max");
    if (o.contains("slow_margin")) {
      m.options.slow_margin = Number(o["slow_margin"], "options.slow_margin");
      if (!(m.options.slow_margin >= 0.0 && m.options.slow_margin <= 10.0))
        throw SchemaError("options.slow_margin: expected a fraction of the speed range in [0, 10]");
    }
    if (o.contains("subject_balance")) {
      m.options.subject_balance = Number(o["subject_balance"], "options.subject_balance");
      if (!(m.options.subject_balance >= 0.0 && m.options.subject_balance <= 1.0))
        throw SchemaError("options.subject_balance: expected a number in [0, 1]");
    }
    if (o.contains("turn_rate_limit")) {
      m.options.turn_rate_limit = Number(o["turn_rate_limit"], "options.turn_rate_limit");
      if (!(m.options.turn_rate_limit >= 0.0 && m.options.turn_rate_limit < 100.0))
        throw SchemaError("options.turn_rate_limit: expected a turn rate in [0, 100) rad/s");
    }
    for (auto [key, flag] : {std::pair<const char*, bool*>{"turn_input", &m.options.turn_input},
                             {"trial_offsets", &m.options.trial_offsets},
                             {"mirror_training", &m.options.mirror_training},
                             {"warm_up_gain", &m.options.warm_up_gain}}) {
      if (!o.contains(key)) continue;
      if (!o[key].is_boolean())
        throw SchemaError(std::string("options.") + key + ": expected true or false");
      *flag = o[key].get<bool>();
    }
    const json& c = Field(j, "cadence", "file");
    m.cadence.intercept = Number(Field(c, "intercept", "cadence"), "cadence.intercept");
    m.cadence.slope = Number(Field(c, "slope", "cadence"), "cadence.slope");
    m.cadence.min_speed = Number(Field(c, "min_speed", "cadence"), "cadence.min_speed");
    m.cadence.max_speed = Number(Field(c, "max_speed", "cadence"), "cadence.max_speed");
    if (j.contains("toe_floor_height")) {
      m.toe_floor_height = Number(j["toe_floor_height"], "toe_floor_height");
      if (!(m.toe_floor_height > -0.5 && m.toe_floor_height < 0.5))
        throw SchemaError("toe_floor_height: expected metres between -0.5 and 0.5");
    }
    const json& subs = Field(j, "subsystems", "file");
    if (!subs.is_array()) throw SchemaError("subsystems: expected an array");
    for (size_t i = 0; i < subs.size(); ++i) {
      const json& s = subs[i];
      const std::string w = "subsystems[" + std::to_string(i) + "]";
      Subsystem sub;
      sub.name = String(Field(s, "name", w), w + ".name");
      const std::string ws = "subsystem " + sub.name;
      sub.kind = KindFromName(String(Field(s, "kind", ws), ws + ".kind"), ws + ".kind");
      for (const json& jt : Field(s, "joints", ws)) {
        const int ji = Integer(jt, ws + ".joints");
        if (ji < 0 || ji >= kNumJoints) throw SchemaError(ws + ".joints: index out of range");
        sub.joints.push_back(ji);
      }
      sub.alpha = Integer(Field(s, "alpha", ws), ws + ".alpha");
      sub.suggested_order = Integer(Field(s, "suggested_order", ws), ws + ".suggested_order");
      sub.model.A = Matrix(Field(s, "A", ws), ws + ".A");
      sub.model.B = Matrix(Field(s, "B", ws), ws + ".B");
      sub.model.C = Matrix(Field(s, "C", ws), ws + ".C");
      sub.model.D = Matrix(Field(s, "D", ws), ws + ".D");
      sub.input_mean = Vector(Field(s, "input_mean", ws), ws + ".input_mean");
      sub.output_mean = Vector(Field(s, "output_mean", ws), ws + ".output_mean");
      sub.state_mean = Vector(Field(s, "state_mean", ws), ws + ".state_mean");
      sub.state_cov = Matrix(Field(s, "state_cov", ws), ws + ".state_cov");
      sub.bias_var = Vector(Field(s, "bias_var", ws), ws + ".bias_var");
      sub.noise_var = Vector(Field(s, "noise_var", ws), ws + ".noise_var");
      sub.singular_values = Vector(Field(s, "singular_values", ws), ws + ".singular_values");
      sub.radius_before = Number(Field(s, "radius_before", ws), ws + ".radius_before");
      sub.gain_var = 0.0;
      if (s.contains("gain_var")) {
        sub.gain_var = Number(s["gain_var"], ws + ".gain_var");
        if (!(sub.gain_var >= 0.0 && sub.gain_var <= 1e6))
          throw SchemaError(ws + ".gain_var: expected a variance in [0, 1e6]");
      }
      if (s.contains("reference_state")) {
        sub.reference_state = Vector(s["reference_state"], ws + ".reference_state");
        if (sub.reference_state.size() != 0 && sub.reference_state.size() != sub.model.order())
          throw SchemaError(ws + ".reference_state: expected " + std::to_string(sub.model.order()) +
                            " numbers (the order)");
      }
      if (s.contains("phase_readout") && !s["phase_readout"].empty()) {
        sub.phase_readout = Matrix(s["phase_readout"], ws + ".phase_readout");
        if (sub.phase_readout.rows() != 4 || sub.phase_readout.cols() != sub.model.order())
          throw SchemaError(ws + ".phase_readout: expected 4 rows of " +
                            std::to_string(sub.model.order()) + " numbers (the order)");
      }
      const json& ho = Field(s, "held_out", ws);
      if (!ho.is_object()) throw SchemaError(ws + ".held_out: expected an object");
      for (auto it = ho.begin(); it != ho.end(); ++it) {
        sub.held_out[it.key()] = Number(it.value(), ws + ".held_out." + it.key());
      }
      if (Integer(Field(s, "order", ws), ws + ".order") != sub.order()) {
        throw SchemaError(ws + ".order: does not match the size of A");
      }
      m.subsystems.push_back(std::move(sub));
    }
    std::string why;
    if (!ValidateWalkModel(m, &why)) throw SchemaError(why);
  } catch (const SchemaError& e) {
    if (error) *error = source + ": " + e.what();
    return false;
  } catch (const std::exception& e) {
    // json::exception, or bad_alloc on absurd sizes: never across the module boundary.
    if (error) *error = source + ": " + e.what();
    return false;
  }
  *out = std::move(m);
  return true;
}

bool SaveWalkModel(const std::string& path, const WalkModel& model, std::string* error) {
  return WriteFileAtomic(path, WalkModelToJson(model) + "\n", error);
}

bool LoadWalkModel(const std::string& path, WalkModel* model, std::string* error) {
  std::string text;
  if (!ReadFile(path, &text, error)) return false;
  return WalkModelFromJson(text, path, model, error);
}

}  // namespace stride

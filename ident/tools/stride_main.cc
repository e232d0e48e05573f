// stride: the command-line tool. `stride fit`, `stride eval`, `stride sysid`.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "cli_util.h"
#include "stride/engine/model_file.h"
#include "stride/ident/clip.h"
#include "stride/ident/evaluate.h"
#include "stride/ident/sysid_csv.h"
#include "stride/ident/training_pack.h"
#include "stride/ident/walk_fit.h"

int CmdSynth(const std::vector<std::string>& args);

namespace {

using nlohmann::json;
using stride::Evaluation;
using stride::Scores;
using namespace stride_cli;  // NOLINT: the tool's own helpers

constexpr const char* kUsage =
    "stride " STRIDE_VERSION
    " - linear state-space models of human walking\n"
    "\n"
    "usage:\n"
    "  stride fit CLIPS... --out MODEL [options]   identify a walking model from BVH clips\n"
    "  stride eval --model MODEL [--json] CLIPS... score a model on BVH clips\n"
    "  stride sysid --order N --alpha K [--json] EXPERIMENT.csv...\n"
    "                                              multi-experiment PO-MOESP on CSV data\n"
    "  stride synth --path FILE|preset:NAME --out FILE.glb|.gltf|.bvh [options]\n"
    "                                              walk a path and export the walk\n"
    "  stride synth --report                       gait realism against the mocap\n"
    "  stride COMMAND --help                       options of one command\n";

constexpr const char* kFitUsage =
    "usage: stride fit CLIPS... --out MODEL [options]\n"
    "  CLIPS are BVH files or folders of them; the subject is the file name's prefix (07_01 -> "
    "07).\n"
    "  Prints leave-one-subject-out held-out figures per subsystem and stores them in MODEL.\n"
    "options:\n"
    "  --out MODEL           model file to write (JSON, written atomically)\n"
    "  --rate HZ             output rate of the models in real time (default 30)\n"
    "  --alpha N             Hankel block rows for every subsystem (default 12; oscillator 16)\n"
    "  --order NAME=N        order of one subsystem (repeatable; NAME in sp, left_leg, right_leg,\n"
    "                        spine, left_arm, right_arm, oscillator)\n"
    "  --samples-per-stride N  canonical gait time with N samples per stride; 0 = real time (32)\n"
    "  --harmonics H         gait-phase inputs sin/cos of H harmonics (default 0 = none)\n"
    "  --no-velocity         no pelvis velocity/height inputs for the chains\n"
    "  --bd ls|eq9           B and D by least squares (default) or by the paper's eq. 9\n"
    "  --max-radius R        pole radius limit of driven models (default 0.5)\n"
    "  --cutoff HZ           low-pass cutoff of the main pelvis path (default 0.25)\n"
    "  --seed-faithful       the paper's configuration: real time, pelvis rotation only, eq. 9\n"
    "  --unit-scale S        metres per BVH unit (default 0.056444, CMU)\n"
    "  --joint-map FILE      joint names for non-CMU skeletons ('StrideName SourceName' lines)\n"
    "  --no-held-out         skip the leave-one-subject-out folds\n"
    "  --pack FILE           also write the training pack: the resampled training signals the\n"
    "                        viewer re-identifies from (order and alpha changes without mocap)\n"
    "  --quiet               no progress bar\n";

constexpr const char* kEvalUsage =
    "usage: stride eval --model MODEL [--json] [--joint-map FILE] CLIPS...\n"
    "  Warm-up on the first 0.5 s of each clip, free simulation scored on the rest; per subsystem\n"
    "  fit %, RMS geodesic joint error, with measured inputs and in the cascade from the true\n"
    "  pelvis path, beside the B = 0 and mean-pose baselines.\n";

constexpr const char* kSysidUsage =
    "usage: stride sysid --order N --alpha K [--json] [--bd ls|eq9] EXPERIMENT.csv...\n"
    "  One CSV per experiment with a header row: columns u... are inputs, y... outputs. No u\n"
    "  column gives an autonomous model. Prints A, B, C, D, the singular values and each\n"
    "  experiment's simulation fit % (x0 by least squares).\n";

void PrintTable(const Evaluation& e, std::ostream& out) {
  char line[256];
  std::snprintf(line, sizeof line, "%-11s | %28s | %28s\n", "", "measured inputs",
                "cascade from the pelvis path");
  out << line;
  std::snprintf(line, sizeof line, "%-11s | %6s %6s %7s %7s | %6s %6s %7s %7s\n", "subsystem",
                "fit%", "err°", "fitB=0", "mean°", "fit%", "err°", "fitB=0", "mean°");
  out << line << std::string(72, '-') << "\n";
  for (const std::string& name : stride::SubsystemNames()) {
    const auto it = e.subsystems.find(name);
    if (it == e.subsystems.end()) continue;
    const Scores& m = it->second.measured;
    const Scores& c = it->second.cascade;
    std::snprintf(line, sizeof line, "%-11s | %6s %6s %7s %7s | %6s %6s %7s %7s\n", name.c_str(),
                  Num(m.fit).c_str(), Num(m.angle_err_deg).c_str(), Num(m.fit_b0).c_str(),
                  Num(m.mean_pose_err_deg).c_str(), Num(c.fit).c_str(),
                  Num(c.angle_err_deg).c_str(), Num(c.fit_b0).c_str(),
                  Num(c.mean_pose_err_deg).c_str());
    out << line;
  }
}

json ScoresJson(const Scores& s) {
  auto num = [](double v) { return std::isfinite(v) ? json(v) : json(nullptr); };
  return {{"fit", num(s.fit)},
          {"angle_err_deg", num(s.angle_err_deg)},
          {"fit_b0", num(s.fit_b0)},
          {"mean_pose_err_deg", num(s.mean_pose_err_deg)}};
}

json ChainsJson(const std::map<std::string, stride::SubsystemScores>& m) {
  json j = json::object();
  for (const auto& [name, sc] : m)
    j[name] = {{"measured", ScoresJson(sc.measured)}, {"cascade", ScoresJson(sc.cascade)}};
  return j;
}

int CmdFit(const std::vector<std::string>& args) {
  stride::FitOptions opts;
  std::vector<std::string> clips;
  std::string out, joint_map, pack;
  bool quiet = false;
  int alpha = 0;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    auto value = [&](std::string* v) {
      if (i + 1 >= args.size()) return false;
      *v = args[++i];
      return true;
    };
    std::string v;
    if (a == "--help" || a == "-h") {
      std::cout << kFitUsage;
      return 0;
    } else if (a == "--out") {
      if (!value(&out)) return Fail("--out needs a file name");
    } else if (a == "--rate") {
      if (!value(&v) || !ParseDouble(v, &opts.model.rate_hz) || opts.model.rate_hz < 5 ||
          opts.model.rate_hz > 120) {
        return Fail("--rate expects a rate in Hz between 5 and 120");
      }
    } else if (a == "--alpha") {
      if (!value(&v) || !ParseInt(v, &alpha) || alpha < 2 || alpha > 200)
        return Fail("--alpha expects an integer in [2, 200]");
    } else if (a == "--order") {
      if (!value(&v)) return Fail("--order expects NAME=N");
      std::istringstream list(v);
      std::string item;
      while (std::getline(list, item, ',')) {
        const size_t eq = item.find('=');
        int n = 0;
        const std::string name = item.substr(0, eq);
        const auto& names = stride::SubsystemNames();
        if (eq == std::string::npos || !ParseInt(item.substr(eq + 1), &n) || n < 1 ||
            std::find(names.begin(), names.end(), name) == names.end()) {
          return Fail(
              "--order expects NAME=N with NAME in sp, left_leg, right_leg, spine, left_arm, "
              "right_arm, "
              "oscillator and N >= 1, got '" +
              item + "'");
        }
        opts.orders[name] = n;
      }
    } else if (a == "--samples-per-stride") {
      if (!value(&v) || !ParseInt(v, &opts.model.samples_per_stride) ||
          opts.model.samples_per_stride < 0 ||
          (opts.model.samples_per_stride > 0 && opts.model.samples_per_stride < 8) ||
          opts.model.samples_per_stride > 200) {
        return Fail("--samples-per-stride expects 0 or an integer in [8, 200]");
      }
    } else if (a == "--harmonics") {
      if (!value(&v) || !ParseInt(v, &opts.model.phase_harmonics) ||
          opts.model.phase_harmonics < 0 || opts.model.phase_harmonics > 6) {
        return Fail("--harmonics expects an integer in [0, 6]");
      }
    } else if (a == "--no-velocity") {
      opts.model.velocity_inputs = false;
    } else if (a == "--bd") {
      if (!value(&v) || (v != "ls" && v != "eq9")) return Fail("--bd expects ls or eq9");
      opts.model.bd_method = v;
    } else if (a == "--max-radius") {
      if (!value(&v) || !ParseDouble(v, &opts.model.max_pole_radius) ||
          opts.model.max_pole_radius <= 0 || opts.model.max_pole_radius >= 1) {
        return Fail("--max-radius expects a number in (0, 1)");
      }
    } else if (a == "--cutoff") {
      if (!value(&v) || !ParseDouble(v, &opts.model.path_cutoff_hz) ||
          opts.model.path_cutoff_hz < 0.05 || opts.model.path_cutoff_hz > 2) {
        return Fail("--cutoff expects a frequency in Hz between 0.05 and 2");
      }
    } else if (a == "--unit-scale") {
      if (!value(&v) || !ParseDouble(v, &opts.model.unit_scale) || opts.model.unit_scale <= 0) {
        return Fail("--unit-scale expects a positive number (metres per file unit)");
      }
    } else if (a == "--seed-faithful") {
      const double rate = opts.model.rate_hz, scale = opts.model.unit_scale;
      opts.model = stride::SeedFaithfulOptions();
      opts.model.rate_hz = rate;
      opts.model.unit_scale = scale;
    } else if (a == "--joint-map") {
      if (!value(&joint_map)) return Fail("--joint-map needs a file name");
    } else if (a == "--no-held-out") {
      opts.held_out = false;
    } else if (a == "--pack") {
      if (!value(&pack)) return Fail("--pack needs a file name");
    } else if (a == "--quiet") {
      quiet = true;
    } else if (!a.empty() && a[0] == '-') {
      return Fail("fit: unknown option '" + a + "' (see stride fit --help)");
    } else {
      clips.push_back(a);
    }
  }
  if (out.empty()) return Fail("fit: --out MODEL is required (see stride fit --help)");
  clips = ExpandClips(clips);
  if (clips.empty()) return Fail("fit: no clips given");
  if (alpha > 0)
    for (const std::string& n : stride::SubsystemNames()) opts.alphas[n] = alpha;
  stride::JointMap map = stride::JointMap::Cmu();
  std::string error;
  if (!joint_map.empty() && !stride::LoadJointMap(joint_map, &map, &error)) return Fail(error);
  std::vector<stride::Clip> loaded;
  if (!LoadClips(clips, map, opts.model.unit_scale, &loaded, &error)) return Fail(error);
  ProgressBar bar(!quiet);
  opts.progress = [&bar](double f, const std::string& w) { bar(f, w); };
  stride::Evaluation held_out;
  stride::WalkModel model;
  try {
    model = stride::FitWalkModel(loaded, opts, &held_out);
  } catch (const std::exception& e) {
    return Fail(std::string("fit: ") + e.what());
  }
  if (!stride::SaveWalkModel(out, model, &error)) return Fail(error);
  std::cout << "fitted " << loaded.size() << " clips; model written to " << out << "\n";
  if (!pack.empty()) {
    if (!stride::SaveTrainingPack(stride::PrepareClips(loaded, opts.model), pack, &error))
      return Fail(error);
    std::cout << "training pack (for live re-identification) written to " << pack << "\n";
  }
  std::cout << "orders:";
  for (const stride::Subsystem& s : model.subsystems) {
    std::cout << " " << s.name << "=" << s.order() << " (alpha " << s.alpha << ", suggested "
              << s.suggested_order << ", radius " << Num(s.radius_before, 3) << ")";
  }
  std::cout << "\n";
  if (!held_out.clips.empty()) {
    std::cout << "\nleave-one-subject-out held-out figures (warm-up 0.5 s, free simulation):\n";
    PrintTable(held_out, std::cout);
  }
  return 0;
}

int CmdEval(const std::vector<std::string>& args) {
  std::string model_path, joint_map;
  bool as_json = false;
  std::vector<std::string> clips;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a == "--help" || a == "-h") {
      std::cout << kEvalUsage;
      return 0;
    } else if (a == "--model") {
      if (i + 1 >= args.size()) return Fail("--model needs a file name");
      model_path = args[++i];
    } else if (a == "--json") {
      as_json = true;
    } else if (a == "--joint-map") {
      if (i + 1 >= args.size()) return Fail("--joint-map needs a file name");
      joint_map = args[++i];
    } else if (!a.empty() && a[0] == '-') {
      return Fail("eval: unknown option '" + a + "' (see stride eval --help)");
    } else {
      clips.push_back(a);
    }
  }
  if (model_path.empty()) return Fail("eval: --model MODEL is required");
  clips = ExpandClips(clips);
  if (clips.empty()) return Fail("eval: no clips given");
  std::string error;
  stride::WalkModel model;
  if (!stride::LoadWalkModel(model_path, &model, &error)) return Fail(error);
  stride::JointMap map = stride::JointMap::Cmu();
  if (!joint_map.empty() && !stride::LoadJointMap(joint_map, &map, &error)) return Fail(error);
  std::vector<stride::Clip> loaded;
  if (!LoadClips(clips, map, model.options.unit_scale, &loaded, &error)) return Fail(error);
  stride::Evaluation e;
  try {
    const stride::TrainingData data = stride::PrepareClips(loaded, model.options);
    e = stride::Evaluate(model, data.clips, data.fs);
  } catch (const std::exception& ex) {
    return Fail(std::string("eval: ") + ex.what());
  }
  if (as_json) {
    json j;
    j["chains"] = ChainsJson(e.subsystems);
    j["clips"] = json::array();
    for (const stride::ClipEvaluation& c : e.clips)
      j["clips"].push_back({{"name", c.name}, {"chains", ChainsJson(c.subsystems)}});
    std::cout << j.dump() << "\n";
  } else {
    PrintTable(e, std::cout);
  }
  return 0;
}

json MatrixJson(const Eigen::MatrixXd& m) {
  json rows = json::array();
  for (Eigen::Index i = 0; i < m.rows(); ++i) {
    json r = json::array();
    for (Eigen::Index k = 0; k < m.cols(); ++k) r.push_back(m(i, k));
    rows.push_back(r);
  }
  return rows;
}

int CmdSysid(const std::vector<std::string>& args) {
  int order = 0, alpha = 0;
  bool as_json = false, ls = true;
  std::vector<std::string> files;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a == "--help" || a == "-h") {
      std::cout << kSysidUsage;
      return 0;
    } else if (a == "--order") {
      if (i + 1 >= args.size() || !ParseInt(args[++i], &order) || order < 1)
        return Fail("--order expects N >= 1");
    } else if (a == "--alpha") {
      if (i + 1 >= args.size() || !ParseInt(args[++i], &alpha) || alpha < 2)
        return Fail("--alpha expects K >= 2");
    } else if (a == "--json") {
      as_json = true;
    } else if (a == "--bd") {
      if (i + 1 >= args.size() || (args[i + 1] != "ls" && args[i + 1] != "eq9"))
        return Fail("--bd expects ls or eq9");
      ls = args[++i] == "ls";
    } else if (!a.empty() && a[0] == '-') {
      return Fail("sysid: unknown option '" + a + "' (see stride sysid --help)");
    } else {
      files.push_back(a);
    }
  }
  if (order < 1 || alpha < 2)
    return Fail("sysid: --order N and --alpha K are required (see stride sysid --help)");
  if (files.empty()) return Fail("sysid: no experiment files given");
  std::vector<stride::Experiment> exps;
  std::vector<std::string> in0, out0;
  for (const std::string& f : files) {
    stride::Experiment e;
    std::vector<std::string> in, out;
    std::string error;
    if (!stride::ReadExperimentCsv(f, &e, &in, &out, &error)) return Fail(error);
    if (!exps.empty() && (in != in0 || out != out0)) {
      return Fail(f + ": columns differ from " + files[0] +
                  " (every experiment needs the same u/y columns)");
    }
    in0 = in;
    out0 = out;
    exps.push_back(std::move(e));
  }
  stride::SysidResult r;
  try {
    r = stride::Sysid(exps, order, alpha, ls);
  } catch (const std::exception& e) {
    return Fail(std::string("sysid: ") + e.what());
  }
  if (as_json) {
    json j;
    j["A"] = MatrixJson(r.model.A);
    j["B"] = MatrixJson(r.model.B);
    j["C"] = MatrixJson(r.model.C);
    j["D"] = MatrixJson(r.model.D);
    j["singular_values"] = std::vector<double>(r.singular_values.data(),
                                               r.singular_values.data() + r.singular_values.size());
    j["fit"] = r.fit;
    std::cout << j.dump() << "\n";
  } else {
    Eigen::IOFormat fmt(6, 0, "  ", "\n", "  ");
    std::cout << "A =\n"
              << r.model.A.format(fmt) << "\nB =\n"
              << r.model.B.format(fmt) << "\nC =\n"
              << r.model.C.format(fmt) << "\nD =\n"
              << r.model.D.format(fmt) << "\nsingular values:";
    for (Eigen::Index i = 0; i < r.singular_values.size(); ++i)
      std::cout << " " << r.singular_values[i];
    std::cout << "\nfit %:";
    for (double f : r.fit) std::cout << " " << Num(f, 2);
    std::cout << "\n";
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> args(argv + 1, argv + argc);
  if (args.empty()) {
    std::cerr << kUsage;
    return 2;
  }
  const std::string cmd = args[0];
  args.erase(args.begin());
  if (cmd == "--help" || cmd == "-h" || cmd == "help") {
    std::cout << kUsage;
    return 0;
  }
  if (cmd == "--version") {
    std::cout << "stride " STRIDE_VERSION "\n";
    return 0;
  }
  if (cmd == "fit") return CmdFit(args);
  if (cmd == "eval") return CmdEval(args);
  if (cmd == "sysid") return CmdSysid(args);
  if (cmd == "synth") return CmdSynth(args);
  std::cerr << "stride: unknown command '" << cmd << "'\n" << kUsage;
  return 2;
}

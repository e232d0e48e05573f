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
#include "stride/engine/atomic_file.h"
#include "stride/engine/model_file.h"
#include "stride/ident/clip.h"
#include "stride/ident/evaluate.h"
#include "stride/ident/model_selection.h"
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
    "  stride select CLIPS... --candidate OPTS...  choose fit options by held-out subjects\n"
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
    "  --harmonics H         gait-phase inputs sin/cos of H harmonics (default 2; 0 = none)\n"
    "  --no-velocity         no pelvis velocity/height inputs for the chains\n"
    "  --speed-harmonics S   walking speed as an input, and its products with sin/cos of S\n"
    "                        phase harmonics (-1 = no speed input; default 1), clamped to the\n"
    "                        training clips' speed range\n"
    "  --turn-input          the main path's turn rate (rad/s) as SP's input\n"
    "  --phase-lift L        phase-varying maps: the driving rotation also times sin/cos of L\n"
    "                        phase harmonics (default 0)\n"
    "  --no-trial-offsets    identify around the pooled means only (default: each trial's own\n"
    "                        output mean is removed; the warm-up estimates a walker's offset)\n"
    "  --bd ls|eq9           B and D by least squares (default) or by the paper's eq. 9\n"
    "  --bd-ridge R          ridge of the B, D least squares, relative to its mean diagonal\n"
    "                        (default 0.01)\n"
    "  --max-radius R        pole radius limit of driven models (default 0.5)\n"
    "  --cutoff HZ           low-pass cutoff of the main pelvis path (default 0.25)\n"
    "  --seed-faithful       the paper's configuration: real time, pelvis rotation only, eq. 9\n"
    "  --unit-scale S        metres per BVH unit (default 0.056444, CMU)\n"
    "  --joint-map FILE      joint names for non-CMU skeletons ('StrideName SourceName' lines)\n"
    "  --no-held-out         skip the leave-one-subject-out folds\n"
    "  --pack FILE           also write the training pack: the resampled training signals the\n"
    "                        viewer re-identifies from (order and alpha changes without mocap)\n"
    "  --quiet               no progress bar\n";

constexpr const char* kSelectUsage =
    "usage: stride select CLIPS... --candidate \"OPTIONS\" [--candidate \"OPTIONS\" ...]\n"
    "                     [--nested] [--learning-curve] [--json FILE] [--joint-map FILE]\n"
    "                     [--quiet]\n"
    "  Scores each candidate set of `stride fit` options by leave-one-subject-out (every subject\n"
    "  weighs the same; score = mean cascade joint error over sp and the five chains) and keeps\n"
    "  one only when it beats the first candidate (the reference; \"\" = the defaults) on the\n"
    "  mean and on at least 2/3 of the subjects. --nested also scores the choosing: for each\n"
    "  subject, the rule applied to the other subjects alone, its choice fitted on them and\n"
    "  scored on the subject it never saw. --learning-curve prints instead, per candidate, the\n"
    "  held-out error against the number of training subjects (every subset of the others).\n";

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
  std::snprintf(line, sizeof line, "%-11s | %28s | %36s\n", "", "measured inputs",
                "cascade from the pelvis path");
  out << line;
  std::snprintf(line, sizeof line, "%-11s | %6s %6s %7s %7s | %6s %6s %7s %7s %7s\n", "subsystem",
                "fit%", "err°", "fitB=0", "mean°", "fit%", "err°", "worst°", "fitB=0", "mean°");
  out << line << std::string(80, '-') << "\n";
  for (const std::string& name : stride::SubsystemNames()) {
    const auto it = e.subsystems.find(name);
    if (it == e.subsystems.end()) continue;
    const Scores& m = it->second.measured;
    const Scores& c = it->second.cascade;
    const Scores& w = e.worst.at(name).cascade;
    std::snprintf(line, sizeof line, "%-11s | %6s %6s %7s %7s | %6s %6s %7s %7s %7s\n",
                  name.c_str(), Num(m.fit).c_str(), Num(m.angle_err_deg).c_str(),
                  Num(m.fit_b0).c_str(), Num(m.mean_pose_err_deg).c_str(), Num(c.fit).c_str(),
                  Num(c.angle_err_deg).c_str(), Num(w.angle_err_deg).c_str(), Num(c.fit_b0).c_str(),
                  Num(c.mean_pose_err_deg).c_str());
    out << line;
  }
  if (e.subjects.size() < 2) return;
  // Per subject: cascade error (fit %) beside the mean pose error.
  out << "\nper subject, cascade: err° (fit %) [mean pose °]; every subject weighs the same\n";
  std::snprintf(line, sizeof line, "%-11s", "subsystem");
  out << line;
  for (const auto& [subject, subs] : e.subjects) {
    std::snprintf(line, sizeof line, " | %-20s", ("subject " + subject).c_str());
    out << line;
  }
  out << "\n";
  for (const std::string& name : stride::SubsystemNames()) {
    std::snprintf(line, sizeof line, "%-11s", name.c_str());
    out << line;
    for (const auto& [subject, subs] : e.subjects) {
      const auto it = subs.find(name);
      std::string cell = "-";
      if (it != subs.end()) {
        const Scores& c = it->second.cascade;
        cell = std::isfinite(c.angle_err_deg) ? Num(c.angle_err_deg) + " (" + Num(c.fit) + ") [" +
                                                    Num(c.mean_pose_err_deg) + "]"
                                              : "(" + Num(c.fit) + ")";
      }
      std::snprintf(line, sizeof line, " | %-20s", cell.c_str());
      out << line;
    }
    out << "\n";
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

// Parses the model option at args[*i] (advancing *i past its value) into opts. Returns 1 when it
// was one, 0 when args[*i] is not a model option, -1 on a bad value (with *error set).
int ParseModelOption(const std::vector<std::string>& args, size_t* index, stride::FitOptions* fit,
                     std::string* error) {
  size_t& i = *index;
  stride::FitOptions& opts = *fit;
  const std::string& a = args[i];
  auto value = [&](std::string* v) {
    if (i + 1 >= args.size()) return false;
    *v = args[++i];
    return true;
  };
  auto Fail = [error](const std::string& msg) {
    *error = msg;
    return -1;
  };
  std::string v;
  if (false) {
  } else if (a == "--rate") {
    if (!value(&v) || !ParseDouble(v, &opts.model.rate_hz) || opts.model.rate_hz < 5 ||
        opts.model.rate_hz > 120) {
      return Fail("--rate expects a rate in Hz between 5 and 120");
    }
  } else if (a == "--alpha") {
    int alpha = 0;
    if (!value(&v) || !ParseInt(v, &alpha) || alpha < 2 || alpha > 200)
      return Fail("--alpha expects an integer in [2, 200]");
    for (const std::string& n : stride::SubsystemNames()) opts.alphas[n] = alpha;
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
    if (!value(&v) || !ParseInt(v, &opts.model.phase_harmonics) || opts.model.phase_harmonics < 0 ||
        opts.model.phase_harmonics > 6) {
      return Fail("--harmonics expects an integer in [0, 6]");
    }
  } else if (a == "--speed-harmonics") {
    if (!value(&v) || !ParseInt(v, &opts.model.speed_harmonics) ||
        opts.model.speed_harmonics < -1 || opts.model.speed_harmonics > 6) {
      return Fail("--speed-harmonics expects an integer in [-1, 6]");
    }
  } else if (a == "--phase-lift") {
    if (!value(&v) || !ParseInt(v, &opts.model.phase_lift) || opts.model.phase_lift < 0 ||
        opts.model.phase_lift > 4) {
      return Fail("--phase-lift expects an integer in [0, 4]");
    }
  } else if (a == "--turn-input") {
    opts.model.turn_input = true;
  } else if (a == "--trial-offsets") {
    opts.model.trial_offsets = true;
  } else if (a == "--no-trial-offsets") {
    opts.model.trial_offsets = false;
  } else if (a == "--no-velocity") {
    opts.model.velocity_inputs = false;
  } else if (a == "--bd") {
    if (!value(&v) || (v != "ls" && v != "eq9")) return Fail("--bd expects ls or eq9");
    opts.model.bd_method = v;
  } else if (a == "--bd-ridge") {
    if (!value(&v) || !ParseDouble(v, &opts.model.bd_ridge) || opts.model.bd_ridge < 0 ||
        opts.model.bd_ridge >= 1) {
      return Fail("--bd-ridge expects a number in [0, 1)");
    }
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
  } else {
    return 0;
  }
  return 1;
}

int CmdFit(const std::vector<std::string>& args) {
  stride::FitOptions opts;
  std::vector<std::string> clips;
  std::string out, joint_map, pack;
  bool quiet = false;
  std::string error;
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
    } else if (a == "--joint-map") {
      if (!value(&joint_map)) return Fail("--joint-map needs a file name");
    } else if (a == "--no-held-out") {
      opts.held_out = false;
    } else if (a == "--pack") {
      if (!value(&pack)) return Fail("--pack needs a file name");
    } else if (a == "--quiet") {
      quiet = true;
    } else if (const int r = ParseModelOption(args, &i, &opts, &error); r != 0) {
      if (r < 0) return Fail(error);
    } else if (!a.empty() && a[0] == '-') {
      return Fail("fit: unknown option '" + a + "' (see stride fit --help)");
    } else {
      clips.push_back(a);
    }
  }
  if (out.empty()) return Fail("fit: --out MODEL is required (see stride fit --help)");
  clips = ExpandClips(clips);
  if (clips.empty()) return Fail("fit: no clips given");
  stride::JointMap map = stride::JointMap::Cmu();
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
    bar.Break();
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

int CmdSelect(const std::vector<std::string>& args) {
  std::vector<stride::Candidate> candidates;
  std::vector<std::string> clips;
  std::string joint_map, json_out, error;
  bool nested = false, quiet = false, curve = false;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a == "--help" || a == "-h") {
      std::cout << kSelectUsage;
      return 0;
    } else if (a == "--candidate") {
      if (i + 1 >= args.size()) return Fail("--candidate needs a (quoted) list of fit options");
      stride::Candidate c;
      c.label = args[++i];
      std::istringstream words(c.label);
      std::vector<std::string> tokens;
      for (std::string w; words >> w;) tokens.push_back(w);
      for (size_t k = 0; k < tokens.size(); ++k) {
        const int r = ParseModelOption(tokens, &k, &c.options, &error);
        if (r < 0) return Fail("--candidate \"" + c.label + "\": " + error);
        if (r == 0) {
          return Fail("--candidate \"" + c.label + "\": '" + tokens[k] +
                      "' is not a model option of stride fit");
        }
      }
      candidates.push_back(std::move(c));
    } else if (a == "--nested") {
      nested = true;
    } else if (a == "--learning-curve") {
      curve = true;
    } else if (a == "--quiet") {
      quiet = true;
    } else if (a == "--json") {
      if (i + 1 >= args.size()) return Fail("--json needs a file name");
      json_out = args[++i];
    } else if (a == "--joint-map") {
      if (i + 1 >= args.size()) return Fail("--joint-map needs a file name");
      joint_map = args[++i];
    } else if (!a.empty() && a[0] == '-') {
      return Fail("select: unknown option '" + a + "' (see stride select --help)");
    } else {
      clips.push_back(a);
    }
  }
  if (candidates.empty()) return Fail("select: give at least one --candidate (the reference)");
  clips = ExpandClips(clips);
  if (clips.empty()) return Fail("select: no clips given");
  stride::JointMap map = stride::JointMap::Cmu();
  if (!joint_map.empty() && !stride::LoadJointMap(joint_map, &map, &error)) return Fail(error);
  std::vector<stride::Clip> loaded;
  if (!LoadClips(clips, map, candidates[0].options.model.unit_scale, &loaded, &error))
    return Fail(error);
  ProgressBar bar(!quiet);
  if (curve) {
    // Held-out error against the number of training subjects, per candidate.
    std::cout << "learning curve: held-out cascade error ° against training subjects (each "
                 "held-out subject weighs the same; all subsets of the others)\n";
    for (size_t k = 0; k < candidates.size(); ++k) {
      std::vector<stride::LearningCurvePoint> lc;
      try {
        lc = stride::LearningCurve(loaded, candidates[k].options,
                                   [&bar](double f, const std::string& w) { bar(f, w); });
      } catch (const std::exception& e) {
        bar.Break();
        return Fail(std::string("select: ") + e.what());
      }
      bar(1.0, "done");
      std::cout << "\n#" << k << " "
                << (candidates[k].label.empty() ? "(defaults)" : candidates[k].label)
                << "\n  subjects  fits held-out  score |";
      for (const std::string& n : stride::SubsystemNames())
        if (n != "oscillator") std::cout << " " << n;
      std::cout << "\n";
      for (const stride::LearningCurvePoint& p : lc) {
        char line[256];
        std::snprintf(line, sizeof line, "  %8d %5d %8d %6s |", p.subjects, p.fits, p.held_out,
                      p.held_out > 0 ? Num(p.score, 2).c_str() : "-");
        std::cout << line;
        for (const std::string& n : stride::SubsystemNames()) {
          if (n == "oscillator") continue;
          const auto it = p.chains.find(n);
          std::cout << " " << (it != p.chains.end() ? Num(it->second) : std::string("-"));
        }
        std::cout << "\n";
      }
    }
    return 0;
  }
  stride::Selection sel;
  try {
    sel = stride::SelectOptions(loaded, candidates, nested,
                                [&bar](double f, const std::string& w) { bar(f, w); });
  } catch (const std::exception& e) {
    bar.Break();
    return Fail(std::string("select: ") + e.what());
  }
  bar(1.0, "done");
  // Candidates: the score, the chains' cascade errors, wins against the reference.
  char line[512];
  std::cout << "\nleave-one-subject-out, cascade joint error ° (every subject weighs the same; "
               "worst subject in brackets)\n";
  std::snprintf(line, sizeof line, "%-3s %7s %6s |", "#", "score", "wins");
  std::cout << line;
  for (const std::string& n : stride::SubsystemNames()) {
    if (n == "oscillator") continue;
    std::snprintf(line, sizeof line, " %12s", n.c_str());
    std::cout << line;
  }
  std::cout << " | options\n";
  for (size_t k = 0; k < sel.candidates.size(); ++k) {
    const stride::CandidateResult& c = sel.candidates[k];
    std::snprintf(line, sizeof line, "%-3zu %7s %3d/%-2zu |", k, Num(c.score, 2).c_str(), c.wins,
                  c.subject_score.size());
    std::cout << line;
    for (const std::string& n : stride::SubsystemNames()) {
      if (n == "oscillator") continue;
      const double m = c.held_out.subsystems.at(n).cascade.angle_err_deg;
      const double w = c.held_out.worst.at(n).cascade.angle_err_deg;
      std::snprintf(line, sizeof line, " %5s (%4s)", Num(m).c_str(), Num(w).c_str());
      std::cout << line;
    }
    std::cout << " | " << (c.label.empty() ? "(defaults)" : c.label)
              << (k == 0 ? "  [reference]" : "") << (c.eligible && k > 0 ? "  [eligible]" : "")
              << (static_cast<int>(k) == sel.chosen ? "  [chosen]" : "") << "\n";
  }
  std::cout << "\nscore per held-out subject:\n";
  std::snprintf(line, sizeof line, "%-3s", "#");
  std::cout << line;
  for (const auto& [subject, v] : sel.candidates[0].subject_score) {
    std::snprintf(line, sizeof line, " %7s", subject.c_str());
    std::cout << line;
  }
  std::cout << "\n";
  for (size_t k = 0; k < sel.candidates.size(); ++k) {
    std::snprintf(line, sizeof line, "%-3zu", k);
    std::cout << line;
    for (const auto& [subject, v] : sel.candidates[k].subject_score) {
      std::snprintf(line, sizeof line, " %7s", Num(v, 2).c_str());
      std::cout << line;
    }
    std::cout << "\n";
  }
  std::cout << "\nrule: beat the reference on the mean and on at least " << sel.min_wins
            << " subjects; chosen: #" << sel.chosen << "\n";
  if (sel.nested) {
    std::cout << "\nnested (the rule run without each subject, its choice scored on it):\n";
    for (const auto& [subject, choice] : sel.nested_choice) {
      std::cout << "  subject " << subject << ": chose #" << choice << ", score "
                << Num(sel.nested_subject_score.at(subject), 2) << " (reference "
                << Num(sel.candidates[0].subject_score.at(subject), 2) << ")\n";
    }
    std::cout << "  nested score " << Num(sel.nested_score, 2) << " vs the reference's "
              << Num(sel.candidates[0].score, 2) << "\n";
  }
  if (!json_out.empty()) {
    json j;
    j["min_wins"] = sel.min_wins;
    j["chosen"] = sel.chosen;
    j["candidates"] = json::array();
    for (const stride::CandidateResult& c : sel.candidates) {
      json subjects = json::object();
      for (const auto& [subject, subs] : c.held_out.subjects) subjects[subject] = ChainsJson(subs);
      j["candidates"].push_back({{"options", c.label},
                                 {"score", c.score},
                                 {"subject_score", c.subject_score},
                                 {"wins", c.wins},
                                 {"eligible", c.eligible},
                                 {"chains", ChainsJson(c.held_out.subsystems)},
                                 {"worst", ChainsJson(c.held_out.worst)},
                                 {"subjects", subjects}});
    }
    if (sel.nested) {
      j["nested"] = {{"choice", sel.nested_choice},
                     {"subject_score", sel.nested_subject_score},
                     {"score", sel.nested_score}};
    }
    if (!stride::WriteFileAtomic(json_out, j.dump(1) + "\n", &error)) return Fail(error);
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
    j["worst"] = ChainsJson(e.worst);
    j["subjects"] = json::object();
    for (const auto& [subject, subs] : e.subjects) j["subjects"][subject] = ChainsJson(subs);
    j["clips"] = json::array();
    for (const stride::ClipEvaluation& c : e.clips) {
      j["clips"].push_back(
          {{"name", c.name}, {"subject", c.subject}, {"chains", ChainsJson(c.subsystems)}});
    }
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
  if (cmd == "select") return CmdSelect(args);
  if (cmd == "sysid") return CmdSysid(args);
  if (cmd == "synth") return CmdSynth(args);
  std::cerr << "stride: unknown command '" << cmd << "'\n" << kUsage;
  return 2;
}

// stride: the command-line tool. `stride fit`, `stride eval`, `stride sysid`.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "cli_util.h"
#include "synth_command.h"
#include "stride/engine/atomic_file.h"
#include "stride/engine/model_file.h"
#include "stride/ident/clip.h"
#include "stride/ident/evaluate.h"
#include "stride/ident/model_selection.h"
#include "stride/ident/sysid_csv.h"
#include "stride/ident/training_pack.h"
#include "stride/ident/walk_fit.h"


namespace {

using nlohmann::json;
using stride::Evaluation;
using stride::Scores;
using namespace stride_cli;  // NOLINT: the tool's own helpers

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

// The model options of `stride fit` (also what a `stride select` candidate holds). --seed-faithful
// comes first: its callback runs first (CLI11 runs them in the order they are added), so that the
// options given with it change the paper's configuration rather than being reset by it.
void AddModelOptions(CLI::App* cmd, stride::FitOptions* opts) {
  stride::ModelOptions& m = opts->model;
  cmd->add_flag_callback(
      "--seed-faithful",
      [&m] {
        const double rate = m.rate_hz, scale = m.unit_scale;
        m = stride::SeedFaithfulOptions();
        m.rate_hz = rate;
        m.unit_scale = scale;
      },
      "the paper's configuration: real time, pelvis rotation only, eq. 9");
  AddDouble(cmd, "--rate", &m.rate_hz, [](double v) { return v >= 5 && v <= 120; },
            "a rate in Hz between 5 and 120", "output rate of the models in real time (default 30)",
            "HZ");
  cmd->add_option_function<std::string>(
         "--alpha",
         [opts](const std::string& v) {
           int alpha = 0;
           ParseInt(v, &alpha);
           for (const std::string& n : stride::SubsystemNames()) opts->alphas[n] = alpha;
         },
         "Hankel block rows for every subsystem (default 12; oscillator 16)")
      ->check(CLI::Validator(
          [](std::string& v) {
            int a = 0;
            return ParseInt(v, &a) && a >= 2 && a <= 200
                       ? std::string()
                       : "expects an integer in [2, 200], got '" + v + "'";
          },
          ""))
      ->type_name("N");
  auto order_of = [](const std::string& item, std::string* name, int* n) {
    const size_t eq = item.find('=');
    *name = item.substr(0, eq);
    const auto& names = stride::SubsystemNames();
    return eq != std::string::npos && ParseInt(item.substr(eq + 1), n) && *n >= 1 &&
           std::find(names.begin(), names.end(), *name) != names.end();
  };
  AddItemLists(
      cmd, "--order",
      [order_of](const std::string& item) {
        std::string name;
        int n = 0;
        return order_of(item, &name, &n);
      },
      [opts, order_of](const std::string& item) {
        std::string name;
        int n = 0;
        if (order_of(item, &name, &n)) opts->orders[name] = n;
      },
      "NAME=N with NAME in sp, left_leg, right_leg, spine, left_arm, right_arm, oscillator and "
      "N >= 1",
      "order of one subsystem, or a comma list (repeatable; NAME in sp, left_leg, right_leg, "
      "spine, left_arm, right_arm, oscillator)",
      "NAME=N");
  AddInt(cmd, "--samples-per-stride", &m.samples_per_stride,
         [](int v) { return v == 0 || (v >= 8 && v <= 200); }, "0 or an integer in [8, 200]",
         "canonical gait time with N samples per stride; 0 = real time (default 32)");
  AddInt(cmd, "--harmonics", &m.phase_harmonics, [](int v) { return v >= 0 && v <= 6; },
         "an integer in [0, 6]", "gait-phase inputs sin/cos of H harmonics (default 2; 0 = none)",
         "H");
  cmd->add_flag_callback("--no-velocity", [&m] { m.velocity_inputs = false; },
                         "no pelvis velocity/height inputs for the chains");
  AddInt(cmd, "--speed-harmonics", &m.speed_harmonics, [](int v) { return v >= -1 && v <= 6; },
         "an integer in [-1, 6]",
         "walking speed as an input, and its products with sin/cos of S phase harmonics (-1 = no "
         "speed input; default 2), clamped to the training clips' speed range (below it, to "
         "--slow-margin)",
         "S");
  AddDouble(cmd, "--slow-margin", &m.slow_margin, [](double v) { return v >= 0 && v <= 10; },
            "a number in [0, 10]",
            "how far below the training clips' speed range the speed inputs may go, as a fraction "
            "of its width (default 0.5; 0: clamped to it; above it they always are)",
            "F");
  AddDouble(cmd, "--subject-balance", &m.subject_balance,
            [](double v) { return v >= 0 && v <= 1; }, "a number in [0, 1]",
            "each training trial weighed by its subject's share of the samples to the power -G "
            "(default 0.1; 0: every sample alike; 1: every subject alike)",
            "G");
  cmd->add_flag_callback("--turn-input", [&m] { m.turn_input = true; },
                         "the main path's turn rate (rad/s) as SP's input (the default)");
  cmd->add_flag_callback("--no-turn-input", [&m] { m.turn_input = false; },
                         "no turn rate input");
  cmd->add_flag_callback("--no-turn-limit", [&m] { m.limit_turn_rate = false; },
                         "a synthesized walker's turn rate into SP as it is (by default it eases "
                         "towards the rate a typical training walker reaches: each subject's "
                         "largest, the median over the subjects)");
  AddInt(cmd, "--phase-lift", &m.phase_lift, [](int v) { return v >= 0 && v <= 4; },
         "an integer in [0, 4]",
         "phase-varying maps: the driving rotation also times sin/cos of L phase harmonics "
         "(default 0)",
         "L");
  cmd->add_flag_callback("--trial-offsets", [&m] { m.trial_offsets = true; },
                         "each trial's own output mean is removed (the default)");
  cmd->add_flag_callback("--no-trial-offsets", [&m] { m.trial_offsets = false; },
                         "identify around the pooled means only");
  cmd->add_flag_callback("--mirror", [&m] { m.mirror_training = true; },
                         "every training clip also enters mirrored left to right, never the "
                         "held-out ones (the default)");
  cmd->add_flag_callback("--no-mirror", [&m] { m.mirror_training = false; },
                         "the training clips as recorded only");
  cmd->add_flag_callback("--warm-up-gain", [&m] { m.warm_up_gain = true; },
                         "held-out figures also read the walker's amplitude on the warm-up: a "
                         "gain on each model's predicted deviations (a synthesized walk has no "
                         "warm-up and never uses it)");
  AddChoice(cmd, "--bd", &m.bd_method, {"ls", "eq9"},
            "B and D by least squares (default) or by the paper's eq. 9");
  // "R" sets every driven subsystem's value (and clears their own); "NAME=R" one subsystem's,
  // each value checked by `ok`.
  auto add_per_subsystem = [cmd](const std::string& option, double* all,
                                 std::map<std::string, double>* each, bool (*ok)(double),
                                 const std::string& range, const std::string& help) {
    auto value_of = [ok](const std::string& item, std::string* name, double* r) {
      const size_t eq = item.find('=');
      *name = eq == std::string::npos ? std::string() : item.substr(0, eq);
      if (!name->empty() && !stride::IsDrivenSubsystem(*name)) return false;
      return ParseDouble(eq == std::string::npos ? item : item.substr(eq + 1), r) && ok(*r);
    };
    AddItemLists(
        cmd, option,
        [value_of](const std::string& item) {
          std::string name;
          double r = 0.0;
          return value_of(item, &name, &r);
        },
        [all, each, value_of](const std::string& item) {
          std::string name;
          double r = 0.0;
          if (!value_of(item, &name, &r)) return;
          if (name.empty()) {
            *all = r;
            each->clear();
          } else {
            (*each)[name] = r;
          }
        },
        "R or NAME=R with R in " + range +
            " and NAME in sp, left_leg, right_leg, spine, left_arm, right_arm",
        help, "R|NAME=R");
  };
  add_per_subsystem(
      "--bd-ridge", &m.bd_ridge, &m.bd_ridges, [](double r) { return r >= 0 && r < 1; }, "[0, 1)",
      "ridge of the B, D least squares, relative to its mean diagonal: R for every driven "
      "model, NAME=R for one (a comma list, repeatable, in order; default 0.03, sp 0.01, the "
      "spine and the arms 0.3)");
  add_per_subsystem(
      "--max-radius", &m.max_pole_radius, &m.pole_radius, [](double r) { return r > 0 && r < 1; },
      "(0, 1)",
      "pole radius limit of the driven models: R for all of them, NAME=R for one (a comma list, "
      "repeatable, in order; default 0.9, the spine and the arms 0.7)");
  AddDouble(cmd, "--cutoff", &m.path_cutoff_hz, [](double v) { return v >= 0.05 && v <= 2; },
            "a frequency in Hz between 0.05 and 2",
            "low-pass cutoff of the main pelvis path (default 0.25)", "HZ");
  AddDouble(cmd, "--unit-scale", &m.unit_scale, [](double v) { return v > 0; },
            "a positive number (metres per file unit)",
            "metres per BVH unit (default 0.056444, CMU)", "S");
}

struct FitArgs {
  stride::FitOptions opts;
  std::vector<std::string> clips;
  std::string out, joint_map, pack;
  bool quiet = false;
};

CLI::App* AddFit(CLI::App* app, FitArgs* a) {
  CLI::App* cmd = app->add_subcommand(
      "fit",
      "Identify a walking model from BVH clips. Prints leave-one-subject-out held-out figures per "
      "subsystem and stores them in the model.");
  cmd->add_option("clips", a->clips,
                  "BVH files or folders of them; the subject is the file name's prefix "
                  "(07_01 -> 07)")
      ->type_name("CLIPS");
  cmd->add_option("--out", a->out, "model file to write (JSON, written atomically)")
      ->required()
      ->type_name("MODEL");
  AddModelOptions(cmd, &a->opts);
  cmd->add_option("--joint-map", a->joint_map,
                  "joint names for non-CMU skeletons ('StrideName SourceName' lines)")
      ->type_name("FILE");
  cmd->add_flag_callback("--no-held-out", [a] { a->opts.held_out = false; },
                         "skip the leave-one-subject-out folds");
  cmd->add_option("--pack", a->pack,
                  "also write the training pack: the resampled training signals the viewer "
                  "re-identifies from (order and alpha changes without mocap)")
      ->type_name("FILE");
  cmd->add_flag("--quiet", a->quiet, "no progress bar");
  return cmd;
}

int RunFit(FitArgs& a) {
  stride::FitOptions& opts = a.opts;
  std::vector<std::string> clips = a.clips;
  const std::string &out = a.out, &joint_map = a.joint_map, &pack = a.pack;
  const bool quiet = a.quiet;
  std::string error;
  clips = ExpandClips(clips);
  if (clips.empty()) return Usage("fit", "no clips given");
  stride::JointMap map = stride::JointMap::Cmu();
  if (!joint_map.empty() && !stride::LoadJointMap(joint_map, &map, &error)) return Fail(error);
  std::vector<stride::Clip> loaded;
  if (!LoadClips(clips, map, opts.model.unit_scale, &loaded, &error)) return Fail(error);
  ProgressBar bar(!quiet);
  opts.progress = [&bar](double f, const std::string& w) { bar(f, w); };
  stride::Evaluation held_out;
  stride::WalkModel model;
  stride::TrainingData prepared;  // the training pack, prepared once with the fit
  try {
    model = stride::FitWalkModel(loaded, opts, &held_out, pack.empty() ? nullptr : &prepared);
  } catch (const std::exception& e) {
    bar.Break();
    return Fail(std::string("fit: ") + e.what());
  }
  if (!stride::SaveWalkModel(out, model, &error)) return Fail(error);
  std::cout << "fitted " << loaded.size() << " clips; model written to " << out << "\n";
  if (!pack.empty()) {
    if (!stride::SaveTrainingPack(prepared, pack, &error))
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

struct SelectArgs {
  std::vector<std::string> labels, clips;
  std::string joint_map, json_out;
  bool nested = false, quiet = false, curve = false;
};

CLI::App* AddSelect(CLI::App* app, SelectArgs* a) {
  CLI::App* cmd = app->add_subcommand(
      "select",
      "Score each candidate set of `stride fit` options by leave-one-subject-out (every subject "
      "weighs the same; score = mean cascade joint error over sp and the five chains) and keep "
      "one only when it beats the first candidate (the reference; \"\" = the defaults) on the "
      "mean and on at least 2/3 of the subjects.");
  cmd->add_option("clips", a->clips, "BVH files or folders of them")->type_name("CLIPS");
  // Read by main before CLI11 (its value may start with "--"); here for --help.
  cmd->add_option("--candidate", a->labels,
                  "fit options as one quoted argument, e.g. --candidate \"--harmonics 0\" "
                  "(repeatable; the first is the reference; \"\" = the defaults)")
      ->type_name("\"OPTIONS\"")
      ->expected(1)
      ->take_all();
  cmd->add_flag("--nested", a->nested,
                "also score the choosing: for each subject, the rule run on the others alone, "
                "its choice scored on the subject it never saw");
  cmd->add_flag("--learning-curve", a->curve,
                "print instead, per candidate, the held-out error against the number of "
                "training subjects (every subset of the others)");
  cmd->add_option("--json", a->json_out, "also write the results as JSON")->type_name("FILE");
  cmd->add_option("--joint-map", a->joint_map, "joint names for non-CMU skeletons")
      ->type_name("FILE");
  cmd->add_flag("--quiet", a->quiet, "no progress bar");
  return cmd;
}

int RunSelect(const SelectArgs& a) {
  std::vector<stride::Candidate> candidates;
  std::vector<std::string> clips = a.clips;
  const std::string &joint_map = a.joint_map, &json_out = a.json_out;
  const bool nested = a.nested, quiet = a.quiet, curve = a.curve;
  std::string error;
  if (a.labels.empty()) return Usage("select", "give at least one --candidate (the reference)");
  // Each candidate's options, read by the model options of `stride fit`.
  for (const std::string& label : a.labels) {
    stride::Candidate c;
    c.label = label;
    CLI::App parser("a candidate's fit options", "--candidate");
    AddModelOptions(&parser, &c.options);
    try {
      parser.parse(label, false);
    } catch (const CLI::ExtrasError& e) {
      std::cerr << "stride select: --candidate \"" << label
                << "\": not a model option of stride fit (" << e.what() << ")\n";
      return 2;
    } catch (const CLI::ParseError& e) {
      std::cerr << "stride select: --candidate \"" << label << "\": " << e.what() << "\n";
      return 2;
    }
    candidates.push_back(std::move(c));
  }
  clips = ExpandClips(clips);
  if (clips.empty()) return Usage("select", "no clips given");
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

struct EvalArgs {
  std::string model_path, joint_map;
  bool as_json = false;
  std::vector<std::string> clips;
};

CLI::App* AddEval(CLI::App* app, EvalArgs* a) {
  CLI::App* cmd = app->add_subcommand(
      "eval",
      "Score a model on BVH clips: warm-up on the first 0.5 s of each clip, free simulation "
      "scored on the rest; per subsystem fit %, RMS geodesic joint error, with measured inputs "
      "and in the cascade from the true pelvis path, beside the B = 0 and mean-pose baselines.");
  cmd->add_option("clips", a->clips, "BVH files or folders of them")->type_name("CLIPS");
  cmd->add_option("--model", a->model_path, "model file")->required()->type_name("MODEL");
  cmd->add_flag("--json", a->as_json, "print JSON (per chain, per subject, worst, per clip)");
  cmd->add_option("--joint-map", a->joint_map, "joint names for non-CMU skeletons")
      ->type_name("FILE");
  return cmd;
}

int RunEval(const EvalArgs& a) {
  const std::string &model_path = a.model_path, &joint_map = a.joint_map;
  const bool as_json = a.as_json;
  std::vector<std::string> clips = a.clips;
  clips = ExpandClips(clips);
  if (clips.empty()) return Usage("eval", "no clips given");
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

struct SysidArgs {
  int order = 0, alpha = 0;
  bool as_json = false;
  std::string bd = "ls";
  std::vector<std::string> files;
};

CLI::App* AddSysid(CLI::App* app, SysidArgs* a) {
  CLI::App* cmd = app->add_subcommand(
      "sysid",
      "Multi-experiment PO-MOESP on CSV data: one CSV per experiment with a header row, columns "
      "u... are inputs and y... outputs (no u column: an autonomous model). Prints A, B, C, D, "
      "the singular values and each experiment's simulation fit % (x0 by least squares).");
  cmd->add_option("experiments", a->files, "CSV files, one per experiment")
      ->required()
      ->type_name("EXPERIMENT.csv");
  AddInt(cmd, "--order", &a->order, [](int v) { return v >= 1; }, "N >= 1", "model order")
      ->required();
  AddInt(cmd, "--alpha", &a->alpha, [](int v) { return v >= 2; }, "K >= 2",
         "Hankel block rows", "K")
      ->required();
  cmd->add_flag("--json", a->as_json, "print JSON");
  AddChoice(cmd, "--bd", &a->bd, {"ls", "eq9"},
            "B and D by least squares (default) or by the paper's eq. 9");
  return cmd;
}

int RunSysid(const SysidArgs& a) {
  const int order = a.order, alpha = a.alpha;
  const bool as_json = a.as_json, ls = a.bd == "ls";
  const std::vector<std::string>& files = a.files;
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
  CLI::App app("stride " STRIDE_VERSION " - linear state-space models of human walking",
               "stride");
  app.require_subcommand(1, 1);
  app.set_version_flag("--version", "stride " STRIDE_VERSION);
  app.footer("stride COMMAND --help lists the options of one command.");
  FitArgs fit;
  EvalArgs eval;
  SelectArgs select;
  SysidArgs sysid;
  SynthArgs synth;
  CLI::App* fit_cmd = AddFit(&app, &fit);
  CLI::App* eval_cmd = AddEval(&app, &eval);
  CLI::App* select_cmd = AddSelect(&app, &select);
  CLI::App* sysid_cmd = AddSysid(&app, &sysid);
  CLI::App* synth_cmd = AddSynth(&app, &synth);
  std::vector<std::string> args;
  for (int i = argc - 1; i >= 1; --i) args.emplace_back(argv[i]);  // CLI11 wants them reversed
  // A select candidate's options are one argument that may start with "--" (or be empty, the
  // defaults): taken out here, so that CLI11 does not read them as options of select itself.
  if (!args.empty() && args.back() == "select") {
    for (size_t k = args.size(); k-- > 0;) {
      if (args[k] != "--candidate") continue;
      if (k == 0) {
        std::cerr << "stride select: --candidate needs a (quoted) list of fit options\n";
        return 2;
      }
      select.labels.push_back(args[k - 1]);
      args.erase(args.begin() + static_cast<long>(k) - 1, args.begin() + static_cast<long>(k) + 1);
      --k;
    }
  }
  if (!args.empty() && !args.back().empty() && args.back()[0] != '-' &&
      app.get_subcommands([&args](const CLI::App* c) { return c->check_name(args.back()); })
          .empty()) {
    std::cerr << "stride: unknown command '" << args.back() << "'\n" << app.help();
    return 2;
  }
  try {
    app.parse(args);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);  // --help, --version
    std::string where = "stride";
    for (const CLI::App* c : app.get_subcommands()) where += " " + c->get_name();
    std::cerr << where << ": " << e.what() << " (" << where << " --help lists the options)\n";
    return 2;
  }
  if (fit_cmd->parsed()) return RunFit(fit);
  if (eval_cmd->parsed()) return RunEval(eval);
  if (select_cmd->parsed()) return RunSelect(select);
  if (sysid_cmd->parsed()) return RunSysid(sysid);
  if (synth_cmd->parsed()) return RunSynth(synth);
  return 2;
}

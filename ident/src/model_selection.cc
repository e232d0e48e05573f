#include "stride/ident/model_selection.h"

#include <cmath>
#include <set>
#include <stdexcept>

#include "stride/engine/walk_model.h"

namespace stride {

namespace {

std::set<std::string> SubjectsOf(const std::vector<Clip>& clips) {
  std::set<std::string> s;
  for (const Clip& c : clips) s.insert(c.subject);
  return s;
}

std::vector<Clip> Without(const std::vector<Clip>& clips, const std::string& subject, bool keep) {
  std::vector<Clip> out;
  for (const Clip& c : clips) {
    if ((c.subject == subject) == keep) out.push_back(c);
  }
  return out;
}

// The rule on scored candidates: who is eligible, who is chosen.
void ApplyRule(Selection* s) {
  const CandidateResult& ref = s->candidates.front();
  const int subjects = static_cast<int>(ref.subject_score.size());
  s->min_wins = (2 * subjects + 2) / 3;
  s->chosen = 0;
  for (size_t k = 0; k < s->candidates.size(); ++k) {
    CandidateResult& c = s->candidates[k];
    c.wins = 0;
    for (const auto& [subject, score] : c.subject_score) {
      const auto r = ref.subject_score.find(subject);
      if (r != ref.subject_score.end() && score < r->second) ++c.wins;
    }
    c.eligible = k == 0 || (c.score < ref.score && c.wins >= s->min_wins);
    if (c.eligible && c.score < s->candidates[s->chosen].score) s->chosen = static_cast<int>(k);
  }
}

Selection Score(const std::vector<Clip>& clips, const std::vector<Candidate>& candidates,
                const std::function<void(const std::string&)>& step) {
  Selection s;
  for (const Candidate& cand : candidates) {
    if (step) step(cand.label);
    CandidateResult r;
    r.label = cand.label;
    r.held_out = LeaveOneSubjectOut(clips, cand.options);
    r.score = SelectionScore(r.held_out);
    for (const auto& [subject, subs] : r.held_out.subjects)
      r.subject_score[subject] = SelectionScore(r.held_out, subject);
    s.candidates.push_back(std::move(r));
  }
  ApplyRule(&s);
  return s;
}

}  // namespace

Evaluation LeaveOneSubjectOut(const std::vector<Clip>& clips, const FitOptions& opts) {
  if (SubjectsOf(clips).size() < 2)
    throw std::invalid_argument("leave-one-subject-out needs clips of at least two subjects");
  // FitWalkModel's own folds (the clips prepared once); the full model it also fits is not used.
  FitOptions o = opts;
  o.held_out = true;
  o.progress = nullptr;
  Evaluation eval;
  FitWalkModel(clips, o, &eval);
  return eval;
}

double SelectionScore(const Evaluation& e, const std::string& subject) {
  const std::map<std::string, SubsystemScores>* subs = &e.subsystems;
  if (!subject.empty()) {
    const auto it = e.subjects.find(subject);
    if (it == e.subjects.end()) return std::nan("");
    subs = &it->second;
  }
  double sum = 0.0;
  int count = 0;
  for (const std::string& name : SubsystemNames()) {
    const auto it = subs->find(name);
    if (it == subs->end() || !std::isfinite(it->second.cascade.angle_err_deg)) continue;
    sum += it->second.cascade.angle_err_deg;
    ++count;
  }
  return count > 0 ? sum / count : std::nan("");
}

Selection SelectOptions(const std::vector<Clip>& clips, const std::vector<Candidate>& candidates,
                        bool nested,
                        const std::function<void(double, const std::string&)>& progress) {
  if (candidates.empty()) throw std::invalid_argument("no candidate options to choose from");
  const std::set<std::string> subjects = SubjectsOf(clips);
  if (nested && subjects.size() < 3)
    throw std::invalid_argument("the nested protocol needs clips of at least three subjects");
  const double total =
      static_cast<double>(candidates.size()) * (nested ? 1.0 + subjects.size() : 1.0);
  double done = 0.0;
  auto step = [&](const std::string& what) {
    if (progress) progress(done / total, what);
    done += 1.0;
  };
  Selection s = Score(clips, candidates, step);
  if (!nested) return s;
  s.nested = true;
  double sum = 0.0;
  for (const std::string& outer : subjects) {
    // The same rule on the other subjects alone; its choice scored on the outer subject.
    const std::vector<Clip> inner_clips = Without(clips, outer, false);
    const Selection inner = Score(inner_clips, candidates, [&](const std::string& label) {
      step("without " + outer + ": " + label);
    });
    s.nested_choice[outer] = inner.chosen;
    FitOptions o = candidates[inner.chosen].options;
    o.held_out = false;
    o.progress = nullptr;
    const WalkModel model = FitWalkModel(inner_clips, o, nullptr);
    const TrainingData test = PrepareClips(Without(clips, outer, true), o.model);
    Evaluation e;
    e.Add(Evaluate(model, test.clips, test.fs).clips);
    s.nested_subject_score[outer] = SelectionScore(e);
    sum += s.nested_subject_score[outer];
  }
  s.nested_score = sum / subjects.size();
  if (progress) progress(1.0, "done");
  return s;
}

std::vector<LearningCurvePoint> LearningCurve(
    const std::vector<Clip>& clips, const FitOptions& opts,
    const std::function<void(double, const std::string&)>& progress) {
  const std::vector<std::string> subjects = [&] {
    const std::set<std::string> s = SubjectsOf(clips);
    return std::vector<std::string>(s.begin(), s.end());
  }();
  const int count = static_cast<int>(subjects.size());
  if (count < 2) throw std::invalid_argument("a learning curve needs at least two subjects");
  FitOptions o = opts;
  o.held_out = false;
  o.cap_orders = true;  // one subject may be one short clip
  o.progress = nullptr;
  std::vector<LearningCurvePoint> curve(count - 1);
  const double total = count * ((1 << (count - 1)) - 1.0);
  double done = 0.0;
  for (int held = 0; held < count; ++held) {
    const TrainingData test = PrepareClips(Without(clips, subjects[held], true), o.model);
    std::vector<int> others;
    for (int k = 0; k < count; ++k)
      if (k != held) others.push_back(k);
    // Every non-empty subset of the other subjects (bit masks), grouped by size.
    std::vector<double> sum(count, 0.0);
    std::vector<std::map<std::string, double>> chain_sum(count);
    std::vector<int> fits(count, 0);
    for (int mask = 1; mask < (1 << others.size()); ++mask) {
      std::vector<Clip> train;
      int n = 0;
      for (size_t b = 0; b < others.size(); ++b) {
        if (!(mask & (1 << b))) continue;
        ++n;
        for (const Clip& c : clips)
          if (c.subject == subjects[others[b]]) train.push_back(c);
      }
      if (progress) progress(done / total, "without " + subjects[held]);
      done += 1.0;
      WalkModel model;
      try {
        model = FitWalkModel(train, o, nullptr);
      } catch (const std::invalid_argument&) {
        continue;  // too little data for these inputs (one short clip): no model, no point
      }
      Evaluation e;
      e.Add(Evaluate(model, test.clips, test.fs).clips);
      sum[n] += SelectionScore(e);
      for (const auto& [name, sc] : e.subsystems) {
        if (std::isfinite(sc.cascade.angle_err_deg)) chain_sum[n][name] += sc.cascade.angle_err_deg;
      }
      ++fits[n];
    }
    for (int n = 1; n < count; ++n) {
      LearningCurvePoint& p = curve[n - 1];
      p.subjects = n;
      if (fits[n] == 0) continue;
      p.fits += fits[n];
      p.held_out += 1;
      p.score += sum[n] / fits[n];
      for (const auto& [name, v] : chain_sum[n]) p.chains[name] += v / fits[n];
    }
  }
  // Means over the held-out subjects that had a model at that size.
  for (LearningCurvePoint& p : curve) {
    if (p.held_out == 0) continue;
    p.score /= p.held_out;
    for (auto& [name, v] : p.chains) v /= p.held_out;
  }
  if (progress) progress(1.0, "done");
  return curve;
}

}  // namespace stride

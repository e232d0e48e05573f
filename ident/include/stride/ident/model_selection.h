// Choosing fit options by a measure that holds (DESIGN.md section 4): leave-one-subject-out with
// every subject weighted equally, a candidate kept only when it beats the reference on the mean
// and on most subjects, and a nested protocol that scores the choosing itself on subjects the
// choice never saw.
#ifndef STRIDE_IDENT_MODEL_SELECTION_H_
#define STRIDE_IDENT_MODEL_SELECTION_H_

#include <functional>
#include <map>
#include <string>
#include <vector>

#include "stride/ident/clip.h"
#include "stride/ident/evaluate.h"
#include "stride/ident/walk_fit.h"

namespace stride {

// Leave-one-subject-out figures of `opts` on `clips` (the subject of each clip held out in turn,
// the model fitted on the others). Throws std::invalid_argument with fewer than two subjects.
Evaluation LeaveOneSubjectOut(const std::vector<Clip>& clips, const FitOptions& opts);

// The selection score of an evaluation: the mean cascade joint-angle error (degrees) over SP and
// the five chains, every subject weighted equally. `subject` non-empty: that subject's alone.
double SelectionScore(const Evaluation& e, const std::string& subject = "");

struct Candidate {
  std::string label;  // e.g. the command-line options that make it
  FitOptions options;
};

struct CandidateResult {
  std::string label;
  Evaluation held_out;                          // leave-one-subject-out
  double score = 0.0;                           // SelectionScore(held_out)
  std::map<std::string, double> subject_score;  // per held-out subject
  int wins = 0;           // subjects on which it scores lower than the reference (candidate 0)
  bool eligible = false;  // the reference, or: lower mean score and wins >= min_wins
};

struct Selection {
  std::vector<CandidateResult> candidates;
  int min_wins = 0;  // ceil(2/3 of the subjects)
  int chosen = 0;    // the eligible candidate with the lowest score
  // Nested protocol (when asked for): for each outer subject, the choice made by the same rule on
  // the other subjects alone, and that choice's score on the outer subject.
  bool nested = false;
  std::map<std::string, int> nested_choice;
  std::map<std::string, double> nested_subject_score;
  double nested_score = 0.0;  // equal-weight mean over the outer subjects
};

// Scores every candidate (candidate 0 is the reference) and applies the rule. Throws
// std::invalid_argument for no candidates or fewer than two subjects (three with `nested`).
Selection SelectOptions(const std::vector<Clip>& clips, const std::vector<Candidate>& candidates,
                        bool nested,
                        const std::function<void(double, const std::string&)>& progress = {});

// The learning curve over training subjects: for each held-out subject and each n, the model
// fitted on every n-subject subset of the other subjects, scored on the held-out one. Row n holds
// the mean over held-out subjects (each weighs the same) of the mean over its subsets.
struct LearningCurvePoint {
  int subjects = 0;    // n, training subjects
  int fits = 0;        // models fitted for this row (subsets too small to fit are left out)
  int held_out = 0;    // held-out subjects with at least one model of this size
  double score = 0.0;  // SelectionScore
  std::map<std::string, double> chains;  // cascade error per subsystem (not the oscillator)
};
std::vector<LearningCurvePoint> LearningCurve(
    const std::vector<Clip>& clips, const FitOptions& opts,
    const std::function<void(double, const std::string&)>& progress = {});

}  // namespace stride

#endif  // STRIDE_IDENT_MODEL_SELECTION_H_

#include "stride/engine/model_file.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "stride/engine/atomic_file.h"
#include "stride/engine/gait_inputs.h"

namespace stride {
namespace {

// A small but complete model: every subsystem of order 2 with the right sizes.
WalkModel SmallModel() {
  WalkModel m;
  m.program_version = "test";
  m.clips = {"a_01", "b_02"};
  for (int j = 0; j < kNumJoints; ++j) {
    m.skeleton.offsets[j] = Eigen::Vector3d(0.01 * j, 0.1, -0.02);
    m.skeleton.end_offsets[j] = Eigen::Vector3d::Zero();
  }
  struct Spec {
    const char* name;
    SubsystemKind kind;
    std::vector<int> joints;
  };
  const Spec specs[] = {{"sp", SubsystemKind::kSp, {0}},
                        {"left_leg", SubsystemKind::kPelvisDriven, {1, 2, 3, 4}},
                        {"right_leg", SubsystemKind::kPelvisDriven, {5, 6, 7, 8}},
                        {"spine", SubsystemKind::kPelvisDriven, {9, 10, 11, 12, 13, 14}},
                        {"left_arm", SubsystemKind::kNeckDriven, {15, 16, 17, 18}},
                        {"right_arm", SubsystemKind::kNeckDriven, {19, 20, 21, 22}},
                        {"oscillator", SubsystemKind::kOscillator, {}}};
  for (const Spec& s : specs) {
    Subsystem sub;
    sub.name = s.name;
    sub.kind = s.kind;
    sub.joints = s.joints;
    sub.alpha = 5;
    const int n = 2, mi = InputCount(m.options, s.kind);
    const int p = s.kind == SubsystemKind::kOscillator ? 3 : 3 * static_cast<int>(s.joints.size());
    sub.model.A = Eigen::MatrixXd::Identity(n, n) * 0.5;
    sub.model.A(0, 1) = 0.1234567890123456789;
    sub.model.B = Eigen::MatrixXd::Constant(n, mi, 0.25);
    sub.model.C = Eigen::MatrixXd::Constant(p, n, -1.0 / 3.0);
    sub.model.D = Eigen::MatrixXd::Constant(p, mi, 1e-17);
    sub.input_mean = Eigen::VectorXd::Ones(mi);
    sub.output_mean = Eigen::VectorXd::Zero(p);
    sub.state_mean = Eigen::VectorXd::Zero(n);
    sub.state_cov = Eigen::MatrixXd::Identity(n, n);
    sub.bias_var = Eigen::VectorXd::Ones(p);
    sub.noise_var = Eigen::VectorXd::Ones(p);
    sub.singular_values = Eigen::VectorXd::LinSpaced(4, 4, 1);
    sub.held_out["fit_cascade"] = 12.5;
    m.subsystems.push_back(sub);
  }
  return m;
}

TEST(ModelFileTest, RoundTripIsExact) {
  const WalkModel m = SmallModel();
  std::string err;
  ASSERT_TRUE(ValidateWalkModel(m, &err)) << err;
  WalkModel back;
  ASSERT_TRUE(WalkModelFromJson(WalkModelToJson(m), "mem", &back, &err)) << err;
  ASSERT_EQ(back.subsystems.size(), m.subsystems.size());
  for (size_t i = 0; i < m.subsystems.size(); ++i) {
    EXPECT_EQ(back.subsystems[i].model.A, m.subsystems[i].model.A);  // bit-exact doubles
    EXPECT_EQ(back.subsystems[i].model.D, m.subsystems[i].model.D);
    EXPECT_EQ(back.subsystems[i].model.B.cols(), m.subsystems[i].model.B.cols());
  }
  EXPECT_EQ(back.subsystems[6].model.B.cols(), 0);  // the oscillator keeps its zero-column B
  EXPECT_EQ(back.clips, m.clips);
  EXPECT_EQ(back.skeleton.offsets[5], m.skeleton.offsets[5]);
  EXPECT_DOUBLE_EQ(back.Find("sp")->held_out.at("fit_cascade"), 12.5);
  // Fit options travel with the model, mirror training included (either way).
  EXPECT_EQ(back.options.mirror_training, m.options.mirror_training);
  WalkModel mirrored = m;
  for (bool on : {false, true}) {
    mirrored.options.mirror_training = on;
    ASSERT_TRUE(WalkModelFromJson(WalkModelToJson(mirrored), "mem", &back, &err)) << err;
    EXPECT_EQ(back.options.mirror_training, on);
  }
  // A model written before the option existed was fitted on the clips as recorded.
  std::string old = WalkModelToJson(mirrored);
  const std::string key = ",\n  \"mirror_training\": true";
  ASSERT_NE(old.find(key), std::string::npos) << old.substr(0, 800);
  old.erase(old.find(key), key.size());
  ASSERT_TRUE(WalkModelFromJson(old, "old.json", &back, &err)) << err;
  EXPECT_FALSE(back.options.mirror_training);
  std::string text = WalkModelToJson(mirrored);
  const size_t at = text.find("\"mirror_training\": true");
  ASSERT_NE(at, std::string::npos);
  text.replace(at, std::string("\"mirror_training\": true").size(), "\"mirror_training\": 1");
  EXPECT_FALSE(WalkModelFromJson(text, "m.json", &back, &err));
  EXPECT_NE(err.find("options.mirror_training: expected true or false"), std::string::npos) << err;
}

// A number among the model file's options: written for `m` as "KEY": VALUE and read back by
// `get`; a file without it (one written before it) reads `absent`; "KEY": BAD is refused with
// `message`.
void ExpectOptionTravels(const WalkModel& m, const std::string& key, const std::string& value,
                         double (*get)(const ModelOptions&), double absent, const std::string& bad,
                         const std::string& message) {
  std::string err;
  WalkModel back;
  const std::string text = WalkModelToJson(m);
  ASSERT_TRUE(WalkModelFromJson(text, "mem", &back, &err)) << err;
  EXPECT_DOUBLE_EQ(get(back.options), get(m.options)) << key;
  const std::string entry = "\"" + key + "\": " + value;
  ASSERT_NE(text.find(entry), std::string::npos) << entry;
  std::string old = text, refused = text;
  old.replace(old.find(entry), entry.size(), "\"unused_key\": 0");
  ASSERT_TRUE(WalkModelFromJson(old, "old.json", &back, &err)) << err;
  EXPECT_EQ(get(back.options), absent) << key;
  refused.replace(refused.find(entry), entry.size(), "\"" + key + "\": " + bad);
  EXPECT_FALSE(WalkModelFromJson(refused, "m.json", &back, &err)) << key;
  EXPECT_NE(err.find(message), std::string::npos) << err;
}

TEST(ModelFileTest, PerSubsystemPoleLimitsTravelWithTheModel) {
  WalkModel m = SmallModel();
  m.options.max_pole_radius = 0.8;
  m.options.pole_radius = {{"left_arm", 0.7}, {"right_arm", 0.65}};
  std::string err;
  WalkModel back;
  ASSERT_TRUE(WalkModelFromJson(WalkModelToJson(m), "mem", &back, &err)) << err;
  EXPECT_EQ(back.options.pole_radius, m.options.pole_radius);
  EXPECT_DOUBLE_EQ(back.options.PoleRadius("left_leg"), 0.8);
  EXPECT_DOUBLE_EQ(back.options.PoleRadius("right_arm"), 0.65);
  // A model written before them holds none: every driven model within max_pole_radius.
  m.options.pole_radius.clear();
  const std::string none = WalkModelToJson(m);
  EXPECT_EQ(none.find("\"pole_radius\""), std::string::npos);
  ASSERT_TRUE(WalkModelFromJson(none, "old.json", &back, &err)) << err;
  EXPECT_TRUE(back.options.pole_radius.empty());
  EXPECT_DOUBLE_EQ(back.options.PoleRadius("left_arm"), 0.8);
  // Bad entries are named.
  m.options.pole_radius = {{"left_arm", 0.7}};
  const std::string good = WalkModelToJson(m);
  const std::string entry = "\"left_arm\": 0.7";
  ASSERT_NE(good.find(entry), std::string::npos) << good.substr(0, 1200);
  for (const auto& [replacement, expect] :
       std::vector<std::pair<std::string, std::string>>{
           {"\"left_arm\": 1.5", "options.pole_radius.left_arm: expected a radius in (0, 1)"},
           {"\"oscillator\": 0.7", "options.pole_radius.oscillator: expected a driven subsystem"},
           {"\"left_elbow\": 0.7", "options.pole_radius.left_elbow: expected a driven"},
           {"\"left_arm\": \"x\"", "options.pole_radius.left_arm"}}) {
    std::string text = good;
    text.replace(text.find(entry), entry.size(), replacement);
    EXPECT_FALSE(WalkModelFromJson(text, "m.json", &back, &err)) << replacement;
    EXPECT_NE(err.find(expect), std::string::npos) << err;
  }
}

TEST(ModelFileTest, PerSubsystemRidgesTravelWithTheModel) {
  WalkModel m = SmallModel();
  m.options.bd_ridge = 0.03;
  m.options.bd_ridges = {{"sp", 0.01}, {"right_arm", 0.25}};
  std::string err;
  WalkModel back;
  ASSERT_TRUE(WalkModelFromJson(WalkModelToJson(m), "mem", &back, &err)) << err;
  EXPECT_EQ(back.options.bd_ridges, m.options.bd_ridges);
  EXPECT_DOUBLE_EQ(back.options.BdRidge("left_leg"), 0.03);
  EXPECT_DOUBLE_EQ(back.options.BdRidge("right_arm"), 0.25);
  EXPECT_DOUBLE_EQ(back.options.BdRidge("sp"), 0.01);
  // A model written before them holds none: every driven model with bd_ridge.
  m.options.bd_ridges.clear();
  const std::string none = WalkModelToJson(m);
  EXPECT_EQ(none.find("\"bd_ridges\""), std::string::npos);
  ASSERT_TRUE(WalkModelFromJson(none, "old.json", &back, &err)) << err;
  EXPECT_TRUE(back.options.bd_ridges.empty());
  EXPECT_DOUBLE_EQ(back.options.BdRidge("spine"), 0.03);
  // Bad entries are named.
  m.options.bd_ridges = {{"spine", 0.125}};
  const std::string good = WalkModelToJson(m);
  const std::string entry = "\"spine\": 0.125";
  ASSERT_NE(good.find(entry), std::string::npos) << good.substr(0, 1200);
  for (const auto& [replacement, expect] :
       std::vector<std::pair<std::string, std::string>>{
           {"\"spine\": 1.0", "options.bd_ridges.spine: expected a number in [0, 1)"},
           {"\"spine\": -0.1", "options.bd_ridges.spine: expected a number in [0, 1)"},
           {"\"oscillator\": 0.1", "options.bd_ridges.oscillator: expected a driven subsystem"},
           {"\"spine\": \"x\"", "options.bd_ridges.spine"}}) {
    std::string text = good;
    text.replace(text.find(entry), entry.size(), replacement);
    EXPECT_FALSE(WalkModelFromJson(text, "m.json", &back, &err)) << replacement;
    EXPECT_NE(err.find(expect), std::string::npos) << err;
  }
}

TEST(ModelFileTest, TheWarmUpGainAndItsPriorTravelWithTheModel) {
  WalkModel m = SmallModel();
  m.options.warm_up_gain = true;
  m.subsystems[0].gain_var = 0.125;
  std::string err;
  WalkModel back;
  const std::string text = WalkModelToJson(m);
  ASSERT_TRUE(WalkModelFromJson(text, "mem", &back, &err)) << err;
  EXPECT_TRUE(back.options.warm_up_gain);
  EXPECT_EQ(back.subsystems[0].gain_var, 0.125);
  EXPECT_EQ(back.subsystems[1].gain_var, 0.0);
  // Off, as a model written before it: no flag read as off, no prior as 0.
  m.options.warm_up_gain = false;
  m.subsystems[0].gain_var = 0.0;
  const std::string off = WalkModelToJson(m);
  EXPECT_EQ(off.find("\"gain_var\""), std::string::npos);
  ASSERT_TRUE(WalkModelFromJson(off, "old.json", &back, &err)) << err;
  EXPECT_FALSE(back.options.warm_up_gain);
  EXPECT_EQ(back.subsystems[0].gain_var, 0.0);
  // A bad prior is named.
  const std::string entry = "\"gain_var\": 0.125";
  ASSERT_NE(text.find(entry), std::string::npos);
  std::string bad = text;
  bad.replace(bad.find(entry), entry.size(), "\"gain_var\": -1");
  EXPECT_FALSE(WalkModelFromJson(bad, "m.json", &back, &err));
  EXPECT_NE(err.find(".gain_var: expected a variance in [0, 1e6]"), std::string::npos) << err;
}

// A synthesized walker's turn rate into SP eases towards the model's limit (the rate a typical
// training walker reaches) and never passes it: a corner's 2.3 rad/s is read as about the limit,
// a gentle curve as itself. The limit travels with the model; a model written before it reads the
// turn rate as it is.
TEST(ModelFileTest, TheTurnRateInputSaturatesAtTheModelsLimit) {
  ModelOptions o;
  o.turn_rate_limit = 0.5;
  EXPECT_DOUBLE_EQ(LimitedTurnRate(o, 0.2), 0.2);
  EXPECT_DOUBLE_EQ(LimitedTurnRate(o, -0.25), -0.25);
  EXPECT_NEAR(LimitedTurnRate(o, -2.3), -0.5, 1e-4);
  EXPECT_LE(LimitedTurnRate(o, 100.0), 0.5);
  double last = 0.0;
  for (double r = 0.01; r < 3.0; r += 0.01) {  // increasing, with no step
    const double v = LimitedTurnRate(o, r);
    EXPECT_GT(v, last) << r;
    EXPECT_LT(v - last, 0.0100001) << r;
    last = v;
  }
  o.turn_rate_limit = 0.0;
  EXPECT_DOUBLE_EQ(LimitedTurnRate(o, 2.3), 2.3);

  WalkModel m = SmallModel();
  m.options.turn_rate_limit = 0.76;
  ExpectOptionTravels(
      m, "turn_rate_limit", "0.76", [](const ModelOptions& o) { return o.turn_rate_limit; }, 0.0,
      "-1", "options.turn_rate_limit: expected a turn rate in [0, 100) rad/s");
}

// The speed input is clamped to the training clips' range above; below it, a slow margin lets
// it go on down by that fraction of the range's width (never below 0). The margin travels with
// the model; a model written before it clamps at both ends.
TEST(ModelFileTest, TheSpeedInputGoesBelowTheRangeByTheSlowMargin) {
  ModelOptions o;
  o.phase_harmonics = 0;
  o.speed_harmonics = 0;
  o.turn_input = false;
  o.speed_min = 1.0;
  o.speed_max = 1.8;
  o.slow_margin = 0.0;
  const SubsystemKind kind = SubsystemKind::kPelvisDriven;
  ASSERT_EQ(InputNames(o, kind).back(), "speed");
  auto speed_input = [&](double v) {
    PelvisFeatures f;
    f.speed = v;
    Eigen::VectorXd u(InputCount(o, kind));
    EXPECT_TRUE(SubsystemInput(o, kind, f, Eigen::Vector3d::Zero(), u));
    return u[u.size() - 1] + kReferenceSpeed;
  };
  EXPECT_DOUBLE_EQ(speed_input(0.5), 1.0);
  EXPECT_DOUBLE_EQ(speed_input(2.5), 1.8);
  o.slow_margin = 0.5;  // down to 1.0 - 0.5 * 0.8 = 0.6
  EXPECT_DOUBLE_EQ(speed_input(0.7), 0.7);
  EXPECT_DOUBLE_EQ(speed_input(0.5), 0.6);
  EXPECT_DOUBLE_EQ(speed_input(1.4), 1.4);
  EXPECT_DOUBLE_EQ(speed_input(2.5), 1.8);
  o.slow_margin = 10.0;
  EXPECT_DOUBLE_EQ(speed_input(-1.0), 0.0);

  WalkModel m = SmallModel();
  m.options.slow_margin = 0.25;
  ExpectOptionTravels(
      m, "slow_margin", "0.25", [](const ModelOptions& o) { return o.slow_margin; }, 0.0, "-0.1",
      "options.slow_margin: expected a fraction of the speed range in [0, 10]");
}

// The subject balance travels with the model; a model written before it weighs every sample
// alike.
TEST(ModelFileTest, TheSubjectBalanceTravelsWithTheModel) {
  WalkModel m = SmallModel();
  m.options.subject_balance = 0.375;
  ExpectOptionTravels(
      m, "subject_balance", "0.375", [](const ModelOptions& o) { return o.subject_balance; }, 0.0,
      "1.5", "options.subject_balance: expected a number in [0, 1]");
}

TEST(ModelFileTest, RejectsCorruptTruncatedAndMismatchedFiles) {
  const std::string good = WalkModelToJson(SmallModel());
  struct Case {
    std::string text;
    const char* expect;
  };
  std::string wrong_version = good;
  wrong_version.replace(wrong_version.find("\"version\": 1"), 12, "\"version\": 99");
  std::string wrong_size = good;
  wrong_size.replace(wrong_size.find("\"rows\": 2"), 9, "\"rows\": 3");
  std::string wrong_joint = good;
  wrong_joint.replace(wrong_joint.find("LeftLeg"), 7, "LeftLag");
  std::string nan = good;
  nan.replace(nan.find("0.25"), 4, "NaN");
  const Case cases[] = {
      {good.substr(0, good.size() / 2), "not valid JSON"},
      {"", "not valid JSON"},
      {"{}", "stride-walk-model"},
      {wrong_version, "not supported"},
      {wrong_size, "rows"},
      {wrong_joint, "LeftLeg"},
      {nan, "not valid JSON"},
      {"{\"format\": 0.026099e404149728587}",
       "model.json:1: expected numbers a double can hold"},  // number overflow, from the fuzzer
  };
  for (const Case& c : cases) {
    WalkModel m = SmallModel();
    m.program_version = "untouched";
    std::string err;
    EXPECT_FALSE(WalkModelFromJson(c.text, "model.json", &m, &err)) << c.expect;
    EXPECT_NE(err.find("model.json"), std::string::npos) << err;
    EXPECT_NE(err.find(c.expect), std::string::npos) << err;
    EXPECT_EQ(m.program_version, "untouched") << "the target must stay untouched on failure";
  }
  // A syntax error names the line.
  std::string broken = good;
  broken.insert(broken.find("\"subsystems\""), "@");
  WalkModel m;
  std::string err;
  EXPECT_FALSE(WalkModelFromJson(broken, "model.json", &m, &err));
  EXPECT_NE(err.find("model.json:"), std::string::npos) << err;
}

TEST(ModelFileTest, SaveIsAtomicAndFailsCleanly) {
  const std::string dir = ::testing::TempDir() + "/stride_model_test";
  std::filesystem::create_directories(dir);
  const std::string path = dir + "/m.json";
  std::string err;
  ASSERT_TRUE(SaveWalkModel(path, SmallModel(), &err)) << err;
  WalkModel back;
  ASSERT_TRUE(LoadWalkModel(path, &back, &err)) << err;
  // No temporary file is left behind.
  int files = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir)) files += e.is_regular_file();
  EXPECT_EQ(files, 1);
  // A write into a missing folder fails with a message and leaves nothing.
  EXPECT_FALSE(SaveWalkModel(dir + "/missing/m.json", SmallModel(), &err));
  EXPECT_NE(err.find("missing/m.json"), std::string::npos) << err;
  EXPECT_FALSE(std::filesystem::exists(dir + "/missing"));
  EXPECT_FALSE(LoadWalkModel(dir + "/none.json", &back, &err));
  EXPECT_NE(err.find("none.json"), std::string::npos);
}

// SimulateStates takes the inputs through B and D in one product: the states and outputs are
// the ones Step walks through, for a driven model and for one without inputs (the oscillator).
TEST(StateSpaceTest, SimulateStatesGivesTheStatesStepWalksThrough) {
  for (const int inputs : {2, 0}) {
    StateSpaceModel m;
    m.A = Eigen::Matrix3d{{0.9, 0.1, 0.0}, {-0.1, 0.9, 0.2}, {0.0, 0.0, 0.5}};
    m.B = Eigen::MatrixXd::Random(3, inputs);
    m.C = Eigen::MatrixXd::Random(2, 3);
    m.D = Eigen::MatrixXd::Random(2, inputs);
    const Eigen::MatrixXd u = Eigen::MatrixXd::Random(30, inputs);
    Eigen::VectorXd x0(3);
    x0 << 1.0, -1.0, 0.5;
    Eigen::MatrixXd y;
    const Eigen::MatrixXd x = SimulateStates(m, x0, u, 30, &y);
    ASSERT_EQ(x.rows(), 3);
    ASSERT_EQ(x.cols(), 30);
    ASSERT_EQ(y.rows(), 30);
    SimState s;
    s.Reset(m);
    s.x = x0;
    Eigen::VectorXd out(2);
    for (int t = 0; t < 30; ++t) {
      EXPECT_LT((x.col(t) - s.x).norm(), 1e-12) << inputs << " inputs, sample " << t;
      ASSERT_TRUE(Step(m, &s, u.row(t).transpose(), out));
      EXPECT_LT((y.row(t).transpose() - out).norm(), 1e-12) << inputs << " inputs, sample " << t;
    }
    EXPECT_EQ(SimulateStates(m, x0, u, 0).cols(), 0);
    EXPECT_THROW(SimulateStates(m, x0, u, -1), std::invalid_argument);
    if (inputs > 0) {
      EXPECT_THROW(SimulateStates(m, x0, u, 31), std::invalid_argument);  // more steps than inputs
    }
  }
}

TEST(StateSpaceTest, StepMatchesSimulateAndRejectsBadSizes) {
  StateSpaceModel m;
  m.A = Eigen::Matrix2d{{0.9, 0.1}, {-0.1, 0.9}};
  m.B = Eigen::MatrixXd(2, 1);
  m.B << 1, 0;
  m.C = Eigen::MatrixXd(1, 2);
  m.C << 1, 2;
  m.D = Eigen::MatrixXd::Constant(1, 1, 0.5);
  Eigen::MatrixXd u = Eigen::MatrixXd::Random(20, 1);
  const Eigen::MatrixXd y = Simulate(m, Eigen::Vector2d(1, -1), u, 20);
  SimState s;
  s.Reset(m);
  s.x = Eigen::VectorXd(2);
  s.x << 1, -1;
  Eigen::VectorXd out(1);
  for (int t = 0; t < 20; ++t) {
    ASSERT_TRUE(Step(m, &s, u.row(t).transpose(), out));
    EXPECT_NEAR(out[0], y(t, 0), 1e-12);
  }
  Eigen::VectorXd wrong(2);
  EXPECT_FALSE(Step(m, &s, wrong, out));
  EXPECT_THROW(Simulate(m, Eigen::Vector3d::Zero(), u, 20), std::invalid_argument);
  // Blow-up is detected and the state reset.
  m.A *= 1e300;
  s.x = Eigen::VectorXd::Constant(2, 1e300);
  EXPECT_FALSE(Step(m, &s, u.row(0).transpose(), out));
  EXPECT_TRUE(s.x.allFinite());
}

}  // namespace
}  // namespace stride

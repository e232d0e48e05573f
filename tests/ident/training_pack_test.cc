// The training pack shipped beside the default model is what live re-identification needs: from it
// alone (no mocap) every subsystem re-identifies at the model's orders to the model itself, and at
// other orders without a new factorisation.
#include "stride/ident/training_pack.h"

#include <gtest/gtest.h>

#include <fstream>

#include "stride/engine/model_file.h"

namespace stride {
namespace {

const std::string kAssets = std::string(STRIDE_SOURCE_DIR) + "/assets";

TEST(TrainingPack, ReidentifiesTheDefaultModelWithoutMocap) {
  WalkModel model;
  TrainingData data;
  std::string err;
  ASSERT_TRUE(LoadWalkModel(kAssets + "/default_model.json", &model, &err)) << err;
  ASSERT_TRUE(LoadTrainingPack(kAssets + "/default_model.pack", &data, &err)) << err;
  // The training clips and, with mirror training, their mirrors after them.
  const size_t copies = model.options.mirror_training ? 2 : 1;
  ASSERT_EQ(data.clips.size(), copies * model.clips.size());
  for (size_t i = 0; i < data.clips.size(); ++i) {
    const std::string& name = model.clips[i % model.clips.size()];
    EXPECT_EQ(data.clips[i].name, i < model.clips.size() ? name : name + "~mirror");
  }
  for (const Subsystem& s : model.subsystems) {
    SubsystemIdent ident = PrepareSubsystem(data, model.options, s.name, s.alpha);
    IdentifyOrder(&ident, model.options, s.order());
    const StateSpaceModel& a = ident.subsystem.model;
    const StateSpaceModel& b = s.model;
    ASSERT_EQ(a.order(), b.order()) << s.name;
    // Markov parameters D, C B, C A B, C A^2 B (and C A^k x for the oscillator): the pack stores
    // single precision, so agreement is to that precision, not bit for bit.
    auto rel = [](const Eigen::MatrixXd& x, const Eigen::MatrixXd& y) {
      return (x - y).norm() / std::max(1e-12, y.norm());
    };
    if (b.inputs() > 0) {
      EXPECT_LT(rel(a.D, b.D), 1e-3) << s.name;
      Eigen::MatrixXd ka = a.B, kb = b.B;
      for (int k = 0; k < 3; ++k) {
        EXPECT_LT(rel(a.C * ka, b.C * kb), 1e-3) << s.name << " k=" << k;
        ka = a.A * ka;
        kb = b.A * kb;
      }
    }
    EXPECT_NEAR(SpectralRadius(a.A), SpectralRadius(b.A), 1e-3) << s.name;
    // Another order, straight from the stored factorisation.
    const int other = std::max(1, s.order() - 2);
    IdentifyOrder(&ident, model.options, other);
    EXPECT_EQ(ident.subsystem.order(), other);
    EXPECT_LE(SpectralRadius(ident.subsystem.model.A), 1.0 + 1e-9) << s.name;
  }
}

TEST(TrainingPack, RejectsCorruptFiles) {
  TrainingData data;
  std::string err;
  EXPECT_FALSE(LoadTrainingPack("/nonexistent/x.pack", &data, &err));
  const std::string bad = ::testing::TempDir() + "/bad.pack";
  {
    std::ofstream f(bad, std::ios::binary);
    f << "not a pack at all";
  }
  EXPECT_FALSE(LoadTrainingPack(bad, &data, &err));
  EXPECT_NE(err.find("STRIDEPK"), std::string::npos) << err;
  // A truncated copy of the real pack.
  std::ifstream in(kAssets + "/default_model.pack", std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  ASSERT_GT(bytes.size(), 1000u);
  for (size_t cut : {size_t{30}, bytes.size() / 2, bytes.size() - 1}) {
    {
      std::ofstream f(bad, std::ios::binary);
      f << bytes.substr(0, cut);
    }
    EXPECT_FALSE(LoadTrainingPack(bad, &data, &err)) << "cut at " << cut;
    EXPECT_NE(err.find("bad.pack"), std::string::npos) << err;
  }
  EXPECT_TRUE(data.clips.empty());
}

}  // namespace
}  // namespace stride

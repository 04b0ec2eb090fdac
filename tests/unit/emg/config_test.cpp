// EstimatorParams from key/value configuration.
#include <gtest/gtest.h>

#include <algorithm>

#include "exo/emg/emg.hpp"

using namespace exo::emg;

namespace {

bool mentions(const std::vector<std::string>& errors, const std::string& word) {
  return std::any_of(errors.begin(), errors.end(),
                     [&](const std::string& e) { return e.find(word) != std::string::npos; });
}

std::map<std::string, std::string> full_calibration() {
  return {{"chain", "chen"},          {"gain_vm", "90"},  {"gain_vl", "85"},
          {"gain_bf", "45"},          {"gain_st", "40"},  {"mvc_vm", "0.61"},
          {"mvc_vl", "0.55"},         {"mvc_bf", "0.32"}, {"mvc_st", "0.29"},
          {"alpha", "1.2"},           {"beta", "5"},      {"adc_full_scale_mv", "4"},
          {"electrode_off_ms", "250"}};
}

}  // namespace

TEST(EmgConfig, FullCalibrationParses) {
  std::vector<std::string> errors;
  const auto p = params_from_config(full_calibration(), errors);
  ASSERT_TRUE(p) << (errors.empty() ? "" : errors.front());
  EXPECT_TRUE(errors.empty());
  EXPECT_TRUE(p->calibrated);
  EXPECT_DOUBLE_EQ(p->channels[kVM].gain_nm, 90.0);
  EXPECT_DOUBLE_EQ(p->channels[kST].mvc_mv, 0.29);
  EXPECT_DOUBLE_EQ(p->alpha_per_rad, 1.2);
  EXPECT_DOUBLE_EQ(p->beta_nm_per_rad, 5.0);
  EXPECT_DOUBLE_EQ(p->adc_full_scale_mv, 4.0);
  EXPECT_DOUBLE_EQ(p->electrode_off_ms, 250.0);
  EXPECT_EQ(p->chain.count, chen_chain().count);
}

TEST(EmgConfig, MissingCalibrationKeysLeaveModelUncalibrated) {
  auto kv = full_calibration();
  kv.erase("mvc_st");
  std::vector<std::string> errors;
  const auto p = params_from_config(kv, errors);
  ASSERT_TRUE(p);
  EXPECT_FALSE(p->calibrated);
  kv["calibrated"] = "true";  // explicit override
  EXPECT_TRUE(params_from_config(kv, errors)->calibrated);
}

TEST(EmgConfig, UnknownKeyIsNamed) {
  auto kv = full_calibration();
  kv["gain_rf"] = "10";
  std::vector<std::string> errors;
  EXPECT_FALSE(params_from_config(kv, errors));
  ASSERT_EQ(errors.size(), 1u);
  EXPECT_TRUE(mentions(errors, "gain_rf"));
}

TEST(EmgConfig, NonNumericValuesAreErrors) {
  auto kv = full_calibration();
  kv["alpha"] = "1.2x";
  kv["mvc_bf"] = "";
  kv["beta"] = "nan";
  std::vector<std::string> errors;
  EXPECT_FALSE(params_from_config(kv, errors));
  EXPECT_EQ(errors.size(), 3u);
  EXPECT_TRUE(mentions(errors, "alpha"));
  EXPECT_TRUE(mentions(errors, "mvc_bf"));
  EXPECT_TRUE(mentions(errors, "beta"));
}

TEST(EmgConfig, UnknownChainAndOutOfRangeValuesAreErrors) {
  std::vector<std::string> errors;
  EXPECT_FALSE(params_from_config({{"chain", "zhu"}, {"mvc_vm", "0"}, {"gain_bf", "-3"}}, errors));
  EXPECT_TRUE(mentions(errors, "zhu"));
  EXPECT_TRUE(mentions(errors, "mvc_vm"));
  EXPECT_TRUE(mentions(errors, "gain_bf"));
}

TEST(EmgConfig, VantiltChainAndDefaults) {
  std::vector<std::string> errors;
  const auto p = params_from_config({{"chain", " vantilt "}}, errors);
  ASSERT_TRUE(p);
  EXPECT_EQ(p->chain.stages[0].kind, StageKind::BandPass);
  EXPECT_DOUBLE_EQ(p->chain.stages[0].f2_hz, 400.0);
  EXPECT_FALSE(p->calibrated);
  EXPECT_TRUE(default_params("chen"));
  EXPECT_FALSE(default_params("nope"));
}

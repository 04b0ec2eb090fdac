// WearerParams::electromechanical_delay_s: in Gait mode the EMG shows the wearer's drive that
// long before its torque acts on the knee (Chen Sec. VI: 55.5 ms); elsewhere EMG and torque are
// simultaneous.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "exo/sim/scenarios.hpp"
#include "plant_test_util.hpp"

namespace exo::sim {
namespace {

// The linear map of plant.cpp step 6: the activation of a torque (extensors, flexors).
std::pair<double, double> linear_activation(const PlantParams& p, double tau) {
  const double base = p.emg.co_contraction;
  return {base + (1.0 - base) * std::max(0.0, -tau) / p.wearer.max_torque_nm,
          base + (1.0 - base) * std::max(0.0, tau) / p.wearer.max_torque_nm};
}

struct Walk {
  std::vector<double> torque, extensor, flexor;
};
Walk walk(const PlantParams& p, int n) {
  const Plant plant(p);
  PlantState s = plant.initial_state();
  Walk w;
  for (int k = 0; k < n; ++k) {
    const PlantOutput o = plant.step(PlantInput{MotorMode::Off, 0.0}, s);
    EXPECT_EQ(o.status, StepStatus::Ok);
    w.torque.push_back(o.human_torque_nm);
    w.extensor.push_back(o.activation[0]);
    w.flexor.push_back(o.activation[2]);
  }
  return w;
}

TEST(ElectromechanicalDelay, DefaultIsChensPhysiologicalValue) {
  EXPECT_DOUBLE_EQ(WearerParams{}.electromechanical_delay_s, 0.0555);
}

// Without the wearer's feedback the torque is the feed-forward alone, so the activation at step k
// is exactly the linear map of the torque that acts 56 steps (55.5 ms, rounded by the
// trajectory's own time) later.
TEST(ElectromechanicalDelay, EmgShowsTheTorqueThatActsTheDelayLater) {
  PlantParams p;
  p.wearer.kp_nm_per_rad = 0.0;
  p.wearer.kd_nm_s_per_rad = 0.0;
  p.wearer.electromechanical_delay_s = 0.055;  // a whole number of steps
  const int lead = 55, n = 3000;
  const Walk w = walk(p, n);
  double worst = 0.0, moving = 0.0;
  for (int k = 0; k + lead < n; ++k) {
    const auto [ext, flex] = linear_activation(p, w.torque[k + lead]);
    worst = std::max({worst, std::abs(w.extensor[k] - ext), std::abs(w.flexor[k] - flex)});
    const auto [ext_now, flex_now] = linear_activation(p, w.torque[k]);
    moving = std::max({moving, std::abs(w.extensor[k] - ext_now), std::abs(w.flexor[k] - flex_now)});
  }
  EXPECT_LT(worst, 1e-9);
  EXPECT_GT(moving, 0.01);  // and it is not the torque acting now
}

TEST(ElectromechanicalDelay, ZeroMakesEmgAndTorqueSimultaneous) {
  PlantParams p;
  p.wearer.electromechanical_delay_s = 0.0;
  const Walk w = walk(p, 2000);
  for (std::size_t k = 0; k < w.torque.size(); ++k) {
    const auto [ext, flex] = linear_activation(p, w.torque[k]);
    ASSERT_NEAR(w.extensor[k], ext, 1e-12) << k;
    ASSERT_NEAR(w.flexor[k], flex, 1e-12) << k;
  }
}

// The delay changes what the EMG shows, not how the leg moves: the same torques and the same
// walk with and without it (the wearer's PD acts now in both).
TEST(ElectromechanicalDelay, TheWalkItselfIsUnchanged) {
  PlantParams with, without;
  without.wearer.electromechanical_delay_s = 0.0;
  const Walk a = walk(with, 3000), b = walk(without, 3000);
  for (std::size_t k = 0; k < a.torque.size(); ++k) ASSERT_EQ(a.torque[k], b.torque[k]) << k;
}

// With a simulated subject's muscles the excitations shown are solved for the planned drive: the
// extensors' EMG peaks before their torque does, by about the delay.
TEST(ElectromechanicalDelay, MusclesExcitationLeadsTheirTorque) {
  const auto subject = simulated_subject("s1");
  ASSERT_TRUE(subject);
  PlantParams p;
  p.subject = subject->body;
  p.muscles = subject->muscles;
  p.emg.amplitude_mv = subject->emg_amplitude_mv;
  const int n = static_cast<int>(2.0 * p.gait.cycle_duration_s() / p.dt_s);
  const Walk w = walk(p, n);
  // Lag of the best match between extensor activation and extension torque.
  int best_lag = -1;
  double best = -1e300;
  for (int lag = 0; lag <= 120; ++lag) {
    double c = 0.0;
    for (int k = 0; k + lag < n; ++k) c += w.extensor[k] * std::max(0.0, -w.torque[k + lag]);
    if (c > best) best = c, best_lag = lag;
  }
  EXPECT_NEAR(best_lag, 55, 10);
}

TEST(ElectromechanicalDelay, OutOfRangeIsRefused) {
  for (double d : {-0.001, 0.25, std::nan("")}) {
    PlantParams p;
    p.wearer.electromechanical_delay_s = d;
    const auto problems = validate(p);
    ASSERT_FALSE(problems.empty()) << d;
    EXPECT_NE(problems.front().find("electromechanical_delay_s"), std::string::npos) << problems.front();
  }
}

}  // namespace
}  // namespace exo::sim

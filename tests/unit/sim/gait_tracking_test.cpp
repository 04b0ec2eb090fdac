// Treadmill gait: the wearer tracks the Fourier-series knee trajectory; assistance by the exo
// (a fraction of the wearer's own feed-forward torque) lowers the wearer's effort.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "plant_test_util.hpp"

namespace exo::sim {
namespace {

using test::kDeg;

TEST(GaitTrajectory, ShapeAndTimingAtOneAndTwoKmh) {
  for (double speed : {1.0, 2.0}) {
    GaitParams g;
    g.speed_kmh = speed;
    const double period = g.cycle_duration_s();
    double stance_peak = -1.0, swing_peak = -1.0, swing_peak_phase = 0.0, min_angle = 10.0;
    for (int k = 0; k < 1000; ++k) {
      const GaitReference r = gait_reference(g, period * k / 1000.0);
      EXPECT_NEAR(r.phase, k / 1000.0, 1e-9);
      if (r.phase < 0.35) stance_peak = std::max(stance_peak, r.angle_rad);
      if (r.angle_rad > swing_peak) {
        swing_peak = r.angle_rad;
        swing_peak_phase = r.phase;
      }
      min_angle = std::min(min_angle, r.angle_rad);
    }
    EXPECT_GE(stance_peak, 15.0 * kDeg);
    EXPECT_LE(stance_peak, 20.0 * kDeg);
    EXPECT_GE(swing_peak, 55.0 * kDeg);
    EXPECT_LE(swing_peak, 65.0 * kDeg);
    EXPECT_GT(swing_peak_phase, 0.65);
    EXPECT_LT(swing_peak_phase, 0.80);
    EXPECT_GT(min_angle, 0.0);  // never asks for hyperextension
  }
  GaitParams one, two;
  one.speed_kmh = 1.0;
  two.speed_kmh = 2.0;
  EXPECT_NEAR(one.cycle_duration_s(), 1.14 * std::sqrt(4.5), 1e-12);   // 2.418 s
  EXPECT_NEAR(two.cycle_duration_s(), 1.14 * std::sqrt(2.25), 1e-12);  // 1.710 s
  EXPECT_GT(two.amplitude_scale(), one.amplitude_scale());             // mildly larger when faster
  EXPECT_LT(two.amplitude_scale() - one.amplitude_scale(), 0.05);
}

TEST(GaitTrajectory, DerivativesAreConsistent) {
  GaitParams g;
  const double h = 1e-5;
  for (double t : {0.0, 0.3, 1.1, 1.9, 2.3}) {
    const GaitReference a = gait_reference(g, t - h), b = gait_reference(g, t),
                        c = gait_reference(g, t + h);
    EXPECT_NEAR(b.velocity_rad_s, (c.angle_rad - a.angle_rad) / (2 * h), 1e-5);
    EXPECT_NEAR(b.acceleration_rad_s2, (c.velocity_rad_s - a.velocity_rad_s) / (2 * h), 1e-4);
  }
}

struct GaitRun {
  double rmse_rad = 0.0;
  double human_rms_nm = 0.0;
  double spring_rms_nm = 0.0;
};

// fraction < 0: exo Off. fraction >= 0: torque mode, reference = fraction * wearer feed-forward.
GaitRun walk(double speed_kmh, double fraction) {
  PlantParams p;
  p.gait.speed_kmh = speed_kmh;
  const Plant plant(p);
  PlantState s = plant.initial_state();
  const double period = p.gait.cycle_duration_s();
  const int n = static_cast<int>(std::lround(3.0 * period / p.dt_s));
  std::vector<double> err, human, spring;
  double ff = 0.0;
  for (int k = 0; k < n; ++k) {
    const PlantInput in = fraction < 0.0 ? PlantInput{MotorMode::Off, 0.0}
                                         : PlantInput{MotorMode::Torque, fraction * ff};
    const PlantOutput o = plant.step(in, s);
    ff = o.feedforward_human_torque_nm;
    if (o.time_s > period) {  // skip the first cycle
      err.push_back(o.knee_angle_rad - o.desired_knee_angle_rad);
      human.push_back(o.human_torque_nm);
      spring.push_back(o.spring_torque_nm);
    }
  }
  return GaitRun{test::rms(err), test::rms(human), test::rms(spring)};
}

TEST(GaitTracking, ExoOffTracksWithinFiveDegrees) {
  for (double speed : {1.0, 2.0}) {
    const GaitRun r = walk(speed, -1.0);
    EXPECT_LT(r.rmse_rad, 5.0 * kDeg) << speed << " km/h";
    EXPECT_GT(r.human_rms_nm, 1.0);  // the wearer does work
  }
}

TEST(GaitTracking, AssistanceReducesHumanEffort) {
  for (double speed : {1.0, 2.0}) {
    const GaitRun off = walk(speed, -1.0);
    const GaitRun transparent = walk(speed, 0.0);
    const GaitRun assisted = walk(speed, 0.3);
    EXPECT_LT(assisted.human_rms_nm, 0.9 * off.human_rms_nm) << speed << " km/h";
    EXPECT_LT(assisted.human_rms_nm, 0.9 * transparent.human_rms_nm) << speed << " km/h";
    EXPECT_GT(assisted.spring_rms_nm, 0.5);  // the exo is doing it
    EXPECT_LT(assisted.rmse_rad, 5.0 * kDeg);
    EXPECT_LT(transparent.spring_rms_nm,
              off.spring_rms_nm);  // zero-torque control beats backdriving
  }
}

TEST(GaitTracking, ResistanceIncreasesHumanEffort) {
  const GaitRun off = walk(1.0, -1.0);
  // Resistance: the exo opposes the wearer's feed-forward (walk() treats fraction < 0 as Off).
  PlantParams p;
  const Plant plant(p);
  PlantState s = plant.initial_state();
  const double period = p.gait.cycle_duration_s();
  std::vector<double> human;
  double ff = 0.0;
  for (int k = 0; k < static_cast<int>(std::lround(3.0 * period / p.dt_s)); ++k) {
    const PlantOutput o = plant.step(PlantInput{MotorMode::Torque, -0.3 * ff}, s);
    ff = o.feedforward_human_torque_nm;
    if (o.time_s > period) human.push_back(o.human_torque_nm);
  }
  EXPECT_GT(test::rms(human), 1.1 * off.human_rms_nm);
}

}  // namespace
}  // namespace exo::sim

namespace exo::sim {
namespace {

TEST(GaitStanceLoad, MomentProfileAndExtensorBurst) {
  GaitParams g;  // 1 km/h: speed factor 1 / 4.5
  // Loading response peak: 75 kg * (1 / 4.5) * 0.5 Nm/kg (+ a negligible tail of the other bump).
  EXPECT_NEAR(g.stance_knee_moment_nm(0.12, 75.0), 75.0 / 4.5 * 0.5, 0.01);
  EXPECT_LT(g.stance_knee_moment_nm(0.45, 75.0), -0.9 * 75.0 / 4.5 * 0.2);
  EXPECT_NEAR(g.stance_knee_moment_nm(0.75, 75.0), 0.0, 1e-3);  // swing: no load
  EXPECT_NEAR(g.stance_knee_moment_nm(0.0, 75.0), g.stance_knee_moment_nm(1.0, 75.0), 1e-12);
  GaitParams off = g;
  off.loading_response_moment_nm_per_kg = 0.0;
  off.terminal_stance_moment_nm_per_kg = 0.0;
  EXPECT_EQ(off.stance_knee_moment_nm(0.12, 75.0), 0.0);

  // With the load, the wearer uses the extensors in loading response; without it, never.
  for (bool loaded : {true, false}) {
    PlantParams p;
    if (!loaded) p.gait = off;
    const Plant plant(p);
    PlantState s = plant.initial_state();
    double max_vm = 0.0;
    const int n = static_cast<int>(std::lround(2.0 * p.gait.cycle_duration_s() / p.dt_s));
    for (int k = 0; k < n; ++k) {
      const PlantOutput o = plant.step(PlantInput{MotorMode::Off, 0.0}, s);
      if (o.gait_phase > 0.05 && o.gait_phase < 0.2) max_vm = std::max(max_vm, o.activation[0]);
    }
    if (loaded) {
      EXPECT_GT(max_vm, 0.08);
    } else {
      EXPECT_NEAR(max_vm, p.emg.co_contraction, 1e-12);
    }
  }
}

}  // namespace
}  // namespace exo::sim

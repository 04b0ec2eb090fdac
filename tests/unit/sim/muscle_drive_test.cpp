// The wearer's own muscles (PlantParams::muscles): the plant turns the wearer's torque demand into
// one excitation per group and applies what the Hill-type model (exo::emg::msk, Karavas eq. 3-10,
// Zhu eq. 4-15) gives for them; the EMG is synthesised from those excitations.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include "exo/sim/scenarios.hpp"
#include "plant_test_util.hpp"

namespace exo::sim {
namespace {

namespace msk = exo::emg::msk;
using test::kDeg;

SimulatedSubject s1() {
  const auto s = simulated_subject("s1");
  if (!s) throw std::runtime_error("no subject s1");
  return *s;
}

PlantParams with_muscles(WearerMode mode) {
  const SimulatedSubject s = s1();
  PlantParams p;
  p.subject = s.body;
  p.muscles = s.muscles;
  p.emg.amplitude_mv = s.emg_amplitude_mv;
  p.wearer.mode = mode;
  return p;
}

// The torque of the plant's own muscle model for the excitations it reports.
msk::JointResult<double> model_torque(const PlantParams& p, const PlantOutput& o, double q,
                                      double qd) {
  const msk::ModelValues<double> v = msk::model_values(*p.muscles);
  const std::array<double, msk::kMaxMuscles> u{
      o.activation[0], o.activation[1], o.activation[2], o.activation[3], 0.0, 0.0};
  return msk::joint_torque(*p.muscles, v, u, q, qd);
}

// Steps the plant; for every step checks that the applied human torque is the model's torque of
// the reported excitations at the state's angle and velocity at the start of the step.
void expect_torque_is_the_models(const Plant& plant, PlantState& s, const PlantInput& in, int n,
                                 int* saturated_steps = nullptr) {
  double worst = 0.0;
  for (int k = 0; k < n; ++k) {
    const double q = s.knee_angle_rad, qd = s.knee_velocity_rad_s;
    const PlantOutput o = plant.step(in, s);
    ASSERT_EQ(o.status, StepStatus::Ok);
    worst = std::max(
        worst, std::abs(o.human_torque_nm - model_torque(plant.params(), o, q, qd).torque_nm));
    // One excitation per group (VM = VL, BF = ST), in [co-contraction, 1].
    EXPECT_EQ(o.activation[0], o.activation[1]);
    EXPECT_EQ(o.activation[2], o.activation[3]);
    for (double a : o.activation) {
      EXPECT_GE(a, plant.params().emg.co_contraction);
      EXPECT_LE(a, 1.0);
    }
    if (saturated_steps != nullptr && o.human_torque_saturated) ++*saturated_steps;
  }
  EXPECT_LT(worst, 1e-6);
}

TEST(MuscleDrive, HoldTorqueIsTheModelsTorqueOfTheReportedExcitations) {
  const PlantParams p = with_muscles(WearerMode::Hold);
  const Plant plant(p);
  // Start 20 deg off the hold angle and moving, so the demand sweeps both signs.
  PlantState s = plant.initial_state_at(p.wearer.hold_angle_rad + 20.0 * kDeg, -1.0);
  expect_torque_is_the_models(plant, s, PlantInput{MotorMode::Off, 0.0}, 2000);
  EXPECT_NEAR(s.knee_angle_rad, p.wearer.hold_angle_rad, 1.0 * kDeg);  // and it holds
}

TEST(MuscleDrive, GaitTorqueIsTheModelsTorqueOfTheReportedExcitations) {
  // EMG and torque at the same instant (electromechanical_delay_test covers the delay).
  PlantParams p = with_muscles(WearerMode::Gait);
  p.wearer.electromechanical_delay_s = 0.0;
  const Plant plant(p);
  PlantState s = plant.initial_state();
  int saturated = 0;
  const int n = static_cast<int>(2.0 * p.gait.cycle_duration_s() / p.dt_s);
  expect_torque_is_the_models(plant, s, PlantInput{MotorMode::Torque, 0.0}, n, &saturated);
  EXPECT_EQ(saturated, 0);  // walking at 1 km/h is well within s1's muscles
}

TEST(MuscleDrive, AFeasibleDemandIsMetAndNotSaturated) {
  PlantParams p = with_muscles(WearerMode::ConstantTorque);
  for (double demand : {-30.0, -5.0, 10.0}) {
    p.wearer.constant_torque_nm = demand;
    const Plant plant(p);
    PlantState s = plant.initial_state_at(45.0 * kDeg);
    const PlantOutput o = plant.step(PlantInput{MotorMode::Off, 0.0}, s);
    EXPECT_FALSE(o.human_torque_saturated) << demand;
    EXPECT_NEAR(o.human_torque_nm, demand, 1e-3) << demand;
    // The agonists work, the antagonists stay at the co-contraction level.
    PlantOutput at_rest{};
    at_rest.activation.fill(p.emg.co_contraction);
    const bool extension = demand < model_torque(p, at_rest, 45.0 * kDeg, 0.0).torque_nm;
    EXPECT_EQ(extension ? o.activation[2] : o.activation[0], p.emg.co_contraction) << demand;
  }
}

TEST(MuscleDrive, DemandsBeyondTheMusclesCapacitySaturate) {
  PlantParams p = with_muscles(WearerMode::ConstantTorque);
  const double q = 110.0 * kDeg;
  // Capacity at 110 deg at rest: all flexors against the extensors' co-contraction, and back.
  PlantOutput flexors_full{}, extensors_full{};
  flexors_full.activation = {p.emg.co_contraction, p.emg.co_contraction, 1.0, 1.0};
  extensors_full.activation = {1.0, 1.0, p.emg.co_contraction, p.emg.co_contraction};
  const double flexion_capacity = model_torque(p, flexors_full, q, 0.0).torque_nm;
  const double extension_capacity = model_torque(p, extensors_full, q, 0.0).torque_nm;
  ASSERT_LT(flexion_capacity, 60.0);
  ASSERT_GT(extension_capacity, -99.0);  // within wearer.max_torque_nm = 100: the muscles limit
  for (double demand : {60.0, -99.0}) {
    p.wearer.constant_torque_nm = demand;
    const Plant plant(p);
    PlantState s = plant.initial_state_at(q);
    const PlantOutput o = plant.step(PlantInput{MotorMode::Off, 0.0}, s);
    EXPECT_TRUE(o.human_torque_saturated) << demand;
    EXPECT_NEAR(o.human_torque_nm, demand > 0 ? flexion_capacity : extension_capacity, 1e-9);
    EXPECT_EQ(demand > 0 ? o.activation[2] : o.activation[0], 1.0);
  }
}

TEST(MuscleDrive, ExtensorMvcExcitesVmAndVlFullyAndFlexorMvcBfAndSt) {
  const PlantParams p = with_muscles(WearerMode::Passive);
  const Plant plant(p);
  for (Contraction c : {Contraction::Extensors, Contraction::Flexors}) {
    PlantState s = plant.initial_state_at(45.0 * kDeg);
    PlantInput in{MotorMode::Off, 0.0};
    in.scenario.active = true;
    in.scenario.desired_angle_rad = in.scenario.rig_equilibrium_rad = 45.0 * kDeg;
    in.scenario.rig_stiffness_nm_per_rad = 2000.0;  // locked rig
    in.scenario.rig_damping_nm_s_per_rad = 40.0;
    in.scenario.contraction = c;
    const double q = s.knee_angle_rad, qd = s.knee_velocity_rad_s;
    const PlantOutput o = plant.step(in, s);
    const double agonist = c == Contraction::Extensors ? o.activation[0] : o.activation[2];
    const double antagonist = c == Contraction::Extensors ? o.activation[2] : o.activation[0];
    EXPECT_EQ(agonist, 1.0);
    EXPECT_EQ(antagonist, p.emg.co_contraction);
    EXPECT_EQ(o.activation[0], o.activation[1]);
    EXPECT_EQ(o.activation[2], o.activation[3]);
    EXPECT_NEAR(o.human_torque_nm, model_torque(p, o, q, qd).torque_nm, 1e-9);
    // A full contraction of one group dominates the other at co-contraction.
    if (c == Contraction::Extensors) {
      EXPECT_LT(o.human_torque_nm, -50.0);
    }
    if (c == Contraction::Flexors) {
      EXPECT_GT(o.human_torque_nm, 20.0);
    }
  }
}

TEST(MuscleDrive, ScenarioCoContractionReplacesThePlantsOwn) {
  const PlantParams p = with_muscles(WearerMode::Passive);
  const Plant plant(p);
  for (double co : {0.0, 0.3, 0.6}) {
    PlantState s = plant.initial_state_at(45.0 * kDeg);
    PlantInput in{MotorMode::Off, 0.0};
    in.scenario.active = true;
    in.scenario.desired_angle_rad = 45.0 * kDeg;
    // A load the extensors must hold beyond what co-contraction alone gives (s1 at 45 deg, both
    // groups at 0.6: -63 N m), within their capacity (-95 N m with the flexors at 0.6).
    in.scenario.external_torque_nm = 85.0;
    in.scenario.co_contraction = co;
    const PlantOutput o = plant.step(in, s);
    EXPECT_EQ(o.activation[2], co > 0.0 ? co : p.emg.co_contraction) << co;
    EXPECT_GT(o.activation[0], o.activation[2]) << co;  // the extensors are the agonists
    EXPECT_FALSE(o.human_torque_saturated) << co;
  }
  // Without muscles, the linear activation map's baseline.
  PlantParams linear;
  linear.wearer.mode = WearerMode::Passive;
  const Plant plain(linear);
  PlantState s = plain.initial_state_at(45.0 * kDeg);
  PlantInput in{MotorMode::Off, 0.0};
  in.scenario.active = true;
  in.scenario.desired_angle_rad = 45.0 * kDeg;
  in.scenario.co_contraction = 0.2;
  const PlantOutput o = plain.step(in, s);
  EXPECT_DOUBLE_EQ(std::min(o.activation[0], o.activation[2]), 0.2);
}

TEST(MuscleDrive, EmgRmsOverASteadyContractionIsAmplitudeTimesExcitation) {
  PlantParams p = with_muscles(WearerMode::Hold);
  p.emg.seed = 11;
  const Plant plant(p);
  // Hold (the wearer braces at the hold angle) and an extensor MVC against the locked rig.
  for (bool mvc : {false, true}) {
    PlantState s = plant.initial_state_at(p.wearer.hold_angle_rad);
    PlantInput in{MotorMode::Off, 0.0};
    if (mvc) {
      in.scenario.active = true;
      in.scenario.desired_angle_rad = in.scenario.rig_equilibrium_rad = p.wearer.hold_angle_rad;
      in.scenario.rig_stiffness_nm_per_rad = 2000.0;
      in.scenario.rig_damping_nm_s_per_rad = 40.0;
      in.scenario.contraction = Contraction::Extensors;
    }
    test::run(plant, s, in, 500);  // settle and warm the filters up
    std::array<double, kEmgChannels> sq{}, expected_sq{};
    const int n = 5000;
    for (int k = 0; k < n; ++k) {
      const PlantOutput o = plant.step(in, s);
      for (std::size_t c = 0; c < sq.size(); ++c) {
        sq[c] += static_cast<double>(o.emg_raw_mv[c]) * o.emg_raw_mv[c];
        const double a = p.emg.amplitude_mv[c] * o.activation[c];
        expected_sq[c] += a * a + p.emg.sensor_noise_mv * p.emg.sensor_noise_mv;
      }
    }
    for (std::size_t c = 0; c < sq.size(); ++c) {
      const double rms = std::sqrt(sq[c] / n), expected = std::sqrt(expected_sq[c] / n);
      EXPECT_NEAR(rms, expected, 0.10 * expected) << (mvc ? "mvc" : "hold") << " channel " << c;
    }
    if (mvc) {
      // Excitation 1: the subject's own amplitude on VM and VL.
      EXPECT_NEAR(std::sqrt(sq[0] / n), p.emg.amplitude_mv[0], 0.10 * p.emg.amplitude_mv[0]);
      EXPECT_NEAR(std::sqrt(sq[1] / n), p.emg.amplitude_mv[1], 0.10 * p.emg.amplitude_mv[1]);
    }
  }
}

TEST(MuscleDriveValidate, TheSixMuscleTableIsRefusedInWords) {
  PlantParams p = with_muscles(WearerMode::Hold);
  p.muscles = msk::seed001_six_muscle();
  const std::vector<std::string> problems = validate(p);
  ASSERT_FALSE(problems.empty());
  bool named = false;
  for (const std::string& m : problems)
    named = named ||
            (m.find("muscles:") != std::string::npos && m.find("vm, vl") != std::string::npos &&
             m.find("6 muscles") != std::string::npos);
  EXPECT_TRUE(named) << problems.front();
  EXPECT_THROW(Plant{p}, std::invalid_argument);
}

TEST(MuscleDriveValidate, WrongChannelOrderAndBadMuscleValuesAreRefused) {
  PlantParams p = with_muscles(WearerMode::Hold);
  std::swap(p.muscles->muscles[0], p.muscles->muscles[2]);  // bf where vm belongs
  std::vector<std::string> problems = validate(p);
  ASSERT_FALSE(problems.empty());
  bool order = false;
  for (const std::string& m : problems)
    order = order || m.find("EMG channel order") != std::string::npos;
  EXPECT_TRUE(order) << problems.front();

  p = with_muscles(WearerMode::Hold);
  p.muscles->muscles[1].values.f_max_n = -1.0;
  problems = validate(p);
  ASSERT_FALSE(problems.empty());
  bool named = false;
  for (const std::string& m : problems)
    named = named || (m.find("muscles: ") == 0 && m.find("f_max_n") != std::string::npos);
  EXPECT_TRUE(named) << problems.front();
  EXPECT_THROW(Plant{p}, std::invalid_argument);
}

}  // namespace
}  // namespace exo::sim

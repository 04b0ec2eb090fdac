// Plant::prepare_wearer: the wearer's part of the next step (torque, EMG) made before the command
// is known. A step after it gives exactly what it gives without it, for walking and for a
// protocol; a prepared step with another scenario is remade; preparing allocates nothing.
#include <gtest/gtest.h>

#include "allocation_counter.hpp"

#include <cstring>
#include <vector>

#include "exo/sim/scenarios.hpp"
#include "plant_test_util.hpp"

namespace exo::sim {
namespace {

// The torque commands of a walk: not zero, changing every step (the command must not matter to
// what is prepared).
double command_at(int k) { return 5.0 * std::sin(0.01 * k); }

std::vector<PlantOutput> run(const Plant& plant, PlantState s, const Protocol* protocol, int n,
                             bool prepare) {
  std::vector<PlantOutput> out;
  for (int k = 0; k < n; ++k) {
    PlantInput in{MotorMode::Torque, command_at(k)};
    if (protocol) in.scenario = protocol->at(s.time_s(plant.params().dt_s)).scenario;
    if (prepare) {
      const PreparedWearer& w = plant.prepare_wearer(in.scenario, s);
      EXPECT_EQ(&plant.prepare_wearer(in.scenario, s), &w);  // idempotent until the step
    }
    out.push_back(plant.step(in, s));
  }
  return out;
}

void expect_same(const std::vector<PlantOutput>& a, const std::vector<PlantOutput>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (size_t k = 0; k < a.size(); ++k) {
    ASSERT_EQ(a[k].knee_angle_rad, b[k].knee_angle_rad) << k;
    ASSERT_EQ(a[k].human_torque_nm, b[k].human_torque_nm) << k;
    ASSERT_EQ(a[k].spring_torque_nm, b[k].spring_torque_nm) << k;
    ASSERT_EQ(std::memcmp(a[k].emg_raw_mv.data(), b[k].emg_raw_mv.data(), sizeof a[k].emg_raw_mv), 0) << k;
    ASSERT_EQ(a[k].activation, b[k].activation) << k;
  }
}

TEST(PreparedWearer, WalkingGivesTheSameStepsWithAndWithout) {
  const Plant plant(PlantParams{});
  expect_same(run(plant, plant.initial_state(), nullptr, 3000, true),
              run(plant, plant.initial_state(), nullptr, 3000, false));
}

TEST(PreparedWearer, AProtocolGivesTheSameStepsWithAndWithout) {
  const StandUpProtocol protocol(StandUpParams{});
  const Plant plant(PlantParams{});
  const PlantState s0 = plant.initial_state_at(protocol.initial_knee_angle_rad());
  expect_same(run(plant, s0, &protocol, 6000, true), run(plant, s0, &protocol, 6000, false));
}

TEST(PreparedWearer, TheEmgPreparedIsTheStepsEmg) {
  const Plant plant(PlantParams{});
  PlantState s = plant.initial_state();
  for (int k = 0; k < 500; ++k) {
    const PreparedWearer w = plant.prepare_wearer({}, s);
    EXPECT_EQ(w.step, s.step_count);
    const PlantOutput o = plant.step(PlantInput{MotorMode::Torque, command_at(k)}, s);
    ASSERT_EQ(std::memcmp(w.emg_raw_mv.data(), o.emg_raw_mv.data(), sizeof w.emg_raw_mv), 0) << k;
    ASSERT_EQ(w.tau_human, o.human_torque_nm) << k;
  }
}

TEST(PreparedWearer, AnotherScenarioIsRemade) {
  const Plant plant(PlantParams{});
  PlantState s = plant.initial_state();
  plant.prepare_wearer({}, s);  // walking
  ScenarioInput held;
  held.active = true;
  held.desired_angle_rad = s.knee_angle_rad;
  held.thigh_angle_rad = 0.0;
  held.external_torque_nm = 30.0;  // the wearer pushes against it: not the walk's torque
  const PlantOutput o = plant.step(PlantInput{MotorMode::Off, 0.0, {}, false, held}, s);
  PlantState fresh = plant.initial_state();
  const PlantOutput expected = plant.step(PlantInput{MotorMode::Off, 0.0, {}, false, held}, fresh);
  EXPECT_EQ(o.feedforward_human_torque_nm, expected.feedforward_human_torque_nm);
  EXPECT_NE(o.human_torque_nm, 0.0);
  EXPECT_FALSE(s.prepared.ready);
}

TEST(PreparedWearer, PreparingAllocatesNothing) {
  const Plant plant(PlantParams{});
  PlantState s = plant.initial_state();
  exo::test::g_allocations = 0;
  exo::test::g_counting = true;
  for (int k = 0; k < 2000; ++k) {
    plant.prepare_wearer({}, s);
    plant.step(PlantInput{MotorMode::Torque, command_at(k)}, s);
  }
  exo::test::g_counting = false;
  EXPECT_EQ(exo::test::g_allocations, 0);
}

}  // namespace
}  // namespace exo::sim

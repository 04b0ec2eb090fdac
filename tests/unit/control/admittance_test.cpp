// Chen eq. 21 admittance, M_d thdd + C_d thd + K_d (th - th_eq) = tau_h, discretised exactly
// (zero-order hold): sampled outputs must equal the continuous closed-form step response.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "exo/control/controller.hpp"

using namespace exo::control;

namespace {

struct Motion {
  double x, v;
};

// Response of M x'' + C x' + K x = tau (constant, from rest at x = 0), for every damping case.
Motion analytic_step(double m, double c, double k, double tau, double t) {
  const double xs = tau / k;
  const double sigma = c / (2.0 * m);
  const double wn = std::sqrt(k / m);
  const double zeta = sigma / wn;
  if (std::abs(zeta - 1.0) < 1e-12) {  // critically damped
    const double e = std::exp(-wn * t);
    return {xs * (1.0 - e * (1.0 + wn * t)), xs * wn * wn * t * e};
  }
  if (zeta < 1.0) {  // underdamped
    const double wd = std::sqrt(wn * wn - sigma * sigma);
    const double e = std::exp(-sigma * t);
    return {xs * (1.0 - e * (std::cos(wd * t) + sigma / wd * std::sin(wd * t))),
            xs * wn * wn / wd * e * std::sin(wd * t)};
  }
  // overdamped: real roots r1, r2
  const double s = std::sqrt(sigma * sigma - wn * wn);
  const double r1 = -sigma + s, r2 = -sigma - s;
  const double e1 = std::exp(r1 * t), e2 = std::exp(r2 * t);
  return {xs * (1.0 + (r2 * e1 - r1 * e2) / (r1 - r2)), xs * r1 * r2 * (e1 - e2) / (r1 - r2)};
}

ControllerInput admittance_input(double tau, double angle = 0.0, double velocity = 0.0) {
  return ControllerInput{Mode::Admittance, tau, true, angle, velocity};
}

// Runs `steps` steps from rest at th_eq with a constant tau and checks the reference against the
// closed form at the sample times listed.
void check_step_response(ControllerParams p, double tau, double tol) {
  const Controller ctl(p);
  ControllerState st = ctl.initial_state();
  const AdmittanceParams& a = p.admittance;
  const double eq = a.equilibrium_rad;
  const int checks[] = {0, 1, 2, 10, 100, 250, 500, 1000, 2000, 5000, 10000};
  int next = 0;
  for (int k = 0; k <= 10000; ++k) {
    // Measured angle held at th_eq: the Absolute form does not depend on it after entry.
    const ControllerOutput out = ctl.step(admittance_input(tau, eq), st);
    ASSERT_NE(out.status, Status::InputInvalid);
    if (k == checks[next]) {
      const Motion want = analytic_step(a.mass, a.damping, a.stiffness, tau, k * p.dt_s);
      EXPECT_NEAR(out.reference_angle_rad, eq + want.x, tol) << "k = " << k;
      EXPECT_NEAR(out.reference_velocity_rad_s, want.v, tol) << "k = " << k;
      ++next;
    }
  }
  EXPECT_EQ(next, static_cast<int>(std::size(checks)));
}

}  // namespace

TEST(Admittance, ChenParametersAreUnderdamped) {
  const AdmittanceParams a;
  EXPECT_DOUBLE_EQ(a.mass, 10.0);
  EXPECT_DOUBLE_EQ(a.damping, 35.0);
  EXPECT_DOUBLE_EQ(a.stiffness, 60.0);
  const double zeta = a.damping / (2.0 * std::sqrt(a.stiffness * a.mass));
  EXPECT_NEAR(zeta, 0.714434, 1e-6);  // < 1: underdamped closed form applies
}

TEST(Admittance, StepResponseMatchesClosedFormUnderdamped) {
  check_step_response(ControllerParams{}, 12.0, 1e-9);  // 12 N m -> 0.2 rad steady state
}

TEST(Admittance, StepResponseMatchesClosedFormOverdampedWithEquilibrium) {
  ControllerParams p;
  p.admittance.damping = 100.0;  // zeta = 2.04
  p.admittance.equilibrium_rad = 20.0 * kDegToRad;
  check_step_response(p, 18.0, 1e-9);
}

TEST(Admittance, StepResponseMatchesClosedFormCriticallyDamped) {
  ControllerParams p;
  p.admittance.damping = 2.0 * std::sqrt(p.admittance.stiffness * p.admittance.mass);
  p.admittance.equilibrium_rad = 0.5;
  check_step_response(p, -9.0, 1e-9);  // flexion torque negative: reference extends from 0.5 rad
}

TEST(Admittance, SteadyStateIsTorqueOverStiffness) {
  for (double eq : {0.0, 0.7}) {
    ControllerParams p;
    p.admittance.equilibrium_rad = eq;
    const Controller ctl(p);
    ControllerState st = ctl.initial_state();
    ControllerOutput out;
    for (int k = 0; k < 30000; ++k) out = ctl.step(admittance_input(15.0, eq), st);  // 30 s
    EXPECT_NEAR(out.reference_angle_rad, eq + 15.0 / 60.0, 1e-9);
    EXPECT_NEAR(out.reference_velocity_rad_s, 0.0, 1e-9);
  }
}

// Exact discretisation: det(Ad) = exp(tr(A) dt) = exp(-C/M dt) < 1 (stable for every dt), and
// the samples stay on the continuous trajectory whatever the step.
TEST(Admittance, StableAndExactForAnyTimeStep) {
  for (double dt : {1e-4, 1e-3, 1e-2, 0.05, 0.1, 0.5, 1.0}) {
    ControllerParams p;
    p.dt_s = dt;
    const Controller ctl(p);
    const auto& ad = ctl.ad();
    const double det = ad[0] * ad[3] - ad[1] * ad[2];
    EXPECT_NEAR(det, std::exp(-35.0 / 10.0 * dt), 1e-12) << dt;
    // Eigenvalues of Ad inside the unit circle: |lambda| = exp(-sigma dt) for complex pairs.
    const double tr = ad[0] + ad[3];
    const double disc = tr * tr / 4.0 - det;
    const double radius = disc < 0.0 ? std::sqrt(det) : std::abs(tr / 2.0) + std::sqrt(disc);
    EXPECT_LT(radius, 1.0) << dt;

    ControllerState st = ctl.initial_state();
    const int n = static_cast<int>(std::lround(10.0 / dt));
    ControllerOutput out;
    for (int k = 0; k <= n; ++k) {
      out = ctl.step(admittance_input(12.0), st);
      ASSERT_TRUE(std::isfinite(out.reference_angle_rad));
      ASSERT_LE(std::abs(out.reference_angle_rad), 0.3);
    }
    const Motion want = analytic_step(10.0, 35.0, 60.0, 12.0, n * dt);
    EXPECT_NEAR(out.reference_angle_rad, want.x, 1e-9) << dt;
  }
}

// Chen eq. 21 literally: q~ = q_d - q_a obeys the admittance, so reference - measured follows the
// closed form whatever the measured motion, and relaxes onto the measured angle.
TEST(Admittance, OffsetFormTracksMeasuredPlusAdmittanceOffset) {
  ControllerParams p;
  p.admittance.form = ReferenceForm::OffsetFromMeasured;
  const Controller ctl(p);
  ControllerState st = ctl.initial_state();
  for (int k = 0; k <= 3000; ++k) {
    const double t = k * p.dt_s;
    const double angle = 0.8 + 0.3 * std::sin(2.0 * t);
    const double velocity = 0.6 * std::cos(2.0 * t);
    const ControllerOutput out = ctl.step(admittance_input(6.0, angle, velocity), st);
    const Motion want = analytic_step(10.0, 35.0, 60.0, 6.0, t);
    ASSERT_NEAR(out.reference_angle_rad - angle, want.x, 1e-9) << k;
    ASSERT_NEAR(out.reference_velocity_rad_s - velocity, want.v, 1e-9) << k;
  }
  EXPECT_NEAR(st.position_rad, 0.1, 2e-3);  // -> tau / K
}

TEST(Admittance, ReferenceClampedToRangeOfMotionWithoutWindUp) {
  const ControllerParams p;
  const Controller ctl(p);
  ControllerState st = ctl.initial_state();
  double measured = 1.5;
  bool clamped = false;
  ControllerOutput out;
  for (int k = 0; k < 5000; ++k) {  // 200 N m would settle at 3.3 rad > 120 deg
    out = ctl.step(admittance_input(200.0, measured), st);
    ASSERT_LE(out.reference_angle_rad, p.rom_max_rad);
    if ((out.flags & kFlagReferenceClamped) != 0) {
      clamped = true;
      EXPECT_EQ(out.reference_velocity_rad_s, 0.0);
      EXPECT_EQ(out.status, Status::ReferenceClamped);
    }
    measured = out.reference_angle_rad;  // perfect tracking: no torque saturation
  }
  ASSERT_TRUE(clamped);
  EXPECT_DOUBLE_EQ(out.reference_angle_rad, p.rom_max_rad);
  // Torque released: the reference leaves the limit at once (no integrated excess to unwind).
  out = ctl.step(admittance_input(0.0, measured), st);
  const ControllerOutput next = ctl.step(admittance_input(0.0, measured), st);
  EXPECT_LT(next.reference_angle_rad, p.rom_max_rad);
  EXPECT_LT(next.reference_velocity_rad_s, 0.0);

  // Extension torque below 0 deg: clamped at full extension.
  ControllerState st2 = ctl.initial_state();
  for (int k = 0; k < 2000; ++k) out = ctl.step(admittance_input(-50.0, 0.0), st2);
  EXPECT_DOUBLE_EQ(out.reference_angle_rad, 0.0);
  EXPECT_EQ(out.reference_velocity_rad_s, 0.0);
  EXPECT_NE(out.flags & kFlagReferenceClamped, 0u);
}

TEST(Admittance, ValidateRejectsNonPositiveOrNonFinite) {
  AdmittanceParams a;
  a.mass = 0.0;
  a.damping = -1.0;
  a.stiffness = NAN;
  a.equilibrium_rad = INFINITY;
  EXPECT_EQ(a.validate().size(), 4u);
  EXPECT_TRUE(AdmittanceParams{}.validate().empty());
  ControllerParams p;
  p.admittance.equilibrium_rad = 150.0 * kDegToRad;  // outside the ROM
  EXPECT_EQ(p.validate().size(), 1u);
  EXPECT_THROW(Controller{p}, std::invalid_argument);
}

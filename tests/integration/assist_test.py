"""The assistive controllers in the controller service, over the real processes (lock-step).

1. deploy/sim-knee-admittance.yaml (RBFAAC): the loop runs in rbfaac mode; run-time parameter
   changes through `exoctl set` are applied when in range and refused with a reason otherwise
   (out of range, unknown name), a mode that is not configured is refused, and after an e-stop
   both a mode change and a parameter change are refused; the adapted M_d, C_d, K_d end inside
   their bounds and Chen eq. 28 (M_d K_d > C_d^2).
2. The same manifest with controller.mode=fixed-aac: the parameters stay 10, 35, 60.
3. deploy/sim-knee-voluntary.yaml: every command in voluntary mode; w = 0.3 accepted, w = 2 refused.
4. deploy/sim-knee-tele-impedance.yaml: every command in tele-impedance mode with a recent
   stiffness set point from the planner.

Usage (ctest): assist_test.py BIN_DIR SOURCE_DIR DOMAIN
"""
import os

import harness
from harness import check

# In lock-step exoctl stretches the supervisor's silence thresholds tenfold (a 20 ms stall of a
# CI host otherwise controlled-stops the run this test is not about).
LOCKSTEP = ["exo-sim.mode=lockstep"]


def share(report, mode):
    by_mode = report["per_service"]["controller"]["commands_by_mode"]
    total = sum(by_mode.values())
    return by_mode.get(mode, 0) / total if total else 0.0, total


def reply(result, accepted, words):
    out = result.stdout + result.stderr
    return (result.returncode == 0) == accepted and ("accepted" if accepted else "refused") in out and words in out


def test(bin_dir, source_dir, domain):
    deploy = os.path.join(source_dir, "deploy")

    # 1. RBFAAC with operator changes.
    stack = harness.Stack(bin_dir, os.path.join(deploy, "sim-knee-admittance.yaml"), domain,
                          duration=harness.UNTIL_FINISHED, sets=LOCKSTEP)
    stack.wait_active()
    check(reply(stack.exoctl("set", "controller", "eta_m", "0.05", "--reason", "slower"), True, "eta_m"),
          "exoctl set controller eta_m 0.05: accepted")
    check(reply(stack.exoctl("set", "controller", "eta_m", "1e9"), False, "range"), "eta_m = 1e9: refused, out of range")
    check(reply(stack.exoctl("set", "controller", "no_such", "1"), False, "no_such"), "an unknown parameter: refused, named")
    check(reply(stack.exoctl("mode", "controller", "voluntary"), False, "not configured"),
          "a mode this run has not configured: refused")
    check(stack.exoctl("estop", "--reason", "test").returncode == 0, "e-stop latched")
    check(reply(stack.exoctl("mode", "controller", "rbfaac"), False, "e-stop"), "in e-stop, a mode change is refused")
    check(reply(stack.exoctl("set", "controller", "eta_m", "0.05"), False, "e-stop"), "in e-stop, a parameter change is refused")
    stack.finish()
    r = stack.report()
    frac, total = share(r, "rbfaac")
    check(frac * total > 1000, f"{total} commands, {frac * total:.0f} of them in rbfaac (the rest after the e-stop)")
    a = r["per_service"]["controller"]["adapted"]
    check(2 <= a["mass"] <= 40 and 5 <= a["damping"] <= 120 and 20 <= a["stiffness"] <= 240,
          f"adapted M_d {a['mass']:.2f}, C_d {a['damping']:.2f}, K_d {a['stiffness']:.2f} inside their bounds")
    check(a["mass"] * a["stiffness"] > a["damping"] ** 2, "Chen eq. 28 holds: M_d K_d > C_d^2")
    rbfaac_rmse = r["tracking_rmse_deg"]

    # 2. FixedAAC.
    stack = harness.Stack(bin_dir, os.path.join(deploy, "sim-knee-admittance.yaml"), domain, duration=4,
                          sets=LOCKSTEP + ["controller.mode=fixed-aac"])
    code = stack.wait()
    r = stack.report()
    check(code == 0, "fixed-aac: the run exits 0")
    frac, total = share(r, "fixed-aac")
    check(frac > 0.99, f"fixed-aac: {100 * frac:.2f} % of {total} commands")
    a = r["per_service"]["controller"]["adapted"]
    check((a["mass"], a["damping"], a["stiffness"]) == (10, 35, 60), f"fixed-aac keeps M_d, C_d, K_d = {a}")
    print(f"  tracking RMSE reference vs knee angle: rbfaac {rbfaac_rmse:.2f} deg (until the e-stop), "
          f"fixed-aac {r['tracking_rmse_deg']:.2f} deg", flush=True)

    # 3. Voluntary assistance.
    stack = harness.Stack(bin_dir, os.path.join(deploy, "sim-knee-voluntary.yaml"), domain,
                          duration=harness.UNTIL_FINISHED, sets=LOCKSTEP)
    stack.wait_active()
    check(reply(stack.exoctl("set", "controller", "w", "0.3"), True, "w"), "w = 0.3: accepted")
    check(reply(stack.exoctl("set", "controller", "w", "2"), False, "w"), "w = 2: refused")
    code = stack.finish(min_active_s=4.0)
    r = stack.report()
    check(code == 0, "voluntary: the run exits 0")
    frac, total = share(r, "voluntary")
    check(frac > 0.99, f"voluntary: {100 * frac:.2f} % of {total} commands")
    stops = [e for e in r["safety_events"] if e["level"] in ("controlled-stop", "e-stop")]
    check(not stops, f"voluntary: no stop {stops[:1]}")

    # 4. Tele-impedance with the planner.
    stack = harness.Stack(bin_dir, os.path.join(deploy, "sim-knee-tele-impedance.yaml"), domain, duration=4, sets=LOCKSTEP)
    code = stack.wait()
    r = stack.report()
    check(code == 0, "tele-impedance: the run exits 0")
    frac, total = share(r, "tele-impedance")
    missing = r["per_service"]["controller"]["commands_without_stiffness_setpoint"]
    check(frac > 0.99 and missing < 0.02 * total,
          f"tele-impedance: {100 * frac:.2f} % of {total} commands, {missing} without a recent set point")
    stops = [e for e in r["safety_events"] if e["level"] in ("controlled-stop", "e-stop")]
    check(not stops, f"tele-impedance: no stop {stops[:1]}")


if __name__ == "__main__":
    harness.main(test)

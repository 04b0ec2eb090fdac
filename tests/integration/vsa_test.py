"""Variable-stiffness actuators in the closed loop (deploy/sim-knee-vsa.yaml): exo-sim with each
actuator of exo::actuators, the stiffness planner commanding its stiffness motor, the wearer
walking at 1 km/h.

1. For nlvsa, rvsa, compact-rs and maccepa, 8 s in real time: the planner's set points reach the
   simulator (>= 95 % of the cycles apply one), the achieved stiffness stays inside the actuator's
   range, the stiffness tracking RMSE over each complete gait cycle is reported (and printed: the
   closing note quotes them), the loop keeps >= 99 % of its commands in time, no stop.
2. An unknown actuator or mapping name in a manifest is refused before anything starts, with the
   valid names; set points for another actuator are not applied and say so in the heartbeat.

Usage (ctest): vsa_test.py BIN_DIR SOURCE_DIR DOMAIN
"""
import json
import math
import os
import subprocess

import harness
from harness import check

ACTUATORS = ["nlvsa", "rvsa", "compact-rs", "maccepa"]
RANGES = {"compact-rs": (200, 800), "maccepa": (18, 90)}  # exo::actuators' stiffness ranges


def run(bin_dir, manifest, domain, actuator, planner_actuator=None, duration=8):
    sets = [f"exo-sim.actuator={actuator}", f"stiffness-planner.actuator={planner_actuator or actuator}"]
    # Each paper's mapping: Zhu's eq. 20 for the RVSA (the manifest's), Chen's estimated human
    # stiffness for the NLVSA, Karavas' STI interval for the CompAct-RS (and the MACCEPA, whose
    # paper has none), the interval spanning the actuator's range over this wearer's STI while
    # walking (10..24 N m, see the manifest).
    if actuator == "nlvsa":
        sets.append("stiffness-planner.mapping=human-stiffness")
    elif actuator in RANGES:
        lo, hi = RANGES[actuator]
        sets += ["stiffness-planner.mapping=sti-interval", "stiffness-planner.interval_sti_min_nm=10",
                 "stiffness-planner.interval_sti_max_nm=24", f"stiffness-planner.interval_k_min_nm_per_rad={lo}",
                 f"stiffness-planner.interval_k_max_nm_per_rad={hi}"]
    stack = harness.Stack(bin_dir, manifest, domain, duration=duration, sets=sets)
    code = stack.wait()
    return code, stack.report(), stack


def test(bin_dir, source_dir, domain):
    manifest = os.path.join(source_dir, "deploy", "sim-knee-vsa.yaml")
    results = {}
    timing_not_judged = []
    for actuator in ACTUATORS:
        # Timing is judged on the first of up to three runs the host did not starve (harness.starved).
        for attempt in range(3):
            code, r, _ = run(bin_dir, manifest, domain, actuator)
            why = harness.starved(r)
            if not why:
                break
            print(f"  {actuator}: starved run {attempt + 1}: {why}", flush=True)
        check(code == 0, f"{actuator}: the run exits 0")
        s = r["per_service"]["exo-sim"]["stiffness"]
        cycles = r["cycles"]
        lo, hi = s["range_nm_per_rad"]
        check(s["actuator"] == actuator and s["setpoints_applied"] >= 0.95 * cycles,
              f"{actuator}: {s['setpoints_applied']} of {cycles} cycles applied a set point")
        check(lo - 1e-6 <= s["achieved_mean_nm_per_rad"] <= hi + 1e-6,
              f"{actuator}: achieved stiffness inside {lo:.0f}..{hi:.0f} N m/rad (mean {s['achieved_mean_nm_per_rad']:.1f})")
        per_cycle = s["gait_cycle_rmse_nm_per_rad"]
        check(per_cycle and all(math.isfinite(x) for x in per_cycle),
              f"{actuator}: RMSE per gait cycle {', '.join(f'{x:.1f}' for x in per_cycle)} N m/rad "
              f"(reference mean {s['reference_mean_nm_per_rad']:.1f}, achieved mean {s['achieved_mean_nm_per_rad']:.1f})")
        if why:
            timing_not_judged.append(actuator)
        else:
            check(r["commands_applied_pct"] >= 99.0, f"{actuator}: {r['commands_applied_pct']:.2f} % of commands in time")
        # On a starved run a stop for a stream gone silent or missing deadlines is the stall's (CI:
        # a 19.8 ms stall, 21.4 ms of silence), not a fault of the stack; any other stop fails.
        stops = harness.stops_not_the_hosts(r)
        check(not stops, f"{actuator}: no stop ({stops[:1]})")
        results[actuator] = {"gait_cycle_rmse_nm_per_rad": per_cycle, "tracking_rmse_nm_per_rad": s["tracking_rmse_nm_per_rad"],
                             "reference_mean": s["reference_mean_nm_per_rad"], "achieved_mean": s["achieved_mean_nm_per_rad"],
                             "planner": r["per_service"]["stiffness-planner"]}
    print("VSA-RESULTS " + json.dumps({k: {kk: v[kk] for kk in ("gait_cycle_rmse_nm_per_rad", "tracking_rmse_nm_per_rad",
                                                                    "reference_mean", "achieved_mean")} for k, v in results.items()}), flush=True)

    # 2. Wrong names and a mismatch.
    for key, value, expect in [("exo-sim.actuator", "springy", "expected sea, nlvsa, rvsa, compact-rs, maccepa"),
                               ("stiffness-planner.actuator", "springy", "nlvsa, rvsa, compact-rs, maccepa"),
                               ("stiffness-planner.mapping", "linear", "sti-interval, sti-saturating, human-stiffness")]:
        out = subprocess.run([os.path.join(bin_dir, "exoctl"), "check", manifest, "--set", f"{key}={value}"],
                             capture_output=True, text=True, timeout=60)
        print("  > " + (out.stdout + out.stderr).strip().replace("\n", "\n  > "), flush=True)
        check(out.returncode != 0 and expect in out.stdout + out.stderr, f"{key}={value} refused, naming the valid ones")
    code, r, mismatch = run(bin_dir, manifest, domain, "rvsa", planner_actuator="compact-rs", duration=3)
    s = r["per_service"]["exo-sim"]["stiffness"]
    check(s["setpoints_applied"] == 0 and s["setpoints_for_another_actuator"] > 0,
          f"set points for compact-rs are not applied to the rvsa ({s['setpoints_for_another_actuator']} ignored)")
    check(any("for another actuator" in l for l in mismatch.lines), "the simulator says so")
    if timing_not_judged:
        raise harness.Skip(f"every check passed, but the host starved all three runs of {', '.join(timing_not_judged)}: "
                           "99 % in time not judged for it")


if __name__ == "__main__":
    harness.main(test)

"""A sample with NaN, inf or an out-of-range angle: flagged, the loop reaches a safe state (torque
off by the device under the e-stop), nothing crashes, and the event names the topic and field.

Usage (ctest): bad_sample_test.py BIN_DIR SOURCE_DIR DOMAIN FAULT
"""
import os
import sys

import harness
from harness import check

EXPECTED = {
    "nan-angle": "exo/joint_state.knee_angle_rad",
    "inf-velocity": "exo/joint_state.knee_velocity_rad_s",
    "angle-out-of-range": "exo/joint_state.knee_angle_rad",
}


def test(bin_dir, source_dir, domain):
    fault = sys.argv[4]
    manifest = os.path.join(source_dir, "deploy", "sim-knee.yaml")
    stack = harness.Stack(bin_dir, manifest, domain, duration=4,
                          sets=[f"exo-sim.inject_fault={fault}", "exo-sim.inject_at_s=1.5"])
    code = stack.wait()
    r = stack.report()
    check(code == 0 and all(s["exit_code"] == 0 for s in r["services"]), "nothing crashed")
    estops = harness.events(r, "e-stop")
    check(estops, "the supervisor raised an e-stop")
    # A scheduling stall on this shared machine may add an unrelated event: look for ours.
    named = [e for e in estops if EXPECTED[fault] in e["cause"]]
    check(named, f"an e-stop event names {EXPECTED[fault]}: {[e['cause'] for e in estops]}")
    e = named[0]
    check(e["source"] == "exo-sim", f"the source is the producer exo-sim ({e['source']})")
    trans = r["watchdog"]["transitions"]
    safe = [t for t in trans if not t["motor_on"] and "e-stop" in t["trips"]]
    check(safe, "the device put the torque off under the e-stop")
    check(r["cycles"] > 3500, "the loop kept running (safe state, not a crash)")


if __name__ == "__main__":
    harness.main(test)

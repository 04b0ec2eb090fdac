"""Lock-step mode: the simulator advances cycle k+1 only once command k arrived (or after its
timeout), so every cycle has its command and the loop runs faster than real time."""
import os

import harness
from harness import check


def test(bin_dir, source_dir, domain):
    manifest = os.path.join(source_dir, "deploy", "sim-knee.yaml")
    stack = harness.Stack(bin_dir, manifest, domain, duration=4, sets=["exo-sim.mode=lockstep"])
    stack.wait_active()
    # Every process of a lock-step run is told so: their 1 kHz streams carry no deadline (the
    # QoS of writers and readers must agree) and the supervisor stretches its silence thresholds.
    told = {}
    for name, pid in stack.pids.items():
        try:
            with open(f"/proc/{pid}/cmdline", "rb") as f:
                told[name] = b"--lockstep" in f.read().split(b"\0")
        except OSError:
            told[name] = None
    check(told and all(told.values()), f"every service was started with --lockstep ({told})")
    code = stack.wait()
    check(any("silence thresholds x10" in l for l in stack.lines), "the supervisor stretched its silence thresholds tenfold")
    check(any("lock-step: the 1 kHz streams carry none" in l for l in stack.lines), "the summary says the streams had no deadline")
    r = stack.report()
    check(code == 0 and r["loop_mode"] == "lockstep", "ran in lock-step and exited cleanly")
    sim = r["per_service"]["exo-sim"]["device"]
    check(sim["lockstep_timeouts"] <= 2, f"almost no lock-step timeouts ({sim['lockstep_timeouts']})")
    check(r["commands_applied"] >= r["cycles"] - 1 - sim["lockstep_timeouts"],
          f"every cycle but the first had its command ({r['commands_applied']} of {r['cycles']})")
    rate = r["cycles"] / r["duration_s"]
    check(rate > 1000, f"faster than real time: {rate:.0f} cycles/s")


if __name__ == "__main__":
    harness.main(test)

"""Lock-step mode: the simulator advances cycle k+1 only once command k arrived (or after its
timeout), so every cycle has its command and the loop runs faster than real time."""
import os

import harness
from harness import check


def test(bin_dir, source_dir, domain):
    manifest = os.path.join(source_dir, "deploy", "sim-knee.yaml")
    stack = harness.Stack(bin_dir, manifest, domain, duration=4, sets=["exo-sim.mode=lockstep"])
    code = stack.wait()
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

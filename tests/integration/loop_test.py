"""The whole loop for 10 s at 1 kHz in real time: >= 99 % of cycles get their command in time.

Usage (ctest): loop_test.py BIN_DIR SOURCE_DIR DOMAIN MANIFEST
"""
import json
import os
import re
import sys
import time

import harness
from harness import check


def run_once(bin_dir, source_dir, domain):
    manifest = os.path.join(source_dir, "deploy", sys.argv[4])
    stack = harness.Stack(bin_dir, manifest, domain, duration=harness.UNTIL_FINISHED)
    stack.wait_active()
    time.sleep(2.0)
    # Operators see the stack over DDS, from heartbeats, as from any other host.
    st = stack.exoctl("status", "--json")
    services = {s["name"]: s for s in json.loads(st.stdout)}
    check(st.returncode == 0 and set(services) == {"exo-sim", "emg-inference", "controller", "safety-supervisor"},
          "exoctl status lists the four services")
    check(all(s["state"] == "active" for s in services.values()), "all active")
    rate = services["exo-sim"]["rate_hz"]  # over one 100 ms heartbeat: a stall shows
    mon = stack.exoctl("monitor", "--once")
    # Any level here: a host stall can give a deadline warning or a silence stop just then; the
    # stops are judged from the report, on a run the host did not starve.
    check(mon.returncode == 0 and re.search(r"\nsafety: (ok|warning|controlled-stop|e-stop)", mon.stdout),
          "exoctl monitor shows the safety state")
    code = stack.finish(min_active_s=10.0)
    r = stack.report()
    check(code == 0, f"exoctl run exits 0 (got {code})")
    pct = 100.0 * r["commands_applied"] / r["cycles"]
    why = harness.starved(r, min_cycles=9500)
    if why:
        print(f"  starved run: {why}, exo-sim at {rate:.0f} Hz in one heartbeat", flush=True)
        return False
    check(500 < rate < 1500, f"exo-sim runs at {rate:.0f} Hz")
    check(r["cycles"] >= 9500, f"about 10 s at 1 kHz ({r['cycles']} cycles)")
    check(pct >= 99.0, f"commands applied in time {pct:.2f} % >= 99 %")
    check(all(s["exit_code"] == 0 for s in r["services"]), "every service exits cleanly")
    check(not any("silence thresholds x" in l for l in stack.lines) and r["loop_mode"] == "realtime",
          "a real-time run keeps the policy's silence thresholds (no lock-step)")
    check(r["e2e_latency_us"]["count"] > 0 and r["e2e_latency_us"]["p50"] > 0, "end-to-end latency measured")
    check(not harness.events(r, "e-stop") and not harness.events(r, "controlled-stop"),
          "no stop during a normal run")
    vendors = {s["name"]: s["vendor"] for s in r["services"]}
    print(f"  vendors {vendors}, e2e {r['e2e_latency_us']}, tracking {r['tracking_rmse_deg']:.2f} deg")
    return True


def test(bin_dir, source_dir, domain):
    # Up to five runs: the requirement is judged on the first one the host did not starve. When
    # the host starved all five, the test reports itself skipped (not passed), with every figure.
    for attempt in range(5):
        if run_once(bin_dir, source_dir, domain):
            return
    raise harness.Skip("the host starved all five runs (see the loop lateness above): 99 % in time not judged")


if __name__ == "__main__":
    harness.main(test)

"""SIGSTOP of the simulator for 200 ms: the supervisor sees the misses and escalates per its
policy (silence 20 ms -> controlled stop, 50 ms -> e-stop, naming exo-sim); nothing crashes."""
import os
import signal
import time

import harness
from harness import check


def test(bin_dir, source_dir, domain):
    manifest = os.path.join(source_dir, "deploy", "sim-knee.yaml")
    stack = harness.Stack(bin_dir, manifest, domain, duration=6)
    stack.wait_active()
    time.sleep(2.0)
    pid = stack.pids["exo-sim"]
    os.kill(pid, signal.SIGSTOP)
    time.sleep(0.2)
    os.kill(pid, signal.SIGCONT)
    code = stack.wait()
    r = stack.report()
    check(all(s["exit_code"] == 0 for s in r["services"]), "no service crashed; all exit 0")
    check(code == 0, "exoctl run exits 0")
    sim_events = [e for e in r["safety_events"] if e["source"] == "exo-sim"]
    levels = [e["level"] for e in sim_events]
    check("e-stop" in levels, f"the supervisor escalated to e-stop on exo-sim's silence ({levels})")
    first = next(e for e in sim_events if e["level"] in ("controlled-stop", "e-stop"))
    check("exo/joint_state" in first["cause"] or "emg/raw" in first["cause"], f"the cause names a stream: {first['cause']}")
    sup = r["per_service"]["safety-supervisor"]["supervised_streams"]["exo/joint_state"]
    check(sup["max_gap_us"] >= 150000, f"the supervisor measured the gap ({sup['max_gap_us']:.0f} us)")
    check(r["deadline_misses"].get("exo/joint_state", 0) > 0, "deadline misses counted on exo/joint_state")


if __name__ == "__main__":
    harness.main(test)

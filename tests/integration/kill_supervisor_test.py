"""kill -9 of the safety supervisor: the device side, on its own, puts the torque off once no
safety state has arrived for its supervisor timeout (200 ms), and keeps it off."""
import os
import signal
import time

import harness
from harness import check


def test(bin_dir, source_dir, domain):
    manifest = os.path.join(source_dir, "deploy", "sim-knee.yaml")
    stack = harness.Stack(bin_dir, manifest, domain, duration=5)
    stack.wait_active()
    time.sleep(2.0)
    os.kill(stack.pids["safety-supervisor"], signal.SIGKILL)
    stack.wait()
    r = stack.report()
    trans = r["watchdog"]["transitions"]
    lost = [t for t in trans if "supervisor-lost" in t["trips"]]
    check(lost and not lost[0]["motor_on"], "the device put the torque off: supervisor lost")
    after = [t for t in trans if t["time_s"] > lost[0]["time_s"]]
    check(all(not t["motor_on"] for t in after), "and kept it off for the rest of the run")
    others = [s for s in r["services"] if s["name"] != "safety-supervisor"]
    check(all(s["exit_code"] == 0 for s in others), "the other services ran on and exited cleanly")
    check(r["cycles"] > 4000, "the loop kept its clock")


if __name__ == "__main__":
    harness.main(test)

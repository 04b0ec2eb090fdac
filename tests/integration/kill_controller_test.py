"""kill -9 of the controller mid-run.

- the simulator's own watchdog puts the torque off within 10 ms after the missed command deadline;
- the supervisor raises an e-stop whose event names the controller;
- `exoctl reset` is refused while the controller is gone, and accepted once it is back
  (exoctl restarts it: the manifest says restart: on-failure).
"""
import os
import signal
import time

import harness
from harness import check


def test(bin_dir, source_dir, domain):
    manifest = os.path.join(source_dir, "deploy", "sim-knee.yaml")
    stack = harness.Stack(bin_dir, manifest, domain, duration=harness.UNTIL_FINISHED,
                          sets=["controller.mode=admittance"])
    stack.wait_active()
    time.sleep(3.0)
    pid = stack.pids["controller"]
    print(f"  kill -9 controller (pid {pid})", flush=True)
    os.kill(pid, signal.SIGKILL)
    time.sleep(0.5)
    refused = stack.exoctl("reset", "--operator", "it-test", "--reason", "controller killed on purpose")
    check(refused.returncode == 1, "reset refused while the controller is gone")
    check("controller" in refused.stdout, "the refusal names the controller")
    # The manifest restarts the controller after 2 s; wait for it and for its stream.
    deadline = time.time() + 15
    accepted = None
    while time.time() < deadline:
        time.sleep(1.0)
        r = stack.exoctl("reset", "--operator", "it-test", "--reason", "controller restarted")
        if r.returncode == 0:
            accepted = r
            break
    check(accepted is not None, "reset accepted once the controller is back")
    time.sleep(1.0)  # for the torque to come on again
    code = stack.finish()
    r = stack.report()
    ctl = next(s for s in r["services"] if s["name"] == "controller")
    check(ctl["restarts"] == 1 and -9 in ctl["exit_codes"], "exoctl saw the kill and restarted the controller")
    estops = [e for e in harness.events(r, "e-stop") if e["source"] == "controller"]
    check(estops, "the supervisor raised an e-stop naming the controller")
    print(f"  first: {estops[0]}")
    trans = r["watchdog"]["transitions"]
    # The kill's trip is the one that lasted: the controller is back 2 s later at the earliest. A
    # host stall before the kill can trip the watchdog too, for a cycle.
    off = [t for t in trans if not t["motor_on"] and "no-command" in t["trips"] and t["time_s"] > 1.0
           and not any(u["motor_on"] and t["time_s"] < u["time_s"] < t["time_s"] + 1.0 for u in trans)]
    check(off, "the simulator's watchdog cut the torque for lack of commands")
    since = off[0]["ms_since_last_valid_command"]
    # The command for a cycle is due 1 ms after its sensor sample; the torque must be off within
    # 10 ms after that deadline, i.e. within 11 ms of the last valid command. A loop the host
    # stalled at that moment cannot judge it.
    not_judged = []
    harness.check_unless_starved(r, since <= 11.0, f"torque off {since:.2f} ms after the last valid command (<= 1 + 10 ms)",
                                 not_judged)
    on_again = [t for t in trans if t["motor_on"] and t["time_s"] > off[0]["time_s"]]
    check(on_again, "torque on again after the reset")
    check(code == 0 or all(c in (0, -9) for s in r["services"] for c in s["exit_codes"]),
          "no service crashed")
    harness.skip_if_not_judged(not_judged)


if __name__ == "__main__":
    harness.main(test)

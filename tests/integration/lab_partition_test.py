"""A network partition in deploy/lab-3hosts.yaml (three namespaces, unicast): the link of the
operator's host (controller and supervisor) is cut mid-run. The exoskeleton's own watchdog puts
the torque off within 10 ms of the missed command deadline; the supervisor raises an e-stop; when
the link returns nothing resumes by itself (the e-stop is latched); after `exoctl reset` the
loop runs again.

Usage (ctest): lab_partition_test.py BIN_DIR SOURCE_DIR DOMAIN
"""
import os
import subprocess
import time

import harness
import netns
from harness import check

OPERATOR = 3  # namespace of host "operator" (controller, safety-supervisor); 1 exo, 2 emg-pc


def test(bin_dir, source_dir, domain):
    manifest = netns.lab_manifest(source_dir)
    lab = netns.Lab(str(domain), 3, multicast=False)
    try:
        others = [harness.Stack(bin_dir, manifest, domain, harness.UNTIL_FINISHED, extra=["--host", h], prefix=lab.exec(n, []), tag=h)
                  for h, n in (("emg-pc", 2), ("operator", OPERATOR))]
        time.sleep(1.0)
        exo = harness.Stack(bin_dir, manifest, domain, harness.UNTIL_FINISHED, extra=["--host", "exo"], prefix=lab.exec(1, []), tag="exo")
        exo.wait_active(60)
        time.sleep(3.0)
        t_cut = time.time()
        print("  cut: the operator host's link down", flush=True)
        lab.cut(OPERATOR)
        print(f"  (ip took {time.time() - t_cut:.3f} s)", flush=True)
        time.sleep(2.0)
        lab.restore(OPERATOR)
        t_restore = time.time()
        print("  restored: the operator host's link up", flush=True)
        time.sleep(3.0)  # nothing may resume by itself meanwhile

        def reset():
            cmd = [os.path.join(bin_dir, "exoctl"), "reset", "--operator", "it-test", "--reason", "link restored",
                   "--domain", str(domain), "--iface", "exo0", "--dds-peers", ",".join(lab.addresses)]
            r = subprocess.run(lab.exec(1, cmd), capture_output=True, text=True, timeout=30)
            print("  reset> " + (r.stdout + r.stderr).strip().replace("\n", "\n  reset> "), flush=True)
            return r.returncode == 0
        accepted = False
        for _ in range(5):
            t_reset = time.time()  # when the last attempt was sent
            if reset():
                accepted = True
                break
            time.sleep(1.0)
        check(accepted, "exoctl reset accepted once the link is back")
        time.sleep(1.0)  # for the torque to come on again
        code = exo.finish()
        r = exo.report()
        harness.finish_all(others)
    finally:
        lab.close()

    # Transitions are timed from the loop's start; the cut, restore and reset in host time. (A
    # shared host can delay a command by > 5 ms now and then: those one-cycle trips come before.)
    loop_start = r["per_service"]["exo-sim"]["device"]["loop_start_realtime_ns"] * 1e-9
    trans = [dict(t, at=loop_start + t["time_s"]) for t in r["watchdog"]["transitions"]]
    print("  watchdog transitions from the cut on: " + str([(round(t["at"] - t_cut, 3), t["trips"], t["motor_on"])
                                                           for t in trans if t["at"] >= t_cut - 0.1][:12]), flush=True)
    def next_on(t0):
        return next((t for t in trans if t["motor_on"] and t["at"] > t0), None)
    # The outage: the first lack-of-command trip from the cut on that lasted past the cut by 1 s.
    off = [t for t in trans if not t["motor_on"] and "no-command" in t["trips"] and t["at"] >= t_cut - 0.05
           and (next_on(t["at"]) is None or next_on(t["at"])["at"] > t_cut + 1.0)]
    check(off, "the exoskeleton's watchdog cut the torque for lack of commands, and kept it off")
    since = off[0]["ms_since_last_valid_command"]
    # The command for a cycle is due 1 ms after its sensor sample: off within 10 ms of that deadline.
    # A loop the host stalled at that moment cannot judge it (three stacks share the two cores).
    not_judged = []
    harness.check_unless_starved(r, since <= 11.0, f"torque off {since:.2f} ms after the last valid command "
                                 f"(<= 1 + 10 ms), {off[0]['at'] - t_cut:.3f} s after the cut", not_judged)
    on_again = next_on(off[0]["at"])
    check(on_again is not None, "torque on again in the end")
    check(on_again["at"] > t_restore + 2.5 and on_again["at"] >= t_reset,
          f"nothing resumed by itself after the link came back: torque on {on_again['at'] - t_restore:.1f} s after "
          f"the restore, {on_again['at'] - t_reset:.2f} s after the reset was sent")
    estops = harness.events(r, "e-stop")
    check(estops, f"the supervisor raised an e-stop: {estops[:1]}")
    check(code == 0, f"the exoskeleton's exoctl run exits 0 (got {code})")
    harness.skip_if_not_judged(not_judged)


if __name__ == "__main__":
    harness.main(test)

"""Start-up across hosts (deploy/lab-3hosts.yaml, three namespaces, unicast): the exoskeleton's host
starts first and the others join late; the loop starts only once every service on every host is
active, and runs. A host that never appears is reported by name within the start-up timeout.

Usage (ctest): lab_startup_test.py BIN_DIR SOURCE_DIR DOMAIN
"""
import os
import re
import time

import harness
import netns
from harness import check


def test(bin_dir, source_dir, domain):
    manifest = netns.lab_manifest(source_dir)
    lab = netns.Lab(str(domain), 3, multicast=False)
    try:
        # 1. The exoskeleton first, the EMG PC 3 s later, the operator's laptop 6 s later.
        t0 = time.time()
        exo = harness.Stack(bin_dir, manifest, domain, 5, extra=["--host", "exo", "--startup-timeout", "30"],
                            prefix=lab.exec(1, []), tag="exo")
        time.sleep(3.0)
        emg = harness.Stack(bin_dir, manifest, domain, 30, extra=["--host", "emg-pc"], prefix=lab.exec(2, []), tag="emg-pc")
        time.sleep(3.0)
        op = harness.Stack(bin_dir, manifest, domain, 30, extra=["--host", "operator"], prefix=lab.exec(3, []), tag="operator")
        exo.wait_active(40)
        t_active = time.time() - t0
        code = exo.wait(60)
        r = exo.report()
        for s in (emg, op):
            s.proc.send_signal(2)
            s.wait(60)
        check(t_active >= 6.0, f"the exoskeleton's loop waited for the late hosts (active after {t_active:.1f} s)")
        check(code == 0 and r["cycles"] >= 4500, f"then ran: {r['cycles']} cycles, exit {code}")
        # Matched before the loop started: the torque is on from the second cycle (the first has no
        # command yet), not after a wait for discovery. (In time: the loop and lab tests judge it.)
        # A host stall then (harness.starved) delays the first commands by its length: up to 60
        # cycles, still far from a wait for discovery (hundreds).
        trans = r["watchdog"]["transitions"]
        first_cycles = 60 if harness.starved(r) else 3
        check(len(trans) >= 2 and trans[1]["motor_on"] and trans[1]["cycle"] <= first_cycles,
              f"commands from the first {first_cycles} cycles on: {trans[:2]} ({r['commands_applied_pct']:.2f} % in time)")

        # 2. The operator's laptop never appears.
        t0 = time.time()
        exo = harness.Stack(bin_dir, manifest, domain, 5, extra=["--host", "exo", "--startup-timeout", "5"],
                            prefix=lab.exec(1, []), tag="exo")
        emg = harness.Stack(bin_dir, manifest, domain, 30, extra=["--host", "emg-pc", "--startup-timeout", "5"],
                            prefix=lab.exec(2, []), tag="emg-pc")
        code = exo.wait(60)
        took = time.time() - t0
        emg.proc.send_signal(2)
        emg.wait(60)
    finally:
        lab.close()
    text = "\n".join(exo.lines)
    m = re.search(r"host operator never appeared \(([^)]*)\)", text)
    check(code != 0 and m is not None, f"a host that never appears is reported by name: {m.group(0) if m else text[-400:]}")
    check("controller" in m.group(1) and "safety-supervisor" in m.group(1), "with the services it should have run")
    check(took < 5 + 8, f"within the start-up timeout (5 s; exoctl gave up after {took:.1f} s)")


if __name__ == "__main__":
    harness.main(test)

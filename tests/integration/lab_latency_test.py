"""Cross-host beside same-host latency, in the same run: two devices of a fleet on one domain
(deploy/lab-3hosts.yaml, three namespaces, unicast): device `lab` spread over the three hosts as
the manifest says, device `local` with all four services on the exoskeleton's host. Both run 10 s
at once on the same machine, so the only difference between their sample -> command latencies is
where the services are; the ratio cross/same is printed (and written to $EXO_LATENCY_OUT, JSON).

Usage (ctest): lab_latency_test.py BIN_DIR SOURCE_DIR DOMAIN
"""
import json
import os
import re
import shutil
import signal
import tempfile
import time

import harness
import netns
from harness import check


def all_on_exo(manifest):
    """The manifest's copy (beside its QoS profile and safety policy) with every service on host exo."""
    d = os.path.join(tempfile.mkdtemp(prefix="exo-it-latency-"), "deploy")
    shutil.copytree(os.path.dirname(manifest), d)
    path = os.path.join(d, "lab-3hosts.yaml")
    with open(manifest) as f:
        text = re.sub(r"\n    host: [a-z-]+\n", "\n    host: exo\n", f.read())
    with open(path, "w") as f:
        f.write(text)
    return path


def once(bin_dir, manifest, local_manifest, domain, lab):
    others = [harness.Stack(bin_dir, manifest, domain, 30, extra=["--host", h, "--device", "lab"], prefix=lab.exec(i, []),
                            tag=f"lab/{h}") for i, h in ((2, "emg-pc"), (3, "operator"))]
    time.sleep(1.0)
    cross = harness.Stack(bin_dir, manifest, domain, 10, extra=["--host", "exo", "--device", "lab"], prefix=lab.exec(1, []),
                          tag="lab/exo")
    same = harness.Stack(bin_dir, local_manifest, domain, 10, extra=["--device", "local"], prefix=lab.exec(1, []),
                         tag="local")
    codes = [cross.wait(120), same.wait(120)]
    for o in others:
        o.proc.send_signal(signal.SIGINT)
    codes += [o.wait(60) for o in others]
    check(all(c == 0 for c in codes), f"every exoctl run exits 0 ({codes})")
    return cross.report(), same.report()


def test(bin_dir, source_dir, domain):
    manifest = netns.lab_manifest(source_dir)
    local_manifest = all_on_exo(manifest)
    # A measurement, not a timing requirement: one run, its starvation recorded beside it.
    lab = netns.Lab(str(domain), 3, multicast=False)
    try:
        cross, same = once(bin_dir, manifest, local_manifest, domain, lab)
    finally:
        lab.close()
    starved = harness.starved(cross) or harness.starved(same)
    for name, r in (("cross-host", cross), ("same-host", same)):
        check(r["cycles"] >= 1000 and r["e2e_latency_us"]["count"] > 0, f"{name}: the loop ran and its latency was measured")
        stops = harness.stops_not_the_hosts(r)
        check(not stops, f"{name}: no stop {stops[:1]}")
    c, s = cross["e2e_latency_us"], same["e2e_latency_us"]
    result = {"cross_host_us": {k: c[k] for k in ("p50", "p99", "max")}, "same_host_us": {k: s[k] for k in ("p50", "p99", "max")},
              "ratio_p50": c["p50"] / s["p50"], "ratio_p99": c["p99"] / s["p99"],
              "commands_in_time_pct": {"cross_host": cross["commands_applied_pct"], "same_host": same["commands_applied_pct"]},
              "starved": bool(starved)}
    print(f"  sample -> command at the device, same run: cross-host p50 {c['p50']:.0f} us, p99 {c['p99']:.0f} us; "
          f"same-host p50 {s['p50']:.0f} us, p99 {s['p99']:.0f} us; ratio p50 {result['ratio_p50']:.2f}, "
          f"p99 {result['ratio_p99']:.2f}; in time {cross['commands_applied_pct']:.2f} % / {same['commands_applied_pct']:.2f} %"
          + (f" (host starved: {starved})" if starved else ""), flush=True)
    if os.environ.get("EXO_LATENCY_OUT"):
        with open(os.environ["EXO_LATENCY_OUT"], "w") as f:
            json.dump(result, f, indent=2)


if __name__ == "__main__":
    harness.main(test)

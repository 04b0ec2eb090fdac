"""A fleet: N simulated exoskeletons on one DDS domain (deploy/sim-knee.yaml, one `exoctl run
--device knee-I` per device), for N = 1, 2, 4. Each device's services are in the DDS partition of
its device id, so:
- `exoctl status` and `exoctl monitor` without --device list every device's services and each
  device's safety state, with `--device ID` only that one's;
- `exoctl estop --device knee-1` e-stops knee-1 alone: every other device runs on without a stop
  of its own (a host starved by 4 stacks makes their supervisors stop them for stalled streams:
  judged by cause, harness.stops_not_the_hosts);
- a lone device (no --device) and a fleet member on one domain do not see each other either.
Prints, per N, each device's commands in time, sample->command latency and the fleet's CPU, and
writes them to $EXO_FLEET_OUT (JSON) when set.

Usage (ctest): fleet_test.py BIN_DIR SOURCE_DIR DOMAIN
"""
import json
import os
import re
import time

import harness
from harness import check

RUN_ON_AFTER_ESTOP_S = 3.0  # the other devices must run on this long after knee-1's e-stop


def run_fleet(bin_dir, manifest, domain, n):
    stacks = [harness.Stack(bin_dir, manifest, domain, harness.UNTIL_FINISHED, extra=["--device", f"knee-{i}"], tag=f"knee-{i}")
              for i in range(1, n + 1)]
    for s in stacks:
        s.wait_active(60)
    time.sleep(1.0)
    everyone = stacks[0].exoctl("status", "--json")
    seen = [(s["device"], s["name"]) for s in json.loads(everyone.stdout)] if everyone.returncode == 0 else []
    check(sorted(seen) == sorted((f"knee-{i}", svc) for i in range(1, n + 1)
                                 for svc in ("exo-sim", "emg-inference", "controller", "safety-supervisor")),
          f"N={n}: exoctl status lists the 4 services of each of the {n} devices")
    one = stacks[0].exoctl("status", "--json", "--device", f"knee-{n}")
    check(one.returncode == 0 and {s["device"] for s in json.loads(one.stdout)} == {f"knee-{n}"},
          f"N={n}: exoctl status --device knee-{n} lists that device's services alone")
    if n > 1:
        mon = stacks[0].exoctl("monitor", "--once")
        check(mon.returncode == 0 and all(f"knee-{i}/controller" in mon.stdout for i in range(1, n + 1))
              and "per device" in mon.stdout, f"N={n}: exoctl monitor shows every device's services")
        mon = stacks[0].exoctl("monitor", "--once", "--device", "knee-2")
        # Whatever its level: 4 stacks on 2 cores can starve a device into its own controlled stop.
        check(mon.returncode == 0 and re.search(r"\nsafety: (ok|warning|controlled-stop|e-stop)", mon.stdout)
              and "knee-1" not in mon.stdout,
              f"N={n}: exoctl monitor --device knee-2 shows that device's safety state")
        r = stacks[0].exoctl("estop", "--device", "knee-1", "--reason", "fleet test")
        check(r.returncode == 0 and "accepted" in r.stdout, f"N={n}: exoctl estop --device knee-1 is accepted")
        # The fleet's view: every device's safety state (the supervisors' states are keyed by device).
        mon = stacks[0].exoctl("monitor", "--once")
        lines = {m.group(1): m.group(2) for m in re.finditer(r"\n  (knee-\d+) +(ok|warning|controlled-stop|e-stop)\b", mon.stdout)}
        check(mon.returncode == 0 and "safety per device:" in mon.stdout and lines.get("knee-1") == "e-stop"
              and set(lines) == {f"knee-{i}" for i in range(1, n + 1)},
              f"N={n}: exoctl monitor shows each device's safety state, knee-1's e-stop among them ({lines})")
        time.sleep(RUN_ON_AFTER_ESTOP_S)
    codes = harness.finish_all(stacks, min_active_s=8.0)  # as long as the README's runs, at least
    reports = [s.report() for s in stacks]
    check(all(c == 0 for c in codes), f"N={n}: every device's exoctl run exits 0 ({codes})")
    return reports


def summary(n, reports):
    rows = []
    for i, r in enumerate(reports, start=1):
        rows.append({"device": f"knee-{i}", "cycles": r["cycles"], "commands_in_time_pct": r["commands_applied_pct"],
                     "e2e_p50_us": r["e2e_latency_us"]["p50"], "e2e_p99_us": r["e2e_latency_us"]["p99"],
                     "cpu_pct_of_one_core": r["cpu_percent_of_one_core"],
                     "loop_lateness_p99_us": r["loop_lateness_us"]["p99"], "starved": bool(harness.starved(r))})
    cpu = sum(x["cpu_pct_of_one_core"] for x in rows)
    print(f"  fleet N={n}: CPU {cpu:.0f} % of one core in all, per device:", flush=True)
    for x in rows:
        print(f"    {x['device']}: {x['commands_in_time_pct']:.2f} % in time, e2e p50 {x['e2e_p50_us']:.0f} us, "
              f"p99 {x['e2e_p99_us']:.0f} us, CPU {x['cpu_pct_of_one_core']:.1f} %, loop lateness p99 "
              f"{x['loop_lateness_p99_us']:.0f} us{' (starved)' if x['starved'] else ''}", flush=True)
    return {"n": n, "cpu_pct_of_one_core": cpu, "devices": rows}


def test(bin_dir, source_dir, domain):
    manifest = os.path.join(source_dir, "deploy", "sim-knee.yaml")
    results = []
    for n in (1, 2, 4):
        reports = run_fleet(bin_dir, manifest, domain, n)
        for i, r in enumerate(reports, start=1):
            check(r["device"] == f"knee-{i}" and r["cycles"] >= 1000, f"N={n}: knee-{i}'s loop ran ({r['cycles']} cycles)")
        if n > 1:
            stopped = harness.events(reports[0], "e-stop")
            check(any("fleet test" in e["cause"] + e["detail"] for e in stopped),
                  f"N={n}: knee-1 reports the operator's e-stop ({sorted({e['detail'] for e in stopped})[:3]})")
            # A loaded host may make another device miss deadlines (a warning): no stop of its own.
            # On a host starved past what it carries (4 stacks on 2 cores, or another stack's
            # shutdown burst), its own supervisor may stop it for a stream gone silent or missing
            # deadlines: that is its safety layer at work, so stops are judged by cause
            # (harness.stops_not_the_hosts), and nothing of knee-1's e-stop may be among them.
            for i, r in enumerate(reports[1:], start=2):
                warnings = len(harness.events(r, "warning"))
                foreign = [e for e in r["safety_events"] if "fleet test" in e["cause"] + e["detail"] or "e-stop requested" in e["cause"]]
                check(not foreign, f"N={n}: knee-{i} saw nothing of knee-1's e-stop: {foreign}")
                own = harness.stops_not_the_hosts(r)
                excused = len(harness.stops(r)) - len(own)
                if excused:
                    print(f"  N={n}: knee-{i}, starved ({harness.starved(r)}), stopped itself {excused} time(s) "
                          f"for streams the stall held up", flush=True)
                check(not own, f"N={n}: knee-{i} ran on without a stop of its own ({warnings} deadline warning(s)): {own[:3]}")
        results.append(summary(n, reports))
        # One device alone on an unstarved host holds the 1 kHz requirement.
        if n == 1 and not harness.starved(reports[0]):
            check(reports[0]["commands_applied_pct"] >= 99.0, "N=1: >= 99 % of commands in time")

    # A lone device (default partition) beside a fleet member: neither sees the other.
    lone = harness.Stack(bin_dir, manifest, domain, harness.UNTIL_FINISHED, tag="lone")
    member = harness.Stack(bin_dir, manifest, domain, harness.UNTIL_FINISHED, extra=["--device", "knee-1"], tag="knee-1")
    lone.wait_active(60)
    member.wait_active(60)
    st = lone.exoctl("status", "--json")
    devices = sorted({s["device"] for s in json.loads(st.stdout)}) if st.returncode == 0 else []
    check(devices == ["", "knee-1"], f"exoctl status lists the lone device's services and the member's ({devices})")
    r = lone.exoctl("estop", "--reason", "lone device")
    check(r.returncode == 0 and "accepted" in r.stdout, "exoctl estop without --device reaches the lone device")
    time.sleep(1.0)
    codes = harness.finish_all([lone, member], min_active_s=4.0)
    check(codes == [0, 0], f"lone device and fleet member exit 0 ({codes})")
    # By cause: two stacks can starve the member into a silence stop of its own.
    operator = lambda rep: [e for e in harness.events(rep, "e-stop") if "lone device" in e["cause"] + e["detail"]]
    check(operator(lone.report()) and not operator(member.report())
          and not any("e-stop requested" in e["cause"] for e in member.report()["safety_events"]),
          "the lone device's e-stop does not reach the fleet member")
    if os.environ.get("EXO_FLEET_OUT"):
        with open(os.environ["EXO_FLEET_OUT"], "w") as f:
            json.dump(results, f, indent=2)


if __name__ == "__main__":
    harness.main(test)

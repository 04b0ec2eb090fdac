#!/usr/bin/python3
"""Latency and deadline harness over the real processes, with Cyclone's ddsperf measured in the
same run as the reference (a benchmark, not a test: nothing here asserts).

  /usr/bin/python3 bench/latency_harness.py [--bin-dir build/bin] [--duration 20] [--out FILE]

For each manifest it runs `exoctl run` and reads the run report (end-to-end latency from the
sensor sample to the command arriving at the device, commands in time, deadline misses) and
samples /proc for the steady-state CPU of every service (the first and last second excluded).
ddsperf ping/pong at 1 kHz gives the one-hop reference (it prints half the round trip); the
stack's chain sim -> emg-inference -> controller -> sim has three hops.
"""
import argparse
import json
import os
import re
import statistics
import subprocess
import sys
import tempfile
import threading
import time

HERE = os.path.dirname(os.path.abspath(__file__))
SOURCE = os.path.dirname(HERE)
CLK_TCK = os.sysconf("SC_CLK_TCK")


def cpu_ticks(pid):
    try:
        with open(f"/proc/{pid}/stat") as f:
            fields = f.read().rsplit(")", 1)[1].split()
        return int(fields[11]) + int(fields[12])
    except OSError:
        return None


def ddsperf(duration, domain):
    env = dict(os.environ)
    env["CYCLONEDDS_URI"] = ('<General><Interfaces><NetworkInterface name="lo"/></Interfaces>'
                             '<AllowMulticast>false</AllowMulticast></General><Discovery>'
                             '<ParticipantIndex>auto</ParticipantIndex><Peers><Peer address="127.0.0.1"/>'
                             '</Peers></Discovery>')
    pong = subprocess.Popen(["ddsperf", "-i", str(domain), "-D", str(duration + 3), "-T", "K32", "pong", "listener"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
    time.sleep(0.5)
    out = subprocess.run(["ddsperf", "-i", str(domain), "-D", str(duration), "-T", "K32", "ping", "1000Hz", "listener"],
                         capture_output=True, text=True, env=env).stdout
    pong.wait()
    p50, p99, mx = [], [], []
    for m in re.finditer(r"50% ([\d.]+)us 90% [\d.]+us 99% ([\d.]+)us max ([\d.]+)us cnt (\d+)", out):
        if int(m.group(4)) > 500:
            p50.append(float(m.group(1)))
            p99.append(float(m.group(2)))
            mx.append(float(m.group(3)))
    if not p50:
        return None
    # ddsperf's own CPU per second (user+system of its threads): the middleware's cost of one
    # 1 kHz send and one 1 kHz receive in one process, the unit the stack pays per delivery.
    cpu = []
    for line in out.splitlines():
        if "rss:" in line:
            cpu.append(sum(float(u) + float(k) for u, k in re.findall(r":(\d+)%\+(\d+)%", line)))
    return {"one_way_p50_us": statistics.median(p50), "one_way_p99_us": statistics.median(p99),
            "one_way_max_us": max(mx), "seconds": len(p50),
            "ping_process_cpu_percent": statistics.median(cpu[2:]) if len(cpu) > 3 else None}


def run_stack(bin_dir, manifest, duration, domain, sets=()):
    tmp = tempfile.mkdtemp(prefix="exo-bench-")
    report = os.path.join(tmp, "report.json")
    cmd = [os.path.join(bin_dir, "exoctl"), "run", manifest, "--domain", str(domain), "--duration", str(duration),
           "--report", report, "--quiet"]
    for s in sets:
        cmd += ["--set", s]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    pids, active = {}, threading.Event()

    def read():
        for line in proc.stdout:
            m = re.match(r"exoctl: started (\S+) \(\w+, pid (\d+)\)", line)
            if m:
                pids[m.group(1)] = int(m.group(2))
            if "all services active" in line:
                active.set()
    t = threading.Thread(target=read, daemon=True)
    t.start()
    active.wait(60)
    time.sleep(1.0)
    t0, c0 = time.time(), {n: cpu_ticks(p) for n, p in pids.items()}
    time.sleep(max(1.0, duration - 2.5))
    t1, c1 = time.time(), {n: cpu_ticks(p) for n, p in pids.items()}
    proc.wait()
    t.join(5)
    with open(report) as f:
        r = json.load(f)
    cpu = {n: 100.0 * (c1[n] - c0[n]) / CLK_TCK / (t1 - t0) for n in pids if c0.get(n) is not None and c1.get(n) is not None}
    r["steady_cpu_percent"] = cpu
    return r


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bin-dir", default=os.path.join(SOURCE, "build", "bin"))
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--domain", type=int, default=90)
    ap.add_argument("--out", default="")
    a = ap.parse_args()

    results = {"ddsperf": ddsperf(int(a.duration), a.domain + 9)}
    for name, manifest, sets in [
            ("cyclone", "sim-knee.yaml", ()),
            ("mixed", "sim-knee-mixed.yaml", ()),
            ("cyclone-lockstep", "sim-knee.yaml", ("exo-sim.mode=lockstep",)),
            # Karavas's stack as `exoctl experiment tele-impedance` runs it: six processes.
            ("tele-lockstep", "sim-knee-tele-impedance.yaml",
             ("exo-sim.mode=lockstep", "exo-sim.scenario=stand-up", "exo-sim.stand_up_repetitions=50"))]:
        print(f"running {name} for {a.duration} s ...", flush=True)
        results[name] = run_stack(a.bin_dir, os.path.join(SOURCE, "deploy", manifest), a.duration, a.domain, sets)

    ref = results["ddsperf"]
    print()
    if ref:
        print(f"ddsperf 1 kHz ping/pong (Cyclone, one hop = half round trip): p50 {ref['one_way_p50_us']:.1f} us, "
              f"p99 {ref['one_way_p99_us']:.1f} us, max {ref['one_way_max_us']:.0f} us; "
              f"CPU of the ping process (1 send + 1 receive per ms) {ref['ping_process_cpu_percent']} %")
    print(f"{'stack':18} {'e2e p50':>9} {'p99':>9} {'max':>9} {'x ddsperf 3 hops':>17} {'in time':>8} "
          f"{'cycles/s':>9} {'misses':>7} {'CPU % of 1 core':>16}")
    # The hops of a lock-step cycle: sim -> controller -> sim (the estimate is made meanwhile);
    # in the tele-impedance stack sim -> emg-inference -> controller -> sim, the planner's set
    # point made beside the controller's command.
    lockstep_hops = {"cyclone-lockstep": 2, "tele-lockstep": 3}
    for name in ("cyclone", "mixed", "cyclone-lockstep", "tele-lockstep"):
        r = results[name]
        l = r["e2e_latency_us"]
        ratio = l["p50"] / (3 * ref["one_way_p50_us"]) if ref else float("nan")
        misses = sum(r["deadline_misses"].values())
        cpu = sum(r["steady_cpu_percent"].values())
        rate = r["cycles"] / r["duration_s"] if r["duration_s"] else 0
        print(f"{name:18} {l['p50']:7.0f}us {l['p99']:7.0f}us {l['max']:7.0f}us {ratio:17.2f} "
              f"{r['commands_applied_pct']:7.2f}% {rate:9.0f} {misses:7d} {cpu:16.1f}")
        print("    CPU per service: " + ", ".join(f"{n} {c:.1f}" for n, c in sorted(r["steady_cpu_percent"].items())))
        print("    deadline misses: " + (", ".join(f"{t} {n}" for t, n in r["deadline_misses"].items() if n) or "none"))
        if name in lockstep_hops and rate and ref:
            # Against ddsperf's hop, which has one reader where the stack's streams have 2-4.
            cycle_us = 1e6 / rate
            hops = lockstep_hops[name]
            print(f"    lock-step cycle {cycle_us:.0f} us = {cycle_us / (hops * ref['one_way_p50_us']):.2f} x ddsperf's "
                  f"{hops} hops, {cycle_us / (2 * ref['one_way_p50_us']):.2f} x its round trip")
    if a.out:
        with open(a.out, "w") as f:
            json.dump(results, f, indent=2)


if __name__ == "__main__":
    main()

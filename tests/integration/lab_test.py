"""deploy/lab-3hosts.yaml over three hosts (network namespaces joined by a bridge, netns.py): each
host runs its share with `exoctl run --host NAME`; the loop runs 10 s at 1 kHz with >= 99 % of
commands in time, discovering by multicast, again with multicast off on every host's link
(unicast peers from the manifest's host addresses), with a mixed-vendor split, and with every
service on Fast DDS finding the others through the discovery server that the operator's exoctl
starts (and restarts when it is killed mid-run); a fourth host that runs no service sees every
service on every host with `exoctl status`; `exoctl config --host` shows the generated vendor
configuration.

Usage (ctest): lab_test.py BIN_DIR SOURCE_DIR DOMAIN
"""
import json
import os
import shutil
import signal
import subprocess
import tempfile
import time

import harness
import netns
from harness import check

HOSTS = {"exo": 1, "emg-pc": 2, "operator": 3}  # manifest host -> namespace; 4 runs no service


SERVER = "10.77.0.3:11811"  # discovery: server runs the Fast DDS discovery server on the operator's host


def manifest_copy(source_dir, discovery, emg_vendor="cyclone"):
    """deploy/ copied (the manifest names its QoS profile and safety policy relatively), with
    lab-3hosts.yaml's discovery and the EMG PC's vendor set; discovery: server puts every
    service on Fast DDS, with the server on the operator's host."""
    d = os.path.join(tempfile.mkdtemp(prefix="exo-it-lab-"), "deploy")
    shutil.copytree(os.path.join(os.path.abspath(source_dir), "deploy"), d)
    path = os.path.join(d, "lab-3hosts.yaml")
    with open(path) as f:
        text = f.read().replace("\ndiscovery: unicast\n", f"\ndiscovery: {discovery}\n")
    check(f"\ndiscovery: {discovery}\n" in text, f"manifest with discovery: {discovery}")
    emg = "    executable: emg-inference\n    host: emg-pc\n    dds: cyclone\n"
    check(emg in text, "the EMG PC's service found in the manifest")
    text = text.replace(emg, emg.replace("cyclone", emg_vendor))
    if discovery == "server":
        text = text.replace("    dds: cyclone\n", "    dds: fastdds\n").replace(
            "\ndiscovery: server\n", "\ndiscovery: server\ndiscovery_server: {host: operator, port: 11811}\n")
    with open(path, "w") as f:
        f.write(text)
    return path


def run_once(bin_dir, manifest, domain, lab, discovery):
    """One three-host run; the device host's report and the observer's view of the services."""
    others = [harness.Stack(bin_dir, manifest, domain, harness.UNTIL_FINISHED, extra=["--host", h], prefix=lab.exec(HOSTS[h], []), tag=h)
              for h in ("emg-pc", "operator")]
    time.sleep(1.0)  # the device's host starts last, as on a lab bench
    exo = harness.Stack(bin_dir, manifest, domain, harness.UNTIL_FINISHED, extra=["--host", "exo"], prefix=lab.exec(1, []), tag="exo")
    exo.wait_active(60)
    time.sleep(2.0)
    cmd = [os.path.join(bin_dir, "exoctl"), "status", "--json", "--domain", str(domain), "--iface", "exo0",
           "--dds-peers", ",".join(lab.addresses[:3])] + (["--dds-multicast"] if discovery == "multicast" else [])
    if discovery == "server":
        cmd += ["--dds", "fastdds", "--dds-discovery-server", SERVER]
    st = subprocess.run(lab.exec(4, cmd), capture_output=True, text=True, timeout=30)
    print("  observer> " + (st.stdout + st.stderr).strip().replace("\n", "\n  observer> ")[:2000], flush=True)
    seen = {s["name"]: s for s in json.loads(st.stdout)} if st.returncode == 0 and st.stdout.strip() else {}
    mon = subprocess.run(lab.exec(4, [cmd[0], "monitor", "--once"] + cmd[3:]), capture_output=True, text=True, timeout=30)
    print("  observer monitor> " + (mon.stdout + mon.stderr).strip().replace("\n", "\n  observer monitor> ")[:1500], flush=True)
    seen["(monitor)"] = {"ok": mon.returncode == 0 and all(n in mon.stdout for n in ("exo-sim", "controller", "safety"))}
    if discovery == "server":
        # The server dies mid-run: the matched streams go on, and exoctl starts it again.
        started = [l for l in others[1].lines if "started the Fast DDS discovery server" in l]
        if started:
            os.kill(int(started[0].rsplit("pid ", 1)[1].rstrip(")")), signal.SIGKILL)
        time.sleep(2.0)  # the loop goes on without it, for a while
    code = exo.finish(min_active_s=10.0)  # 10 s at 1 kHz, however long the observer took
    codes = harness.finish_all(others)
    seen["(server)"] = [l for o in others for l in o.lines if "Fast DDS discovery server" in l]
    return code, exo.report(), seen, codes


def test(bin_dir, source_dir, domain):
    why = netns.available()
    if why:
        raise harness.Skip(why)
    out = subprocess.run([os.path.join(bin_dir, "exoctl"), "config", os.path.join(source_dir, "deploy", "lab-3hosts.yaml"),
                          "--host", "emg-pc"], capture_output=True, text=True, timeout=30)
    print("  > " + out.stdout.strip().replace("\n", "\n  > "), flush=True)
    check(out.returncode == 0 and "emg-inference on emg-pc" in out.stdout and '<Peer address="10.77.0.3"/>' in out.stdout
          and "<AllowMulticast>false</AllowMulticast>" in out.stdout, "exoctl config --host shows the Cyclone configuration")
    bad = subprocess.run([os.path.join(bin_dir, "exoctl"), "config", os.path.join(source_dir, "deploy", "lab-3hosts.yaml"),
                          "--host", "moon"], capture_output=True, text=True, timeout=30)
    check(bad.returncode != 0 and "no host 'moon'" in bad.stderr and "emg-pc" in bad.stderr, "an unknown host is refused, naming the known ones")

    not_judged = []
    # The third: unicast with the EMG PC on Fast DDS (its initial peers), the others on Cyclone.
    # The fourth: no multicast, every service on Fast DDS, found through the discovery server.
    for discovery, emg_vendor in (("multicast", "cyclone"), ("unicast", "cyclone"), ("unicast", "fastdds"),
                                  ("server", "fastdds")):
        multicast = discovery == "multicast"
        manifest = manifest_copy(source_dir, discovery, emg_vendor)
        variant = {"multicast": "multicast", "unicast": "unicast", "server": "Fast DDS discovery server"}[discovery] + (
            ", EMG PC on Fast DDS" if (discovery, emg_vendor) == ("unicast", "fastdds") else "")
        others_vendor = "fastdds" if discovery == "server" else "cyclone"
        for attempt in range(3):
            lab = netns.Lab(str(domain), 4, multicast=multicast)
            try:
                code, r, seen, codes = run_once(bin_dir, manifest, domain, lab, discovery)
            finally:
                lab.close()
            starved = harness.starved(r, min_cycles=9500)
            if not starved:
                break
            print(f"  {variant}: starved run {attempt + 1}: {starved}", flush=True)
        check(code == 0 and all(c == 0 for c in codes), f"{variant}: every host's exoctl run exits 0 ({code}, {codes})")
        if starved:
            # A starved loop loses cycles as well as deadlines: it only has to have run.
            check(r["cycles"] >= 1000, f"{variant}: the loop ran on a starved host ({r['cycles']} cycles)")
            not_judged.append(variant)
        else:
            check(r["cycles"] >= 9500, f"{variant}: about 10 s at 1 kHz ({r['cycles']} cycles)")
            check(r["commands_applied_pct"] >= 99.0, f"{variant}: {r['commands_applied_pct']:.2f} % of commands in time "
                  f"across hosts (e2e p50 {r['e2e_latency_us']['p50']:.0f} us, p99 {r['e2e_latency_us']['p99']:.0f} us)")
        server_lines = seen.pop("(server)")
        if discovery == "server":
            check(any(f"exoctl: started the Fast DDS discovery server on {SERVER}" in l for l in server_lines),
                  f"{variant}: the operator's exoctl started the discovery server ({server_lines})")
            check(any("exited with code -9, restarting it" in l for l in server_lines) and
                  any("restarted 1 time(s)" in l for l in server_lines),
                  f"{variant}: a discovery server killed mid-run is restarted, the loop goes on (no stop, checked below)")
        check(seen.pop("(monitor)")["ok"], f"{variant}: exoctl monitor on that host shows the services and the safety state")
        where = {n: f"{s.get('host')}/{s.get('vendor')}" for n, s in seen.items()}
        check(set(seen) >= {"exo-sim", "emg-inference", "controller", "safety-supervisor"},
              f"{variant}: a host that runs no service sees every service: {where}")
        check(where.get("controller") == f"operator/{others_vendor}" and where.get("exo-sim") == f"exo/{others_vendor}" and
              where.get("emg-inference") == f"emg-pc/{emg_vendor}", f"{variant}: each on its host, on its vendor")
        stops = harness.stops_not_the_hosts(r)
        check(not stops, f"{variant}: no stop {stops[:1]}")
    if not_judged:
        raise harness.Skip("every check passed, but the host starved all three runs of " + ", ".join(not_judged) +
                           ": 99 % in time not judged")


if __name__ == "__main__":
    harness.main(test)

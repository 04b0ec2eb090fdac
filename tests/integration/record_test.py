"""The recorder beside the 1 kHz stack, read back with h5py.

1. A recorder started before `exoctl run deploy/sim-knee.yaml --duration 10` and stopped with
   SIGTERM after it: every 1 kHz topic has as many rows as the recorder received, none dropped
   in its rings; exo/joint_state has ~10,000 rows (<= the run's cycles), strictly increasing
   source_seq whose gaps equal the file's attribute, plausible values; the attributes name the
   IDL hash, version, start time, manifest and every service's vendor.
2. A recorder killed with SIGKILL 2 s into a 4 s run: the file opens (SWMR read) and holds the
   rows up to its last flush; the stack does not notice (an observer).

Usage (ctest): record_test.py BIN_DIR SOURCE_DIR DOMAIN
"""
import hashlib
import json
import os
import shutil
import signal
import subprocess
import tempfile
import threading
import time

import h5py
import numpy as np

import harness
from harness import check


class Recorder:
    """build/bin/recorder in the background, its log collected."""

    def __init__(self, bin_dir, domain, out, stats, manifest):
        cmd = [os.path.join(bin_dir, "recorder"), "--domain", str(domain), "--out", out,
               "--stats-out", stats, "--manifest", manifest]
        print("$ " + " ".join(cmd), flush=True)
        self.proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        self.lines = []
        self.ready = threading.Event()
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self):
        for line in self.proc.stdout:
            line = line.rstrip("\n")
            self.lines.append(line)
            print("  rec| " + line, flush=True)
            if "recording" in line and "topics to" in line:
                self.ready.set()

    def wait_ready(self, timeout=20):
        if not self.ready.wait(timeout):
            self.proc.kill()
            raise harness.Failure("the recorder did not start recording within %d s" % timeout)

    def stop(self, sig=signal.SIGTERM, timeout=30):
        self.proc.send_signal(sig)
        try:
            code = self.proc.wait(timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            raise harness.Failure("the recorder did not exit %d s after %s" % (timeout, sig.name))
        self._reader.join(5)
        return code


def datasets(group, prefix=""):
    """{topic name: dataset} below /topics."""
    out = {}
    for name, obj in group.items():
        path = prefix + name
        if isinstance(obj, h5py.Dataset):
            out[path] = obj
        else:
            out.update(datasets(obj, path + "/"))
    return out


def text(v):
    return v.decode() if isinstance(v, bytes) else str(v)


def clean_run(bin_dir, source_dir, domain, tmp):
    manifest = os.path.join(source_dir, "deploy", "sim-knee.yaml")
    out, stats_path = os.path.join(tmp, "run.h5"), os.path.join(tmp, "rec.json")
    rec = Recorder(bin_dir, domain, out, stats_path, manifest)
    rec.wait_ready()
    stack = harness.Stack(bin_dir, manifest, domain, duration=10)
    stack.wait_active()
    code = stack.wait()
    time.sleep(0.5)  # the services' last heartbeats
    rcode = rec.stop()
    check(code == 0, f"exoctl run exits 0 (got {code})")
    check(rcode == 0, f"the recorder exits 0 after SIGTERM (got {rcode})")
    report = stack.report()
    with open(stats_path) as f:
        stats = json.load(f)
    cycles = report["cycles"]

    with h5py.File(out, "r") as f:  # closed cleanly: a plain read
        tables = datasets(f["topics"])
        check(set(tables) == set(stats["topics"]), f"one table per topic of the profile ({len(tables)})")
        for topic, d in sorted(tables.items()):
            st = stats["topics"][topic]
            if d.attrs["cycle_monitor"] == 1:
                check(d.shape[0] == st["received"] and st["ring_overflows"] == 0 and d.attrs["rows"] == d.shape[0],
                      f"{topic}: {d.shape[0]} rows = {st['received']} received, 0 ring overflows")
            r = d["received_ns"]
            check(len(r) == 0 or bool(np.all(np.diff(r) >= 0)), f"{topic}: received_ns never goes back")

        js = tables["exo/joint_state"]
        seq = js["source_seq"].astype(np.int64)
        steps = np.diff(seq)
        check(bool(np.all(steps > 0)), "exo/joint_state: source_seq strictly increasing")
        gaps = int(np.sum(steps - 1))
        check(gaps == int(js.attrs["sequence_gaps"]) == stats["topics"]["exo/joint_state"]["sequence_gaps"],
              f"exo/joint_state: {gaps} missing source_seq = the sequence_gaps attribute")
        n = js.shape[0]
        check(9500 <= n <= cycles + 2, f"exo/joint_state: {n} rows, about 10 s at 1 kHz and <= {cycles} cycles + 2")
        check(n + gaps >= cycles - 50, f"rows + gaps ({n + gaps}) cover the run's {cycles} cycles")
        knee = js["knee_angle_rad"]
        check(bool(np.all(np.isfinite(knee))) and 0.0 <= knee.min() and knee.max() <= 2.1,
              f"knee angle within [0, 2.1] rad ({knee.min():.3f} .. {knee.max():.3f})")
        torque = tables["human/estimate"]["torque_nm"]
        check(len(torque) >= 9500 and bool(np.all(np.isfinite(torque))),
              f"human/estimate: {len(torque)} finite torque estimates")
        model = text(tables["human/estimate"][0]["model"])
        check(model != "", f"bounded strings read back (human/estimate model '{model}')")

        a = f.attrs
        with open(os.path.join(source_dir, "idl", "exo.idl"), "rb") as idl:
            sha = hashlib.sha256(idl.read()).hexdigest()
        check(text(a["idl_sha256"]) == sha, "idl_sha256 is the SHA-256 of idl/exo.idl")
        check(text(a["project_version"]) != "", f"project_version {text(a['project_version'])}")
        check(text(a["start_time_utc"]).endswith("Z") and a["start_realtime_ns"] > 0,
              f"start time {text(a['start_time_utc'])}")
        check("name: sim-knee" in text(a["manifest"]) and text(a["manifest_path"]) == manifest,
              "the manifest's path and text")
        check(a["clean_shutdown"] == 1, "clean_shutdown = 1")
        writers = {text(w["name"]): (text(w["vendor"]), text(w["host"])) for w in f["writers"][:]}
        for s in report["services"]:
            check(writers.get(s["name"], ("?",))[0] == s["vendor"],
                  f"writers: {s['name']} on {s['vendor']} ({writers.get(s['name'])})")
    size = os.path.getsize(out)
    print(f"  measured: {stats['rows_total']} rows in {stats['recording_s']:.1f} s "
          f"({stats['rows_per_s']:.0f} rows/s), {stats['ring_overflows_total']} ring overflows, "
          f"{stats['flushes']} flushes (max {stats['flush_max_ms']:.2f} ms), {size / 1e6:.2f} MB, "
          f"recorder CPU {stats['cpu_s']:.2f} s; run: {cycles} cycles, "
          f"{report['commands_applied_pct']:.2f} % commands in time", flush=True)


def killed_run(bin_dir, source_dir, domain, tmp):
    manifest = os.path.join(source_dir, "deploy", "sim-knee.yaml")
    out = os.path.join(tmp, "killed.h5")
    rec = Recorder(bin_dir, domain, out, os.path.join(tmp, "killed.json"), manifest)
    rec.wait_ready()
    stack = harness.Stack(bin_dir, manifest, domain, duration=4)
    stack.wait_active()
    time.sleep(2.0)
    rcode = rec.stop(signal.SIGKILL)
    check(rcode == -signal.SIGKILL, "the recorder was killed")
    code = stack.wait()
    report = stack.report()
    stops = harness.stops_not_the_hosts(report)
    check(code == 0 and not stops, f"the stack runs on without a stop when its recorder dies {stops[:1]}")
    # Still marked as being written (SWMR): opens as an SWMR reader.
    with h5py.File(out, "r", libver="latest", swmr=True) as f:
        js = f["topics/exo/joint_state"]
        check(js.shape[0] > 500, f"the killed recorder's file holds {js.shape[0]} exo/joint_state rows (> 500)")
        check(bool(np.all(np.diff(js["source_seq"].astype(np.int64)) > 0)), "and they are whole, in order")
        check(f.attrs["clean_shutdown"] == 0, "clean_shutdown = 0 marks it as not finished")


def test(bin_dir, source_dir, domain):
    tmp = tempfile.mkdtemp(prefix=f"exo-it-{domain}-rec-")
    clean_run(bin_dir, source_dir, domain, tmp)
    killed_run(bin_dir, source_dir, domain, tmp)
    shutil.rmtree(tmp, ignore_errors=True)  # kept for a look when a check failed


if __name__ == "__main__":
    harness.main(test)

"""`exoctl experiment admittance`, `voluntary` and `tele-impedance` through the real processes,
briefly (admittance: 2 trials of 8 s per controller at 1 km/h; voluntary: 10 s per condition;
tele-impedance: one stand-up, twice). The report has the RMSE per trial and controller, their means, the
reduction and the paired t-test, Chen's numbers beside them, and the plots; the same seed gives the
same numbers (lock-step is deterministic); the runs are faster than real time; bad input (a speed
out of range, an unknown subject) is refused before anything starts.

Usage (ctest): experiment_test.py BIN_DIR SOURCE_DIR DOMAIN
"""
import json
import os
import subprocess
import tempfile

import harness
from harness import check


def run(cmd, timeout):
    print("$ " + " ".join(cmd), flush=True)
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    out = r.stdout + r.stderr
    print("  > " + "\n  > ".join(out.strip().splitlines()[-25:]), flush=True)
    return r.returncode, out


def experiment(exoctl, name, out, domain, *args):
    """`exoctl experiment NAME` into OUT: its exit code and report.json (None if it wrote none)."""
    code, _ = run([exoctl, "experiment", name] + list(args) + ["--out", out, "--domain", str(domain)], timeout=400)
    path = os.path.join(out, "report.json")
    if not os.path.exists(path):
        return code, None
    with open(path) as f:
        return code, json.load(f)


STREAMS = {"emg/raw", "exo/joint_state", "human/estimate", "exo/stiffness_setpoint", "exo/actuator_command"}


def recorded_topics(directory):
    """The topics in the HDF5 recordings of DIR: {file: [topic, ...]}."""
    script = r"""
import sys, os, json, h5py
out = {}
for name in sorted(os.listdir(sys.argv[1])):
    if name.endswith(".h5"):
        with h5py.File(os.path.join(sys.argv[1], name), "r") as f:
            found = []
            f["topics"].visititems(lambda n, o: found.append(n) if isinstance(o, h5py.Dataset) else None)
            out[name] = found
print(json.dumps(out))
"""
    p = subprocess.run(["/usr/bin/python3", "-c", script, directory], capture_output=True, text=True, timeout=60)
    check(p.returncode == 0, f"h5py lists the recordings of {directory} {p.stderr.strip()[-300:]}")
    return json.loads(p.stdout)


def test(bin_dir, source_dir, domain):
    tmp = tempfile.mkdtemp(prefix=f"exo-it-{domain}-")
    exoctl = os.path.join(bin_dir, "exoctl")
    reports = []
    for i in range(2):
        out = os.path.join(tmp, f"a{i}")
        # The second records every topic: what is recorded changes nothing of the run.
        code, report = experiment(exoctl, "admittance", out, domain, "--speed", "1", "--trials", "2", "--trial-s", "8",
                                  "--seed", "3", *(["--record-all"] if i else []))
        check(code == 0, f"run {i + 1}: exoctl experiment admittance exits 0")
        reports.append(report)
    r = reports[0]
    rm = r["rmse_deg"]["1"]
    check(len(rm["rbfaac"]) == 2 and len(rm["fixed"]) == 2 and all(0 < x < 20 for x in rm["rbfaac"] + rm["fixed"]),
          f"RMSE per trial: rbfaac {rm['rbfaac']}, fixed {rm['fixed']} deg")
    check("1" in r["reduction_pct"] and r["paired_t_test"]["1"]["pairs"] == 2,
          f"reduction {r['reduction_pct']['1']:.1f} %, paired t-test {r['paired_t_test']['1']}")
    check(r["paper"]["rmse_deg"]["1"]["rbfaac"] == 1.56, "Chen's numbers beside ours")
    check(rm["rbfaac_mean"] < rm["fixed_mean"], f"RBFAAC tracks better than FixedAAC: {rm['rbfaac_mean']:.2f} < {rm['fixed_mean']:.2f} deg")
    check(reports[1]["rmse_deg"] == r["rmse_deg"], "the same seed gives the same numbers")
    check(r["speed_vs_real_time"] > 1.0, f"{r['speed_vs_real_time']:.1f} x real time")
    # Only the streams the plots read are recorded (each costs a datagram a cycle), every slow topic
    # too; with --record-all, everything.
    plain, everything = recorded_topics(os.path.join(tmp, "a0")), recorded_topics(os.path.join(tmp, "a1"))
    check(plain and all(STREAMS & set(t) == {"exo/joint_state", "exo/actuator_command"} and "safety/events" in t
                        for t in plain.values()), f"the recordings hold the plotted streams and the slow topics: {plain}")
    check(everything and all({"emg/raw", "human/estimate", "exo/joint_state"} <= set(t) for t in everything.values()),
          "with --record-all they hold every topic")
    out = os.path.join(tmp, "a0")
    for png in ("angle-1kmh-rbfaac.png", "angle-1kmh-fixed-aac.png", "parameters-1kmh.png"):
        path = os.path.join(out, png)
        check(os.path.exists(path) and os.path.getsize(path) > 1000, f"plot {png}")
    check(os.path.exists(os.path.join(out, "report.md")), "report.md")

    # Voluntary assistance, briefly: 10 s per condition.
    out = os.path.join(tmp, "v")
    code, v = experiment(exoctl, "voluntary", out, domain, "--trial-s", "10", "--seed", "3")
    check(code == 0, "exoctl experiment voluntary exits 0")
    eff = v["efficiency_pct"]
    check(sorted(eff) == ["0", "0.1", "0.2", "0.3"], f"efficiency per w: {eff}")
    check(eff["0"] < 0, f"w = 0 costs the wearer effort (the exoskeleton's mass): {eff['0']:.2f} %")
    check(eff["0"] < eff["0.1"] < eff["0.2"] < eff["0.3"], "the efficiency rises with w")
    check(eff["0.3"] >= 15.0, f"at least 15 % at w = 0.3 (Zhu's 1 m/s): {eff['0.3']:.2f} %")
    check(v["paper"]["s1"]["efficiency_pct"]["0.3"] == 21.45, "Zhu's Table IV beside ours")
    for png in ("human-torque.png", "efficiency.png"):
        check(os.path.getsize(os.path.join(out, png)) > 1000, f"plot {png}")
    vol = recorded_topics(out)
    check(len(vol) == 5 and all(STREAMS & set(t) == {"exo/joint_state"} for t in vol.values()),
          "voluntary records the joint states only of the 1 kHz streams (its plot is the wearer's torque)")

    # Tele-impedance while standing up, one stand-up.
    out = os.path.join(tmp, "t")
    code, t = experiment(exoctl, "tele-impedance", out, domain, "--trials", "1", "--seed", "3")
    check(code == 0, "exoctl experiment tele-impedance exits 0")
    lo, hi = t["sti_range_nm"]["p1"], t["sti_range_nm"]["p99"]
    check(0 < lo < hi, f"the STI range measured on the task: {lo:.1f}..{hi:.1f} N m")
    check(t["stiffness_reference_vs_sti_correlation"] > 0.9,
          f"the stiffness reference follows the STI while rising (r = {t['stiffness_reference_vs_sti_correlation']:.3f})")
    # Six processes and a planner whose set points the device and the controller use: the same
    # seed still gives the same numbers, to the last digit (here with Vantilt's shank link, the
    # default, stated as an override: the report keeps it).
    link = "exo-sim.exo_shank_mass_kg=1.96"
    code, t2 = experiment(exoctl, "tele-impedance", os.path.join(tmp, "t2"), domain, "--trials", "1", "--seed", "3",
                          "--set", link)
    same = code == 0 and all(t2[k] == t[k] for k in ("peak_assist_nm", "stiffness_reference_vs_sti_correlation", "sti_range_nm"))
    check(same, f"tele-impedance: the same seed gives the same numbers ({t['peak_assist_nm']!r} and "
                f"{t2.get('peak_assist_nm') if t2 else None!r} N m)")
    check(t["overrides"] == [] and t2 and t2["overrides"] == [link], "the report keeps the run's overrides")
    with open(os.path.join(tmp, "t2", "report.md")) as f:
        check(f"Overrides: `{link}`." in f.read(), "report.md names them")
    check(5 < t["peak_assist_nm"] < 80, f"peak assistive torque {t['peak_assist_nm']:.1f} N m")
    check(t["paper"]["assist_torque_nm"] == 20, "Karavas's numbers beside ours")
    check(os.path.getsize(os.path.join(out, "tele-impedance.png")) > 1000, "plot tele-impedance.png")

    manifest = os.path.join(source_dir, "deploy", "sim-knee-tele-impedance.yaml")
    code, text = run([exoctl, "check", manifest, "--set", "controller.assist=admittance"], timeout=60)
    check(code != 0 and "parameter assist='admittance'" in text, "controller: an assist that is not one is refused")
    code, text = run([exoctl, "check", manifest, "--set", "controller.mode=voluntary", "--set", "controller.assist=tele-impedance"],
                     timeout=60)
    check(code != 0 and "must be the configured assist" in text, "controller: mode and assist that disagree are refused")
    code, text = run([exoctl, "check", manifest, "--set", "controller.mode=admittance", "--set", "controller.assist=tele-impedance"],
                     timeout=60)
    check(code != 0 and "start off or transparent" in text, "controller: admittance with an assist is refused")

    code, text = run([exoctl, "experiment", "walking-on-the-moon", "--out", os.path.join(tmp, "bad")], timeout=30)
    check(code != 0 and "unknown experiment" in text and "tele-impedance" in text, "an unknown experiment is refused, naming the known ones")
    code, text = run([exoctl, "experiment", "admittance", "--speed", "9", "--out", os.path.join(tmp, "bad")], timeout=30)
    check(code != 0 and "out of range" in text, "a speed out of range is refused")
    code, text = run([exoctl, "experiment", "admittance", "--subject", "s7", "--out", os.path.join(tmp, "bad"),
                      "--domain", str(domain)], timeout=60)
    check(code != 0 and "nothing started" in text and "s1, s2, s3" in text, "an unknown subject is refused, naming the known ones")


if __name__ == "__main__":
    harness.main(test)

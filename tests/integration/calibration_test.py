"""Musculoskeletal calibration through the real processes (deploy/sim-knee-calibration.yaml).

1. `exoctl experiment calibration` on simulated subject s3: the protocol (two MVCs, standing
   flexion and seated extension on the rig, 0..200 N m/rad in 40 N m/rad steps, two trials each)
   runs in lock-step through exo-sim, emg-inference, the controller and the supervisor, recorded
   by the recorder; exo-calibrate fits the even trials from nominal parameters. On the held-out
   (odd) trials each group's NRMSE is <= 7.21 % (Zhu Table III's worst) and below the nominal
   model's, every fitted parameter is inside its bounds, and 30 s of walking on the fitted model
   (emg-inference loading the subject file) estimates the wearer's true muscle torque with r >= 0.8.
2. The recording holds the protocol: 26 marked trials (24 + 2 MVC), the rig's torque reading in
   them, the markers' stiffness levels 0..200.
3. Bad input: an unknown subject or experiment is refused before anything starts; exo-calibrate on
   a recording without trials says so; the subject file refused for another model, when missing
   and when malformed, each with a message naming the file.
4. The fitted subject file estimates the wearer's torque for `exoctl experiment voluntary`
   (--subject-file): the efficiency is negative at w = 0 and rises with w; --subject-file
   without --subject, or for the calibration itself, is refused.

Usage (ctest): calibration_test.py BIN_DIR SOURCE_DIR DOMAIN
"""
import json
import os
import subprocess
import tempfile

import harness
from harness import check

PY_H5 = "/usr/bin/python3"  # Debian's h5py belongs to this interpreter


def run(cmd, timeout):
    print("$ " + " ".join(cmd), flush=True)
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    out = r.stdout + r.stderr
    print("  > " + "\n  > ".join(l for l in out.strip().splitlines() if "iteration" not in l and "recorder info" not in l),
          flush=True)
    return r.returncode, out


def test(bin_dir, source_dir, domain):
    tmp = tempfile.mkdtemp(prefix=f"exo-it-{domain}-")
    exoctl = os.path.join(bin_dir, "exoctl")
    out_dir = os.path.join(tmp, "s3")

    # 1. The experiment.
    code, _ = run([exoctl, "experiment", "calibration", "--subject", "s3", "--seed", "4", "--out", out_dir,
                   "--domain", str(domain), "--quiet"], timeout=600)
    check(code == 0, "exoctl experiment calibration exits 0")
    with open(os.path.join(out_dir, "report.json")) as f:
        r = json.load(f)
    rows = {row["group"]: row for row in r["table_iii"]}
    for group in ("extensor", "flexor"):
        row = rows[group]
        check(row["nrmse_percent"] <= 7.21,
              f"{group}: held-out NRMSE {row['nrmse_percent']:.2f} % <= 7.21 % (RMSE {row['rmse_nm']:.2f} N m, "
              f"r {row['correlation']:.4f}; Zhu s3: {row['zhu_table_iii']['nrmse_percent']} %)")
        check(row["nrmse_percent"] < row["nominal_nrmse_percent"],
              f"{group}: better than the nominal model ({row['nominal_nrmse_percent']:.2f} %)")
    params = r["calibration"]["parameters"]
    outside = [p["name"] for p in params if not p["lower"] - 1e-12 <= p["value"] <= p["upper"] + 1e-12]
    check(params and not outside, f"{len(params)} fitted parameters, all inside their bounds {outside}")
    walk = r["walking"]["estimate_vs_true_torque"]
    check(walk["samples"] >= 20000 and walk["invalid"] == 0,
          f"walking on the fitted model: {walk['samples']} valid estimates, {walk['invalid']} invalid")
    check(walk["correlation"] >= 0.8,
          f"walking: estimate vs true muscle torque r {walk['correlation']:.3f}, RMSE {walk['rmse_nm']:.2f} N m, "
          f"NRMSE {walk['nrmse_percent']:.2f} %")
    print("CALIBRATION-RESULTS " + json.dumps({"table_iii": r["table_iii"], "walking": walk,
                                              "session_s": r["session"]["seconds"],
                                              "calibration_s": r["calibration_s"]}), flush=True)
    check(os.path.exists(os.path.join(out_dir, "report.md")), "report.md written")

    # 2. The recording.
    script = r"""
import sys, json, h5py, numpy as np
f = h5py.File(sys.argv[1], "r")
js = f["topics/exo/joint_state"][:]
m = js["marker"]
trials = sorted(set(int(x) for x in m if x))
inside = m != 0
print(json.dumps({"trials": len(trials), "mvc": sum(1 for t in trials if t >> 24 == 3),
                  "levels": sorted(set(((t >> 12) & 0xfff) for t in trials if t >> 24 != 3)),
                  "sensor_range": [float(js["torque_sensor_nm"][inside].min()), float(js["torque_sensor_nm"][inside].max())]}))
"""
    p = subprocess.run([PY_H5, "-c", script, os.path.join(out_dir, "session.h5")], capture_output=True, text=True, timeout=120)
    check(p.returncode == 0, f"h5py reads the session {p.stderr.strip()[-300:]}")
    rec = json.loads(p.stdout)
    check(rec["trials"] == 26 and rec["mvc"] == 2, f"{rec['trials']} marked trials, {rec['mvc']} of them MVCs")
    check(rec["levels"] == [0, 40, 80, 120, 160, 200], f"rig stiffness levels {rec['levels']}")
    lo, hi = rec["sensor_range"]
    check(hi - lo > 20, f"the rig's torque reading spans {lo:.1f} .. {hi:.1f} N m in the trials")

    # 3. Bad input.
    code, text = run([exoctl, "experiment", "calibration", "--subject", "s9", "--out", os.path.join(tmp, "bad"),
                      "--domain", str(domain)], timeout=60)
    check(code != 0 and "expected default or one of s1, s2, s3" in text and "nothing started" in text,
          "an unknown subject is refused, naming the known ones")
    code, text = run([exoctl, "experiment", "dance", "--domain", str(domain)], timeout=30)
    check(code != 0 and "unknown experiment 'dance'" in text, "an unknown experiment is refused")
    code, text = run([exoctl, "calibrate", os.path.join(out_dir, "walk.h5"), "--out", os.path.join(tmp, "x.yaml")],
                     timeout=120)
    check(code != 0 and "no calibration trials" in text, "exo-calibrate on a walk: no calibration trials")
    subject_file = os.path.join(out_dir, "s3.yaml")
    emg = os.path.join(bin_dir, "emg-inference")
    code, text = run([emg, "--check-config", "-p", "model=seed002-4muscle", "-p", f"subject_file={subject_file}"], 30)
    check(code == 0, "emg-inference accepts the fitted subject file")
    code, text = run([emg, "--check-config", "-p", "model=seed001-6muscle", "-p", f"subject_file={subject_file}"], 30)
    check(code != 0 and "s3.yaml" in text, "... refuses it for the six-muscle model, naming the file")
    code, text = run([emg, "--check-config", "-p", "model=seed002-4muscle", "-p",
                      f"subject_file={os.path.join(tmp, 'missing.yaml')}"], 30)
    check(code != 0 and "missing.yaml" in text, "a missing subject file is refused, named")
    broken = os.path.join(tmp, "broken.yaml")
    with open(subject_file) as f, open(broken, "w") as g:
        g.write(f.read()[:400] + "\n  : [unclosed\n")
    code, text = run([emg, "--check-config", "-p", "model=seed002-4muscle", "-p", f"subject_file={broken}"], 30)
    check(code != 0 and "broken.yaml" in text, "a malformed subject file is refused, named")

    # 4. Zhu's pipeline to its end: the fitted model estimates tau_joint for voluntary assistance
    # (eq. 18), 10 s per condition on s3, the lightest subject, for whom the exoskeleton's own mass
    # costs most.
    vol = os.path.join(tmp, "voluntary")
    code, text = run([exoctl, "experiment", "voluntary", "--subject", "s3", "--subject-file", subject_file,
                      "--trial-s", "10", "--seed", "4", "--out", vol, "--domain", str(domain), "--quiet"], timeout=300)
    check(code == 0, "exoctl experiment voluntary --subject-file exits 0")
    with open(os.path.join(vol, "report.json")) as f:
        v = json.load(f)
    eff = v["efficiency_pct"]
    check(v["emg_model"] == subject_file, f"estimated with the subject file: {v['emg_model']}")
    check(eff["0"] < 0 and eff["0"] < eff["0.1"] < eff["0.2"] < eff["0.3"],
          f"efficiency negative at w = 0 and rising with w: {eff}")
    check(eff["0.3"] >= 10.0, f"w = 0.3: {eff['0.3']:.2f} % (s3, 50 kg, pays {-eff['0']:.1f} % for the exoskeleton)")
    code, text = run([exoctl, "experiment", "voluntary", "--subject-file", subject_file, "--out", os.path.join(tmp, "bad"),
                      "--domain", str(domain)], timeout=60)
    check(code != 0 and "needs --subject" in text, "--subject-file without --subject is refused")
    code, text = run([exoctl, "experiment", "calibration", "--subject", "s3", "--subject-file", subject_file,
                      "--out", os.path.join(tmp, "bad"), "--domain", str(domain)], timeout=60)
    check(code != 0 and "--subject-file is for" in text, "calibration refuses --subject-file")


if __name__ == "__main__":
    harness.main(test)

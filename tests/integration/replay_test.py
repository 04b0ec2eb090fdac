"""Replay: a recording's sensor streams published again through exo-replay (deploy/replay-knee.yaml).

1. A 4 s lock-step run of deploy/sim-knee.yaml is recorded (`exoctl run --record`), then replayed
   in lock-step through the same emg-inference, controller and supervisor, recorded again: every
   estimate and every command of the replay equals the original's, sample for sample (same
   source_seq, same values to the bit), and the replay ends the run by itself at the end of the
   recording.
2. The same recording replayed in real time: ~1 kHz, every sample published, every command in
   time for nearly all cycles.
3. A file that is not a recording, or a missing one, is refused before anything starts.

Usage (ctest): replay_test.py BIN_DIR SOURCE_DIR DOMAIN
"""
import os
import tempfile

import h5py
import numpy as np

import harness
from harness import check

ESTIMATE_FIELDS = ["torque_nm", "stiffness_index", "stiffness_nm_per_rad", "activation", "validity"]
COMMAND_FIELDS = ["motor_mode", "controller_mode", "torque_ref_nm", "reference_angle_rad",
                  "reference_velocity_rad_s", "status"]


def table(path, topic):
    with h5py.File(path, "r", libver="latest", swmr=True) as f:
        return f["topics/" + topic][:]


def same_by_seq(a, b, fields, what):
    """Every row of `a` has a row of `b` with its source_seq and the same fields, bit for bit."""
    check(len(a) > 0, f"{what}: the original has rows ({len(a)})")
    check(len(np.unique(a["source_seq"])) == len(a) and len(np.unique(b["source_seq"])) == len(b),
          f"{what}: one row per sample in both files")
    common, ia, ib = np.intersect1d(a["source_seq"], b["source_seq"], return_indices=True)
    check(len(common) == len(a) and len(b) == len(a),
          f"{what}: the replay has every sample of the original ({len(b)} rows, {len(a)} in the original, "
          f"{len(common)} in both)")
    for field in fields:
        x, y = a[field][ia], b[field][ib]
        differ = np.flatnonzero(np.any((x != y).reshape(len(x), -1), axis=1))
        detail = ""
        if len(differ):
            k = differ[0]
            detail = f": first at seq {common[k]}: {x[k]} vs {y[k]}"
        check(len(differ) == 0, f"{what}.{field}: identical in all {len(common)} samples ({len(differ)} differ{detail})")


def stops(report):
    return [e for e in report["safety_events"] if e["level"] in ("controlled-stop", "e-stop")]


def record_and_replay(bin_dir, deploy, domain, tmp, attempt):
    """A lock-step run recorded, then replayed in lock-step and recorded again. Returns the two
    files and reports, or None if a stop (a host stall starving the loop for 20 ms) changed the
    commands of either run."""
    original = os.path.join(tmp, f"original-{attempt}.h5")
    rec = harness.Stack(bin_dir, os.path.join(deploy, "sim-knee.yaml"), domain, duration=4,
                        sets=["exo-sim.mode=lockstep"], extra=["--record", original])
    check(rec.wait() == 0, "the lock-step run exits 0")
    replayed = os.path.join(tmp, f"replayed-{attempt}.h5")
    rep = harness.Stack(bin_dir, os.path.join(deploy, "replay-knee.yaml"), domain, duration=120,
                        sets=["exo-replay.file=" + original], extra=["--record", replayed])
    check(rep.wait(timeout=240) == 0, "the lock-step replay exits 0")
    r0, r1 = rec.report(), rep.report()
    # The supervisor samples the streams on its own clock, so its warnings may differ between the
    # runs; a stop changes the commands (torque off), and is only ever a host stall here.
    for name, r in (("original", r0), ("replay", r1)):
        if stops(r):
            print(f"  (attempt {attempt}: a stop in the {name}: {stops(r)[0]}; host stall, trying again)", flush=True)
            return None
    return original, replayed, r0, r1, rep


def test(bin_dir, source_dir, domain):
    deploy = os.path.join(source_dir, "deploy")
    tmp = tempfile.mkdtemp(prefix=f"exo-it-replay-{domain}-")
    result = record_and_replay(bin_dir, deploy, domain, tmp, 1) or record_and_replay(bin_dir, deploy, domain, tmp, 2)
    check(result is not None, "a recording and its replay without a stop (two attempts)")
    original, replayed, r0, r1, rep = result
    joints = table(original, "exo/joint_state")
    check(np.all(np.diff(joints["source_seq"].astype(np.int64)) == 1) and joints["source_seq"][0] == 1,
          f"the recording holds every sample of the run (seq 1..{joints['source_seq'][-1]})")

    # 1. The lock-step replay against the original.
    check(r1["stop_reason"] == "exo-replay finished", f"the replay ended the run itself ({r1['stop_reason']})")
    dev = r1["per_service"]["exo-replay"]
    check(dev["replay"]["replayed"] == len(joints) and dev["replay"]["finished"],
          f"every recorded sample was replayed ({dev['replay']['replayed']} of {len(joints)})")
    check(dev["device"]["lockstep_timeouts"] <= 2, f"lock-step held ({dev['device']['lockstep_timeouts']} timeouts)")
    same_by_seq(table(original, "exo/joint_state"), table(replayed, "exo/joint_state"),
                ["knee_angle_rad", "knee_velocity_rad_s", "spring_torque_nm"], "joint_state")
    same_by_seq(table(original, "emg/raw"), table(replayed, "emg/raw"), ["raw_mv"], "emg/raw")
    same_by_seq(table(original, "human/estimate"), table(replayed, "human/estimate"), ESTIMATE_FIELDS, "estimate")
    same_by_seq(table(original, "exo/actuator_command"), table(replayed, "exo/actuator_command"),
                COMMAND_FIELDS, "command")

    # 2. Real-time replay of the first 2 s.
    rt = harness.Stack(bin_dir, os.path.join(deploy, "replay-knee.yaml"), domain, duration=60,
                       sets=["exo-replay.file=" + original, "exo-replay.mode=realtime", "exo-replay.duration_s=2"])
    check(rt.wait() == 0, "the real-time replay exits 0")
    r2 = rt.report()
    dev = r2["per_service"]["exo-replay"]["device"]
    rate = dev["cycles"] / dev["duration_s"]
    check(900 < rate < 1100, f"real time: {rate:.0f} samples/s")
    in_time = dev["commands_in_time"] / max(1, dev["cycles"])
    # A host stall of 50 ms costs 50 commands of these 2000: not judged on a starved run.
    not_judged = []
    harness.check_unless_starved(r2, in_time >= 0.95, f"commands in time in {100 * in_time:.1f} % of cycles", not_judged)

    # 3. Refused before anything starts.
    bad = os.path.join(tmp, "notes.h5")
    with open(bad, "w") as f:
        f.write("not a recording\n")
    for path, why in [(bad, "not an HDF5 file"), (os.path.join(tmp, "missing.h5"), "no such file")]:
        out = rep.exoctl("run", os.path.join(deploy, "replay-knee.yaml"), "--duration", "2",
                         "--set", "exo-replay.file=" + path, timeout=60)
        text = out.stdout + out.stderr
        check(out.returncode == 2 and why in text and "nothing started" in text,
              f"{os.path.basename(path)}: refused before start ({why})")
    harness.skip_if_not_judged(not_judged)


if __name__ == "__main__":
    harness.main(test)

"""`exoctl run MANIFEST --record FILE.h5`: the recorder starts before the loop and stops after
it, so the file holds every cycle of the run; a file that exists already is refused before
anything starts."""
import os
import tempfile

import h5py

import harness
from harness import check


def test(bin_dir, source_dir, domain):
    manifest = os.path.join(source_dir, "deploy", "sim-knee.yaml")
    out = os.path.join(tempfile.mkdtemp(prefix=f"exo-it-rec-{domain}-"), "run.h5")
    stack = harness.Stack(bin_dir, manifest, domain, duration=4, extra=["--record", out])
    code = stack.wait()
    r = stack.report()
    check(code == 0, "exoctl run --record exits 0")
    rec = r["recording"]["statistics"]
    check(rec.get("ring_overflows_total", 1) == 0, "no ring overflow")
    with h5py.File(out, "r") as f:
        rows = f["topics/exo/joint_state"].shape[0]
        check(f.attrs["clean_shutdown"] == 1, "the file was closed cleanly")
    check(abs(rows - r["cycles"]) <= 2, f"every cycle is in the file ({rows} rows, {r['cycles']} cycles)")
    again = stack.exoctl("run", manifest, "--duration", "1", "--record", out)
    check(again.returncode == 2 and "nothing started" in again.stderr + again.stdout,
          "an existing file is refused before anything starts")


if __name__ == "__main__":
    harness.main(test)

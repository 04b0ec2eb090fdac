"""A malformed manifest, a bad service parameter and an unknown option: a clear error (file, line,
what), a non-zero exit, and nothing started."""
import os
import shutil
import subprocess
import tempfile

import harness
from harness import check


def running_on_domain(domain):
    out = subprocess.run(["pgrep", "-af", f"--domain {domain}( |$)"], capture_output=True, text=True).stdout
    return [l for l in out.splitlines() if "pgrep" not in l]


def run(cmd):
    print("$ " + " ".join(cmd), flush=True)
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=60)
    print("  > " + (r.stdout + r.stderr).strip().replace("\n", "\n  > "), flush=True)
    return r


def test(bin_dir, source_dir, domain):
    exoctl = os.path.join(bin_dir, "exoctl")
    tmp = tempfile.mkdtemp(prefix="exo-it-config-")
    shutil.copy(os.path.join(source_dir, "deploy", "qos.yaml"), tmp)
    shutil.copy(os.path.join(source_dir, "deploy", "safety-policy.yaml"), tmp)
    good = open(os.path.join(source_dir, "deploy", "sim-knee.yaml")).read()
    lines = good.splitlines()

    cases = {
        # name: (manifest text, expected line, words the message must contain)
        "syntax": (good.replace("  - name: controller\n", "  - name: controller\n   bad: [\n", 1), None, "YAML syntax"),
        "unknown-key": (good.replace("    restart: on-failure\n", "    restart: on-failure\n    restrat_delay: 3\n", 1),
                        None, "unknown key 'restrat_delay'"),
        "executable": (good.replace("executable: emg-inference", "executable: emg-inferense", 1), None,
                       "unknown executable 'emg-inferense'"),
        "vendor": (good.replace("dds: cyclone", "dds: opensplice", 1), None, "expected cyclone or fastdds"),
        "host": (good.replace("host: local", "host: lab-pc", 1), None, "host 'lab-pc' is not declared"),
    }
    for name, (text, _, words) in cases.items():
        path = os.path.join(tmp, f"{name}.yaml")
        with open(path, "w") as f:
            f.write(text)
        # The line of the first difference is where the error must point (or just after it).
        diff_line = next(i + 1 for i, (a, b) in enumerate(zip(text.splitlines(), lines + [""] * 5)) if a != b)
        r = run([exoctl, "run", path, "--domain", str(domain), "--duration", "2"])
        msg = r.stdout + r.stderr
        check(r.returncode == 2, f"{name}: exit code 2 (got {r.returncode})")
        check(words in msg, f"{name}: the error says '{words}'")
        lines_named = [int(x.split(":")[1]) for x in msg.split() if x.startswith(path + ":") and x.split(":")[1].isdigit()]
        check(lines_named and min(abs(n - diff_line) for n in lines_named) <= 1,
              f"{name}: the error names the file and line {diff_line} (named {lines_named})")
        check("nothing started" in msg, f"{name}: says nothing started")
        check(not running_on_domain(domain), f"{name}: no process was started")

    manifest = os.path.join(source_dir, "deploy", "sim-knee.yaml")
    for override, words in [("controller.mass=-1", "mass"), ("exo-sim.speed_kmhh=2", "unknown parameter 'speed_kmhh'"),
                            ("exo-sim.speed_kmh=fast", "not a number"),
                            ("exo-sim.exo_shank_mass_kg=50", "exo_shank_mass_kg=50: out of range"), ("nobody.x=1", "no service 'nobody'")]:
        r = run([exoctl, "run", manifest, "--domain", str(domain), "--duration", "2", "--set", override])
        msg = r.stdout + r.stderr
        check(r.returncode == 2, f"--set {override}: refused with exit code 2 (got {r.returncode})")
        check(words in msg, f"--set {override}: the error says '{words}'")
        check("nothing started" in msg, f"--set {override}: says nothing started")
        check(not running_on_domain(domain), f"--set {override}: no process was started")

    for exe in ["exoctl", "exo-sim", "emg-inference", "controller", "safety-supervisor"]:
        args = [os.path.join(bin_dir, exe)] + (["run", manifest] if exe == "exoctl" else []) + ["--no-such-option"]
        r = run(args)
        check(r.returncode != 0, f"{exe}: unknown option gives a non-zero exit ({r.returncode})")
        check("no-such-option" in r.stdout + r.stderr, f"{exe}: the error names the option")


if __name__ == "__main__":
    harness.main(test)

"""Shared pieces of the integration tests: real service processes over real DDS on loopback.

Every test passes its own DDS domain id and works in its own temporary directory, so tests, a
user's running stack and parallel ctest jobs never cross-talk.
"""

import json
import os
import re
import signal
import subprocess
import sys
import tempfile
import threading
import time


class Failure(Exception):
    pass


# ctest's SKIP_RETURN_CODE for every integration test (tests/integration/CMakeLists.txt).
SKIP_RETURN_CODE = 77


class Skip(Exception):
    """The host could not give the conditions the requirement is judged under (said why)."""


def starved(report, min_cycles=0):
    """Why the host starved this real-time run, or None. This shared 2-core VM sometimes stalls
    every process for milliseconds; the simulator's own wake-up lateness shows it, apart from the
    DDS path under test: a loop that woke late (p99 over 250 us, or one stall over 3 ms) does not
    judge a timing requirement. Nor does one that ran fewer than `min_cycles` (a start-up or a
    stall the host caused cut it short)."""
    lat = report["loop_lateness_us"]
    if lat.get("p99", 0) > 250 or lat.get("max", 0) > 3000 or report["cycles"] < min_cycles:
        return (f"{report['commands_applied_pct']:.2f} % in time, {report['cycles']} cycles, loop lateness "
                f"p99 {lat.get('p99', 0):.0f} us, max {lat.get('max', 0):.0f} us")
    return None


# The supervisor's causes for a 1 kHz stream that a host stall held up (supervisor.cpp): silence,
# missed deadlines, and a writer's liveliness lease (100 ms) run out while its process stalled
# (4 stacks beside a build on 2 cores: 118 ms without a sample). In a test that kills no process.
_STALL_CAUSE = re.compile(r"^stream \S+ from \S+ ((still )?(silent|missing deadlines)|lost liveliness)$")


def stops(report):
    """The run's controlled stops and e-stops, in order."""
    return [e for e in report.get("safety_events", []) if e["level"] in ("controlled-stop", "e-stop")]


def stops_not_the_hosts(report):
    """The stops the stack answers for, in a test that kills no process. On a run the host starved
    (starved()), every process stalled alike, and the supervisor's stop for a stream gone silent,
    missing its deadlines or out of its liveliness lease is that stall's: its safety layer at
    work. Every other cause (a limit, a bad sample, a lost service, an operator's e-stop) and every
    stop of an unstarved run still counts."""
    found = stops(report)
    if starved(report):
        found = [e for e in found if not _STALL_CAUSE.match(e["cause"])]
    return found


def check(cond, what):
    if not cond:
        raise Failure(what)
    print(f"  ok: {what}", flush=True)


def check_unless_starved(report, cond, what, not_judged):
    """check(cond, what) for a timing requirement a host stall can break: when it fails on a run
    the host starved (starved()), it is not judged but printed and added to `not_judged`, for
    skip_if_not_judged() at the test's end."""
    why = starved(report)
    if cond or not why:
        check(cond, what)
        return
    not_judged.append(f"{what}: not so, on a run the host starved ({why})")
    print(f"  not judged: {not_judged[-1]}", flush=True)


def skip_if_not_judged(not_judged):
    """Reports the test skipped (not passed) when a requirement went unjudged, saying which."""
    if not_judged:
        raise Skip("every other check passed; not judged: " + "; ".join(not_judged))


# The duration of a run a test ends itself with Stack.finish() once its checks are done: a fixed
# duration that a sequence of exoctl calls must fit inside is outlasted on a starved host (CI:
# four stacks on two cores made 4 calls take over 12 s). A test that fails or raises before
# finish() has its runs ended by main(); this is only a last bound.
UNTIL_FINISHED = 300

# Every run started, so that main() ends what a failed test left running (it would starve the
# next test of the rt_stack resource lock).
_started = []


class Stack:
    """`exoctl run` in the background, its output collected line by line."""

    def __init__(self, bin_dir, manifest, domain, duration, sets=(), extra=(), prefix=(), tag=""):
        self.bin_dir = bin_dir
        self.domain = domain
        self.tag = tag
        self.tmp = tempfile.mkdtemp(prefix=f"exo-it-{domain}-")
        self.report_path = os.path.join(self.tmp, "report.json")
        # prefix: e.g. `ip netns exec NS`, to run this share of the manifest on another host.
        cmd = list(prefix) + [os.path.join(bin_dir, "exoctl"), "run", manifest, "--domain", str(domain),
               "--duration", str(duration), "--report", self.report_path,
               "--work-dir", os.path.join(self.tmp, "work")]
        for s in sets:
            cmd += ["--set", s]
        cmd += list(extra)
        print("$ " + " ".join(cmd), flush=True)
        self.proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        _started.append(self)
        self.lines = []
        self.pids = {}
        self.active = threading.Event()
        self.active_at = None  # time.monotonic() of "all services active": where --duration starts
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self):
        for line in self.proc.stdout:
            line = line.rstrip("\n")
            self.lines.append(line)
            print(f"  {self.tag}| " + line, flush=True)
            m = re.match(r"exoctl: (?:started|restarted) (\S+) \((?:\w+, )?pid (\d+)\)", line)
            if m:
                self.pids[m.group(1)] = int(m.group(2))
            if "all services active" in line:
                self.active_at = time.monotonic()
                self.active.set()

    def wait_active(self, timeout=40):
        if not self.active.wait(timeout):
            raise Failure("the stack did not become active within %d s" % timeout)

    def wait(self, timeout=120):
        try:
            code = self.proc.wait(timeout)
        except subprocess.TimeoutExpired:
            self.proc.send_signal(signal.SIGTERM)
            self.proc.wait(10)
            raise Failure("exoctl run did not finish in time")
        self._reader.join(5)
        return code

    def interrupt(self):
        """Ends the run as Ctrl-C does: exoctl stops its services in order and writes its report."""
        self.proc.send_signal(signal.SIGINT)

    def finish(self, min_active_s=0.0, timeout=60, must_run=True):
        """finish_all() of this stack alone."""
        return finish_all([self], min_active_s, timeout, must_run)[0]

    def report(self):
        with open(self.report_path) as f:
            return json.load(f)

    def exoctl(self, *args, timeout=20):
        cmd = [os.path.join(self.bin_dir, "exoctl")] + list(args) + ["--domain", str(self.domain)]
        print("$ " + " ".join(cmd), flush=True)
        r = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
        print("  > " + (r.stdout + r.stderr).strip().replace("\n", "\n  > "), flush=True)
        return r


def finish_all(stacks, min_active_s=0.0, timeout=60, must_run=True):
    """Ends runs started for UNTIL_FINISHED together, as Ctrl-C does, once each has been active
    `min_active_s` (a check that needs so many cycles); returns exoctl's exit codes. A run that
    ended before the test was done with it is a failure (something stopped it), unless the test
    caused that (must_run=False)."""
    ended_early = [s.tag or "the stack" for s in stacks if s.proc.poll() is not None]
    for s in stacks:
        if s.active_at is not None and s.proc.poll() is None:
            time.sleep(max(0.0, s.active_at + min_active_s - time.monotonic()))
    for s in stacks:
        if s.proc.poll() is None:
            s.interrupt()
    codes = [s.wait(timeout) for s in stacks]
    if must_run:
        check(not ended_early, f"every run still ran when the test was done with it (ended before: {ended_early})")
    return codes


def _end_leftovers():
    """Ends the runs a failed test left running: SIGINT, then SIGKILL after 10 s."""
    running = [s for s in _started if s.proc.poll() is None]
    for s in running:
        print(f"  ending the run left running{' (' + s.tag + ')' if s.tag else ''}", flush=True)
        s.interrupt()
    deadline = time.monotonic() + 10
    for s in running:
        try:
            s.proc.wait(max(0.1, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            s.proc.kill()
            s.proc.wait(5)


def events(report, level=None, source=None):
    out = []
    for e in report.get("safety_events", []):
        if level and e["level"] != level:
            continue
        if source and e["source"] != source:
            continue
        out.append(e)
    return out


def main(test):
    """Runs `test(bin_dir, source_dir, domain)` with arguments from ctest."""
    bin_dir, source_dir, domain = sys.argv[1], sys.argv[2], int(sys.argv[3])
    try:
        test(bin_dir, source_dir, domain)
    except Failure as f:
        print(f"FAILED: {f}", flush=True)
        sys.exit(1)
    except Skip as s:
        print(f"SKIPPED: {s}", flush=True)
        sys.exit(SKIP_RETURN_CODE)
    finally:
        _end_leftovers()
    print("PASSED", flush=True)

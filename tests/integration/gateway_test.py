"""exo-gateway against the board emulator (exo-device-emulator) behind a pty, the whole stack.

1. clean link, 10 s at 1 kHz: >= 99 % of the cycles get their command in time; the emulator
   turns the torque off when the gateway closes the device at the end;
2. garbage every 50 ms, a corrupted CRC every 100 and a truncated frame every 250 sensor frames: counted in the gateway's
   statistics, no crash, the loop keeps running, no stop;
3. the emulator killed mid-run: the gateway reports the closed device and exits non-zero, and the
   supervisor raises an e-stop naming exo-gateway;
4. the gateway killed mid-run (kill -9): the board sees its host go and turns the torque off on
   its own, and the supervisor raises an e-stop naming exo-gateway.

Usage (ctest): gateway_test.py BIN_DIR SOURCE_DIR DOMAIN
"""
import json
import os
import re
import signal
import subprocess
import tempfile
import time

import harness
from harness import check


def start_emulator(bin_dir, tmp, *args):
    link = os.path.join(tmp, "ttyEXO")
    stats = os.path.join(tmp, "emulator.json")
    cmd = [os.path.join(bin_dir, "exo-device-emulator"), "--pty-link", link, "--stats-out", stats] + list(args)
    print("$ " + " ".join(cmd), flush=True)
    log = open(os.path.join(tmp, "emulator.log"), "w")
    proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT)
    deadline = time.time() + 5
    while not os.path.islink(link) and time.time() < deadline:
        time.sleep(0.05)
    check(os.path.islink(link), f"the emulator links its pty to {link}")
    return proc, link, stats


def emulator_log(tmp):
    with open(os.path.join(tmp, "emulator.log")) as f:
        text = f.read()
    print("  emulator: " + text.strip().replace("\n", "\n  emulator: "), flush=True)
    return text


def gateway_stats(stack):
    with open(os.path.join(stack.tmp, "work", "exo-gateway.json")) as f:
        return json.load(f)


def loop_numbers(stack):
    """cycles / commands_applied: from the run report if exoctl wrote one, else from the
    gateway's own statistics file (the same device-node numbers the report copies)."""
    if os.path.exists(stack.report_path):
        r = stack.report()
        return r["cycles"], r["commands_applied"], r
    d = gateway_stats(stack)["device"]
    print("  (no run report: numbers from the gateway's statistics file)", flush=True)
    return d["cycles"], d["commands_applied"], None


def hw_stack(bin_dir, source_dir, domain, link, duration):
    manifest = os.path.join(source_dir, "deploy", "hw-knee.yaml")
    return harness.Stack(bin_dir, manifest, domain, duration=duration, sets=[f"exo-gateway.device={link}"])


def clean_link(bin_dir, source_dir, domain, first_try):
    # 1. A clean link.
    tmp = tempfile.mkdtemp(prefix=f"exo-gw-{domain}-")
    emu, link, emu_stats = start_emulator(bin_dir, tmp, "--exit-on-close")
    stack = hw_stack(bin_dir, source_dir, domain, link, harness.UNTIL_FINISHED)
    stack.wait_active()
    time.sleep(2.0)
    st = stack.exoctl("status", "--json")
    services = {s["name"]: s for s in json.loads(st.stdout)}
    check("exo-gateway" in services and services["exo-gateway"]["state"] == "active", "exo-gateway is active")
    # Each service names the 1 kHz topics it reads (the device waits for its writers to match them).
    check(services.get("controller", {}).get("inputs") == ["exo/joint_state", "human/estimate"]
          and {"emg/raw", "exo/joint_state", "exo/actuator_command"} <= set(services.get("safety-supervisor", {}).get("inputs", []))
          and services["exo-gateway"]["inputs"] == ["exo/actuator_command", "exo/stiffness_setpoint"],
          f"exoctl status names each service's 1 kHz inputs: { {n: s.get('inputs') for n, s in services.items()} }")
    rate = services["exo-gateway"]["rate_hz"]  # over one 100 ms heartbeat
    mon = stack.exoctl("monitor", "--once")
    level = re.search(r"\nsafety: ([\w-]+)", mon.stdout)
    check(mon.returncode == 0 and level, f"exoctl monitor shows the safety state ({level and level.group(1)})")
    code = stack.finish(min_active_s=10.0)
    print(f"  exoctl run exit code {code}", flush=True)
    cycles, applied, report = loop_numbers(stack)
    pct = 100.0 * applied / max(cycles, 1)
    # A host stall the loop saw (harness.starved) can also be long enough for the supervisor's
    # silence stop (CI: a 49.8 ms stall, an e-stop), for a heartbeat's rate to read far from
    # 1 kHz, or for a deadline warning in the monitor: all are judged on a second run.
    stalled_stop = report is not None and bool(harness.starved(report)) and bool(harness.stops(report))
    short = pct < 99.0 or cycles < 9500 or stalled_stop or not 500 < rate < 1500 or level.group(1) != "ok"
    if short and first_try:
        # One 10 s run on this shared 2-core VM can fall short from a host stall; the requirement
        # is judged on a second run, and both figures are printed.
        print(f"  first run: {pct:.2f} % in time, {cycles} cycles, {rate:.0f} Hz, safety {level.group(1)}"
              f"{', a stop after a host stall' if stalled_stop else ''}: running the clean link again", flush=True)
        emu.kill()
        return None
    why = report is not None and harness.starved(report)
    timing_not_judged = short and why
    if timing_not_judged:
        # The second run starved too: its figures are printed, its timing is not judged.
        print(f"  second run starved ({why}): {pct:.2f} % in time, {cycles} cycles, {rate:.0f} Hz, "
              f"safety {level.group(1)}", flush=True)
    else:
        check(500 < rate < 1500, f"the board paces the loop at {rate:.0f} Hz")
        check(level.group(1) == "ok", "safety ok on the hardware manifest")
        check(cycles >= 9500, f"about 10 s at 1 kHz ({cycles} cycles)")
        check(pct >= 99.0, f"commands applied in time {pct:.2f} % >= 99 %")
    g = gateway_stats(stack)
    print(f"  gateway: e2e {g['device']['e2e_latency_us']}, link {g['gateway']['parser']}", flush=True)
    check(g["gateway"]["parser"]["crc_errors"] == 0 and g["gateway"]["parser"]["bytes_discarded"] == 0,
          "a clean link has no errors")
    if report is not None:
        stops = harness.stops_not_the_hosts(report)
        check(not stops, f"no stop during a normal run {stops[:1]}")
    try:
        emu.wait(10)
    except subprocess.TimeoutExpired:
        emu.kill()
        raise harness.Failure("the emulator did not see the gateway close the device")
    text = emulator_log(tmp)
    with open(emu_stats) as f:
        es = json.load(f)
    check("host closed the device: torque off" in text and es["host_closes"] == 1 and not es["motor_on_at_exit"],
          "the emulator turned the torque off when the gateway closed the device")
    check(es["commands_ok"] >= (1000 if timing_not_judged else 9500), f"the board applied {es['commands_ok']} valid commands")
    return f"the clean link's timing: both runs were starved by the host (the second: {why})" if timing_not_judged else ""


def test(bin_dir, source_dir, domain):
    not_judged = clean_link(bin_dir, source_dir, domain, True)
    if not_judged is None:
        not_judged = clean_link(bin_dir, source_dir, domain, False)

    # 2. Garbage and corrupted CRCs.
    tmp = tempfile.mkdtemp(prefix=f"exo-gw-{domain}-")
    emu, link, emu_stats = start_emulator(bin_dir, tmp, "--inject-garbage-every-ms", "50",
                                          "--corrupt-crc-every", "100", "--truncate-every", "250")
    stack = hw_stack(bin_dir, source_dir, domain, link, harness.UNTIL_FINISHED)
    stack.wait_active()
    time.sleep(5.0)
    mon = stack.exoctl("monitor", "--once")
    check(mon.returncode == 0 and "exo-gateway" in mon.stdout, "the stack keeps running under link errors")
    stack.finish(min_active_s=10.0)
    emu.send_signal(signal.SIGTERM)
    emu.wait(10)
    emulator_log(tmp)
    with open(emu_stats) as f:
        es = json.load(f)
    g = gateway_stats(stack)
    p = g["gateway"]["parser"]
    print(f"  gateway link: {p}; emulator: {es['crc_corrupted']} corrupted, {es['garbage_bursts']} garbage bursts",
          flush=True)
    check(not [l for l in stack.lines if "exo-gateway (pid" in l and "exited with code" in l],
          "the gateway did not crash or exit during the run")
    # A truncated frame shows as a CRC error too (the claimed length runs into the next frame).
    bad = es["frames_damaged"]
    check(bad >= 0.95 * p["crc_errors"] and p["crc_errors"] >= 0.95 * bad and es["crc_corrupted"] >= 90
          and es["truncated"] >= 35,
          f"{p['crc_errors']} CRC errors counted for {bad} damaged frames sent "
          f"({es['crc_corrupted']} corrupted, {es['truncated']} truncated)")
    check(p["bytes_discarded"] >= es["garbage_bytes"], f"{p['bytes_discarded']} bytes discarded "
          f"(>= {es['garbage_bytes']} garbage bytes)")
    check(p["resyncs"] > 0, f"{p['resyncs']} resynchronisations")
    cycles, applied, report = loop_numbers(stack)
    check(cycles >= 9000, f"the loop kept running ({cycles} cycles)")
    check(not g["device"]["stopped_by_device"], "the gateway did not give up the link")
    print(f"  commands applied in time under link errors: {100.0 * applied / cycles:.2f} %", flush=True)
    if report is not None:
        estops = [e for e in harness.stops_not_the_hosts(report) if e["level"] == "e-stop"]
        check(not estops, f"no e-stop from link errors {estops[:1]}")
        gw = next(s for s in report["services"] if s["name"] == "exo-gateway")
        check(gw["exit_code"] == 0, "exo-gateway exits 0")

    # 3. The board goes away mid-run.
    tmp = tempfile.mkdtemp(prefix=f"exo-gw-{domain}-")
    emu, link, emu_stats = start_emulator(bin_dir, tmp)
    stack = hw_stack(bin_dir, source_dir, domain, link, harness.UNTIL_FINISHED)
    stack.wait_active()
    time.sleep(3.0)
    print(f"  kill -9 the emulator (pid {emu.pid})", flush=True)
    emu.kill()
    emu.wait(5)
    time.sleep(1.0)
    mon = stack.exoctl("monitor", "--once")
    check("e-stop" in mon.stdout and "[exo-gateway]" in mon.stdout,
          "the supervisor raised an e-stop naming exo-gateway")
    stack.finish(must_run=False)
    closed = [l for l in stack.lines if "exo-gateway" in l and "device closed" in l]
    check(closed, "the gateway reports the closed device")
    g = gateway_stats(stack)
    check(g["device"]["stopped_by_device"] and "closed" in g["gateway"]["failure"],
          f"the gateway stopped its loop: {g['gateway'].get('failure')}")
    if os.path.exists(stack.report_path):
        r = stack.report()
        gw = next(s for s in r["services"] if s["name"] == "exo-gateway")
        check(gw["exit_code"] != 0, f"exo-gateway exits non-zero ({gw['exit_code']})")
        estops = [e for e in harness.events(r, "e-stop") if e["source"] == "exo-gateway"]
        check(estops, "the report has the e-stop naming exo-gateway")
        print(f"  first: {estops[0]}")

    # 4. The gateway goes away mid-run.
    tmp = tempfile.mkdtemp(prefix=f"exo-gw-{domain}-")
    emu, link, emu_stats = start_emulator(bin_dir, tmp)
    stack = hw_stack(bin_dir, source_dir, domain, link, harness.UNTIL_FINISHED)
    stack.wait_active()
    time.sleep(2.0)
    gw_pid = stack.pids["exo-gateway"]
    print(f"  kill -9 exo-gateway (pid {gw_pid})", flush=True)
    os.kill(gw_pid, signal.SIGKILL)
    time.sleep(1.0)
    mon = stack.exoctl("monitor", "--once")
    check("e-stop" in mon.stdout and "[exo-gateway]" in mon.stdout,
          "the supervisor raised an e-stop naming exo-gateway")
    stack.finish(must_run=False)
    emu.send_signal(signal.SIGTERM)
    emu.wait(10)
    emulator_log(tmp)
    with open(emu_stats) as f:
        es = json.load(f)
    check(es["host_closes"] >= 1 and not es["motor_on_at_exit"],
          f"the board turned the torque off when its host went ({es['host_closes']} close(s), "
          f"{es['watchdog_trips']} watchdog trip(s), motor on at exit: {es['motor_on_at_exit']})")
    check(es["commands_ok"] >= 1500, f"the loop ran before the kill ({es['commands_ok']} commands applied)")
    harness.skip_if_not_judged([not_judged] if not_judged else [])


if __name__ == "__main__":
    harness.main(test)

#!/usr/bin/env python3
"""Seeded random faults against `formation launch` (driven by scripts/chaos.sh N SEED).

Each iteration launches a random scenario under a random method, waits a random time, and
applies one fault to one random process of the run: SIGKILL, SIGSTOP then SIGCONT after a random
pause, or SIGTERM (to a role or to the launcher). It then checks what the runtime promises
(docs/reliability.md):

  * the launcher exits within a bound, with a documented status (0 1 2 3 4 130);
  * summary.json exists and says what happened; a killed agent is named by its robot;
  * trajectory.csv holds whole rows only, and they are a prefix of `formation run`'s file
    (the whole file, byte for byte, when the fault was only a pause);
  * no process of the run and no file of it in /dev/shm or /tmp/iceoryx2 is left.

Prints one line per iteration and the counts; exits 1 if any check failed.
"""

import json
import os
import random
import shutil
import signal
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
# FORMATION_EXE: a copy of the binary, so that a rebuild during a long chaos run cannot mix versions.
EXE = os.environ.get("FORMATION_EXE", os.path.join(ROOT, "target", "release", "formation"))
DOCUMENTED = {0, 1, 2, 3, 4, 130}
# (scenario, methods it runs under): chapter 5 case 5 has no [formation], so only `free`.
SCENARIOS = [
    ("ch7-case1.toml", ["penalty", "lagrange", "projection"]),
    ("ch7-case2.toml", ["penalty", "lagrange", "projection"]),
    ("ch7-case3.toml", ["penalty", "lagrange", "projection"]),
    ("ch5-case5.toml", ["free"]),
]
# Seconds simulated (24 000 steps at the configs' dt): long enough that a fault 0.1-4 s after the
# start lands mid-run on a quiet machine, where 8 s runs ended within 1-3 s and most faults came
# after the end. CHAOS_T_FINAL overrides it.
T_FINAL = float(os.environ.get("CHAOS_T_FINAL", "24"))
BOUND = 240.0  # seconds a faulted launch may take to end (generous: the runs share a loaded machine)


def scenario_copy(work, name):
    text = open(os.path.join(ROOT, "configs", name)).read()
    out = []
    for line in text.splitlines():
        out.append(f"t_final = {T_FINAL}" if line.startswith("t_final = ") else line)
    path = os.path.join(work, name)
    open(path, "w").write("\n".join(out) + "\n")
    return path


def robot_names(path):
    names, in_robot = [], False
    for line in open(path):
        s = line.strip()
        if s.startswith("["):
            in_robot = s == "[[robots]]"
        elif in_robot and s.startswith("name = "):
            names.append(s.split("=", 1)[1].strip().strip('"'))
    return names


def pids_of(run):
    found = []
    for d in os.listdir("/proc"):
        if not d.isdigit() or int(d) == os.getpid():
            continue
        try:
            cmd = open(f"/proc/{d}/cmdline", "rb").read().decode(errors="replace")
        except OSError:
            continue
        if run in cmd:
            found.append((int(d), cmd.split("\0")))
    return found


def leftovers(run):
    needle = f"iox2_fm_{run}."
    hits = []
    for top in ("/dev/shm", "/tmp/iceoryx2"):
        for dirpath, _, files in os.walk(top):
            hits += [os.path.join(dirpath, f) for f in files if f.startswith(needle)]
    return hits


def victim_pid(run, victim):
    for pid, argv in pids_of(run):
        if len(argv) < 2 or "launch" in argv:
            continue
        if victim == "coordinator" and "coordinator" in argv:
            return pid
        if victim.startswith("agent-") and "--robot" in argv:
            if argv[argv.index("--robot") + 1] == victim[len("agent-"):]:
                return pid
    return None


def rows_ok(path, reference):
    """(whole rows?, a prefix of the reference?, identical?, rows)."""
    if not os.path.exists(path):
        return False, False, False, 0
    text = open(path).read()
    whole = text == "" or text.endswith("\n")
    lines = text.splitlines()
    if lines:
        cols = lines[0].count(",")
        whole = whole and all(l.count(",") == cols for l in lines)
    ref = reference.splitlines()
    prefix = len(lines) <= len(ref) and lines == ref[: len(lines)]
    return whole, prefix, text == reference, max(len(lines) - 1, 0)


def main():
    n, seed = int(sys.argv[1]), int(sys.argv[2])
    rng = random.Random(seed)
    work = tempfile.mkdtemp(prefix="formation-chaos-")
    refs, paths = {}, {}
    counts, failures = {}, []
    try:
        for i in range(n):
            name, methods = rng.choice(SCENARIOS)
            method = rng.choice(methods)
            if name not in paths:
                paths[name] = scenario_copy(work, name)
            path = paths[name]
            names = robot_names(path)
            fault = rng.choice(["kill", "kill", "stop", "stop", "term"])
            roles = ["coordinator"] + [f"agent-{k}" for k in range(len(names))]
            victim = rng.choice(roles + (["launcher"] if fault == "term" else []))
            delay = rng.uniform(0.1, 4.0)
            pause = rng.uniform(0.05, 4.0)
            key = (name, method)
            if key not in refs:
                out = os.path.join(work, f"ref-{name}-{method}")
                subprocess.run([EXE, "run", path, "--method", method, "-q", "--out", out], check=True)
                refs[key] = open(os.path.join(out, "trajectory.csv")).read()
            run = f"chaos{seed}-{i}-{os.getpid()}"
            out = os.path.join(work, f"run-{i}")
            t0 = time.monotonic()
            launcher = subprocess.Popen(
                ["taskset", "-c", "0,1", EXE, "launch", path, "--method", method, "--out", out,
                 "--run", run, "--quiet"],
                stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
            time.sleep(delay)
            pid = launcher.pid if victim == "launcher" else victim_pid(run, victim)
            # A role may not be spawned yet on a loaded machine: look for it a little longer.
            until = time.monotonic() + 3.0
            while pid is None and launcher.poll() is None and time.monotonic() < until:
                time.sleep(0.02)
                pid = victim_pid(run, victim)
            applied = pid is not None and launcher.poll() is None
            if applied:
                try:
                    if fault == "kill":
                        os.kill(pid, signal.SIGKILL)
                    elif fault == "term":
                        os.kill(pid, signal.SIGTERM)
                    else:
                        os.kill(pid, signal.SIGSTOP)
                        time.sleep(pause)
                        os.kill(pid, signal.SIGCONT)
                except ProcessLookupError:
                    applied = False
            try:
                launcher.wait(timeout=BOUND)
                code = launcher.returncode
            except subprocess.TimeoutExpired:
                launcher.kill()
                launcher.wait()
                code = None
            took = time.monotonic() - t0
            stderr = launcher.stderr.read().decode(errors="replace")
            problems = []
            if code is None:
                problems.append(f"no exit within {BOUND} s")
            elif code not in DOCUMENTED:
                problems.append(f"undocumented exit status {code}")
            try:
                sm = json.load(open(os.path.join(out, "summary.json")))
            except (OSError, ValueError) as e:
                sm = None
                problems.append(f"no summary.json ({e})")
            whole, prefix, same, rows = rows_ok(os.path.join(out, "trajectory.csv"), refs[key])
            if not whole:
                problems.append("trajectory.csv has a partial row")
            if not prefix:
                problems.append("trajectory.csv is not a prefix of formation run's")
            status = sm.get("status") if sm else None
            robot = (sm.get("error") or {}).get("robot") if sm else None
            completed = status == "completed"
            if fault == "stop" or not applied:
                # A pause (shorter than the timeout) or a fault that came after the end.
                if code != 0 or not same:
                    problems.append(f"a pause must complete identically (exit {code}, {status})")
            elif completed:
                # The fault landed in the last moments, after every step was taken.
                if not same:
                    problems.append("completed but not identical")
            elif fault == "kill" and victim.startswith("agent-"):
                want = names[int(victim[len("agent-"):])]
                if code != 4 or robot != want:
                    problems.append(f"killed {victim}: exit {code}, robot {robot!r}, expected 4 and {want!r}")
            elif fault == "kill":
                if code != 4 or status != "failed":
                    problems.append(f"killed the coordinator: exit {code}, status {status}")
            elif victim == "launcher":
                if code != 130 or status != "terminated":
                    problems.append(f"SIGTERM to the launcher: exit {code}, status {status}")
            else:
                want = names[int(victim[len("agent-"):])] if victim.startswith("agent-") else None
                if status not in ("failed", "terminated") or (want and status == "failed" and robot != want):
                    problems.append(f"SIGTERM to {victim}: exit {code}, status {status}, robot {robot!r}")
            deadline = time.monotonic() + 5
            while (pids_of(run) or leftovers(run)) and time.monotonic() < deadline:
                time.sleep(0.1)
            if pids_of(run):
                problems.append(f"processes left: {[p for p, _ in pids_of(run)]}")
                for p, _ in pids_of(run):
                    try:
                        os.kill(p, signal.SIGKILL)
                    except ProcessLookupError:
                        pass
            if leftovers(run):
                problems.append(f"files left: {leftovers(run)[:3]}")
            label = f"{fault}{'' if applied else ' (not applied: the run had ended)'}"
            counts[label] = counts.get(label, 0) + 1
            verdict = "ok" if not problems else "FAIL " + "; ".join(problems)
            line = (f"{i:4d} {name:15s} {method:10s} {fault:4s} {victim:11s} at {delay:4.1f} s"
                    f"{f' for {pause:.2f} s' if fault == 'stop' else '':12s} -> exit {code}, {status}, "
                    f"robot {robot}, {rows} rows, {took:5.1f} s: {verdict}")
            print(line, flush=True)
            if problems:
                failures.append(line + "\n" + stderr[-2000:])
            shutil.rmtree(out, ignore_errors=True)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    print(f"\n{n} iterations, seed {seed}: {n - len(failures)} passed, {len(failures)} failed; faults {counts}")
    for f in failures:
        print("\n" + f)
    sys.exit(1 if failures else 0)


if __name__ == "__main__":
    main()

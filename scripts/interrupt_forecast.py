"""Interrupt ``memforecast forecast`` at random times and check what ``--out`` holds afterwards.

    python scripts/interrupt_forecast.py [--runs 20] [--universes 300] [--seed 0] [--signal INT|TERM]

First a complete forecast (seed 1) is written into a temporary ``--out`` (twice; the second is timed); then each run
starts a forecast with another seed (2) into the same directory and sends it SIGINT (or SIGTERM)
at a random time between 0.5 s and the measured duration. After each one the script checks:

* ``--out`` holds either the earlier run or the new one, complete: every file ``forecast.json``
  lists exists with its SHA-256, no file is unlisted, the seed is one of the two;
* the command exited with status 130 and one line on stderr (or 0 if it finished first);
* no process of the command (its process group) survives it by more than 1 s (the longest
  survival is printed);
* nothing is left beside ``--out`` (staging or old directories).

It prints one line per run and the count of consistent outcomes. ``tests/test_interrupt.py``
uses :func:`check_out` and :func:`interrupt_once`.
"""

from __future__ import annotations

import argparse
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
sys.path.insert(0, os.path.join(ROOT, "src"))
from memforecast.runtime.provenance import file_checksum  # noqa: E402  (SHA-256, as forecast.json has it)


def forecast_command(out, seed, universes, extra=()):
    return [sys.executable, "-m", "memforecast", "forecast", "--out", out, "--seed", str(seed),
            "--universes", str(universes), "--no-progress", *extra]


def environment():
    env = dict(os.environ)
    env["PYTHONPATH"] = os.path.join(ROOT, "src") + os.pathsep + env.get("PYTHONPATH", "")
    return env


def check_out(out):
    """``(seed, problems)`` of a forecast directory: its seed per forecast.json and what is inconsistent."""
    problems = []
    record_path = os.path.join(out, "forecast.json")
    if not os.path.isfile(record_path):
        return None, [f"{out}: no forecast.json" + (f" (holds {sorted(os.listdir(out))})" if os.path.isdir(out) else "")]
    with open(record_path) as handle:
        record = json.load(handle)
    listed = record["outputs"]
    present = set(os.listdir(out)) - {"forecast.json"}
    for name, checksum in listed.items():
        if name not in present:
            problems.append(f"{name} listed but missing")
        elif file_checksum(os.path.join(out, name)) != checksum:
            problems.append(f"{name}: SHA-256 differs from forecast.json")
    problems += [f"{name} not listed in forecast.json" for name in sorted(present - set(listed))]
    figures = [n for n in listed if n.endswith((".png", ".pdf"))]
    if not figures:
        problems.append("forecast.json lists no figure")
    return record["options"]["seed"], problems


def leftovers(out):
    """Entries beside ``out`` that a run leaves only when something went wrong (staging, old)."""
    parent, name = os.path.split(os.path.abspath(out))
    return [n for n in os.listdir(parent) if n.startswith(f".{name}.")]


def group_processes(pgid):
    """Pids of the live (not zombie) processes of process group ``pgid``, from /proc."""
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/stat") as handle:
                fields = handle.read().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[2]) == pgid and fields[0] != "Z":
            yield int(entry)


def _group_alive(pgid):
    try:
        os.killpg(pgid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return any(True for _ in group_processes(pgid))


def interrupt_once(out, delay, seed=2, universes=300, sig=signal.SIGINT, extra=(), command=None, before=None):
    """Start a forecast into ``out``, send ``sig`` after ``delay`` s; return its outcome as a dict
    (``status``, ``stderr``, ``survived`` seconds of its last process after it exited, ``sent``: whether
    it was still running to receive the signal, ``seen``: what ``before()`` returned).

    ``command`` replaces the forecast's command line (a grid build, ``tests/test_faults.py``);
    ``before()``, if given, is called just before the signal is sent (what the run had done by then)."""
    process = subprocess.Popen(command or forecast_command(out, seed, universes, extra), env=environment(),
                               stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, start_new_session=True, text=True)
    sent, seen = False, None
    try:
        process.wait(timeout=delay)
    except subprocess.TimeoutExpired:
        seen = before() if before is not None else None
        os.kill(process.pid, sig)
        sent = True
    stderr = process.communicate(timeout=120)[1]
    ended = time.perf_counter()
    survived = 0.0
    while _group_alive(process.pid):  # its own session: every child is in this group
        survived = time.perf_counter() - ended
        if survived > 10:
            os.killpg(process.pid, signal.SIGKILL)
            break
        time.sleep(0.02)
    return {"status": process.returncode, "stderr": stderr, "survived": survived, "sent": sent, "seen": seen}


def judge(out, outcome, seeds):
    """Problems of one interrupted run: the directory, the status and message, survivors, leftovers."""
    seed, problems = check_out(out)
    if seed not in seeds:
        problems.append(f"seed {seed} is neither run's")
    lines = [line for line in outcome["stderr"].splitlines() if line.strip()]
    if outcome["status"] == 130:
        if len(lines) != 1 or "interrupted; --out" not in lines[0]:
            problems.append(f"stderr is not one interruption line: {lines!r}")
    elif outcome["status"] != 0:
        problems.append(f"status {outcome['status']}: {lines[-3:]!r}")
    if outcome["survived"] > 1.0:
        problems.append(f"a process survived the command by {outcome['survived']:.2f} s")
    problems += [f"left beside --out: {n}" for n in leftovers(out)]
    return seed, problems


def _group_memory(pgid):
    """Proportional set size of every live process of a group [bytes] (a shared page split among its users)."""
    total = 0
    for pid in group_processes(pgid):
        try:
            with open(f"/proc/{pid}/smaps_rollup") as handle:
                total += next(int(line.split()[1]) * 1024 for line in handle if line.startswith("Pss:"))
        except (OSError, StopIteration):
            continue
    return total


def measure(universes_list=(1000, 5000, 20000), years=4):
    """Wall time and peak memory of the default forecast at several ``--universes``, and the costs per
    event draw and per universe they give (beside what :func:`memforecast.population.estimate.forecast_cost` gives)."""
    import numpy as np

    from memforecast.population.catalogs import load_models

    models = load_models()
    per_universe_draws = sum(years * m.n_read / m.n_files for m in models)
    rows = []
    work = tempfile.mkdtemp(prefix="measure_forecast_")
    try:
        for universes in universes_list:
            out = os.path.join(work, f"u{universes}")
            start = time.perf_counter()
            process = subprocess.Popen(forecast_command(out, 0, universes, ("--years", str(years))), env=environment(),
                                       stdout=subprocess.DEVNULL, start_new_session=True)
            peak = 0
            while process.poll() is None:
                peak = max(peak, _group_memory(process.pid))
                time.sleep(0.05)
            seconds = time.perf_counter() - start
            rows.append((universes, universes * per_universe_draws, seconds, peak))
            print(f"--universes {universes:6d}: {universes * per_universe_draws:.3g} draws, {seconds:5.1f} s, "
                  f"peak {peak / 1e6:6.0f} MB (all processes)")
    finally:
        shutil.rmtree(work, ignore_errors=True)
    u, draws, seconds, peak = (np.array(c, dtype=float) for c in zip(*rows))
    time_fit = np.polyfit(draws, seconds, 1)
    memory_fit = np.polyfit(u, peak, 1)
    print(f"time {time_fit[1]:.2f} s + {time_fit[0] * 1e9:.1f} ns per draw (whole command, all cores); "
          f"memory {memory_fit[1] / 1e6:.0f} MB + {memory_fit[0]:.0f} bytes per universe "
          f"({memory_fit[0] / (per_universe_draws / len(models)):.1f} per draw of one model)")
    return rows


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=20)
    parser.add_argument("--universes", type=int, default=300)
    parser.add_argument("--seed", type=int, default=0, help="seed of the random interruption times")
    parser.add_argument("--signal", choices=("INT", "TERM"), default="INT")
    parser.add_argument("--measure", action="store_true",
                        help="instead: time and memory of forecasts at several --universes (the size estimate's costs)")
    args = parser.parse_args(argv)
    if args.measure:
        measure()
        return 0
    sig = getattr(signal, f"SIG{args.signal}")
    rng = random.Random(args.seed)
    work = tempfile.mkdtemp(prefix="interrupt_forecast_")
    out = os.path.join(work, "results")
    try:
        for _ in range(2):  # the second one, with warm caches, is timed
            start = time.perf_counter()
            subprocess.run(forecast_command(out, 1, args.universes), env=environment(), check=True,
                           stdout=subprocess.DEVNULL)
            duration = time.perf_counter() - start
        print(f"complete run: {duration:.1f} s; interrupting at random times in [0.5, {duration:.1f}] s")
        good, longest, signalled = 0, 0.0, 0
        for i in range(args.runs):
            delay = rng.uniform(0.5, duration)
            outcome = interrupt_once(out, delay, 2, args.universes, sig)
            seed, problems = judge(out, outcome, (1, 2))
            longest = max(longest, outcome["survived"])
            signalled += outcome["sent"]
            good += not problems
            held = {1: "earlier run", 2: "new run"}.get(seed, "?")
            when = "signalled" if outcome["sent"] else "had ended"
            print(f"{i + 1:2d}  t = {delay:5.2f} s  {when:9s}  status {outcome['status']:3d}  --out holds the {held}  "
                  f"last process gone {outcome['survived']:.2f} s after exit  "
                  + ("consistent" if not problems else "PROBLEMS: " + "; ".join(problems)))
            if seed == 2:  # start each run from the earlier one again
                subprocess.run(forecast_command(out, 1, args.universes), env=environment(), check=True,
                               stdout=subprocess.DEVNULL)
        print(f"{good} of {args.runs} runs ({signalled} signalled while running) left a consistent --out; the longest "
              f"any process outlived the command: {longest:.2f} s")
        return 0 if good == args.runs else 1
    finally:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())

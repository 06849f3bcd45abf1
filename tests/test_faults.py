"""Fault injection: forecasts and grid builds killed (SIGKILL, SIGTERM) at random moments.

Seed ``i`` of :data:`SEEDS` sends SIGKILL (even ``i``) or SIGTERM (odd ``i``) after a delay that
``random.Random(i)`` draws within the measured duration of a complete run, so that the kills
land in every phase (start-up, reading and preparing, the universes, the summaries, writing,
figures, the commit; for a build the sky factorisation, the chunks and the merge). After each:

* ``--out`` holds either the earlier run or the new one, whole: every file that ``forecast.json``
  lists with its SHA-256, nothing else, and the data checksum of a complete run of that seed;
  a killed grid build writes no grid file, and its resumed build gives the uninterrupted build's
  data checksum (and the same bytes);
* no process of the run (its process group, every forked child with it) is alive 5 s after the
  command ended;
* nothing is beside ``--out``: after SIGTERM no staging directory, no half-written grid or part;
  after SIGKILL only the killed process's staging directory and resumable parts, which the next
  run into the same ``--out`` removes (and the next build's ``--resume`` uses).

The checks of one forecast are those of ``scripts/interrupt_forecast.py`` (:func:`check_out`,
:func:`interrupt_once`, :func:`judge`), as in ``tests/test_interrupt.py``. The fast test runs
:data:`FAST_SEEDS` of the forecast, the slow ones every seed of both (docs/usage.md,
"Interruptions"); each prints a table of its kills (``pytest -s``).
"""

import json
import os
import random
import signal
import subprocess
import sys
import time

import pytest
from conftest import TINY_GRID_TOML, needs
from test_interrupt import _script, linux

from memforecast.runtime.staging import StagedOutput

SEEDS = tuple(range(10))
FAST_SEEDS = (4, 5, 6)  # SIGKILL, SIGTERM, SIGKILL: landing early, in the middle and late (module docstring)
#: Seconds a process of a killed run may outlive it.
SURVIVAL = 5.0
#: The forecast that is killed (the heavy-delays-sn model, 4 years, 200 universes: ~8 s here).
UNIVERSES = 200
FORECAST = ("--model", "heavy-delays-sn", "--years", "4")
#: The build that is killed: the tests' tiny grid in 8 chunks of one node (~26 s on 2 workers).
BUILD_TOML = TINY_GRID_TOML.replace("nodes_per_chunk = 4", "nodes_per_chunk = 1")


def _signal_of(seed):
    return signal.SIGKILL if seed % 2 == 0 else signal.SIGTERM


def _delay(seed, duration):
    return random.Random(seed).uniform(0.2, duration)


def _beside(out):
    """Entries beside ``out`` that start with its name (staging, old, parts, temporary files)."""
    parent, name = os.path.split(os.path.abspath(out))
    return sorted(n for n in os.listdir(parent) if n != name and (n.startswith(f".{name}.") or n.startswith(name)))


def _watch(command, probe, log=None):
    """Run ``command`` to its end; return its duration and the times ``probe()`` (a phase name) changed."""
    env = _script().environment()
    start = time.perf_counter()
    with open(log or os.devnull, "w") as err:
        process = subprocess.Popen(command, env=env, stdout=subprocess.DEVNULL, stderr=err)
        timeline = [(0.0, "start-up")]
        while process.poll() is None:
            phase = probe()
            if phase and phase != timeline[-1][1] and phase not in [p for _, p in timeline]:
                timeline.append((time.perf_counter() - start, phase))
            time.sleep(0.01)
    assert process.returncode == 0, command
    return time.perf_counter() - start, timeline


# -- forecasts ---------------------------------------------------------------------------------------
def _staged(out):
    """A forecast into ``out`` as its staging directory shows it: ``("commit", None)`` in its commit,
    ``(None, None)`` with no staging directory, else ``("staging", files)`` (what the run has written)."""
    parent, name = os.path.split(out)
    staging = [n for n in os.listdir(parent) if n.startswith(f".{name}.staging-")]
    if not staging:
        return ("commit" if any(n.startswith(f".{name}.old-") for n in os.listdir(parent)) else None), None
    try:
        files = os.listdir(os.path.join(parent, staging[0]))
    except FileNotFoundError:
        return "commit", None
    return ("commit", None) if "forecast.json" in files else ("staging", files)


def _forecast_probe(out, log):
    """The phase of a watched forecast (its staging directory, then its progress log before it writes)."""
    def probe():
        state, files = _staged(out)
        if state != "staging":
            return state or ("exit" if os.path.isdir(out) else None)
        if any(f.endswith(".png") for f in files):
            return "figures"
        if files:
            return "writing"
        with open(log) as handle:
            text = handle.read()
        if f"{UNIVERSES}/{UNIVERSES}" in text:
            return "summaries"
        return "universes" if "universe/s" in text else "reading and preparing"
    return probe


def _forecast_state(out):
    """What a forecast into ``out`` has done by now, from its staging directory (the phase a kill lands in)."""
    state, files = _staged(out)
    if state != "staging":
        return state or "start-up or exit"
    if any(f.endswith(".png") for f in files):
        return f"figures ({len(files)} files)"
    return f"writing ({len(files)} files)" if files else "reading to universes"


def _data_checksum(out):
    with open(os.path.join(out, "forecast.json")) as handle:
        return json.load(handle)["data_checksum"]


class ForecastFaults:
    """Kill forecasts into one ``--out`` (seeds alternate between 1 and 2) and check each outcome."""

    def __init__(self, tmp_path):
        self.script = _script()
        self.tmp = tmp_path
        self.out = str(tmp_path / "results")
        env = self.script.environment()
        start = time.perf_counter()
        subprocess.run(self.script.forecast_command(self.out, 1, UNIVERSES, FORECAST), env=env, check=True,
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)  # the earlier run
        self.duration = time.perf_counter() - start  # the kills' range (the watched run below is slower)
        reference = str(tmp_path / "reference-2")  # the new run, complete, elsewhere, with its phases
        log = str(tmp_path / "reference.err")
        command = self.script.forecast_command(reference, 2, UNIVERSES, FORECAST)
        command.remove("--no-progress")  # the bars mark the phases
        self.watched, self.timeline = _watch(command, _forecast_probe(reference, log), log)
        self.references = {1: _data_checksum(self.out), 2: _data_checksum(reference)}
        self.held = 1
        self.rows = []

    def kill(self, seed):
        sig, delay = _signal_of(seed), _delay(seed, self.duration)
        new = 3 - self.held
        outcome = self.script.interrupt_once(self.out, delay, new, UNIVERSES, sig, FORECAST,
                                             before=lambda: _forecast_state(self.out))
        held, problems = self.script.check_out(self.out)
        if held not in (self.held, new):
            problems.append(f"--out holds seed {held}, neither the earlier run's ({self.held}) nor the new one's ({new})")
        elif _data_checksum(self.out) != self.references[held]:
            problems.append(f"--out's data checksum is not that of a complete run of seed {held}")
        problems += self._status_problems(outcome, sig)
        if outcome["survived"] > SURVIVAL:
            problems.append(f"a process outlived the command by {outcome['survived']:.1f} s")
        left = _beside(self.out)
        if sig == signal.SIGKILL and outcome["sent"]:  # only the killed run's own: the next run removes them
            problems += [f"left beside --out: {n}" for n in left if not n.startswith((f".results.staging-",
                                                                                       f".results.old-"))]
            with StagedOutput(self.out, "forecast"):
                pass
            left_after = _beside(self.out)
            problems += [f"left beside --out after the next run: {n}" for n in left_after]
        else:
            problems += [f"left beside --out: {n}" for n in left]
        self.rows.append((seed, sig.name, delay, outcome["seen"] if outcome["sent"] else "(had ended)",
                          outcome["status"], {self.held: "earlier", new: "new"}.get(held, "?"),
                          outcome["survived"], left, problems))
        self.held = held if held in (1, 2) else self.held
        return problems

    @staticmethod
    def _status_problems(outcome, sig):
        lines = [line for line in outcome["stderr"].splitlines() if line.strip()]
        if outcome["status"] == 0:
            return []
        if sig == signal.SIGKILL:
            return [] if outcome["status"] == -signal.SIGKILL else [f"status {outcome['status']}: {lines[-3:]}"]
        if outcome["status"] != 130:
            return [f"status {outcome['status']} after SIGTERM: {lines[-3:]}"]
        if len(lines) != 1 or "memforecast forecast: interrupted; --out" not in lines[0]:
            return [f"stderr is not one interruption line: {lines!r}"]
        return []

    def table(self):
        phases = ", ".join(f"{name} {start:.1f} s" for start, name in self.timeline)
        lines = [f"forecast: a complete run {self.duration:.1f} s; watched, {self.watched:.1f} s ({phases})",
                 "seed  signal   t [s]  phase                   status  --out holds  survived [s]  left beside --out"]
        for seed, sig, delay, phase, status, held, survived, left, problems in self.rows:
            lines.append(f"{seed:4d}  {sig:7s} {delay:6.2f}  {phase:22s} {status:6d}  {held:11s}  {survived:12.2f}  "
                         f"{', '.join(left) or '-'}" + (f"  PROBLEMS: {'; '.join(problems)}" if problems else ""))
        return "\n".join(lines)


def _run_forecast_seeds(tmp_path, seeds):
    faults = ForecastFaults(tmp_path)
    problems = {seed: faults.kill(seed) for seed in seeds}
    print("\n" + faults.table())
    assert not any(problems.values()), faults.table()
    return faults


@linux
def test_forecasts_killed_at_three_random_moments_leave_a_whole_run_and_nothing_else(tmp_path):
    _run_forecast_seeds(tmp_path, FAST_SEEDS)


@linux
@pytest.mark.slow
def test_forecasts_killed_at_ten_random_moments_leave_a_whole_run_and_nothing_else(tmp_path):
    faults = _run_forecast_seeds(tmp_path, SEEDS)
    assert len({row[3].split(" (")[0] for row in faults.rows}) >= 3, faults.table()  # the kills landed in several phases


# -- the commit, step by step ------------------------------------------------------------------------
_COMMIT_KILLER = """
import os, shutil, signal, sys
from memforecast.runtime import staging
out, step = sys.argv[1], int(sys.argv[2])
calls = []

def killing(function):
    def wrapped(*args, **kwargs):
        calls.append(function.__name__)
        if len(calls) == step:
            os.kill(os.getpid(), signal.SIGKILL)
        return function(*args, **kwargs)
    wrapped.__name__ = function.__name__
    return wrapped

with staging.StagedOutput(out, "forecast") as stage:
    for name in ("forecast.csv", "forecast.json"):
        with open(os.path.join(stage.path, name), "w") as handle:
            handle.write("new")
    staging.os.rename = killing(os.rename)
    staging.shutil.rmtree = killing(shutil.rmtree)
    if hasattr(staging, "exchange"):
        staging.exchange = killing(staging.exchange)
    stage.commit()
print(len(calls))
"""


@linux
def test_a_run_killed_at_any_step_of_its_commit_leaves_the_earlier_run_or_the_new_one(tmp_path):
    """SIGKILL before each rename, exchange and removal of a commit: ``--out`` is never missing nor
    mixed (before the atomic exchange, a kill between "--out to old" and "staging to --out" left no
    ``--out``, and the next run deleted the earlier one with the stale directories)."""
    env = _script().environment()
    out = tmp_path / "out"
    step, seen = 1, []
    while True:
        out.mkdir()
        for name in ("forecast.csv", "forecast.json"):
            (out / name).write_text("earlier")
        done = subprocess.run([sys.executable, "-c", _COMMIT_KILLER, str(out), str(step)], env=env,
                              capture_output=True, text=True)
        assert done.returncode in (0, -signal.SIGKILL), done.stderr
        contents = {p.name: p.read_text() for p in out.iterdir()} if out.is_dir() else None
        seen.append(contents and set(contents.values()))
        assert contents is not None and sorted(contents) == ["forecast.csv", "forecast.json"] and \
            len(set(contents.values())) == 1, (step, contents)
        with StagedOutput(str(out), "forecast"):  # the next run tidies what the killed one left
            pass
        assert _beside(str(out)) == [] and {p.read_text() for p in out.iterdir()} == set(contents.values())
        for entry in tmp_path.iterdir():
            subprocess.run(["rm", "-rf", str(entry)], check=True)
        if done.returncode == 0:
            break
        step += 1
    assert step >= 3 and {"earlier"} in seen and {"new"} in seen, (step, seen)


@linux
def test_the_next_run_puts_back_an_earlier_run_left_aside_by_a_killed_commit(tmp_path):
    """Without an atomic exchange (another filesystem) a commit renames ``--out`` aside first; a run
    killed right then left ``.<name>.old-<pid>`` and no ``--out``: the next run restores it."""
    pid = os.fork()
    if pid == 0:
        os._exit(0)
    os.waitpid(pid, 0)
    old = tmp_path / f".out.old-{pid}"
    old.mkdir()
    (old / "forecast.csv").write_text("earlier")
    (tmp_path / f".out.staging-{pid}").mkdir()
    with StagedOutput(str(tmp_path / "out"), "forecast") as stage:
        assert (tmp_path / "out" / "forecast.csv").read_text() == "earlier"
    assert stage.state() == "the earlier run kept"
    assert sorted(os.listdir(tmp_path)) == ["out"]


# -- grid builds -------------------------------------------------------------------------------------
def test_a_build_removes_the_temporary_files_of_a_killed_build_and_keeps_a_live_ones(tmp_path):
    from memforecast.grid.build import remove_stale_temporaries

    pid = os.fork()
    if pid == 0:
        os._exit(0)
    os.waitpid(pid, 0)
    out = tmp_path / "grid.parquet"
    parts = tmp_path / "grid.parquet.parts"
    parts.mkdir()
    for path in (tmp_path / f"grid.parquet.tmp-{pid}", parts / f"part-00003.parquet.tmp-{pid}",
                 tmp_path / f"grid.parquet.tmp-{os.getppid()}", parts / "part-00001.parquet",
                 tmp_path / f"other.parquet.tmp-{pid}"):
        path.write_text("x")
    remove_stale_temporaries(str(out), str(parts))
    assert sorted(os.listdir(tmp_path)) == sorted(["grid.parquet.parts", f"grid.parquet.tmp-{os.getppid()}",
                                                   f"other.parquet.tmp-{pid}"])
    assert os.listdir(parts) == ["part-00001.parquet"]


def _build_probe(out):
    parent, name = os.path.split(out)
    parts = f"{out}.parts"

    def probe():
        if os.path.exists(out):
            return "exit"
        if any(n.startswith(f"{name}.tmp-") for n in os.listdir(parent)):
            return "merge"
        if os.path.isdir(parts):
            try:
                done = sum(n.endswith(".parquet") for n in os.listdir(parts))
            except FileNotFoundError:
                return None
            return "chunks" if done else "sky factorisation and warm-up"
        return None
    return probe


def _build_command(config, out, resume=False):
    return [sys.executable, "-m", "memforecast", "build-grid", "--config", str(config), "--out", str(out),
            "--workers", "2", "--no-progress"] + (["--resume"] if resume else [])


@linux
@pytest.mark.slow
@needs("pyseobnr", "lisaorbits")
def test_grid_builds_killed_at_ten_random_moments_resume_to_the_uninterrupted_checksum(tmp_path):
    from memforecast.grid import schema

    script = _script()
    env = script.environment()
    config = tmp_path / "tiny.toml"
    config.write_text(BUILD_TOML)
    reference = str(tmp_path / "reference.parquet")
    duration, timeline = _watch(_build_command(config, reference), _build_probe(reference))
    checksum = schema.read_grid(reference)[2]["data_checksum"]
    with open(reference, "rb") as handle:
        reference_bytes = handle.read()
    out = str(tmp_path / "grid.parquet")
    rows, failed = [], False
    for seed in SEEDS:
        sig, delay = _signal_of(seed), _delay(seed, duration)
        outcome = script.interrupt_once(out, delay, sig=sig, command=_build_command(config, out),
                                        before=lambda: _build_probe(out)() or "start-up")
        problems = []
        if outcome["survived"] > SURVIVAL:
            problems.append(f"a process outlived the build by {outcome['survived']:.1f} s")
        lines = [line for line in outcome["stderr"].splitlines() if line.strip()]
        if outcome["status"] == 130 and sig == signal.SIGTERM:
            if len(lines) != 1 or "memforecast build-grid: interrupted" not in lines[0]:
                problems.append(f"stderr is not one interruption line: {lines!r}")
        elif outcome["status"] not in (0, -signal.SIGKILL):
            problems.append(f"status {outcome['status']}: {lines[-3:]}")
        if outcome["status"] != 0 and os.path.exists(out):
            problems.append("a killed build left a grid file")
        killed_left = _beside(out)
        allowed = (f"{os.path.basename(out)}.parts",) + ((f"{os.path.basename(out)}.tmp-",)
                                                         if sig == signal.SIGKILL else ())
        problems += [f"left beside --out: {n}" for n in killed_left if not n.startswith(allowed)]
        parts = f"{out}.parts"
        if sig == signal.SIGTERM and os.path.isdir(parts):
            problems += [f"half-written part left: {n}" for n in os.listdir(parts) if not n.endswith(".parquet")]
        kept = sum(n.endswith(".parquet") for n in os.listdir(parts)) if os.path.isdir(parts) else 0
        if not os.path.exists(out):
            resumed = subprocess.run(_build_command(config, out, resume=True), env=env, capture_output=True, text=True)
            if resumed.returncode != 0:
                problems.append(f"the resumed build failed: {resumed.stderr.strip().splitlines()[-1:]}")
        if os.path.exists(out):
            if schema.read_grid(out)[2]["data_checksum"] != checksum:
                problems.append("the resumed grid's data checksum differs from the uninterrupted build's")
            with open(out, "rb") as handle:
                if handle.read() != reference_bytes:
                    problems.append("the resumed grid's bytes differ from the uninterrupted build's")
            os.remove(out)
        problems += [f"left beside --out after the resumed build: {n}" for n in _beside(out)]
        failed = failed or bool(problems)
        rows.append((seed, sig.name, delay, outcome["seen"] if outcome["sent"] else "(had ended)",
                     outcome["status"], kept, outcome["survived"], killed_left, problems))
    phases = ", ".join(f"{name} {start:.1f} s" for start, name in timeline)
    table = [f"build-grid: an uninterrupted build {duration:.1f} s ({phases}), data checksum {checksum[:12]}",
             "seed  signal   t [s]  phase                          status  parts kept  survived [s]  left by the kill"]
    for seed, sig, delay, phase, status, kept, survived, left, problems in rows:
        table.append(f"{seed:4d}  {sig:7s} {delay:6.2f}  {phase:30s} {status:6d}  {kept:10d}  {survived:12.2f}  "
                     f"{', '.join(left) or '-'}" + (f"  PROBLEMS: {'; '.join(problems)}" if problems else
                                                     "  resumed to the same checksum"))
    print("\n" + "\n".join(table))
    assert not failed, "\n".join(table)

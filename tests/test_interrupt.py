"""Interruptions and output directories: all-or-nothing outputs, one line and status 130, no survivors.

The end-to-end test starts real ``python -m memforecast forecast`` processes into a directory
holding an earlier complete run and interrupts them (SIGINT at several points, and SIGTERM);
the checks are those of ``scripts/interrupt_forecast.py`` (which does the same at 20 random times).
"""

import importlib.util
import os
import signal
import subprocess
import sys
import time

import pytest

from memforecast.runtime import executors, parallel
from memforecast.errors import InputError, Interrupted
from memforecast.runtime.staging import StagedOutput, deferred_interrupts, interrupt_handlers

SCRIPT = os.path.join(os.path.dirname(__file__), "..", "scripts", "interrupt_forecast.py")
linux = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="fork, signals and /proc: Linux")


def _script():
    spec = importlib.util.spec_from_file_location("interrupt_forecast", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@linux
def test_an_interrupted_forecast_leaves_the_earlier_run_or_the_new_one_and_no_process(tmp_path):
    script = _script()
    out = str(tmp_path / "results")
    universes = 40
    start = time.perf_counter()
    assert script.interrupt_once(out, 600, seed=1, universes=universes)["status"] == 0  # the earlier run, complete
    duration = time.perf_counter() - start
    assert script.check_out(out) == (1, [])
    held = []
    # early (reading), during the forecast, while writing; the last as SIGTERM
    for fraction, sig in ((0.15, signal.SIGINT), (0.45, signal.SIGINT), (0.75, signal.SIGINT),
                          (0.6, signal.SIGTERM)):
        outcome = script.interrupt_once(out, fraction * duration, seed=2, universes=universes, sig=sig)
        seed, problems = script.judge(out, outcome, (1, 2))
        assert not problems, (fraction, sig, outcome, problems)
        if outcome["status"] == 130:
            line = outcome["stderr"].strip()
            state = {1: "the earlier run kept", 2: "the new run is complete"}[seed]
            assert line == f"memforecast forecast: interrupted; --out {out}: {state}", line
            assert "Traceback" not in outcome["stderr"]
        held.append((outcome["status"], seed))
        if seed == 2:  # back to the earlier run for the next interruption
            assert script.interrupt_once(out, 600, seed=1, universes=universes)["status"] == 0
    assert any(status == 130 for status, _ in held), held


@linux
def test_an_interrupted_forecast_into_a_new_directory_writes_nothing(tmp_path):
    script = _script()
    out = str(tmp_path / "new")
    outcome = script.interrupt_once(out, 1.0, seed=2, universes=40)
    assert outcome["status"] == 130 and outcome["survived"] <= 1.0
    assert outcome["stderr"].strip() == f"memforecast forecast: interrupted; --out {out}: nothing written"
    assert os.listdir(tmp_path) == []


def _write(stage, names):
    for name in names:
        with open(os.path.join(stage.path, name), "w") as handle:
            handle.write(f"{name} of this run")


def test_replace_moves_the_whole_run_in_and_drops_the_earlier_runs_other_files(tmp_path):
    out = tmp_path / "out"
    with StagedOutput(str(out), "forecast") as stage:
        _write(stage, ["forecast.csv", "mem_counts_10yr.png"])
        stage.commit()
    with StagedOutput(str(out), "forecast") as stage:
        assert stage.existed
        _write(stage, ["forecast.csv", "forecast.json"])
        assert sorted(os.listdir(out)) == ["forecast.csv", "mem_counts_10yr.png"]  # untouched until the commit
        stage.commit()
    # the 10-year figure of the earlier run is not presented as this run's
    assert sorted(os.listdir(out)) == ["forecast.csv", "forecast.json"]
    assert sorted(os.listdir(tmp_path)) == ["out"]
    assert stage.final(os.path.join(stage.path, "forecast.csv")) == os.path.join(str(out), "forecast.csv")


def test_an_error_before_the_commit_keeps_the_earlier_run_and_removes_the_staging(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "forecast.csv").write_text("earlier")
    with pytest.raises(RuntimeError):
        with StagedOutput(str(out), "forecast") as stage:
            _write(stage, ["forecast.csv"])
            raise RuntimeError("a bug half-way")
    assert stage.state() == "the earlier run kept"
    assert (out / "forecast.csv").read_text() == "earlier"
    assert sorted(os.listdir(tmp_path)) == ["out"]


def test_out_checks_name_the_problem_before_any_work(tmp_path):
    (tmp_path / "file").write_text("x")
    with pytest.raises(InputError, match="is an existing file, not a directory"):
        StagedOutput(str(tmp_path / "file"), "forecast")
    with pytest.raises(InputError, match="is a file, not a directory"):
        StagedOutput(str(tmp_path / "file" / "sub"), "forecast")
    (tmp_path / "mine").mkdir()
    for name in ("a.txt", "b.txt", "c.txt", "d.txt", "forecast.csv"):
        (tmp_path / "mine" / name).write_text("x")
    with pytest.raises(InputError, match=r"does not write \(a.txt, b.txt, c.txt and 1 more\)"):
        StagedOutput(str(tmp_path / "mine"), "forecast")
    StagedOutput(str(tmp_path / "mine"), "waterfall", mode="merge")  # a collection: other files are fine


def test_merge_replaces_only_the_entries_the_run_wrote(tmp_path):
    out = tmp_path / "maps"
    out.mkdir()
    (out / "waterfall_snr_mem_mass_q.csv").write_text("earlier q map")
    (out / "waterfall_snr_tot_mass_redshift.csv").write_text("earlier redshift map")
    (out / "README.md").write_text("the user's")
    with StagedOutput(str(out), "waterfall", mode="merge") as stage:
        _write(stage, ["waterfall_snr_mem_mass_q.csv"])
        stage.commit()
    assert (out / "waterfall_snr_mem_mass_q.csv").read_text() == "waterfall_snr_mem_mass_q.csv of this run"
    assert (out / "waterfall_snr_tot_mass_redshift.csv").read_text() == "earlier redshift map"
    assert (out / "README.md").read_text() == "the user's"
    assert sorted(os.listdir(tmp_path)) == ["maps"]


@linux
def test_staging_left_by_a_killed_run_is_removed_by_the_next_one(tmp_path):
    pid = os.fork()
    if pid == 0:  # a process that exits at once: its pid is then free
        os._exit(0)
    os.waitpid(pid, 0)
    stale = tmp_path / f".out.staging-{pid}"
    stale.mkdir()
    (stale / "forecast.csv").write_text("half")
    live = tmp_path / f".out.staging-{os.getppid()}"  # a running process's staging is left alone
    live.mkdir()
    with StagedOutput(str(tmp_path / "out"), "forecast") as stage:
        stage.commit()
    assert sorted(os.listdir(tmp_path)) == sorted(["out", live.name])


@linux
def test_a_signal_during_the_commit_waits_for_it_then_interrupts():
    with interrupt_handlers():
        with pytest.raises(Interrupted) as caught:
            with deferred_interrupts():
                os.kill(os.getpid(), signal.SIGTERM)
                time.sleep(0.05)
                done = True  # reached: the signal waited
        assert done and caught.value.signum == signal.SIGTERM
    assert signal.getsignal(signal.SIGTERM) == signal.SIG_DFL


def _sleep(seconds):
    time.sleep(seconds)
    return seconds


def _interrupt_self():
    os.kill(os.getpid(), signal.SIGINT)
    time.sleep(5)


@linux
def test_stop_children_kills_running_jobs_at_once_and_their_results_say_interrupted():
    handles = [parallel.start((_sleep, 30)) for _ in range(2)]
    start = time.perf_counter()
    assert parallel.stop_children() == 2
    assert time.perf_counter() - start < 1.0
    for handle in handles:
        with pytest.raises(ProcessLookupError):
            os.kill(handle.pid, 0)  # reaped, not a zombie
        with pytest.raises(Interrupted):
            handle.result()
    assert parallel.stop_children() == 0


@linux
def test_a_child_stopped_by_sigint_interrupts_the_parent_and_normal_jobs_still_work():
    with pytest.raises(Interrupted):
        parallel.start((_interrupt_self,)).result()
    assert executors.run_all([(_sleep, 0.01), (_sleep, 0.02)], executors.ProcessExecutor(2)) == [0.01, 0.02]


@linux
def test_the_watchdog_ends_a_process_stuck_in_compiled_code_within_a_second(tmp_path):
    """Python handlers wait for the main thread to return from compiled code (a numba kernel, BLAS);
    the watchdog, a thread woken by the signal's wakeup fd, does not."""
    import subprocess

    code = ("import sys\nfrom memforecast.runtime.staging import StagedOutput, interrupt_handlers\n"
            f"stage = StagedOutput({str(tmp_path / 'out')!r}, 'forecast')\n"
            "import numba\n"
            "@numba.njit(nogil=True)\n"
            "def spin(n):\n"
            "    x = 0.0\n"
            "    for i in range(n):\n"
            "        x = (x + i) % 7.0\n"
            "    return x\n"
            "spin(10)\n"
            "with interrupt_handlers(lambda: print('reported', stage.state(), file=sys.stderr)), stage:\n"
            "    print('ready', flush=True)\n"
            "    spin(10 ** 12)  # compiled, without the GIL, for minutes: no Python handler runs inside it\n")
    env = dict(os.environ, PYTHONPATH=os.path.join(os.path.dirname(SCRIPT), "..", "src"))
    process = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env,
                               text=True)
    assert process.stdout.readline() == "ready\n"
    time.sleep(0.2)
    start = time.perf_counter()
    process.send_signal(signal.SIGINT)
    _, err = process.communicate(timeout=10)
    assert time.perf_counter() - start < 1.5
    assert process.returncode == 130 and err == "reported nothing written\n"
    assert os.listdir(tmp_path) == []  # its staging directory is gone


HELD = """
import os, signal, sys
from memforecast.runtime.staging import hold_early_interrupts
hold_early_interrupts()
os.kill(os.getpid(), signal.{sig})           # arrives while the command line is still being imported
from memforecast.cli import main
sys.exit(main(["forecast", "--out", sys.argv[1], "--universes", "5", "--no-progress"]))
"""


@pytest.mark.parametrize("sig, status", [("SIGINT", 130), ("SIGTERM", 130)])
def test_a_signal_while_the_program_starts_ends_it_with_one_line(tmp_path, sig, status):
    """A Ctrl-C (or a scheduler's SIGTERM) before cli.main has installed its handlers is held
    (memforecast.__main__.run: hold_early_interrupts) and acted on as they take over: one line,
    status 130, nothing written; not a traceback, nor death by the signal."""
    out = str(tmp_path / "new")
    env = _script().environment()
    done = subprocess.run([sys.executable, "-c", HELD.format(sig=sig), out], capture_output=True, text=True,
                          timeout=120, env=env)
    assert done.returncode == status, done.stderr
    assert done.stderr.strip() == f"memforecast forecast: interrupted; --out {out}: nothing written"
    assert os.listdir(tmp_path) == []


def test_an_interrupt_wrapped_by_python_in_a_runtime_error_is_still_an_interruption(monkeypatch, capsys):
    """An interruption inside a class body's ``__set_name__`` (as when SIGINT lands while matplotlib's axes
    module is imported: seen in the random-moment test above) reaches the command wrapped in a RuntimeError
    (Python 3.11) whose cause is the KeyboardInterrupt; it must still give one line and status 130, and any
    other RuntimeError keeps its traceback."""
    from memforecast import cli
    from memforecast.cli import snr as cli_snr

    class Interrupting:
        def __set_name__(self, owner, name):
            raise Interrupted(signal.SIGINT)

    def interrupted_while_importing(args):
        class Axes:  # noqa: F841 - defining it runs __set_name__
            method = Interrupting()

    monkeypatch.setattr(cli_snr, "_run_snr", interrupted_while_importing)
    assert cli.main(["snr"]) == cli.INTERRUPTED_STATUS
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "interrupted" in err[0], err

    def broken(args):
        raise RuntimeError("a bug, not an interruption")

    monkeypatch.setattr(cli_snr, "_run_snr", broken)
    with pytest.raises(RuntimeError, match="a bug"):
        cli.main(["snr"])

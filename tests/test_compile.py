"""The first run after an install waits for no compiler: `memforecast compile`, the notice, the cache's place."""

import os
import subprocess
import sys

import pytest

from memforecast.runtime import resources

ROOT = os.path.join(os.path.dirname(__file__), "..")


def test_numba_cache_goes_to_the_user_cache_where_the_package_is_read_only(tmp_path, monkeypatch):
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    monkeypatch.setenv("MEMFORECAST_CACHE", str(tmp_path / "cache"))
    writable = tmp_path / "package"
    assert resources.numba_cache_location(str(writable)) == (None, "beside the modules")
    blocked = tmp_path / "a-file"
    blocked.write_text("")  # nothing can be created under a regular file, whoever runs the test
    path, reason = resources.numba_cache_location(str(blocked / "memforecast"))
    assert path == str(tmp_path / "cache" / "numba") and "not writable" in reason
    # $NUMBA_CACHE_DIR, when the user sets it, wins
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "mine"))
    assert resources.numba_cache_location(str(blocked / "memforecast"))[0] == str(tmp_path / "mine")


@pytest.mark.slow  # compiles every kernel afresh (~30-60 s)
def test_compile_leaves_nothing_for_the_first_forecast_to_compile(tmp_path):
    """With an empty numba cache: `memforecast compile` says once that it compiles; the forecast after it
    neither says so nor compiles anything (numba's cache log shows no saved function)."""
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "numba"), PYTHONPATH=os.path.join(ROOT, "src"))
    env.pop("NUMBA_DEBUG_CACHE", None)
    first = subprocess.run([sys.executable, "-m", "memforecast", "compile"], env=env, capture_output=True, text=True,
                           timeout=900)
    assert first.returncode == 0, first.stderr
    assert first.stderr.count("compiling the grid kernels for this machine, once") == 1
    assert "kernels compiled and cached" in first.stdout
    env["NUMBA_DEBUG_CACHE"] = "1"
    run = subprocess.run([sys.executable, "-m", "memforecast", "forecast", "--model", "heavy-short-sn", "--universes",
                          "20", "--no-progress", "--out", str(tmp_path / "out")], env=env, capture_output=True,
                         text=True, timeout=900)
    assert run.returncode == 0, run.stderr
    assert "compiling the grid kernels" not in run.stderr
    saved = [line for line in (run.stdout + run.stderr).splitlines() if "data saved" in line]
    assert not saved, saved


@pytest.mark.slow  # compiles the forecast's kernels afresh (~30 s)
@pytest.mark.parametrize("command", [["forecast", "--model", "heavy-short-sn", "--universes", "20", "--no-progress"],
                                     ["snr", "--grid", "--json"]], ids=["forecast", "snr-grid"])
def test_the_notice_comes_once_and_only_when_numba_compiles(tmp_path, command):
    """After a plain install the first run says once that it compiles; the second, whose kernels
    are then cached, says nothing (numba announces only real compilations: grid.jit.on_first_compile)."""
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "numba"), PYTHONPATH=os.path.join(ROOT, "src"))
    if command[0] == "forecast":
        command = command + ["--out", str(tmp_path / "out")]
    runs = [subprocess.run([sys.executable, "-m", "memforecast", *command], env=env, capture_output=True, text=True,
                           timeout=900, cwd=tmp_path) for _ in range(2)]
    assert [r.returncode for r in runs] == [0, 0], runs[0].stderr + runs[1].stderr
    notice = "compiling the grid kernels for this machine, once"
    assert runs[0].stderr.count(notice) == 1
    assert notice not in runs[1].stderr

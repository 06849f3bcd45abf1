"""Resource failures (a full disk, a quota, a read-only or unwritable path, a killed process) give one line
naming the path and the fix, exit status 2, the earlier ``--out`` kept byte for byte and nothing left beside it;
and a read-only install runs, its numba cache elsewhere (docs/usage.md, "Exit status"; docs/design.md §2.2)."""

import errno
import hashlib
import os
import re
import signal

import pytest

from memforecast.cli import main
from memforecast.errors import InputError, ResourceError
from memforecast.runtime.resources import COMPILE_SECONDS

from test_cli import one_line_error, shipped_grid

FORECAST = ["forecast", "--model", "heavy-short-sn", "--universes", "2", "--years", "1", "--no-progress"]
STRERROR = {errno.ENOSPC: "No space left on device", errno.EDQUOT: "Disk quota exceeded",
            errno.EACCES: "Permission denied", errno.EROFS: "Read-only file system"}
SAYS = {errno.ENOSPC: "no space left on the device", errno.EDQUOT: "the disk quota is exceeded",
        errno.EACCES: "permission denied", errno.EROFS: "the filesystem is read-only"}
FIX = {errno.ENOSPC: "free about ", errno.EDQUOT: "within your quota", errno.EACCES: "choose a writable --out",
       errno.EROFS: "choose an --out on a writable filesystem"}


def tree(path):
    """``{relative path: sha256}`` of every file under ``path``."""
    found = {}
    for root, _, names in os.walk(path):
        for n in names:
            p = os.path.join(root, n)
            with open(p, "rb") as handle:
                found[os.path.relpath(p, path)] = hashlib.sha256(handle.read()).hexdigest()
    return found


@pytest.fixture(scope="module")
def earlier(tmp_path_factory):
    """An earlier forecast's ``--out`` (made once) and its files' checksums."""
    out = tmp_path_factory.mktemp("earlier") / "out"
    assert main([*FORECAST, "--out", str(out)]) == 0
    return out, tree(out)


def fresh_copy(earlier, tmp_path):
    import shutil

    out = tmp_path / "out"
    shutil.copytree(earlier[0], out)
    return out


def check_kept(out, earlier):
    assert tree(out) == earlier[1], "the earlier --out changed"
    assert sorted(os.listdir(out.parent)) == ["out"], f"left beside --out: {os.listdir(out.parent)}"


def raiser(code, path="{out}"):
    def fail(*args, **kwargs):
        target = path
        if "{stem}" in target:  # a figure job: (results, years, path_stem)
            target = args[-1] + ".pdf"
        raise OSError(code, STRERROR[code], target)
    return fail


@shipped_grid
@pytest.mark.parametrize("code", [errno.ENOSPC, errno.EDQUOT, errno.EACCES, errno.EROFS])
def test_a_write_that_fails_on_the_disk_is_one_line_and_the_earlier_output_is_kept(capsys, tmp_path, monkeypatch,
                                                                                   earlier, code):
    from memforecast.report import tables

    out = fresh_copy(earlier, tmp_path)

    def write_parquet(frame, path):
        raise OSError(code, STRERROR[code], path)

    monkeypatch.setattr(tables, "write_parquet", write_parquet)
    assert main([*FORECAST, "--out", str(out)]) == 2
    line = one_line_error(capsys)
    assert line.startswith(f"memforecast forecast: error: --out {out}: {SAYS[code]} ({out}/forecast.parquet); "), line
    assert FIX[code] in line and line.endswith("; the earlier run kept"), line
    if code in (errno.ENOSPC, errno.EDQUOT):
        assert re.search(r"free about [0-9.]+ MB (within your quota )?on the filesystem at \S+ \([0-9.]+ [MG]B free\)", line), line
    check_kept(out, earlier)


@shipped_grid
def test_a_forked_figure_job_that_fills_the_disk_comes_back_as_one_line(capsys, tmp_path, monkeypatch, earlier):
    from memforecast.report import figures
    from memforecast.runtime import parallel

    assert parallel.forking(), "the figures must run in forked processes for this test"
    out = fresh_copy(earlier, tmp_path)
    monkeypatch.setattr(figures, "plot_memory_count_histograms", raiser(errno.ENOSPC, "{stem}"))
    assert main([*FORECAST, "--out", str(out)]) == 2
    line = one_line_error(capsys)
    assert f"--out {out}: no space left on the device ({out}/mem_counts_1yr.pdf); free about " in line, line
    size = sum(os.path.getsize(out / n) for n in earlier[1]) / 1e6
    assert f"free about {size:.1f} MB on the filesystem at " in line, line  # the earlier output's size
    check_kept(out, earlier)


@shipped_grid
def test_a_figure_process_killed_is_one_line(capsys, tmp_path, monkeypatch, earlier):
    from memforecast.report import figures

    out = fresh_copy(earlier, tmp_path)
    monkeypatch.setattr(figures, "plot_p_max_snr_mem", lambda *a: os.kill(os.getpid(), signal.SIGKILL))
    assert main([*FORECAST, "--out", str(out)]) == 2
    line = one_line_error(capsys)
    assert line == (f"memforecast forecast: error: --out {out}: the process of <lambda> was killed (SIGKILL), most "
                    "often by the out-of-memory killer; run again with fewer --workers or --threads (--threads 1 "
                    "runs everything in one process) or on a machine with more memory; the earlier run kept"), line
    check_kept(out, earlier)


@shipped_grid
def test_a_catalogue_that_cannot_be_read_is_named_not_the_output(capsys, tmp_path, monkeypatch, earlier):
    from memforecast.population.catalogs import model

    out = fresh_copy(earlier, tmp_path)
    monkeypatch.setattr(model, "read_catalogue", raiser(errno.EACCES, "/data/cat/y1.parquet"))
    assert main([*FORECAST, "--out", str(out)]) == 2
    line = one_line_error(capsys)
    assert line == ("memforecast forecast: error: /data/cat/y1.parquet: permission denied; give a path you can write "
                    f"(and read), or change its permissions; --out {out}: the earlier run kept"), line
    check_kept(out, earlier)


def test_synth_catalogs_into_a_full_disk_is_one_line(capsys, tmp_path, monkeypatch):
    from memforecast.commands import catalogs

    (tmp_path / "cats").mkdir()
    (tmp_path / "cats" / "keep.txt").write_text("mine")

    def write(self, out_dir, recorded_out=None):
        with open(os.path.join(out_dir, "part"), "wb") as handle:
            handle.write(b"x" * 3_000_000)
        raise OSError(errno.ENOSPC, STRERROR[errno.ENOSPC], os.path.join(out_dir, "heavy-short-sn", "y2.dat"))

    monkeypatch.setattr(catalogs.SyntheticCatalogs, "write", write)
    assert main(["synth-catalogs", "--model", "heavy-short-sn", "--years", "1", "--out", str(tmp_path / "cats")]) == 2
    line = one_line_error(capsys)
    assert line.startswith(f"memforecast synth-catalogs: error: --out {tmp_path / 'cats'}: no space left on the device "
                           f"({tmp_path / 'cats'}/heavy-short-sn/y2.dat); free about 3.0 MB on the filesystem at "), line
    assert sorted(os.listdir(tmp_path)) == ["cats"] and os.listdir(tmp_path / "cats") == ["keep.txt"]


def test_an_os_error_outside_a_staged_output_is_one_line(capsys, tmp_path, monkeypatch):
    from memforecast.cli import grids

    def build(*args, **kwargs):
        raise OSError(errno.EROFS, STRERROR[errno.EROFS], str(tmp_path / "grid.parquet.parts"))

    monkeypatch.setattr(grids, "build_grid_file", build)
    assert main(["build-grid", "--out", str(tmp_path / "grid.parquet"), "--mass-points", "2", "--q-points", "2",
                 "--chi-points", "2", "--no-progress"]) == 2
    line = one_line_error(capsys)
    assert line.startswith(f"memforecast build-grid: error: {tmp_path}/grid.parquet.parts: the filesystem is read-only; "
                           "the filesystem at "), line


def test_a_bug_os_error_keeps_its_traceback(tmp_path, monkeypatch):
    from memforecast.cli import grids

    def build(*args, **kwargs):
        raise OSError(errno.EIO, "Input/output error")

    monkeypatch.setattr(grids, "build_grid_file", build)
    with pytest.raises(OSError):
        main(["build-grid", "--out", str(tmp_path / "grid.parquet"), "--mass-points", "2", "--q-points", "2",
              "--chi-points", "2", "--no-progress"])


def test_resource_error_is_an_input_error_with_errno_and_filename():
    error = ResourceError.from_os_error(OSError(errno.ENOSPC, "x", "/tmp/a/b"), out="/tmp/a", needed_bytes=2_500_000)
    assert isinstance(error, InputError) and error.errno == errno.ENOSPC and error.filename == "/tmp/a/b"
    assert "free about 2.5 MB on the filesystem at " in str(error) and error.parameters == ("out",)


# -- a read-only install --------------------------------------------------------------------------------------------
# As root, chmod does not stop writes (and this machine's interpreter is under /root, which `nobody` cannot enter), so
# unwritability is made the way it holds for every user: each place numba or platformdirs would write is a regular
# file, under which nothing can be created (every package directory's `__pycache__`, `$HOME/.cache`).
KERNEL = ("import numpy as np, memforecast, memforecast.runtime.resources as r; from memforecast.population import stats; "
          "print(stats._splitmix64(np.uint64(1))[1]); print(r.numba_cache_location())")


def read_only_install(tmp_path):
    """A copy of the package whose directories, like `$HOME/.cache`, cannot be written; and its environment."""
    import shutil

    src = tmp_path / "site-packages"
    shutil.copytree(os.path.join(os.path.dirname(__file__), "..", "src", "memforecast"), src / "memforecast",
                    ignore=shutil.ignore_patterns("__pycache__"))
    for root, dirs, _ in os.walk(src / "memforecast"):
        (open(os.path.join(root, "__pycache__"), "w")).close()
    home = tmp_path / "home"
    home.mkdir()
    (home / ".cache").write_text("")
    env = {k: v for k, v in os.environ.items() if not k.startswith(("NUMBA_", "MEMFORECAST_", "XDG_"))}
    env.update(PYTHONPATH=str(src), HOME=str(home), PYTHONDONTWRITEBYTECODE="1", TMPDIR=str(tmp_path / "tmp"))
    (tmp_path / "tmp").mkdir()
    return env


def run_kernel(env, cwd):
    import subprocess
    import sys

    return subprocess.run([sys.executable, "-W", "always::memforecast.errors.MemforecastWarning", "-c", KERNEL],
                          env=env, capture_output=True, text=True, timeout=300, cwd=cwd)


@pytest.mark.parametrize("temporary", [True, False], ids=["temporary-cache", "uncached"])
def test_a_read_only_install_runs_and_says_where_the_cache_went(tmp_path, temporary):
    env = read_only_install(tmp_path)
    cache = tmp_path / "tmp" / f"memforecast-numba-{os.getuid()}"
    if not temporary:
        cache.write_text("")  # the temporary directory is blocked too
    run = run_kernel(env, tmp_path)
    assert run.returncode == 0, run.stderr
    assert "no locator available" not in run.stderr
    warnings = [line for line in run.stderr.splitlines() if "MemforecastWarning" in line]
    assert len(warnings) == 1, run.stderr
    if temporary:
        assert f"are not writable; numba's compiled kernels are cached in {cache} instead (about {COMPILE_SECONDS} s" in warnings[0]
        # numba makes a directory per module it loads (importing stats loads the grid's kernels' modules too,
        # which compile nothing here): the index of the function compiled is in one of them
        assert any(n.endswith(".nbi") for _, _, files in os.walk(cache) for n in files), "nothing cached"
        assert str(cache) in run.stdout.splitlines()[-1]
        again = run_kernel(env, tmp_path)  # the second run loads them: nothing compiled, nothing new saved
        assert again.returncode == 0 and again.stdout.splitlines()[0] == run.stdout.splitlines()[0], again.stderr
    else:
        assert f"numba's kernels are compiled in every run, not cached (about {COMPILE_SECONDS} s each time" in warnings[0]
        assert "not cached" in run.stdout.splitlines()[-1]


def test_compile_tells_the_administrator_where_to_put_a_shared_cache():
    from memforecast.commands.compile import ADMIN_ADVICE, Compilation

    assert Compilation(1.0, None, "beside the modules").text() == "kernels compiled and cached in 1.0 s: beside the " \
        "package's modules"
    user = Compilation(1.0, "/home/u/.cache/memforecast/numba", "/site/memforecast is not writable").text()
    assert user.splitlines()[1] == ADMIN_ADVICE and "$NUMBA_CACHE_DIR (or $MEMFORECAST_CACHE)" in ADMIN_ADVICE
    assert "as the owner of " in ADMIN_ADVICE
    assert Compilation(1.0, None, "not cached: no writable directory").text().startswith(
        "kernels compiled in 1.0 s but not cached")

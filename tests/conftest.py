"""Shared fixtures and options for the memforecast tests."""

import functools
import importlib.util
import math
import os
import re
import subprocess
import sys
import tracemalloc

import numpy as np
import pytest

from memforecast.physics.params import REFERENCE_BINARY

#: A tiny grid configuration (3 masses x 2 x 2 x 2 nodes, a coarse sky; a build takes ~20 s of one core),
#: for the tests that build, register or measure a whole grid.
TINY_GRID_TOML = """\
log10_mass = {start = 5.0, stop = 7.0, num = 3}
q = [1.0, 4.0]
chi1z = [-0.6, 0.9]
chi2z = [-0.6, 0.9]
nodes_per_chunk = 4
[sky]
n_sky = 300
n_f = 200
n_lon = 24
n_lat = 13
n_rotation = 64
"""


def pytest_addoption(parser):
    parser.addoption("--runslow", action="store_true", default=False, help="also run tests marked slow")


def pytest_collection_modifyitems(config, items):
    if config.getoption("--runslow") or "slow" in (config.getoption("-m") or ""):
        return
    skip = pytest.mark.skip(reason="slow check: run with --runslow or -m slow")
    for item in items:
        if "slow" in item.keywords:
            item.add_marker(skip)


@pytest.fixture
def reference():
    """The paper's reference binary as keyword arguments of compute_snr (a fresh dict per test)."""
    return dict(REFERENCE_BINARY)


@pytest.fixture
def rng():
    return np.random.default_rng(20261212)


def peak_bytes(function):
    """Peak bytes allocated while ``function`` runs, above what was held before (tracemalloc: numpy's buffers
    and Python's objects)."""
    tracemalloc.start()
    try:
        tracemalloc.reset_peak()
        base = tracemalloc.get_traced_memory()[0]
        function()
        return tracemalloc.get_traced_memory()[1] - base
    finally:
        tracemalloc.stop()


def time_shift_overlap(a, b, max_lag):
    """Normalised overlap of two real series, maximised over integer lags |lag| <= max_lag only.

    A small lag window absorbs different t = 0 conventions but cannot absorb
    a sign or phase-convention error of a chirp.
    """
    n = 1 << int(math.ceil(math.log2(2 * max(a.size, b.size))))
    corr = np.fft.irfft(np.fft.rfft(a, n) * np.conj(np.fft.rfft(b, n)), n)
    lags = np.r_[corr[: max_lag + 1], corr[-max_lag:]]
    return float(lags.max() / math.sqrt(np.dot(a, a) * np.dot(b, b)))


@functools.lru_cache(maxsize=None)
def installed(module):
    """Is an optional package importable here (found, not imported)?"""
    try:
        return importlib.util.find_spec(module) is not None
    except (ImportError, ValueError):
        return False


def needs(*modules):
    """Mark a test that needs optional packages: it is skipped, naming them, where one is missing.

    Only the tests that use a package carry this mark, so that a lookup-only install (without the
    ``[build]`` extra or pyseobnr) still runs every test it can.
    """
    missing = [m for m in modules if not installed(m)]
    return pytest.mark.skipif(bool(missing), reason=f"needs {', '.join(missing)} (not installed)")


def require(*modules):
    """Inside a fixture: skip the tests that use it when one of ``modules`` is missing."""
    for module in modules:
        pytest.importorskip(module)


#: Lines an IPython kernel writes to the build's stderr while the tutorials execute (its own log, not
#: a Sphinx warning: those fail the build under -W)
_KERNEL_LOG = re.compile(r"^\[IPKernelApp\] WARNING \| Kernel is running over TCP without encryption\..*$", re.M)


@pytest.fixture(scope="session")
def site(tmp_path_factory):
    """The documentation site built once per session as CI builds it (``-n -W --keep-going``; the tutorials
    executed), shared by tests/test_sphinx_docs.py, tests/test_site.py and tests/test_tutorial.py: the
    directory of its HTML (``jupyter_execute/`` beside it holds the executed notebooks). The build's
    output is in the assertion message if it fails."""
    out = tmp_path_factory.mktemp("site")
    root = os.path.normpath(os.path.join(os.path.dirname(__file__), ".."))
    build = subprocess.run(
        [sys.executable, "-m", "sphinx", "-n", "-W", "--keep-going", "-q", "-b", "html",
         "-d", str(out / "doctrees"), os.path.join(root, "docs"), str(out / "html")],
        capture_output=True, text=True, timeout=900, cwd=root,
        env=dict(os.environ, PYTHONPATH=os.pathsep.join([os.path.join(root, "src"), os.environ.get("PYTHONPATH", "")])))
    assert build.returncode == 0, (build.stdout + build.stderr)[-5000:]
    stderr = _KERNEL_LOG.sub("", build.stderr)
    assert "WARNING" not in stderr and "ERROR" not in stderr, stderr[-5000:]
    return out / "html"

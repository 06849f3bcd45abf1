"""The public API is typed (PEP 561: ``py.typed``) and mypy finds it clean.

mypy runs with the ``[tool.mypy]`` section of pyproject.toml (the modules of ``import memforecast as mf``,
docs/design.md §4), as CI runs it through the README's test command; its cache lives in the temporary
directory, so a second run takes seconds. A user's script that misuses the API is caught, which shows that
type checkers see the names the lazy ``memforecast/__init__.py`` imports on first use.
"""

import importlib.util
import os
import subprocess
import sys
import tempfile
import tomllib

import pytest

ROOT = os.path.normpath(os.path.join(os.path.dirname(__file__), ".."))
CACHE = os.path.join(tempfile.gettempdir(), "memforecast-mypy-cache")

needs_mypy = pytest.mark.skipif(importlib.util.find_spec("mypy") is None,
                                reason="mypy is not installed (pip install -e '.[test]' installs it)")


def _mypy(*args):
    env = dict(os.environ, PYTHONPATH=os.path.join(ROOT, "src"))
    return subprocess.run([sys.executable, "-m", "mypy", "--cache-dir", CACHE, *args], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=300)


def test_the_package_ships_its_type_hints():
    assert os.path.isfile(os.path.join(ROOT, "src", "memforecast", "py.typed"))
    with open(os.path.join(ROOT, "pyproject.toml"), "rb") as handle:
        project = tomllib.load(handle)
    assert "py.typed" in project["tool"]["setuptools"]["package-data"]["memforecast"]
    assert any(req.startswith("mypy") for req in project["project"]["optional-dependencies"]["test"])


@needs_mypy
def test_the_public_api_is_clean_under_mypy():
    result = _mypy()  # the files of [tool.mypy]
    assert result.returncode == 0, result.stdout + result.stderr
    assert "Success: no issues found" in result.stdout


@needs_mypy
def test_mypy_sees_the_lazy_api_and_catches_its_misuse(tmp_path):
    script = tmp_path / "user.py"
    script.write_text(
        "import memforecast as mf\n"
        "from memforecast.physics.params import Binary\n"
        "result: mf.SNRResult = mf.compute_snr(Binary(1e6, 1.5, 0.4, 0.4, 1e4), model='IMRPhenomTHM')\n"
        "snr: float = result.snr_mem\n"
        "grid: mf.SNRGrid = mf.load_grid('default')\n"
        "name: int = mf.run_thresholds().bf_noise\n"          # a str
        "mf.run_fisher(1e6, 1.5, 0.4, 0.4, 1e4, 1.0, 0.0, 0.0, ra=0.7, dec=0.3, memory='no')\n")  # a bool
    result = _mypy(str(script))
    errors = [line for line in result.stdout.splitlines() if ": error:" in line]
    assert result.returncode == 1, result.stdout + result.stderr
    assert [line.split(":")[1] for line in errors] == ["6", "7"], result.stdout
    assert "has no attribute" not in result.stdout  # every name of mf is seen

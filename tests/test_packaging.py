"""The wheel carries the shipped data, and an installed package finds it from any directory."""

import json
import os
import shutil
import subprocess
import sys
import zipfile

import pytest

from memforecast.runtime import resources

ROOT = os.path.normpath(os.path.join(os.path.dirname(__file__), ".."))
has_data = pytest.mark.skipif(not os.path.isfile(os.path.join(ROOT, "grids", "default.parquet")),
                              reason="no shipped grid in this checkout")


@pytest.fixture(scope="module")
def wheel(tmp_path_factory):
    """A wheel built from this checkout with the interpreter's own setuptools (no network)."""
    pytest.importorskip("setuptools")
    pytest.importorskip("wheel")
    out = tmp_path_factory.mktemp("wheel")
    build = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q",
                            "-w", str(out), ROOT], capture_output=True, text=True, timeout=600)
    assert build.returncode == 0, build.stderr
    shutil.rmtree(os.path.join(ROOT, "build"), ignore_errors=True)  # setuptools' scratch copy
    (path,) = out.glob("memforecast-*.whl")
    return path


@has_data
def test_wheel_carries_the_default_grid_and_every_preset_file(wheel):
    names = set(zipfile.ZipFile(wheel).namelist())
    shipped = [n for n in names if n.startswith("memforecast/shipped/")]
    assert "memforecast/shipped/grids/default.parquet" in names
    assert "memforecast/shipped/grids/default.toml" in names and "memforecast/shipped/grids/README.md" in names
    for preset in sorted(os.listdir(os.path.join(ROOT, "catalogs"))):
        directory = os.path.join(ROOT, "catalogs", preset)
        if os.path.isdir(directory):
            for name in os.listdir(directory):
                assert f"memforecast/shipped/catalogs/{preset}/{name}" in names
    with zipfile.ZipFile(wheel) as archive:
        assert archive.read("memforecast/shipped/grids/default.parquet") == \
            open(os.path.join(ROOT, "grids", "default.parquet"), "rb").read()
    assert not any("/tests/" in n or n.startswith("tests/") for n in names)
    assert len(shipped) == 3 + 1 + sum(len(os.listdir(os.path.join(ROOT, "catalogs", p)))
                                       for p in os.listdir(os.path.join(ROOT, "catalogs"))
                                       if os.path.isdir(os.path.join(ROOT, "catalogs", p)))


def unpacked(wheel, tmp_path):
    """The wheel unpacked as pip installs it, an empty working directory, and an environment that sees only it."""
    site = tmp_path / "site"
    zipfile.ZipFile(wheel).extractall(site)
    empty = tmp_path / "empty"
    empty.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("MEMFORECAST_GRID", "MEMFORECAST_CATALOGS", "PYTHONPATH")}
    env["PYTHONPATH"] = str(site)
    return site, empty, env


@has_data
def test_installed_wheel_finds_its_data_from_an_empty_directory(wheel, tmp_path):
    """Outside the source tree: the packaged grid and presets are found, with no third-party warning."""
    site, empty, env = unpacked(wheel, tmp_path)
    code = ("import json, memforecast, memforecast.runtime.resources as r; from memforecast.population.catalogs import load_models; "
            "from memforecast.grid.schema import read_grid; "
            "print(json.dumps({'package': memforecast.__file__, 'grid': r.default_grid_path(), "
            "'catalogs': r.default_catalog_root(), 'models': len(load_models()), "
            "'checksum': read_grid(r.default_grid_path())[2]['data_checksum']}))")
    run = subprocess.run([sys.executable, "-W", "error::UserWarning", "-c", code], cwd=empty, env=env,
                         capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    found = json.loads(run.stdout)
    assert found["package"].startswith(str(site))
    assert found["grid"] == str(site / "memforecast" / "shipped" / "grids" / "default.parquet")
    assert found["catalogs"] == str(site / "memforecast" / "shipped" / "catalogs")
    assert found["models"] == 8 and len(found["checksum"]) == 64
    # the environment still overrides the packaged data
    moved = tmp_path / "other.parquet"
    shutil.copyfile(found["grid"], moved)
    env_override = dict(env, MEMFORECAST_GRID=str(moved), MEMFORECAST_CATALOGS=str(empty))
    override = subprocess.run([sys.executable, "-c", "import memforecast.runtime.resources as r; "
                               "print(r.default_grid_path()); print(r.default_catalog_root())"],
                              cwd=empty, env=env_override, capture_output=True, text=True, timeout=120)
    assert override.stdout.split() == [str(moved), str(empty)]


@pytest.mark.slow  # ~30 s: the unpacked package compiles its numba kernels afresh
@has_data
def test_installed_wheel_runs_snr_grid_from_an_empty_directory(wheel, tmp_path):
    site, empty, env = unpacked(wheel, tmp_path)
    snr = subprocess.run([sys.executable, "-W", "error::UserWarning", "-m", "memforecast", "snr", "--grid", "--json"],
                         cwd=empty, env=env, capture_output=True, text=True, timeout=600)
    assert snr.returncode == 0, snr.stderr
    out = json.loads(snr.stdout)
    assert out["grid"] == str(site / "memforecast" / "shipped" / "grids" / "default.parquet")
    assert out["snr_mem"] == pytest.approx(16.3, rel=0.03)   # the reference binary, all modes and terms


def test_source_tree_lookup_and_overrides(monkeypatch):
    monkeypatch.delenv("MEMFORECAST_GRID", raising=False)
    monkeypatch.delenv("MEMFORECAST_CATALOGS", raising=False)
    assert os.path.normpath(resources.default_grid_path()).endswith(os.path.join("grids", "default.parquet"))
    assert os.path.basename(os.path.normpath(resources.default_catalog_root())) == "catalogs"
    monkeypatch.setenv("MEMFORECAST_GRID", "/some/where.parquet")
    assert resources.default_grid_path() == "/some/where.parquet"
    with pytest.raises(ValueError, match="not a shipped data directory"):
        resources.shipped_path("nothing")


def test_missing_default_grid_is_one_clear_error(monkeypatch, tmp_path):
    from memforecast.grid import load_grid
    from memforecast.grid.schema import GridFileError

    monkeypatch.setenv("MEMFORECAST_GRID", str(tmp_path / "absent.parquet"))
    with pytest.raises(GridFileError, match=r"the default grid is missing at .*absent.parquet.*MEMFORECAST_GRID"):
        load_grid()


#: Import names that scripts/install_pyseobnr.sh and the ``[dask]`` extra's companion add, besides
#: the top-level modules of every distribution in the ``[build]`` and ``[test]`` extras.
ALSO_OPTIONAL = ("pyseobnr", "pygsl_lite", "distributed", "lal", "lalsimulation")

#: ``sys.modules[name] = None`` is Python's own way to make ``import name`` fail and
#: ``importlib.util.find_spec(name)`` say "not installed", as in an environment without it.
_HIDE_OPTIONAL = """
import sys
for name in {names!r}:
    sys.modules[name] = None
"""


def _requirement_name(requirement):
    import re

    return re.split(r"[<>=!\[ ;]", requirement, maxsplit=1)[0].lower().replace("_", "-")


def _optional_imports():
    """Top-level import names of the distributions the extras add (and :data:`ALSO_OPTIONAL`)."""
    import tomllib
    from importlib.metadata import packages_distributions

    with open(os.path.join(ROOT, "pyproject.toml"), "rb") as handle:
        extras = tomllib.load(handle)["project"]["optional-dependencies"]
    optional = {_requirement_name(r) for requirements in extras.values() for r in requirements}
    names = {name for name, dists in packages_distributions().items()
             if any(d.lower().replace("_", "-") in optional for d in dists) and not name.startswith("_")}
    return sorted(names | set(ALSO_OPTIONAL))


def test_the_hidden_imports_are_the_extras_and_no_base_dependency():
    """What the next test hides: every extra's modules (h5py, dask, lisaorbits, ...), none of a base
    dependency (numpy, numba, threadpoolctl, ...)."""
    import tomllib

    with open(os.path.join(ROOT, "pyproject.toml"), "rb") as handle:
        base = {_requirement_name(r) for r in tomllib.load(handle)["project"]["dependencies"]}
    hidden = set(_optional_imports())
    assert {"h5py", "dask", "lisaorbits", "pytdi", "healpy", "pyseobnr", "pytest", "emcee"} <= hidden
    assert "threadpoolctl" in base  # provenance reads numpy's BLAS through it on every forecast
    assert not hidden & (base | {"numpy", "scipy", "numba", "pandas", "pyarrow", "astropy", "matplotlib"})


@has_data
def test_main_job_runs_with_only_the_declared_dependencies(tmp_path):
    """A plain ``pip install`` has no extra: the main job and ``snr --grid`` run with every optional
    package hidden from the import system (a base-path import of one would fail here, as it failed
    a plain install once with threadpoolctl)."""
    hide = tmp_path / "hide"
    hide.mkdir()
    (hide / "sitecustomize.py").write_text(_HIDE_OPTIONAL.format(names=_optional_imports()))
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(hide), os.path.join(ROOT, "src")]))
    probe = subprocess.run([sys.executable, "-c", "import h5py"], env=env, capture_output=True, text=True)
    assert probe.returncode != 0 and "ModuleNotFoundError" in probe.stderr  # the hiding works
    forecast = subprocess.run([sys.executable, "-m", "memforecast", "forecast", "--universes", "20", "--years", "4",
                               "--out", str(tmp_path / "out")], env=env, capture_output=True, text=True,
                              timeout=600, cwd=tmp_path)
    assert forecast.returncode == 0, forecast.stderr[-3000:]
    record = json.loads((tmp_path / "out" / "forecast.json").read_text())
    assert record["platform"]["versions"]["numpy"] and len(record["models"]) == 8
    snr = subprocess.run([sys.executable, "-m", "memforecast", "snr", "--grid", "--json"], env=env,
                         capture_output=True, text=True, timeout=600, cwd=tmp_path)
    assert snr.returncode == 0, snr.stderr[-3000:]
    assert json.loads(snr.stdout)["snr_mem"] > 0

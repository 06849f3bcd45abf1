"""Misuse a new user may try: each refused before any work, in one line naming the value and the fix."""

import os

import numpy as np
import pytest

from memforecast.population.catalogs import CatalogueError, parse_column_map, read_catalogue
from memforecast.cli import main
from memforecast.errors import InputError

HEADER = "z,m1,m2,chi1z,chi2z"
ROWS = ["2.0,1e6,5e5,0.1,0.2", "3.0,2e6,4e5,-0.3,0.5"]


def text_file(path, header=HEADER, rows=ROWS, extra=(), encoding="utf-8"):
    with open(path, "wb") as handle:
        handle.write("\n".join([header, *rows, *extra]).encode(encoding) + b"\n")
    return str(path)


# --- --columns: an empty value, a key given twice -----------------------------------------------------------

def test_a_column_map_entry_with_nothing_after_the_equals_sign_is_refused_up_front():
    with pytest.raises(CatalogueError, match=r"'z=': nothing after '='; give a column index or a header name"):
        parse_column_map("z=")
    with pytest.raises(CatalogueError, match=r"'table=': nothing after '='"):
        parse_column_map("z=0,table=")
    assert parse_column_map("z=0, m1=Mass1") == {"z": 0, "m1": "Mass1"}


def test_a_column_map_key_given_twice_is_refused_not_overwritten():
    with pytest.raises(CatalogueError, match=r"'z' is given twice \(z='Redshift' before\); keep one"):
        parse_column_map("z=Redshift,m1=1,z=0")


# --- text catalogues: duplicate header names, lines the csv module cannot split, Windows text ---------------

def test_a_header_naming_a_used_column_twice_is_refused_naming_both_columns(tmp_path):
    path = text_file(tmp_path / "year_0.csv", header="z,m1,m2,chi1z,m1")
    with pytest.raises(CatalogueError, match=r"year_0.csv: the header names 'm1' 2 times \(columns 2, 5\); "
                                             r"rename the duplicate, or choose one .*`columns=m1=1`"):
        read_catalogue(path)
    # the column map resolves it: the chosen column is read, the duplicate is then an unused extra column
    rows = [r + ",7.0" for r in ROWS]
    path = text_file(tmp_path / "year_1.csv", header="z,m1,m2,chi1z,chi2z,m1", rows=rows)
    catalogue = read_catalogue(path, columns={"m1": 1})
    assert catalogue.n_read == 2


def test_library_errors_name_their_parameter_and_the_command_line_shows_its_flag(tmp_path, capsys):
    """A library error names the Python parameter (``InputError.parameter``, in backticks); ``main`` shows
    the flag of ``cli.PARAMETER_FLAGS`` instead, also through a re-raise with a prefix or across a fork."""
    import pickle

    from memforecast.cli import PARAMETER_FLAGS
    from memforecast.errors import name_parameters, named_parameters
    from memforecast.physics.gaps import gap_setting
    from memforecast.runtime.staging import StagedOutput
    from memforecast.runtime.threads import set_threads

    path = text_file(tmp_path / "year_0.csv", header="z,m1,m2,chi1z,m1")
    errors = []
    for call in (lambda: set_threads(0), lambda: gap_setting("lisa-gap-realistic", 0.5),
                 lambda: StagedOutput(path, "forecast"), lambda: read_catalogue(path)):
        with pytest.raises(InputError) as caught:
            call()
        errors.append(caught.value)
        assert "--" not in str(caught.value) and caught.value.parameters
        assert all(f"`{name}" in str(caught.value) and name in PARAMETER_FLAGS for name in caught.value.parameters)
    assert str(errors[0]) == "`threads` must be >= 1, got 0" and errors[0].parameter == "threads"
    shown = [name_parameters(str(e), PARAMETER_FLAGS) for e in errors]
    assert shown[0] == "--threads must be >= 1, got 0"
    assert shown[1] == "--gaps lisa-gap-realistic and --duty-cycle 0.5 both given; choose one"
    assert shown[2].startswith(f"--out {path} is an existing file") and shown[3].endswith("(e.g. --columns m1=1)")
    # the parameter survives a pickle (a forked child's error) and a re-raise that wraps the message
    assert pickle.loads(pickle.dumps(errors[3])).parameter == "columns"
    try:
        try:
            raise errors[0]
        except InputError as error:
            raise InputError(f"forecast: {error}") from None
    except InputError as wrapped:
        assert named_parameters(wrapped) == ("threads",)
    # only the named parameters are renamed: other backticked text and unknown names stay
    assert name_parameters("`threads=2` and `other`", {"threads": "--threads"}) == "--threads 2 and `other`"
    assert main(["forecast", "--catalog", str(tmp_path), "--universes", "5", "--no-progress",
                 "--out", str(tmp_path / "out")]) == 2
    assert capsys.readouterr().err.rstrip().endswith("(e.g. --columns m1=1)")


def test_grid_and_run_checks_name_their_parameters_and_each_command_shows_its_own_flag(tmp_path, capsys):
    """The grid commands' and a run's checks name Python parameters (``commands.grids``, ``commands.forecast``);
    the command line shows the flag of the command that gave them: ``points`` is ``--points`` of ``grids
    validate`` but ``--validate`` of ``build-grid``, and ``store=False`` is ``--no-store``."""
    from memforecast.cli import PARAMETER_FLAGS
    from memforecast.commands import check_run_bounds, check_validation, grid_config
    from memforecast.errors import name_parameters

    for call, parameter, text in (
            (lambda: check_validation(points=0), "points", "`points=0`: the accuracy needs at least 1 point"),
            (lambda: check_validation(workers=0), "workers", "`workers=0`: give at least 1"),
            (lambda: grid_config(q_points=1), "q_points", "`q_points=1`: an axis needs at least 2 points"),
            (lambda: check_run_bounds(0, [4]), "universes", "`universes=0`: give 1 to 10,000,000 universes"),
            (lambda: check_run_bounds(5, [4, 101]), "years", "`years=101`: give whole mission years from 1 to 100")):
        with pytest.raises(InputError) as caught:
            call()
        assert str(caught.value).startswith(text) and caught.value.parameter == parameter and "--" not in text
    assert name_parameters("or pass `store=False`", PARAMETER_FLAGS) == "or pass --no-store"
    out = str(tmp_path / "never.parquet")
    for argv, shown in ((["grids", "validate", "default", "--points", "0"], "grids: error: --points 0: the accuracy"),
                        (["build-grid", "--validate", "0", "--out", out], "build-grid: error: --validate 0: the accuracy"),
                        (["build-grid", "--mass-points", "1", "--out", out], "error: --mass-points 1: an axis needs"),
                        (["build-grid", "--noise-budget", "nosuch", "--out", out], "error: build-grid: unknown noise"),
                        (["forecast", "--years", "4", "200"], "forecast: error: --years 200: give whole mission years")):
        assert main(argv) == 2
        assert shown in capsys.readouterr().err
    assert not os.path.exists(out)


def test_a_line_too_long_for_the_csv_module_names_its_line_not_a_traceback(tmp_path):
    path = text_file(tmp_path / "year_0.csv", extra=["1" * 200_000])
    with pytest.raises(CatalogueError, match=r"year_0.csv: line 4 \(200,000 characters\) cannot be split into "
                                             r"comma-separated fields .*not damaged or missing line breaks"):
        read_catalogue(path)


def test_a_windows_1252_file_gets_the_conversion_as_its_fix(tmp_path):
    path = text_file(tmp_path / "year_0.csv", header="# masses in Msun \u00b5\n" + HEADER, encoding="cp1252")
    with pytest.raises(CatalogueError, match=r"not a UTF-8 text file .*save it as UTF-8 \(e.g. `iconv -f cp1252"):
        read_catalogue(path)
    assert read_catalogue(text_file(tmp_path / "year_1.csv", header="# masses in Msun \u00b5\n" + HEADER)).n_read == 2


# --- $MEMFORECAST_CACHE naming a file ------------------------------------------------------------------------

def test_a_cache_variable_naming_a_file_is_refused_by_every_command_that_uses_the_cache(tmp_path, monkeypatch,
                                                                                        capsys):
    from memforecast.runtime.resources import cache_dir

    not_a_directory = tmp_path / "cache"
    not_a_directory.write_text("")
    monkeypatch.setenv("MEMFORECAST_CACHE", str(not_a_directory))
    with pytest.raises(InputError, match=r"MEMFORECAST_CACHE=.*cache is an existing file, not a directory"):
        cache_dir()
    assert main(["grids", "list"]) == 2
    assert "is an existing file, not a directory; point $MEMFORECAST_CACHE at a directory" in capsys.readouterr().err
    monkeypatch.setenv("MEMFORECAST_CACHE", str(tmp_path / "new"))
    assert cache_dir() == str(tmp_path / "new")


# --- the Python API: run values refused before any work ------------------------------------------------------

@pytest.mark.parametrize("keyword, value, message", [
    ("years", [-1], r"`years` must be a whole number >= 1, got -1"),
    ("years", [1.5], r"`years` must be a whole number >= 1, got 1.5"),
    ("years", [], r"`years` is empty"),
    ("universes", 0, r"`universes` must be a whole number >= 1, got 0"),
    ("orderings", 0, r"`orderings` must be a whole number >= 1, got 0"),
    ("seed", -1, r"seed -1: a seed is a whole number"),
    ("seed", 1.5, r"seed 1.5: a seed is a whole number"),
])
def test_run_forecasts_refuses_bad_run_values_as_input_errors(keyword, value, message):
    from memforecast.population.forecast import run_forecasts

    kwargs = {"years": [1], "universes": 5, "seed": 0, "orderings": 10, keyword: value}
    # no model or grid is touched: the values are refused first (a model list that would fail later is given)
    with pytest.raises(InputError, match=message) as error:
        run_forecasts(["not a model"], None, **kwargs)
    if keyword != "seed":  # the parameter as the caller typed it, for the CLI's flag
        assert error.value.parameters == (keyword,)


def test_run_forecasts_refuses_an_empty_model_list_and_takes_one_duration_as_a_number():
    from memforecast.population.forecast import check_run_values, run_forecasts

    with pytest.raises(InputError, match="no models to forecast"):
        run_forecasts([], None, [1], 5)
    assert check_run_values(4, 5, 0, "mean", 10) == (4,)
    assert check_run_values([np.int64(2), 3.0], 5, 0, "mean", 10) == (2, 3)


SHIPPED = os.path.join(os.path.dirname(__file__), "..", "grids", "default.parquet")


@pytest.mark.skipif(not os.path.isfile(SHIPPED), reason="no shipped grid in this checkout")
def test_grid_snr_names_a_nan_mass_instead_of_calling_it_outside_the_grid():
    from memforecast.grid.interp import GridRangeWarning, load_grid_file as load_grid

    grid = load_grid(SHIPPED)
    binary = dict(mass_msun=[1e6, 2e6], q=2.0, chi1z=0.3, chi2z=0.2, distance_mpc=1e4, inclination=1.0, phase=0.0,
                  psi=0.0, ra=1.0, dec=0.3)
    tot, _ = grid.snr(**binary)
    assert np.all(np.isfinite(tot))
    with pytest.raises(InputError, match=r"mass_msun=array of 2 is not a finite number \(first bad value: "
                                         r"element 1 = nan\)"):
        grid.snr(**{**binary, "mass_msun": [1e6, np.nan]})
    with pytest.raises(InputError, match=r"chi1z=nan is not a finite number"):
        grid.snr(**{**binary, "chi1z": np.nan})
    with pytest.warns(GridRangeWarning, match="outside the grid"):  # a real binary beyond the grid: NaN, counted
        tot, _ = grid.snr(**{**binary, "mass_msun": [1e6, 1e12]})
    assert np.isfinite(tot[0]) and np.isnan(tot[1])


@pytest.mark.skipif(not os.path.isfile(SHIPPED), reason="no shipped grid in this checkout")
def test_snr_outside_the_grid_names_the_binary_and_the_fix(capsys):
    assert main(["snr", "--grid", SHIPPED, "--mass", "1e12"]) == 2
    err = capsys.readouterr().err
    assert "the binary (detector-frame M=1e+12 Msun, q=" in err and "lies outside the grid on mass" in err
    assert "compute it directly without --grid" in err and len(err.strip().splitlines()) == 1


def test_run_forecasts_names_the_parameter_the_caller_typed_and_takes_the_old_spellings_once():
    """`universes=0` reads about `universes` in every layer; the old inner spellings (`n_universes`, ...) still
    work for one release with one DeprecationWarning naming the new one."""
    import warnings

    import memforecast as mf
    from memforecast.population.forecast import run_forecasts
    from memforecast.runtime import moved

    with pytest.raises(InputError, match=r"`universes` must be a whole number >= 1, got 0") as error:
        mf.run_forecasts(universes=0)
    assert error.value.parameters == ("universes",)
    moved._warned.clear()
    with pytest.warns(DeprecationWarning, match=r"run_forecasts\(n_universes=\.\.\.\) is now `universes=`"):
        with pytest.raises(InputError, match="`universes` must be a whole number >= 1, got 0"):
            run_forecasts(["not a model"], None, n_universes=0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the second call with the same old name does not warn again
        with pytest.raises(InputError, match="`orderings`"):
            run_forecasts(["not a model"], None, n_universes=5, orderings=0)
    with pytest.raises(InputError, match="`n_universes` is the old name of `universes`: give `universes` only"):
        run_forecasts(["not a model"], None, universes=5, n_universes=5)

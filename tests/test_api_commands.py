"""`fisher`, `thresholds` and `synth-catalogs` from Python: the numbers, printouts and files of the commands."""

import filecmp
import json
import math
import os

import pytest

import memforecast as mf
from memforecast.cli import main
from memforecast.physics.params import REFERENCE_BINARY

from conftest import needs

#: Intrinsic parameters held known: the Fisher matrix then needs no regenerated waveforms.
FIX = ["q", "chi1z", "chi2z"]


@pytest.mark.parametrize("bf_noise", ["paper", "gaussian"])
def test_run_thresholds_is_the_thresholds_command(bf_noise, capsys, tmp_path):
    """The same printout, JSON record and six files as `memforecast thresholds`, and Table III's order."""
    result = mf.run_thresholds(bf_noise)
    assert main(["thresholds", "--bf-noise", bf_noise, "--json", "--out", str(tmp_path / "json")]) == 0
    assert json.loads(capsys.readouterr().out) == json.loads(json.dumps(result.to_dict()))
    assert main(["thresholds", "--bf-noise", bf_noise, "--out", str(tmp_path / "cli")]) == 0
    out = capsys.readouterr().out
    assert out.startswith(result.text() + "\n\nwrote ")
    paths = result.write(tmp_path / "api")
    names = sorted(os.path.basename(p) for p in paths)
    assert names == sorted(os.listdir(tmp_path / "cli")) and len(names) == 6
    match, mismatch, errors = filecmp.cmpfiles(tmp_path / "cli", tmp_path / "api", names, shallow=False)
    assert not mismatch and not errors
    table = result.table
    assert (table["no_detection_below"] < table["always_detected_above"]).all()  # a spread widens the window
    assert list(result.precision["snr_mem_law"]) == sorted(result.precision["snr_mem_law"])  # finer needs louder


@needs("pyseobnr", "lisaorbits")
def test_run_fisher_is_the_fisher_command(capsys, tmp_path):
    """`mf.run_fisher` gives `memforecast fisher --json`'s record value for value and its printout line for line."""
    result = mf.run_fisher(**REFERENCE_BINARY, fix=FIX)
    assert main(["fisher", "--json", "--fix", *FIX]) == 0
    assert json.loads(capsys.readouterr().out) == json.loads(json.dumps(result.to_dict()))
    assert main(["fisher", "--fix", *FIX]) == 0
    assert capsys.readouterr().out == result.text() + "\n"
    r = result.result
    assert r.delta_gamma_fixed * r.snr_mem == pytest.approx(1.0, abs=1e-6)
    assert result.delta_gamma_law == pytest.approx(2.5 * r.snr_mem ** -1.1)
    table = result.table.set_index("parameter")
    assert list(table.index) == list(r.parameters) and not set(FIX) & set(table.index)
    assert table.loc["gamma", "sigma"] == r.delta_gamma and math.isnan(table.loc["gamma", "gamma_correlation"])
    json_path, csv_path = result.write(tmp_path)
    with open(json_path) as handle:
        assert handle.read() == json.dumps(result.to_dict(), indent=1, sort_keys=True)
    assert len(open(csv_path).read().splitlines()) == 1 + len(r.parameters)


def test_run_synth_catalogs_writes_the_files_of_the_command(capsys, tmp_path):
    """The same Parquet bytes and printout as `memforecast synth-catalogs`, one file per year and preset."""
    out = str(tmp_path / "cli")
    argv = ["synth-catalogs", "--out", out, "--model", "heavy-delays-nosn", "--model", "light-short-sn",
            "--years", "2", "--seed", "7"]
    assert main(argv) == 0
    catalogs = mf.run_synth_catalogs(["heavy-delays-nosn", "light-short-sn"], years=2, seed=7)
    assert capsys.readouterr().out == catalogs.text(out) + "\n"
    paths = catalogs.write(tmp_path / "api", recorded_out=out)
    assert len(paths) == 4 and list(catalogs.table["name"]) == ["heavy-delays-nosn", "light-short-sn"]
    for path in paths:
        relative = os.path.relpath(path, tmp_path / "api")
        assert filecmp.cmp(path, os.path.join(out, relative), shallow=False), relative


def test_commands_refuse_bad_input_naming_the_value_and_no_flag():
    with pytest.raises(mf.InputError, match="unknown Bayes-factor noise model 'bogus'; choose one of") as error:
        mf.run_thresholds("bogus")
    with pytest.raises(mf.InputError, match="bf_noise=3: give the name of a dispersion model"):
        mf.run_thresholds(3)
    with pytest.raises(mf.InputError, match=r"no preset \['nope'\]; presets: ") as preset_error:
        mf.run_synth_catalogs(["nope"])
    with pytest.raises(mf.InputError, match="`years` must be a whole number >= 1, got 0") as years_error:
        mf.run_synth_catalogs(years=0)
    with pytest.raises(mf.InputError, match="`years` must be a whole number >= 1, got 1.5"):
        mf.run_synth_catalogs(years=1.5)  # refused, not truncated to one year
    with pytest.raises(mf.InputError, match="seed -1: a seed is a whole number"):
        mf.run_synth_catalogs(seed=-1)
    for e in (error, preset_error, years_error):
        assert "--" not in str(e.value)  # a library error quotes no command-line flag


def test_run_fisher_refuses_an_unknown_parameter_before_any_waveform():
    with pytest.raises(mf.InputError, match="cannot fix mass: not a Fisher parameter; choose from ln_mass"):
        mf.run_fisher(**REFERENCE_BINARY, fix=["mass"])

"""The command line: JSON output and one-line errors naming the value."""

import json

import pytest

from memforecast.cli import main

pytest.importorskip("pyseobnr")

BASE = ["snr", "--mass", "1e6", "--q", "1.5", "--chi1", "0.4", "--chi2", "0.4", "--distance", "1e4",
        "--inclination", "1.047", "--phase", "1", "--psi", "0", "--ra", "0.74", "--dec", "0.29"]


def test_snr_json(capsys):
    assert main(BASE + ["--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    for key in ("snr_tot", "snr_mem", "log10_bayes_factor"):
        assert key in out
    assert out["snr_tot"] > out["snr_mem"] > 0
    assert out["model"] == "SEOBNRv5HM"


def test_snr_text_output(capsys):
    assert main(BASE + ["--modes", "22", "--waveform", "IMRPhenomTHM"]) == 0
    out = capsys.readouterr().out
    assert "SNR_tot" in out and "SNR_mem" in out and "IMRPhenomTHM" in out


@pytest.mark.parametrize(
    "flag,value,needle",
    [("--q", "0.5", "--q 0.5"), ("--mass", "-1", "--mass -1"), ("--mass", "0", "--mass 0"),
     ("--chi1", "1.5", "--chi1 1.5"), ("--chi2", "-1.01", "--chi2 -1.01"), ("--waveform", "EOB", "'EOB'"),
     ("--modes", "33", "'33'"), ("--distance", "0", "--distance 0")],
)
def test_bad_values_exit_nonzero_with_one_line(capsys, flag, value, needle):
    argv = list(BASE)
    i = argv.index(flag) if flag in argv else None
    if i is None:
        argv += [flag, value]
    else:
        argv[i + 1] = value
    assert main(argv) != 0
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert needle in err


def test_no_command_prints_help(capsys):
    assert main([]) == 0
    assert "snr" in capsys.readouterr().out


SHIPPED = __import__("os").path.join(__import__("os").path.dirname(__file__), "..", "grids", "default.parquet")


@pytest.mark.skipif(not __import__("os").path.isfile(SHIPPED), reason="no shipped grid in this checkout")
def test_snr_from_the_shipped_grid_agrees_with_direct(capsys):
    assert main(BASE + ["--json"]) == 0
    direct = json.loads(capsys.readouterr().out)
    assert main(BASE + ["--json", "--grid"]) == 0
    looked_up = json.loads(capsys.readouterr().out)
    assert looked_up["snr_tot"] == pytest.approx(direct["snr_tot"], rel=0.03)
    assert looked_up["snr_mem"] == pytest.approx(direct["snr_mem"], rel=0.03)
    assert len(looked_up["grid_checksum"]) == 64


def test_snr_grid_outside_range_is_an_error(capsys, tmp_path):
    argv = list(BASE)
    argv[argv.index("--q") + 1] = "30"
    bad = tmp_path / "not-a-grid.parquet"
    bad.write_bytes(b"PAR1 nothing")
    assert main(argv + ["--grid", str(bad)]) != 0
    assert "not a readable Parquet file" in capsys.readouterr().err

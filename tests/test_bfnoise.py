"""The Bayes-factor noise study against the Gaussian-noise closed forms."""

import math

import numpy as np
import pytest

from memforecast.physics import bfnoise
from memforecast.physics.snr import ChannelSignals, inner_product


def toy_channels(rng, n_f=400):
    """A smooth memory-like spectrum in three channels, with a coloured PSD (no waveform package needed)."""
    f = np.geomspace(1e-4, 1e-1, n_f)
    w = np.gradient(f)
    psd = np.stack([1e-40 * (1 + (1e-3 / f) ** 4), 1.2e-40 * (1 + (1e-3 / f) ** 4), 1e-38 * np.ones(n_f)])
    mem = (1e-20 / (1 + (f / 3e-3) ** 2)) * np.exp(-2j * np.pi * f * 100.0)
    memory = np.stack([mem, 0.7j * mem, 0.05 * mem])
    return ChannelSignals(f_hz=f, weights_hz=w, oscillatory=10 * memory, memory=memory, psd=psd)


def test_noise_normalisation_gives_unit_variance_overlaps(rng):
    c = toy_channels(rng)
    h = c.memory
    noise = bfnoise.noise_realisations(rng, c.psd, c.weights_hz, 20000)
    overlaps = inner_product(noise, h, c.psd, c.weights_hz)
    norm = inner_product(h, h, c.psd, c.weights_hz)
    assert np.var(overlaps) / norm == pytest.approx(1.0, abs=4 * math.sqrt(2 / 20000))
    assert abs(np.mean(overlaps)) < 4 * math.sqrt(norm / 20000)


def test_delta_log_likelihood_is_the_difference_of_the_two_likelihoods(rng):
    c = toy_channels(rng)
    data = c.oscillatory + c.memory + bfnoise.noise_realisations(rng, c.psd, c.weights_hz, 3)

    def log10_l(h):
        r = data - h
        return -0.5 * inner_product(r, r, c.psd, c.weights_hz) / math.log(10)

    direct = log10_l(c.oscillatory + c.memory) - log10_l(c.oscillatory)
    np.testing.assert_allclose(bfnoise.delta_log10_likelihood(data - c.oscillatory, c.memory, c.psd, c.weights_hz),
                               direct, rtol=1e-9)


@pytest.fixture(scope="module")
def reference_study():
    pytest.importorskip("pyseobnr")
    from memforecast.physics.snr import binary_signal, channel_signals

    binary, signal, _ = binary_signal(1e6, 1.5, 0.4, 0.4, 1e4, math.pi / 3, 1.0, 0.0, ra=0.74, dec=0.29)
    return bfnoise.run_noise_study(channel_signals(signal, binary), 1e4, n_realisations=4000, seed=0,
                                   snr_mem_series=(1.0, 2.0, 4.0, 8.0))


def test_fitted_slope_and_spread_are_the_gaussian_ones(reference_study):
    s = reference_study
    assert s.mean_slope == pytest.approx(1 / (2 * math.log(10)), rel=0.02)
    assert s.sd_coefficient == pytest.approx(1 / math.log(10), rel=0.03)
    np.testing.assert_allclose(s.snr_mem, [1.0, 2.0, 4.0, 8.0], rtol=1e-9)


def test_memory_free_data_centre_and_false_detection_rate(reference_study):
    s = reference_study
    expected_mean = -s.null_snr_mem ** 2 / (2 * math.log(10))
    sd = s.null_snr_mem / math.log(10)
    assert np.mean(s.null_delta_log10_l) == pytest.approx(expected_mean, abs=4 * sd / math.sqrt(4000))
    assert abs(s.false_detection_rate - s.false_detection_prediction) <= 3 * s.false_detection_rate_err
    assert s.false_detection_prediction == pytest.approx(0.5 * math.erfc(2 * math.sqrt(math.log(10)) / math.sqrt(2)))


def test_bf_noise_cli_json(tmp_path, capsys):
    pytest.importorskip("pyseobnr")
    import json

    from memforecast.cli import main

    assert main(["bf-noise", "--realizations", "300", "--distances", "3e4", "6e4", "--json", "--out",
                 str(tmp_path)]) == 0
    out = json.loads(capsys.readouterr().out)
    for key in ("mean_slope", "sd_coefficient", "false_detection_rate", "false_detection_prediction"):
        assert key in out
    assert out["distances_mpc"] == [3e4, 6e4] and out["realizations"] == 300
    assert (tmp_path / "bf_noise.png").stat().st_size > 10_000
    assert main(["bf-noise", "--realizations", "5", "--out", str(tmp_path)]) == 2
    assert "--realizations 5: give at least 10" in capsys.readouterr().err


def test_too_few_realisations_are_named_by_the_parameter():
    """The library names its own parameter, not a command-line flag (the CLI checks its flag first)."""
    from memforecast.physics.bfnoise import run_noise_study
    from memforecast.errors import InputError

    with pytest.raises(InputError, match=r"^n_realisations=5: give at least 10") as error:
        run_noise_study(toy_channels(np.random.default_rng(1)), 1e4, 5)
    assert "--" not in str(error.value)


def test_linear_shortcut_equals_regenerated_residuals():
    """The study's projection of the normals gives the Delta log10 L of the full residual computation."""
    c = toy_channels(np.random.default_rng(5))
    snr_ref = math.sqrt(inner_product(c.memory, c.memory, c.psd, c.weights_hz))
    projection = bfnoise._memory_projection(c)
    for with_memory, scale in ((True, 0.7), (False, 1.9)):
        fast = bfnoise._study_at(np.random.default_rng(9), projection, snr_ref, c.psd.shape, scale, 150, with_memory)
        noise = bfnoise.noise_realisations(np.random.default_rng(9), c.psd, c.weights_hz, 150)
        residual = noise + c.memory * scale if with_memory else noise
        direct = bfnoise.delta_log10_likelihood(residual, c.memory * scale, c.psd, c.weights_hz)
        np.testing.assert_allclose(fast, direct, rtol=1e-9, atol=1e-9 * np.abs(direct).max())


def test_study_does_not_depend_on_the_number_of_threads():
    """The distances run on threads, each with its own stream: 1 and 2 threads give the same numbers."""
    from memforecast.grid import set_threads

    c = toy_channels(np.random.default_rng(4))
    studies = []
    try:
        for threads in (1, 2):
            set_threads(threads)
            studies.append(bfnoise.run_noise_study(c, 1000.0, n_realisations=300, seed=11).to_dict())
    finally:
        set_threads(None)
    assert studies[0] == studies[1]

"""Fisher matrix of the memory amplitude: exact limits, derivatives against differences, a sampler."""

import dataclasses
import json
import math

import numpy as np
import pytest

from memforecast.physics import fisher, snr
from memforecast.constants import MSUN_S
from memforecast.errors import InputError
from memforecast.physics.params import REFERENCE_BINARY

from conftest import needs, require

#: The tests that generate waveforms and evaluate the LISA response.
direct = needs("pyseobnr", "lisaorbits")

INTRINSIC_AND_SKY = ("ln_mass", "q", "chi1z", "chi2z", "ecliptic_longitude", "sin_ecliptic_latitude")


@pytest.fixture(scope="module")
def prepared():
    """The paper's reference binary: its signal and channel spectra."""
    require("pyseobnr", "lisaorbits")
    binary, signal, _ = snr.binary_signal(**REFERENCE_BINARY)
    return binary, signal, snr.channel_signals(signal, binary)


@pytest.fixture(scope="module")
def reference_fisher():
    require("pyseobnr", "lisaorbits")
    return fisher.fisher_matrix(1e6, 1.5, 0.4, 0.4, 1e4, math.pi / 3, 1.0, 0.0, ra=0.74, dec=0.29)


def _norm(x, channels):
    return math.sqrt(snr.inner_product(x, x, channels.psd, channels.weights_hz))


def test_gamma_alone_unknown_gives_inverse_snr_mem(reference_fisher):
    """delta_gamma with every other parameter known is 1/SNR_mem of compute_snr, to 1e-6."""
    direct = snr.compute_snr(mass_msun=1e6, q=1.5, chi1z=0.4, chi2z=0.4, distance_mpc=1e4, inclination=math.pi / 3,
                             phase=1.0, psi=0.0, ra=0.74, dec=0.29)
    assert reference_fisher.delta_gamma_fixed * direct.snr_mem == pytest.approx(1.0, abs=1e-6)
    assert reference_fisher.snr_tot == pytest.approx(direct.snr_tot, rel=1e-12)
    # the same with everything else fixed explicitly: a 1x1 matrix
    alone = fisher.fisher_matrix(1e6, 1.5, 0.4, 0.4, 1e4, math.pi / 3, 1.0, 0.0, ra=0.74, dec=0.29,
                                 fix=[p for p in fisher.PARAMETERS if p != "gamma"])
    assert alone.parameters == ("gamma",)
    assert alone.delta_gamma * direct.snr_mem == pytest.approx(1.0, abs=1e-6)
    # marginalising can only lose precision
    assert reference_fisher.delta_gamma >= reference_fisher.delta_gamma_fixed


def test_covariance_inverts_fisher_and_scales_with_distance(reference_fisher):
    """C F = 1; every error scales as d_L at fixed angles (F ~ 1/d_L^2), correlations unchanged."""
    r = reference_fisher
    assert np.allclose(r.covariance @ r.fisher, np.eye(len(r.parameters)), atol=1e-6)
    far = fisher.fisher_matrix(1e6, 1.5, 0.4, 0.4, 2e4, math.pi / 3, 1.0, 0.0, ra=0.74, dec=0.29)
    for p in r.parameters:
        assert far.sigma[p] == pytest.approx(2.0 * r.sigma[p], rel=0.05 if p in ("q", "chi1z", "chi2z") else 1e-6)
    assert far.delta_gamma_fixed == pytest.approx(2.0 * r.delta_gamma_fixed, rel=1e-9)


def test_mode_spectra_reproduce_channel_signals(prepared):
    """The mode-by-mode spectra recombine into exactly the spectra compute_snr weighs."""
    binary, signal, channels = prepared
    model = fisher.ExtrinsicModel(signal, binary, channels)
    total = channels.oscillatory + channels.memory
    assert _norm(model.spectrum(model.theta0) - total, channels) < 1e-10 * _norm(total, channels)


def _pipeline(signal, binary, channels, **changes):
    """Channel spectra (oscillatory + memory) of a changed binary, on the frequencies of ``channels``."""
    b = binary.with_(**changes)
    h_plus, h_cross, m_plus, m_cross = snr.polarization_spectra(signal, b, channels.grid)
    from memforecast.physics import response

    k, u, v = response.sky_basis(b.ecliptic_longitude, b.ecliptic_latitude)
    transfer = response.tdi_transfer(channels.f_hz, k, u, v, channels.constellation)
    return snr.channel_spectra(transfer, h_plus + m_plus, h_cross + m_cross)


def _finite_difference(name, signal, binary, channels, step):
    """Central difference of the full pipeline (compute_snr's functions) in one parameter."""
    v = fisher.parameter_values(binary)[name]
    if name in ("phase", "psi", "ecliptic_longitude"):
        return (_pipeline(signal, binary, channels, **{name: v + step})
                - _pipeline(signal, binary, channels, **{name: v - step})) / (2 * step)
    if name == "ln_distance":
        at = lambda x: _pipeline(signal, binary, channels, distance_mpc=math.exp(x))
    elif name == "cos_inclination":
        at = lambda x: _pipeline(signal, binary, channels, inclination=math.acos(x))
    elif name == "sin_ecliptic_latitude":
        at = lambda x: _pipeline(signal, binary, channels, ecliptic_latitude=math.asin(x))
    elif name == "time_shift":
        m_s = binary.mass_msun * MSUN_S
        at = lambda x: _pipeline(dataclasses.replace(signal, times=signal.times + x / m_s), binary, channels)
    elif name == "gamma":
        at = lambda x: _pipeline(dataclasses.replace(signal, memory_rate=signal.memory_rate * x), binary, channels)
    return (at(v + step) - at(v - step)) / (2 * step)


@pytest.mark.parametrize("name, step", [("ln_distance", 1e-4), ("cos_inclination", 1e-5), ("phase", 1e-5),
                                        ("psi", 1e-5), ("ecliptic_longitude", 1e-5), ("sin_ecliptic_latitude", 1e-5),
                                        ("time_shift", 1e-2), ("gamma", 1e-3)])
def test_analytic_derivative_matches_finite_difference(prepared, name, step):
    """Each analytic (or mode-coefficient / transfer) derivative agrees with differences of the pipeline."""
    binary, signal, channels = prepared
    derivative = fisher.signal_derivatives(signal, binary, channels, [name])[0][0]
    difference = _finite_difference(name, signal, binary, channels, step)
    assert _norm(derivative - difference, channels) < 1e-5 * _norm(derivative, channels)


def test_mass_derivative_matches_finite_difference(prepared):
    """d h / d ln M from the time moments equals differences of the spectrum at fixed physical frequency.

    The spectrum at another mass is needed on the same physical frequencies: it is evaluated by
    direct Fourier sums at ``M' f`` on a subset of the frequencies.
    """
    binary, signal, channels = prepared
    derivative = fisher.signal_derivatives(signal, binary, channels, ["ln_mass"])[0][0]
    pick = np.arange(0, channels.f_hz.size, 7)
    f = channels.f_hz[pick]

    def at(ln_mass):
        mass = math.exp(ln_mass)
        grid = snr.FrequencyGrid(f, snr.trapezoid_weights(f), f * mass * MSUN_S, np.empty(0, dtype=int),
                                 channels.grid.n_fft)
        h_plus, h_cross, m_plus, m_cross = snr.polarization_spectra(signal, binary.with_(mass_msun=mass), grid)
        return snr.channel_spectra(channels.transfer[..., pick], h_plus + m_plus, h_cross + m_cross)

    step = 1e-5
    ln_m = math.log(binary.mass_msun)
    difference = (at(ln_m + step) - at(ln_m - step)) / (2 * step)
    sub = dataclasses.replace(channels, psd=channels.psd[:, pick], weights_hz=np.ones(pick.size))
    assert _norm(derivative[:, pick] - difference, sub) < 1e-5 * _norm(difference, sub)


def test_numerical_derivatives_stable_under_step_halving(reference_fisher):
    """Halving the q and spin steps moves their derivatives by < 20 % and delta_gamma by < 1 %.

    The derivatives' change (found: 2.7 % q, 4.9 % chi1z, 12 % chi2z) is SEOBNRv5HM's own jitter
    under small parameter changes (~1e-3 of the signal, ~0.04 M in the phase 10 cycles before the
    peak); it grows as the step shrinks and lies mostly along the time and phase directions and the
    nearly degenerate chi1z - chi2z combination, which the marginalisation absorbs.
    """
    check = reference_fisher.step_check
    for name in fisher.INTRINSIC:
        assert check[name] < 0.2, (name, check[name])
    assert check["sigma"]["gamma"] < 1e-2
    for name in ("ln_distance", "cos_inclination", "psi", "sin_ecliptic_latitude"):
        assert check["sigma"][name] < 0.05, (name, check["sigma"][name])


def test_marginalised_errors_stable_under_step_halving_at_reference(reference_fisher):
    """With the segment start interpolated, halving the steps moves delta_gamma by < 0.1 % and the rest by < 2 %.

    Found (docs/fisher.md, Validation): delta_gamma 0.015 %, the errors of ln_mass, q and the spins
    0.2 - 0.5 %, of every other parameter but time_shift <= 0.63 %.  With the start counted from
    the first sample after the peak (jumping by ~2.6 M as q or a spin moved) they were 0.22 %
    and 1.7 - 60 % (chi1z 60 %, chi2z 53 %, ln_mass 8.5 %).  time_shift's error, set by the
    jittering peak time of the regenerated waveforms, still moves by ~10 %.
    """
    changes = reference_fisher.step_check["sigma"]
    assert changes["gamma"] < 1e-3
    for name, change in changes.items():
        if name != "time_shift":
            assert change < 0.02, (name, change)


@pytest.mark.slow
@direct
def test_marginalised_errors_stable_under_step_halving_near_reference():
    """Around the reference point the step-halving change of delta_gamma stays < 0.1 % at every point,
    and the median of the largest change of the ln_mass, q and spin errors < 10 %.

    Found at these seven points: delta_gamma <= 0.04 % (with the old, sample-snapped segment start up
    to 0.38 %); the largest intrinsic change per point 0.5 - 13 %, median 5 % (old: 12 - 60 %, median 28 %).
    """
    largest = []
    for q, chi1z, chi2z in ((1.5, 0.4, 0.4), (1.51, 0.4, 0.4), (1.5, 0.41, 0.4), (1.5, 0.4, 0.41),
                            (1.53, 0.43, 0.37), (1.47, 0.38, 0.42), (1.5, 0.45, 0.35)):
        r = fisher.fisher_matrix(1e6, q, chi1z, chi2z, 1e4, math.pi / 3, 1.0, 0.0, ra=0.74, dec=0.29)
        changes = r.step_check["sigma"]
        assert changes["gamma"] < 1e-3, ((q, chi1z, chi2z), changes["gamma"])
        largest.append(max(changes[p] for p in ("ln_mass", "q", "chi1z", "chi2z")))
    assert np.median(largest) < 0.1, largest


@direct
def test_equal_masses_use_one_sided_differences():
    """At q = 1 the q stencil stays inside q >= 1 and is still stable under halving."""
    r = fisher.fisher_matrix(1e6, 1.0, 0.4, 0.4, 1e4, math.pi / 3, 1.0, 0.0, ra=0.74, dec=0.29)
    assert r.step_check["sigma"]["gamma"] < 1e-2
    assert np.isfinite(r.sigma["q"]) and r.sigma["q"] > 0


@direct
def test_face_on_refused_naming_phase_and_psi():
    """Near face-on only phase + psi (or minus) enters: the matrix is refused, naming both."""
    with pytest.raises(InputError, match=r"phase.*psi|psi.*phase"):
        fisher.fisher_matrix(1e6, 1.5, 0.4, 0.4, 1e4, 1e-4, 1.0, 0.0, ra=0.74, dec=0.29, fix=fisher.INTRINSIC)
    with pytest.raises(InputError, match="cos iota"):
        fisher.fisher_matrix(1e6, 1.5, 0.4, 0.4, 1e4, 0.0, 1.0, 0.0, ra=0.74, dec=0.29, fix=fisher.INTRINSIC)
    with pytest.raises(InputError, match="not a Fisher parameter"):
        fisher.fisher_matrix(1e6, 1.5, 0.4, 0.4, 1e4, 1.0, 1.0, 0.0, ra=0.74, dec=0.29, fix=["distance"])


@direct
def test_without_memory_gamma_is_not_a_parameter():
    r = fisher.fisher_matrix(1e6, 1.5, 0.4, 0.4, 1e4, math.pi / 3, 1.0, 0.0, ra=0.74, dec=0.29, memory=False,
                             fix=fisher.INTRINSIC)
    assert "gamma" not in r.parameters and math.isnan(r.delta_gamma)


@direct
def test_cli_fisher_json():
    from memforecast.cli import main
    import contextlib
    import io

    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        assert main(["fisher", "--json", "--fix", "q", "chi1z", "chi2z"]) == 0
    record = json.loads(out.getvalue())
    assert record["delta_gamma_fixed"] * record["snr_mem"] == pytest.approx(1.0, abs=1e-6)
    assert set(record["sigma"]) == set(record["parameters"]) and "q" not in record["parameters"]
    assert set(record["gamma_correlation"]) == set(record["parameters"]) - {"gamma"}
    assert record["delta_gamma_law"] == pytest.approx(2.5 * record["snr_mem"] ** -1.1)
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        assert main(["fisher", "--inclination", "0.0001", "--fix", "q", "chi1z", "chi2z"]) == 2
    assert "phase" in err.getvalue() and "psi" in err.getvalue()


def _run_emcee(model, fisher_result, n_walkers=32, n_steps=1400, burn=400, seed=1):
    emcee = pytest.importorskip("emcee")
    rng = np.random.default_rng(seed)
    start = rng.multivariate_normal(model.theta0, fisher_result.covariance, size=n_walkers)
    start[:, 1] = np.clip(start[:, 1], -0.999, 0.999)
    sampler = emcee.EnsembleSampler(n_walkers, len(model.theta0), model.log_likelihood)
    sampler.run_mcmc(start, n_steps, progress=False)
    return sampler.get_chain(discard=burn, flat=True)


@pytest.mark.slow
@needs("emcee")
def test_fisher_agrees_with_emcee_on_the_extrinsic_set(prepared):
    """Reduced set (ln d_L, cos iota, phi, psi, dt, gamma), noise-free likelihood at SNR_mem = 16:
    Fisher widths within 10 % and correlations within 0.1 of the emcee posterior."""
    binary, signal, channels = prepared
    model = fisher.ExtrinsicModel(signal, binary, channels)
    result = fisher.fisher_matrix(1e6, 1.5, 0.4, 0.4, 1e4, math.pi / 3, 1.0, 0.0, ra=0.74, dec=0.29,
                                  fix=INTRINSIC_AND_SKY)
    assert result.parameters == fisher.EXTRINSIC and result.snr_mem >= 10
    chain = _run_emcee(model, result)
    widths = chain.std(axis=0)
    for i, p in enumerate(result.parameters):
        assert widths[i] == pytest.approx(result.sigma[p], rel=0.10), p
    sampled = np.corrcoef(chain.T)
    assert np.max(np.abs(sampled - result.correlation)) < 0.1


def test_population_draws_reproduce_the_forecast_universes():
    """The loud draws' re-derived angles give back the grid SNR_mem the universes drew them with."""
    from memforecast.population.catalogs import load_models
    from memforecast.grid import load_grid
    from memforecast.population.precision import SNR_MEM_CUT, draw_loud_events

    grid = load_grid()
    model = load_models(names=["heavy-short-sn"])[0]
    events, n_loud, _ = draw_loud_events(model, grid, events=25, years=4, universes=60, seed=3)
    assert events["event"].size == 25 and n_loud >= 25
    assert np.all(events["snr_mem_grid"] > SNR_MEM_CUT)
    prepared = grid.prepare(events["mass_msun"], events["q"], events["chi1z"], events["chi2z"], warn=False)
    _, snr_mem = grid.evaluate(prepared, np.arange(25), events["distance_mpc"], events["inclination"],
                               events["phase"], events["psi"], events["ecliptic_longitude"],
                               events["ecliptic_latitude"], events["t_c"])
    assert np.allclose(snr_mem, events["snr_mem_grid"], rtol=1e-10)
    with pytest.raises(InputError, match="only"):
        draw_loud_events(model, grid, events=10**7, years=4, universes=2, seed=3)


@direct
def test_precision_study_table(tmp_path, capsys):
    """Two events end to end through ``memforecast precision``: ratio = Fisher / law of the direct SNR_mem,
    fixed = 1/SNR_mem, counts from both, table, record and figure written."""
    import json

    import pandas as pd

    from memforecast.cli import main
    from memforecast.population.stats import PRECISION_LEVELS, amplitude_precision

    out = tmp_path / "precision"
    assert main(["precision", "--model", "heavy-short-sn", "--events", "2", "--years", "4", "--universes", "10",
                 "--seed", "1", "--workers", "1", "--threads", "1", "--out", str(out)]) == 0
    assert "delta_gamma Fisher / law" in capsys.readouterr().out
    t = pd.read_csv(out / "precision_heavy-short-sn.csv", keep_default_na=False)
    assert (t["error"] == "").all()
    assert np.allclose(t["delta_gamma_fixed"] * t["snr_mem"], 1.0, atol=1e-6)
    assert np.allclose(t["ratio"], t["delta_gamma"] / amplitude_precision(t["snr_mem"]), rtol=1e-7)
    assert np.allclose(t["snr_mem"], t["snr_mem_grid"], rtol=0.05)  # grid vs direct
    counts = json.loads((out / "precision_heavy-short-sn.json").read_text())["precision_counts"]
    assert [c["precision"] for c in counts] == list(PRECISION_LEVELS)
    assert counts[0]["fraction_fisher"] == np.mean(t["delta_gamma"] <= 0.25)
    assert (out / "precision_heavy-short-sn.png").stat().st_size > 5000

"""Direct SNR: exact scalings, limits, model agreement, the reference point, conventions."""

import math

import numpy as np
import pytest
from conftest import needs

from memforecast.physics import fourier
from memforecast.physics import snr as snr_module
from memforecast.constants import LN10
from memforecast.physics.snr import compute_snr, frequency_grid, log10_bayes_factor

#: The direct computation: SEOBNRv5HM (pyseobnr) and the constellation's orbits (lisaorbits).
direct = needs("pyseobnr", "lisaorbits")


@direct
def test_reference_point_orientation_values(reference):
    """Independent estimate at the paper's reference point: SNR_tot ~ 1.9e3, SNR_mem ~ 13.5
    (SEOBNRv5HM (2,2), first memory term, 10 cycles, EqualArmlengthOrbits at t = 0)."""
    result = compute_snr(**reference, modes="22", memory_terms="22")
    assert result.snr_tot == pytest.approx(1.9e3, rel=0.05)
    assert result.snr_mem == pytest.approx(13.5, rel=0.05)
    assert result.log10_bayes_factor == pytest.approx(result.snr_mem**2 / (2 * LN10))


@direct
def test_snr_scales_exactly_as_inverse_distance(reference):
    near = compute_snr(**{**reference, "distance_mpc": 2e3})
    far = compute_snr(**{**reference, "distance_mpc": 2e4})
    assert far.snr_tot * 10 == pytest.approx(near.snr_tot, rel=1e-12)
    assert far.snr_mem * 10 == pytest.approx(near.snr_mem, rel=1e-12)


@direct
def test_memory_snr_goes_as_sin_squared_inclination(reference):
    base = compute_snr(**{**reference, "inclination": math.pi / 2})
    for iota in (0.3, 1.0, 2.2):
        other = compute_snr(**{**reference, "inclination": iota})
        assert other.snr_mem == pytest.approx(base.snr_mem * math.sin(iota) ** 2, rel=1e-12)
    face_on = compute_snr(**{**reference, "inclination": 0.0})
    assert face_on.snr_mem == 0.0
    assert face_on.snr_tot == pytest.approx(face_on.snr_osc, rel=1e-12)


@direct
def test_memory_is_independent_of_phase_and_total_of_osc_plus_memory(reference):
    a = compute_snr(**{**reference, "phase": 0.0})
    b = compute_snr(**{**reference, "phase": 2.0})
    assert a.snr_mem == pytest.approx(b.snr_mem, rel=1e-12)
    for r in (a, b):  # triangle inequality of the inner product
        assert abs(r.snr_osc - r.snr_mem) <= r.snr_tot <= r.snr_osc + r.snr_mem


@direct
@needs("lalsimulation")
@pytest.mark.parametrize("mass", [1e5, 1e6, 1e7])
def test_seobnr_and_phenom_22_agree(reference, mass):
    kwargs = {**reference, "mass_msun": mass, "modes": "22", "memory_terms": "22"}
    eob = compute_snr(**kwargs, model="SEOBNRv5HM")
    phenom = compute_snr(**kwargs, model="IMRPhenomTHM")
    assert phenom.snr_tot == pytest.approx(eob.snr_tot, rel=0.10)
    assert phenom.snr_mem == pytest.approx(eob.snr_mem, rel=0.10)


@direct
def test_tdi_15_and_20_are_identical(reference):
    """docs/physics.md §5-§6: the full channel spectra (reduced transfer times ``full_tdi_factor``) and
    the full PSDs (``noise.psd``) differ between TDI 1.5 and 2.0 by ``|1 - D^4|^2 = 4 sin^2 2x``, and
    that factor cancels in the SNR: both generations' SNRs from the full quantities are compute_snr's.

    rtol 1e-12: the full path multiplies by the complex ``(1 - D^2)(1 - D^4)`` and divides by the
    closed-form ``4 sin^2 x 4 sin^2 2x``; their rounding differs by ~1e-16 / |sin 2x| per bin, and the
    bin nearest a zero of sin 2x (0.030, 0.060, 0.090 Hz) has |sin 2x| ~ 1e-3 here (measured: 1e-16)."""
    from memforecast.physics import noise, response

    binary, signal, _ = snr_module.binary_signal(**reference)
    c = snr_module.channel_signals(signal, binary)
    arm = c.constellation.arm_length_m
    full = {}
    for tdi in ("1.5", "2.0"):
        factor = response.full_tdi_factor(c.f_hz, tdi, arm)
        psd = np.stack([noise.psd(c.f_hz, ch, tdi, arm_length_m=arm) for ch in response.CHANNELS])
        osc, mem = c.oscillatory * factor, c.memory * factor
        snrs = [math.sqrt(snr_module.inner_product(x, x, psd, c.weights_hz)) for x in (osc + mem, mem, osc)]
        result = compute_snr(**reference, tdi=tdi)
        assert result.tdi == tdi
        np.testing.assert_allclose(snrs, [result.snr_tot, result.snr_mem, result.snr_osc], rtol=1e-12, err_msg=tdi)
        full[tdi] = mem, psd
    # the signal and the noise themselves differ between the generations, by the factor of Eq. (19)
    (mem_15, psd_15), (mem_20, psd_20) = full["1.5"], full["2.0"]
    extra = 4.0 * np.sin(2.0 * response.arm_phase(c.f_hz, arm)) ** 2
    assert extra.min() < 1e-5 and extra.max() > 3.9  # far from 1 over the band: ignoring `tdi` cannot pass
    np.testing.assert_allclose(psd_20 / psd_15, np.broadcast_to(extra, psd_15.shape), rtol=1e-9)
    np.testing.assert_allclose(np.abs(mem_20) ** 2, np.abs(mem_15) ** 2 * extra, rtol=1e-9,
                               atol=1e-12 * np.abs(mem_20).max() ** 2)


@direct
def test_result_converged_in_sampling_and_padding(reference, monkeypatch):
    base = compute_snr(**reference)
    fine = compute_snr(**reference, dt=0.25)
    assert fine.snr_tot == pytest.approx(base.snr_tot, rel=5e-3)
    assert fine.snr_mem == pytest.approx(base.snr_mem, rel=5e-3)
    monkeypatch.setattr(fourier, "PAD_FACTOR", 16)  # read by fourier.frequency_grid
    monkeypatch.setattr(fourier, "LOW_FREQUENCY_PER_DECADE", 200)
    padded = compute_snr(**reference)  # same cached waveform, denser frequency grid
    assert padded.snr_tot == pytest.approx(base.snr_tot, rel=2e-3)
    assert padded.snr_mem == pytest.approx(base.snr_mem, rel=2e-3)


@direct
def test_lowest_masses_are_memory_dominated(reference):
    """At M = 1e4 Msun the 10-cycle oscillatory signal lies above 0.1 Hz: only the memory is in band."""
    light = compute_snr(**{**reference, "mass_msun": 1e4})
    assert light.snr_mem > 0.9 * light.snr_tot


@direct
def test_source_frame_mass_is_redshifted(reference):
    detector = compute_snr(**reference)
    z = detector.redshift
    assert z == pytest.approx(1.368, abs=0.01)  # d_L = 10 Gpc in Planck15
    source = compute_snr(**{**reference, "mass_msun": 1e6 / (1 + z)}, mass_frame="source")
    assert source.mass_msun == pytest.approx(1e6, rel=1e-9)
    assert source.snr_tot == pytest.approx(detector.snr_tot, rel=1e-6)


@direct
def test_ecliptic_and_equatorial_sky_agree(reference):
    from memforecast.physics.response import equatorial_to_ecliptic

    lam, beta = equatorial_to_ecliptic(reference["ra"], reference["dec"])
    eq = compute_snr(**reference)
    kwargs = {k: v for k, v in reference.items() if k not in ("ra", "dec")}
    ecl = compute_snr(**kwargs, ecliptic_longitude=float(lam), ecliptic_latitude=float(beta))
    assert ecl.snr_tot == pytest.approx(eq.snr_tot, rel=1e-12)


@direct
def test_galactic_noise_lowers_snr_near_1e6(reference):
    quiet = compute_snr(**reference)
    noisy = compute_snr(**reference, galactic=True, observation_years=4.0)
    assert noisy.snr_mem < quiet.snr_mem
    assert noisy.snr_mem > 0.5 * quiet.snr_mem


def test_frequency_grid_covers_band_with_positive_weights():
    for mass in (1e4, 1e6, 1e8):
        grid = frequency_grid(2000, 0.5, mass)
        assert np.all(np.diff(grid.f_hz) > 0)
        assert grid.f_hz[0] == pytest.approx(1e-4, rel=1e-12)
        assert np.all(grid.weights_hz > 0)
        assert grid.weights_hz.sum() == pytest.approx(grid.f_hz[-1] - grid.f_hz[0], rel=1e-12)


def test_bayes_factor_threshold():
    """The mean log10 B is the paper's fit 0.2172 SNR_mem^2 (Sec. III C; docs/physics.md §9), and the
    default (`mean`) model claims memory (log10 B > 2) from the paper's SNR_mem = 3.034 on."""
    from memforecast.physics.dispersion import BAYES_FACTOR_TARGET, dispersion_model

    snr_mem = np.array([0.5, 3.0, 16.0])
    np.testing.assert_allclose(log10_bayes_factor(snr_mem), 0.2172 * snr_mem**2, rtol=1e-3)  # the fit's 4 digits
    mean = dispersion_model("mean")
    step = mean.snr_at_detection_probability(0.5, 1e6)
    assert BAYES_FACTOR_TARGET == 2.0 and step == pytest.approx(3.034, abs=0.002)
    assert log10_bayes_factor(step) == pytest.approx(BAYES_FACTOR_TARGET, rel=1e-12)
    assert mean.detection_probability(np.array([step * (1 - 1e-9), step * (1 + 1e-9)]), 1e6).tolist() == [0.0, 1.0]


@pytest.mark.parametrize(
    "change,match",
    [
        ({"mass_msun": 0.0}, "mass_msun=0.0"),
        ({"q": 0.9}, "q=0.9"),
        ({"chi1z": 1.1}, "chi1z=1.1"),
        ({"distance_mpc": -3.0}, "distance_mpc=-3.0"),
        ({"inclination": 4.0}, "inclination=4.0"),
    ],
)
def test_bad_parameters_are_refused_with_the_value(reference, change, match):
    with pytest.raises(ValueError, match=match):
        compute_snr(**{**reference, **change})


def test_sky_must_be_given_once(reference):
    kwargs = {k: v for k, v in reference.items() if k not in ("ra", "dec")}
    with pytest.raises(ValueError, match="sky position is needed"):
        compute_snr(**kwargs)
    with pytest.raises(ValueError, match="not both"):
        compute_snr(**reference, ecliptic_longitude=0.1, ecliptic_latitude=0.2)


@needs("lalsimulation", "lisaorbits")
def test_a_binary_record_gives_the_numbers_of_its_parameters(reference):
    """``compute_snr(Binary)`` and the eleven numbers of the reference binary: the same result, bit for bit."""
    from memforecast.physics.params import Binary

    sky = {k: reference.pop(k) for k in ("ra", "dec")}
    binary = Binary.from_equatorial(sky["ra"], sky["dec"], **reference)
    spelt = compute_snr(**reference, **sky, model="IMRPhenomTHM")
    record = compute_snr(binary, model="IMRPhenomTHM")
    assert record == spelt
    assert compute_snr(binary.with_(q=2.0), model="IMRPhenomTHM").snr_mem != spelt.snr_mem


def test_the_model_is_model_and_unknown_waveform_keywords_are_named(reference):
    """``waveform=`` (the CLI's --waveform) and a misspelt keyword are refused before any waveform work."""
    from memforecast.errors import InputError
    from memforecast.physics.params import Binary

    with pytest.raises(InputError, match=r"compute_snr\(\) takes no `waveform`: the waveform model is `model`") as e:
        compute_snr(**reference, waveform="IMRPhenomTHM")
    assert e.value.parameter == "waveform"
    with pytest.raises(InputError, match=r"no keyword `modle`; its waveform keywords are model, modes, .*dt") as e:
        compute_snr(**reference, modle="IMRPhenomTHM")
    assert e.value.parameters == ("modle",)
    binary = Binary(1e6, 1.5, 0.4, 0.4, 1e4)
    with pytest.raises(InputError, match=r"a Binary holds every parameter of the binary: drop `q`, `ra`, `dec`"):
        compute_snr(binary, q=2.0, ra=1.0, dec=0.2)
    with pytest.raises(InputError, match=r"a Binary's mass is detector-frame: drop `mass_frame='source'`"):
        compute_snr(binary, mass_frame="source")
    with pytest.raises(InputError, match=r"the binary needs `chi2z`, `distance_mpc`") as e:
        compute_snr(1e6, 1.5, 0.4, inclination=1.0, phase=0.0, psi=0.0, ra=1.0, dec=0.2)
    assert e.value.parameters == ("chi2z", "distance_mpc")

"""Direct SNR: exact scalings, limits, model agreement, the reference point, conventions."""

import math

import numpy as np
import pytest
from conftest import needs

from memforecast.physics import fourier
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
    a = compute_snr(**reference, tdi="1.5")
    b = compute_snr(**reference, tdi="2.0")
    assert a.snr_tot == b.snr_tot and a.snr_mem == b.snr_mem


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
    # log10 B = 2 at SNR_mem = sqrt(4 ln 10) = 3.035 (paper: 3.034)
    assert log10_bayes_factor(math.sqrt(4 * LN10)) == pytest.approx(2.0)
    assert math.sqrt(4 * LN10) == pytest.approx(3.034, abs=0.002)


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

"""Fast static-constellation TDI response against lisagwresponse + pytdi, and its invariances."""

import math

import numpy as np
import pytest

from conftest import needs, require

from memforecast.physics import noise, response
from memforecast.constants import LISA_ARM_LENGTH_M, SPEED_OF_LIGHT

SKIES = [(0.74, 0.29), (3.0, -1.2), (5.0, 0.8)]


@pytest.fixture(scope="module")
def constellation():
    require("lisaorbits")
    return response.constellation_at(0.0)


def test_constellation_geometry(constellation):
    x = constellation.positions_m
    assert np.allclose(x.mean(axis=0), 0.0, atol=1e-3)
    for r, s in response.LINKS:
        assert np.linalg.norm(x[r - 1] - x[s - 1]) == pytest.approx(LISA_ARM_LENGTH_M, rel=1e-3)
    # the constellation plane is inclined by 60 degrees to the ecliptic
    normal = np.cross(x[1] - x[0], x[2] - x[0])
    assert abs(normal[2]) / np.linalg.norm(normal) == pytest.approx(0.5, abs=0.01)


def test_sky_basis_is_orthonormal():
    k, u, v = response.sky_basis(1.1, -0.4)
    for a in (k, u, v):
        assert np.linalg.norm(a) == pytest.approx(1.0)
    assert abs(k @ u) < 1e-15 and abs(k @ v) < 1e-15 and abs(u @ v) < 1e-15


def test_equatorial_to_ecliptic_known_points():
    # the north ecliptic pole is at ra = 270 deg, dec = 90 deg - obliquity (23.44 deg)
    lam, beta = response.equatorial_to_ecliptic(math.radians(270.0), math.radians(90.0 - 23.4393))
    assert math.degrees(beta) == pytest.approx(90.0, abs=1e-3)
    # the vernal equinox is on both equators
    lam, beta = response.equatorial_to_ecliptic(0.0, 0.0)
    assert abs(beta) < 1e-4 and min(lam, 2 * math.pi - lam) < 1e-4


def test_link_filter_is_regular_along_the_arm(constellation):
    """k parallel to n: the exact limit of y_rs/H is -i pi f L/c exp(-i pi f (L + k.(xs + xr))/c)."""
    x = constellation.positions_m
    n = (x[0] - x[1]) / np.linalg.norm(x[0] - x[1])  # link 12: from 2 to 1
    f = np.array([1e-3, 3e-2])
    filters, _ = response.link_transfer(f, n, constellation)
    w = math.pi * f / SPEED_OF_LIGHT
    expected = -1j * w * LISA_ARM_LENGTH_M * np.exp(-1j * w * (LISA_ARM_LENGTH_M + n @ (x[0] + x[1])))
    assert np.all(np.isfinite(filters))
    assert np.allclose(filters[0], expected, rtol=1e-12)


def test_low_frequency_limit_of_a_link(constellation):
    """For f L/c << 1, y_rs -> -(i pi f L / c) H (the long-wavelength limit), whatever the sky."""
    k, _, _ = response.sky_basis(0.3, 0.2)
    f = np.array([1e-6])
    filters, _ = response.link_transfer(f, k, constellation)
    assert np.allclose(filters[:, 0], -1j * math.pi * f[0] * LISA_ARM_LENGTH_M / SPEED_OF_LIGHT, rtol=1e-3)


def test_t_channel_is_suppressed_at_low_frequency(constellation):
    k, u, v = response.sky_basis(2.0, 0.5)
    f = np.array([1e-4, 1e-3])
    transfer = response.tdi_transfer(f, k, u, v, constellation)
    assert np.all(np.abs(transfer[2]) < 1e-2 * np.abs(transfer[0]).max(axis=0))


def test_full_spectra_give_same_snr_for_tdi_15_and_20(constellation):
    """Full channel spectra over full PSDs (away from the zeros) equal the reduced ones, both generations."""
    f = np.geomspace(1e-4, 0.1, 3000)
    f = f[np.abs(f - np.round(f / 0.029979) * 0.029979) > 3e-4]
    k, u, v = response.sky_basis(0.7, 0.3)
    transfer = response.tdi_transfer(f, k, u, v, constellation)
    h_plus = f ** (-7.0 / 6.0) * np.exp(2j * np.pi * f * 300.0)
    h_cross = 0.5j * h_plus
    reduced = transfer[:, 0] * h_plus + transfer[:, 1] * h_cross
    snr = {}
    for tdi in ("1.5", "2.0"):
        full = reduced * response.full_tdi_factor(f, tdi)
        psd = np.stack([noise.psd(f, ch, tdi) for ch in "AET"])
        snr[tdi] = np.sum(np.abs(full) ** 2 / psd)
    psd_red = np.stack([noise.reduced_psd(f, ch) for ch in "AET"])
    # the generations' spectra and PSDs do differ, by |1 - D^4|^2 = 4 sin^2 2x (Eq. 19): the equality
    # below is the cancellation, not two copies of one quantity
    extra = 4.0 * np.sin(2.0 * response.arm_phase(f)) ** 2
    factor_15, factor_20 = response.full_tdi_factor(f, "1.5"), response.full_tdi_factor(f, "2.0")
    np.testing.assert_allclose(np.abs(factor_20) ** 2, np.abs(factor_15) ** 2 * extra, rtol=1e-9)
    np.testing.assert_allclose(noise.psd(f, "A", "2.0"), noise.psd(f, "A", "1.5") * extra, rtol=1e-9)
    assert np.ptp(extra) > 1.0
    assert snr["1.5"] == pytest.approx(snr["2.0"], rel=1e-10)
    assert snr["2.0"] == pytest.approx(np.sum(np.abs(reduced) ** 2 / psd_red), rel=1e-10)


@needs("lisaorbits")
def test_sky_averaged_response_against_random_skies_and_real_orbits():
    """Quadrature on an ideal triangle == Monte Carlo over isotropic skies with lisaorbits positions."""
    rng = np.random.default_rng(3)
    constellation = response.constellation_at(1.3e7)
    f = np.array([3e-4, 3e-3, 2e-2, 7e-2])
    n = 4000
    lam = rng.uniform(0, 2 * np.pi, n)
    beta = np.arcsin(rng.uniform(-1, 1, n))
    samples = np.empty((n, 3, f.size))
    for i in range(n):
        k, u, v = response.sky_basis(lam[i], beta[i])
        t = response.tdi_transfer(f, k, u, v, constellation)
        samples[i] = 0.5 * (np.abs(t[:, 0]) ** 2 + np.abs(t[:, 1]) ** 2)
    mean = samples.mean(axis=0)
    err = samples.std(axis=0) / math.sqrt(n)
    for j, ch in enumerate("AE"):
        quad = response.sky_averaged_response(f, ch)
        assert np.all(np.abs(quad - mean[j]) < 4 * err[j] + 2e-3 * mean[j]), ch
    # T (the Sagnac-like null channel) sees almost none of an isotropic background at low f
    assert np.all(response.sky_averaged_response(f[:2], "T") < 1e-2 * response.sky_averaged_response(f[:2], "A"))


@pytest.mark.parametrize("mass", [1e5, 1e6, 1e7])
@pytest.mark.parametrize("sky", SKIES)
def test_fast_response_agrees_with_lisagwresponse_and_pytdi(mass, sky, constellation):
    pytest.importorskip("pytdi")
    pytest.importorskip("lisagwresponse")
    pytest.importorskip("pyseobnr")
    from memforecast.physics import validation
    from memforecast.physics.params import Binary
    from memforecast.physics.snr import prepare_signal

    signal = prepare_signal("SEOBNRv5HM", 1.5, 0.4, 0.4, "all", "all")
    binary = Binary.from_equatorial(*sky, mass_msun=mass, q=1.5, chi1z=0.4, chi2z=0.4, distance_mpc=1e4,
                                    inclination=1.047, phase=1.0, psi=0.4)
    result = validation.compare_with_time_domain(signal, binary, constellation)
    for part in ("tot", "osc", "mem"):
        assert result[part]["ratio"] == pytest.approx(1.0, abs=0.03), part
        assert result[part]["overlap"] > 0.999, part


def test_fast_sky_conversion_matches_astropy():
    import astropy.units as u
    from astropy.coordinates import ICRS, BarycentricMeanEcliptic

    rng = np.random.default_rng(11)
    ra, dec = rng.uniform(0, 2 * math.pi, 200), np.arcsin(rng.uniform(-1, 1, 200))
    lon, lat = response.equatorial_to_ecliptic(ra, dec)
    ecl = ICRS(ra=ra * u.rad, dec=dec * u.rad).transform_to(BarycentricMeanEcliptic())
    dlon = np.angle(np.exp(1j * (lon - ecl.lon.to_value(u.rad))))
    assert np.all(np.abs(dlon * np.cos(lat)) < 1e-9) and np.allclose(lat, ecl.lat.to_value(u.rad), atol=1e-9)

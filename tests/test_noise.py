"""SciRD PSDs against independent closed forms; TDI common factors; Galactic noise."""

import math

import numpy as np
import pytest

from memforecast.physics import noise

C = 299792458.0
L = 2.5e9


def closed_form_a(f, tdi):
    """S_A written out independently (Babak et al. 2021; docs/physics.md §6), in a different order."""
    x = 2 * math.pi * f * L / C
    acc = (3e-15) ** 2 * (1 + (0.4e-3 / f) ** 2) * (1 + (f / 8e-3) ** 4) / (2 * math.pi * f * C) ** 2
    oms = (15e-12) ** 2 * (1 + (2e-3 / f) ** 4) * (2 * math.pi * f / C) ** 2
    value = 8 * math.sin(x) ** 2 * (2 * acc * (3 + 2 * math.cos(x) + math.cos(2 * x)) + oms * (2 + math.cos(x)))
    return value * (4 * math.sin(2 * x) ** 2 if tdi == "2.0" else 1.0)


def closed_form_t(f, tdi):
    x = 2 * math.pi * f * L / C
    acc = (3e-15) ** 2 * (1 + (0.4e-3 / f) ** 2) * (1 + (f / 8e-3) ** 4) / (2 * math.pi * f * C) ** 2
    oms = (15e-12) ** 2 * (1 + (2e-3 / f) ** 4) * (2 * math.pi * f / C) ** 2
    s = math.sin(x / 2) ** 2
    value = 32 * math.sin(x) ** 2 * s * (4 * acc * s + oms)
    return value * (4 * math.sin(2 * x) ** 2 if tdi == "2.0" else 1.0)


@pytest.mark.parametrize("tdi", ["1.5", "2.0"])
@pytest.mark.parametrize("f", [1.3e-4, 1e-3, 4.7e-3, 2.2e-2, 0.071])
def test_psd_matches_closed_form(f, tdi):
    assert noise.psd(f, "A", tdi) == pytest.approx(closed_form_a(f, tdi), rel=1e-12)
    assert noise.psd(f, "E", tdi) == pytest.approx(closed_form_a(f, tdi), rel=1e-12)
    assert noise.psd(f, "T", tdi) == pytest.approx(closed_form_t(f, tdi), rel=1e-12)


def test_known_magnitude_at_bucket():
    # Around 5 mHz the TDI 1.5 A-channel PSD of the SciRD model is ~1e-41 /Hz in
    # fractional frequency; a wrong unit (strain vs fractional frequency) is off by many decades.
    assert 1e-43 < noise.psd(5e-3, "A", "1.5") < 1e-39


def test_reduced_times_common_factor_is_full_psd():
    f = np.geomspace(1e-4, 0.1, 200)
    for tdi in ("1.5", "2.0"):
        for ch in "AET":
            full = noise.psd(f, ch, tdi)
            assert np.allclose(noise.reduced_psd(f, ch) * noise.common_tdi_factor(f, tdi), full, rtol=1e-13)


def test_tdi2_factor_has_in_band_zeros_and_reduced_psd_does_not():
    zeros = np.array([1, 2, 3]) * C / (4 * L)
    assert np.allclose(zeros, [0.030, 0.060, 0.090], atol=2e-4)
    assert np.all(noise.common_tdi_factor(zeros, "2.0") < 1e-20)
    assert np.all(noise.reduced_psd(zeros, "A") > 0)
    assert np.all(noise.reduced_psd(zeros, "T") > 0)


def test_t_channel_is_quiet_at_low_frequency():
    f = np.geomspace(1e-4, 1e-3, 10)
    assert np.all(noise.psd(f, "T") < 1e-2 * noise.psd(f, "A"))


def test_bad_inputs_name_the_value():
    with pytest.raises(ValueError, match="channel 'X'"):
        noise.psd(1e-3, "X")
    with pytest.raises(ValueError, match="TDI generation '3.0'"):
        noise.psd(1e-3, "A", tdi="3.0")
    with pytest.raises(ValueError, match="-0.001"):
        noise.psd(np.array([1e-3, -1e-3]), "A")


def test_galactic_strain_psd_fit_behaviour():
    f = np.geomspace(1e-4, 1e-2, 300)
    s1 = noise.galactic_strain_psd(f, 1.0)
    s4 = noise.galactic_strain_psd(f, 4.0)
    assert np.all(s1 >= 0) and np.all(s1[f < 3e-3] > 0)
    # longer observation resolves more binaries: the foreground shrinks
    assert np.all(s4 <= s1 * (1 + 1e-12))
    assert s4[-1] < 1e-3 * s4[0]
    # the knee f_k moves down with T as 10^(-0.27 log10 T - 2.47) (LISA TN, arXiv:2108.01167, Eq. 85-86):
    # at f = f_k the tanh factor is exactly 1, a width 0.31 mHz below it 1 + tanh(1), and the
    # smooth part is 0.5 * 1.14e-44 f^(-7/3) exp(-(f/f1)^1.8), log10 f1 = -0.25 log10 T - 2.70
    for years in (1.0, 4.0, 10.0):
        f_knee = 10 ** (-0.27 * math.log10(years) - 2.47)
        f_1 = 10 ** (-0.25 * math.log10(years) - 2.70)
        for f, tanh_factor in ((f_knee, 1.0), (f_knee - 0.31e-3, 1 + math.tanh(1.0))):
            smooth = 0.5 * 1.14e-44 * f ** (-7 / 3) * math.exp(-((f / f_1) ** 1.8))
            assert noise.galactic_strain_psd(f, years) == pytest.approx(smooth * tanh_factor, rel=1e-12)
    with pytest.raises(ValueError, match="observation_years"):
        noise.galactic_strain_psd(1e-3, 0.0)


def test_galactic_noise_raises_a_and_e_not_t():
    f = np.array([5e-4, 1e-3, 2e-3])
    with_gal = noise.psd(f, "A", galactic=True, observation_years=1.0)
    without = noise.psd(f, "A")
    assert np.all(with_gal > 1.5 * without)
    t_ratio = noise.psd(f, "T", galactic=True, observation_years=1.0) / noise.psd(f, "T")
    assert np.all(t_ratio < 1.01)


def test_common_tdi_factor_is_the_squared_modulus_of_the_complex_one():
    from memforecast.physics import response

    f = np.geomspace(1e-5, 0.5, 400)
    for tdi in ("1.5", "2.0"):
        assert np.allclose(noise.common_tdi_factor(f, tdi), np.abs(response.full_tdi_factor(f, tdi)) ** 2,
                           rtol=1e-9, atol=1e-30)
    with pytest.raises(ValueError, match="unknown TDI generation '3'"):
        response.full_tdi_factor(f, "3")


def independent_sky_averaged_responses(f, n_theta=48, n_phi=96):
    """Reduced R_X, R_A, R_E, R_T = <(|T+|^2 + |Tx|^2)/2> over the sky, computed here from the link
    model alone (docs/physics.md §5) on a Gauss-Legendre x uniform grid (not memforecast's Fibonacci table)."""
    f = np.asarray(f, dtype=float)[:, None, None]
    mu, w_mu = np.polynomial.legendre.leggauss(n_theta)
    phi = (np.arange(n_phi) + 0.5) * 2 * np.pi / n_phi
    mu, phi = np.meshgrid(mu, phi, indexing="ij")
    weights = (w_mu[:, None] / 2 / n_phi) * np.ones_like(phi)
    s = np.sqrt(1 - mu**2)
    k = np.stack([s * np.cos(phi), s * np.sin(phi), mu], axis=-1)  # propagation directions
    u = np.stack([mu * np.cos(phi), mu * np.sin(phi), -s], axis=-1)
    v = np.stack([-np.sin(phi), np.cos(phi), np.zeros_like(phi)], axis=-1)
    angles = 2 * np.pi * np.arange(3) / 3
    x_sc = L / math.sqrt(3) * np.stack([np.cos(angles), np.sin(angles), np.zeros(3)], axis=-1)
    delay = np.exp(-2j * np.pi * f * L / C)

    def link(r, e, pol):  # y_re: received at r, emitted at e
        n = (x_sc[r] - x_sc[e]) / L
        nu, nv, kn = u @ n, v @ n, k @ n
        xi = nu**2 - nv**2 if pol == "+" else 2 * nu * nv
        phase = np.exp(-1j * np.pi * f * (L + k @ (x_sc[r] + x_sc[e])) / C)
        return xi * (-1j * np.pi * f * L / C) * np.sinc(f * L * (1 - kn) / C) * phase

    def michelson(i, pol):  # reduced X_i: (y_ij + D y_ji) - (y_ik + D y_ki), j, k the next and previous
        j, kk = (i + 2) % 3, (i + 1) % 3
        return (link(i, j, pol) + delay * link(j, i, pol)) - (link(i, kk, pol) + delay * link(kk, i, pol))

    out = {}
    for pol in "+x":
        x, y, z = (michelson(i, pol) for i in range(3))
        channels = {"X": x, "A": (z - x) / math.sqrt(2), "E": (x - 2 * y + z) / math.sqrt(6),
                    "T": (x + y + z) / math.sqrt(3)}
        for name, value in channels.items():
            out[name] = out.get(name, 0) + 0.5 * np.sum(weights * np.abs(value) ** 2, axis=(1, 2))
    return out


def tn_six_link_sensitivity(f, r_x_reduced):
    """The TN's semi-analytic 6-link sky-averaged sensitivity (Eq. 42-43, as pycbc
    ``sensitivity_curve_lisa_semi_analytical`` writes it): (S_oms + S_acc (3 + cos 2x)) / (x^2 <F+^2>) / 2,
    with <F+^2> = R_X / (16 x^2 sin^2 x), i.e. the reduced R_X / (4 x^2)."""
    f = np.asarray(f, dtype=float)
    x = 2 * np.pi * f * L / C
    acc = (3e-15) ** 2 * (1 + (0.4e-3 / f) ** 2) * (1 + (f / 8e-3) ** 4) / (2 * np.pi * f * C) ** 2
    oms = (15e-12) ** 2 * (1 + (2e-3 / f) ** 4) * (2 * np.pi * f / C) ** 2
    fplus_sq = r_x_reduced / (4 * x**2)
    return (oms + acc * (3 + np.cos(2 * x))) / (x**2 * fplus_sq) / 2


FREQUENCIES = np.geomspace(2e-5, 2.4e-2, 37)  # below the first TDI 2.0 zero, 0.030 Hz


def test_independent_sky_average_is_the_tn_response():
    """The test's own average: <F+^2> -> 3/20 at low f (TN Eq. 39-40), and memforecast's table agrees."""
    from memforecast.physics import response

    r = independent_sky_averaged_responses(FREQUENCIES)
    x = 2 * np.pi * FREQUENCIES * L / C
    assert np.allclose((r["X"] / (4 * x**2))[:3], 3 / 20, rtol=1e-4)
    assert np.allclose((r["A"] / r["X"])[:3], 1.5, rtol=1e-4)  # A and E share X's power: R_A = R_X - R_XY
    for channel in noise.CHANNELS:
        mine = response.sky_averaged_response(FREQUENCIES, channel)
        assert np.allclose(mine, r[channel], rtol=3e-3), channel


@pytest.mark.parametrize("tdi", ["1.5", "2.0"])
@pytest.mark.parametrize("channel", ["A", "E", "T"])
def test_galactic_psd_is_self_consistent_with_the_sensitivity_the_fit_is_added_to(channel, tdi):
    """Issue 22: in every channel, P_gal / S_gal = S_instr / S_n, S_n the sensitivity the TN adds its fit to.

    S_n is the 6-link sky-averaged sensitivity, S_alpha / (2 R_alpha) seen through channel alpha, with
    R_alpha this test's own sky average and S_alpha the closed forms above.  For A and E it is the TN's
    Eq. 42-43 (built from X) wherever the foreground lives (to O(x^2): 0.2 % at 5 mHz), and it tends to
    the SciRD form (10/3)(S_oms + 4 S_acc)/x^2 (TN Eq. 114) at low f.  The one-channel convention
    (3.6, the fit read as a term of S_alpha / R_alpha) fails this by a factor 2.
    """
    f = FREQUENCIES
    r = independent_sky_averaged_responses(f)
    closed = closed_form_t if channel == "T" else closed_form_a
    s_instr = np.array([closed(fi, tdi) for fi in f])
    common = noise.common_tdi_factor(f, tdi)
    s_n = s_instr / (2 * r[channel] * common)
    s_gal = noise.galactic_strain_psd(f)
    assert np.all(s_gal[f < 5e-3] > 0)
    # P_gal = S_gal S_instr / S_n, written as a product (S_gal underflows to 0 above ~20 mHz)
    assert np.allclose(noise.galactic_psd(f, channel, tdi=tdi), s_gal * s_instr / s_n, rtol=3e-3, atol=0)
    # ... and the same in the total PSD that weighs the inner products
    total = noise.psd(f, channel, tdi=tdi, galactic=True)
    assert np.allclose(total, noise.psd(f, channel, tdi=tdi) + s_gal * s_instr / s_n, rtol=3e-3, atol=0)
    one_channel = noise.galactic_psd(f, channel, tdi=tdi, convention="one-channel")
    assert not np.allclose(one_channel[f < 5e-3], (s_gal * s_instr / s_n)[f < 5e-3], rtol=0.3, atol=0)
    if channel != "T":
        tn = tn_six_link_sensitivity(f, r["X"])
        band = f <= 5e-3
        assert np.allclose(s_n[band], tn[band], rtol=3e-3)
        x = 2 * np.pi * f * L / C
        acc = (3e-15) ** 2 * (1 + (0.4e-3 / f) ** 2) / (2 * np.pi * f * C) ** 2
        oms = (15e-12) ** 2 * (1 + (2e-3 / f) ** 4) * (2 * np.pi * f / C) ** 2
        assert np.allclose((s_n / ((10 / 3) * (oms + 4 * acc) / x**2))[:3], 1.0, rtol=1e-3)


@pytest.mark.parametrize("tdi", ["1.5", "2.0"])
def test_one_channel_convention_is_exactly_half(tdi):
    f = np.geomspace(1e-5, 0.02, 200)
    for channel in noise.CHANNELS:
        for years in (1.0, 4.0, 10.0):
            tn = noise.galactic_psd(f, channel, years, tdi=tdi, convention="tn-6link")
            one = noise.galactic_psd(f, channel, years, tdi=tdi, convention="one-channel")
            assert np.array_equal(one * 2, tn)
            assert np.array_equal(noise.galactic_psd(f, channel, years, tdi=tdi), tn)  # the default
    assert noise.galactic_channel_factor("tn-6link") == 2 * noise.galactic_channel_factor("one-channel")


def test_galactic_projection_at_low_frequency_tn_and_one_channel():
    """TDI 1.5 A and E at low f: 7.2 x^2 sin^2 x S_gal in the TN convention (default), 3.6 in the one-channel one."""
    f = np.array([1e-4, 2e-4])
    x = 2 * np.pi * f * 2.5e9 / 299792458.0
    for convention, value in (("tn-6link", 7.2), ("one-channel", 3.6)):
        for channel in ("A", "E"):
            psd = noise.galactic_psd(f, channel, tdi="1.5", convention=convention)
            assert np.allclose(psd / (x**2 * np.sin(x) ** 2 * noise.galactic_strain_psd(f)), value, rtol=2e-3)


def test_unknown_galactic_convention_names_the_known_ones():
    with pytest.raises(ValueError, match="unknown Galactic convention '20/3'.*'tn-6link', 'one-channel'"):
        noise.galactic_psd(1e-3, "A", convention="20/3")
    with pytest.raises(ValueError, match="unknown Galactic convention"):
        noise.psd(1e-3, "A", galactic=True, galactic_convention="six")


@pytest.mark.slow
def test_projection_matches_a_simulated_isotropic_background():
    """lisagwresponse StochasticBackground + pytdi on the static orbits: Welch PSDs of A, E, T equal
    the strain PSD times the projection (the quick configuration of scripts/validate_galactic.py)."""
    pytest.importorskip("lisagwresponse")
    pytest.importorskip("pytdi")
    pytest.importorskip("healpy")
    pytest.importorskip("lisaorbits")
    from memforecast.physics import response, validation

    runs = tuple((band, dt, duration / 10.0, segment) for band, dt, duration, segment in validation.STOCHASTIC_RUNS)
    check = validation.stochastic_projection_check(response.constellation_at(0.0), runs=runs, seed=3)
    ratio, sigma = check["ratio"], check["sigma"]
    assert check["f"][0] < 1.5e-4 and check["f"][-1] > 6e-3  # third-of-a-decade bands over 1e-4 .. 1e-2 Hz
    # every band within 4 sigma (3-6 % here), and A and E pooled over all bands within 3 %
    assert np.all(np.abs(ratio - 1.0) < 4.0 * sigma), ratio
    pooled = np.sum(ratio[:2] / sigma**2) / (2 * np.sum(1 / sigma**2))
    assert abs(pooled - 1.0) < 0.03, pooled

"""Mode sum and polarizations: LAL's harmonics and each backend's own polarizations."""

import math

import numpy as np
import pytest

from conftest import time_shift_overlap
from memforecast.physics import strain



@pytest.mark.parametrize("l,m", [(2, 2), (2, 1), (2, 0), (2, -2), (3, 3), (3, -2), (4, 4), (4, 3), (5, 5), (5, -5)])
def test_harmonics_match_lal(l, m):
    lal = pytest.importorskip("lal")
    for theta in (0.0, 0.4, math.pi / 2, 2.9, math.pi):
        for phi in (0.0, 1.3, -2.0):
            ours = complex(strain.spin_weighted_harmonic(-2, l, m, theta, phi))
            assert ours == pytest.approx(lal.SpinWeightedSphericalHarmonic(theta, phi, -2, l, m), abs=1e-12)


def test_memory_harmonic_closed_form():
    for iota in (0.0, 0.3, math.pi / 2, 2.5):
        assert strain.memory_coefficient(iota) == pytest.approx(
            complex(strain.spin_weighted_harmonic(-2, 2, 0, iota, 0.7)).real, abs=1e-14
        )
    assert strain.memory_coefficient(0.0) == 0.0


def test_polarization_rotation_preserves_power_and_composes():
    rng = np.random.default_rng(1)
    hp, hc = rng.normal(size=100), rng.normal(size=100)
    a, b = strain.rotate_polarization(hp, hc, 0.4)
    assert np.allclose(a**2 + b**2, hp**2 + hc**2)
    c, d = strain.rotate_polarization(*strain.rotate_polarization(hp, hc, 0.4), 0.3)
    e, f = strain.rotate_polarization(hp, hc, 0.7)
    assert np.allclose(c, e) and np.allclose(d, f)
    # psi -> psi + pi/2 flips the sign of both polarizations
    g, h = strain.rotate_polarization(hp, hc, 0.4 + math.pi / 2)
    assert np.allclose(g, -a) and np.allclose(h, -b)


def test_edge_on_aligned_spin_has_no_cross_polarization():
    """Reflection symmetry of a non-precessing binary: hx = 0 in the orbital plane, any phi_ref."""
    pytest.importorskip("lalsimulation")
    from memforecast.physics.waveforms import phenom

    _, modes = phenom.raw_modes(2.0, 0.3, -0.1, 0.022, 0.5)
    for phi in (0.0, 0.9, -2.2):
        hp, hc = strain.polarizations(modes, math.pi / 2, phi)
        assert np.abs(hc).max() < 1e-12 * np.abs(hp).max()


def test_face_on_22_is_circular():
    t = np.linspace(0, 100, 2001)
    h22 = np.exp(-0.3j * t)
    hp, hc = strain.polarizations({(2, 2): h22}, 0.0, 0.0)
    assert np.allclose(hp**2 + hc**2, (hp**2 + hc**2)[0], rtol=1e-12)


ANGLES = [(0.3, 0.0), (math.pi / 3, 1.0), (1.9, 2.5), (1.45, -0.8)]


@pytest.mark.parametrize("iota,phi", ANGLES)
def test_mode_sum_reproduces_pyseobnr_polarizations(iota, phi):
    pytest.importorskip("pyseobnr")
    lal = pytest.importorskip("lal")
    from pyseobnr.generate_waveform import GenerateWaveform

    mass, distance = 1e6, 1e3
    m_s = mass * lal.MTSUN_SI
    f22 = 0.022 / (math.pi * m_s)
    params = dict(mass1=mass * 0.6, mass2=mass * 0.4, spin1z=0.4, spin2z=-0.2, distance=distance, inclination=iota,
                  phi_ref=phi, f22_start=f22, f_ref=f22, deltaT=0.5 * m_s, approximant="SEOBNRv5HM",
                  ModeArray=[(2, 2), (2, 1), (3, 3), (3, 2), (4, 4), (4, 3)])
    generator = GenerateWaveform(params)
    hp_ref, hc_ref = generator.generate_td_polarizations()
    _, modes = generator.generate_td_modes()
    positive = {lm: h for lm, h in modes.items() if lm[1] > 0}
    hp, hc = strain.polarizations(positive, iota, phi)
    for ours, theirs in ((hp, hp_ref.data.data), (hc, hc_ref.data.data)):
        n = min(ours.size, theirs.size)
        assert time_shift_overlap(ours[:n], theirs[:n], max_lag=2) > 0.9999


@pytest.mark.parametrize("iota,phi", ANGLES)
def test_mode_sum_reproduces_lalsimulation_polarizations(iota, phi):
    ls = pytest.importorskip("lalsimulation")
    lal = pytest.importorskip("lal")
    from memforecast.physics.waveforms import phenom

    mass = 100.0
    m_s = mass * lal.MTSUN_SI
    omega = 0.022
    f22 = omega / (math.pi * m_s)
    distance = 1e6 * lal.PC_SI
    q, chi1, chi2 = 2.0, 0.3, -0.1
    hp_ref, hc_ref = ls.SimInspiralChooseTDWaveform(
        mass * q / (1 + q) * lal.MSUN_SI, mass / (1 + q) * lal.MSUN_SI, 0, 0, chi1, 0, 0, chi2, distance, iota, phi,
        0, 0, 0, 0.5 * m_s, f22, f22, lal.CreateDict(), ls.IMRPhenomTHM,
    )
    _, modes = phenom.raw_modes(q, chi1, chi2, omega, 0.5)
    hp, hc = strain.polarizations(modes, iota, phi)
    for ours, theirs in ((hp, hp_ref.data.data), (hc, hc_ref.data.data)):
        theirs = np.asarray(theirs) * distance / (mass * lal.MRSUN_SI)
        assert time_shift_overlap(ours, theirs, max_lag=4) > 0.9999
        assert np.abs(ours).max() == pytest.approx(np.abs(theirs).max(), rel=1e-3)


def test_wrong_convention_would_be_caught():
    """The overlap test is sensitive: the azimuth phi instead of pi/2 - phi drops it well below 0.9999."""
    pytest.importorskip("lalsimulation")
    from memforecast.physics.waveforms import phenom

    _, modes = phenom.raw_modes(2.0, 0.3, -0.1, 0.022, 0.5)
    hp, _ = strain.polarizations(modes, 1.0, 1.0)
    wrong, _ = strain.polarizations(modes, 1.0, math.pi / 2 - 1.0)
    assert time_shift_overlap(hp, wrong, max_lag=4) < 0.99

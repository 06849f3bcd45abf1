"""Waveform backends: one interface, one convention, the paper's segment."""

import math

import numpy as np
import pytest

from conftest import needs

from memforecast.physics import waveforms
from memforecast.physics.waveforms import generate_modes, segment, surrogate

#: Comparisons and conventions of the two installed backends (SEOBNRv5HM: pyseobnr; IMRPhenomTHM: lalsimulation).
both_backends = needs("pyseobnr", "lalsimulation")


@both_backends
@pytest.mark.parametrize("model", ["SEOBNRv5HM", "IMRPhenomTHM"])
def test_segment_convention(model):
    times, modes, (t_taper, taper_length) = generate_modes(model, 2.0, 0.3, -0.2, return_taper=True)
    assert set(modes) == set(waveforms.backend(model).MODES)
    assert np.allclose(np.diff(times), waveforms.DEFAULT_DT)
    # t = 0 at the peak of |h22| (to within the parabolic refinement)
    assert abs(times[np.argmax(np.abs(modes[(2, 2)]))]) <= waveforms.DEFAULT_DT
    # ten (2,2) cycles before the peak
    untapered = generate_modes(model, 2.0, 0.3, -0.2, taper=False)
    assert segment.cycles_before_peak(untapered[0], untapered[1][(2, 2)]) == pytest.approx(10.0, abs=0.05)
    # tapered from zero over one (2,2) cycle, untouched afterwards
    assert abs(modes[(2, 2)][0]) < 1e-12
    period = 2 * math.pi / np.abs(np.gradient(np.unwrap(np.angle(untapered[1][(2, 2)])), untapered[0]))[0]
    assert taper_length == pytest.approx(period, rel=0.02)
    after = times > t_taper + taper_length
    assert np.allclose(modes[(2, 2)][after], untapered[1][(2, 2)][after])
    # only m > 0
    assert all(m > 0 for _, m in modes)


@needs("pyseobnr")
def test_segment_start_is_n_cycles_before_the_interpolated_peak():
    """The 10 cycles are counted from the peak itself (t = 0, between samples), not from a sample.

    Counted from the first sample at or after the peak, the start moved by up to one sample's
    phase (~0.27 rad, ~2.6 M) as the parameters moved; the start must lie exactly
    2 pi n_cycles of (2,2) phase before the phase interpolated at t = 0, and move smoothly with q.
    """
    starts = []
    for q in (2.0, 2.02, 2.04, 2.06, 2.08):
        times, modes, (t_start, _) = generate_modes("SEOBNRv5HM", q, 0.3, -0.2, taper=False, return_taper=True)
        phase = np.unwrap(np.angle(modes[(2, 2)]))
        cycles = (np.interp(0.0, times, phase) - np.interp(t_start, times, phase)) / (2 * math.pi)
        assert abs(abs(cycles) - 10.0) < 2e-4
        starts.append(t_start)
    # the start drifts by ~0.65 M per 0.02 in q; a jump by a sample (0.5 M) would show in the steps
    steps = np.diff(starts)
    assert np.ptp(steps) < 0.2 * np.abs(steps).mean()


@both_backends
def test_22_selection_and_n_cycles():
    times, modes = generate_modes("SEOBNRv5HM", 1.5, 0.4, 0.4, modes="22", n_cycles=20, taper=False)
    assert list(modes) == [(2, 2)]
    assert segment.cycles_before_peak(times, modes[(2, 2)]) == pytest.approx(20.0, abs=0.05)


@both_backends
def test_backends_agree_on_the_22_mode():
    """SEOBNRv5HM and IMRPhenomTHM are both calibrated to NR: their (2,2) peaks agree to a few %."""
    _, eob = generate_modes("SEOBNRv5HM", 2.0, 0.2, 0.2, taper=False)
    _, phenom = generate_modes("IMRPhenomTHM", 2.0, 0.2, 0.2, taper=False)
    assert np.abs(eob[(2, 2)]).max() == pytest.approx(np.abs(phenom[(2, 2)]).max(), rel=0.03)


@both_backends
def test_seobnr_modes_are_lal_modes():
    """Our SEOBNRv5HM modes equal GenerateWaveform.generate_td_modes (LAL convention) up to M/d_L."""
    import lal
    from pyseobnr.generate_waveform import GenerateWaveform

    mass, distance = 1e6, 1e3
    omega = 0.022
    m_s = mass * lal.MTSUN_SI
    params = dict(mass1=mass * 0.6, mass2=mass * 0.4, spin1z=0.4, spin2z=0.4, distance=distance, inclination=0.0,
                  phi_ref=0.0, f22_start=omega / (math.pi * m_s), f_ref=omega / (math.pi * m_s), deltaT=0.5 * m_s,
                  approximant="SEOBNRv5HM", ModeArray=[(2, 2), (2, 1), (3, 3), (3, 2), (4, 4), (4, 3)])
    _, lal_modes = GenerateWaveform(params).generate_td_modes()
    from memforecast.physics.waveforms import seobnr

    _, ours = seobnr.raw_modes(1.5, 0.4, 0.4, omega, 0.5)
    scale = mass * lal.MRSUN_SI / (distance * 1e6 * lal.PC_SI)
    early = slice(0, 1000)  # the first 500 M, same start frequency and phase; later the two
    # runs dephase by ~0.1 rad because pyseobnr's integration depends weakly on its mass setting
    for lm, h in ours.items():
        theirs = lal_modes[lm]
        assert np.abs(h[early] * scale - theirs[early]).max() < 0.03 * np.abs(theirs[early]).max(), lm
        assert np.abs(h).max() * scale == pytest.approx(np.abs(theirs).max(), rel=1e-3), lm


@both_backends
def test_long_inspiral_option_and_its_limit():
    times, modes = generate_modes("SEOBNRv5HM", 1.5, 0.0, 0.0, f_start_hz=5e-4, mass_msun=1e6)
    assert segment.cycles_before_peak(times, modes[(2, 2)] + 1e-30) > 20
    with pytest.raises(ValueError, match="static-constellation response"):
        generate_modes("SEOBNRv5HM", 1.5, 0.0, 0.0, f_start_hz=1e-4, mass_msun=1e5)
    with pytest.raises(ValueError, match="mass_msun"):
        generate_modes("SEOBNRv5HM", 1.5, 0.0, 0.0, f_start_hz=1e-3)


def test_chirp_time_scaling():
    # Newtonian chirp time scales as M^(-5/3) at fixed frequency and as f^(-8/3)
    t1 = segment.chirp_time_s(1e6, 1.0, 1e-3)
    assert segment.chirp_time_s(2e6, 1.0, 1e-3) == pytest.approx(t1 * 2 ** (-5 / 3))
    assert segment.chirp_time_s(1e6, 1.0, 2e-3) == pytest.approx(t1 * 2 ** (-8 / 3))


def test_bad_intrinsic_values():
    with pytest.raises(ValueError, match="q=0.5"):
        generate_modes("SEOBNRv5HM", 0.5, 0.0, 0.0)
    with pytest.raises(ValueError, match="chi2z=1.2"):
        generate_modes("SEOBNRv5HM", 1.0, 0.0, 1.2)
    with pytest.raises(ValueError, match="unknown waveform model 'EOB'"):
        generate_modes("EOB", 1.0, 0.0, 0.0)
    with pytest.raises(ValueError, match="mode selection"):
        generate_modes("SEOBNRv5HM", 1.0, 0.0, 0.0, modes="33")


def test_planck_taper_shape():
    t = np.linspace(0, 10, 1001)
    w = segment.planck_taper(t, 2.0, 4.0)
    assert np.all(w[t <= 2.0] == 0) and np.all(w[t >= 6.0] == 1)
    assert np.all(np.diff(w) >= 0)
    assert w[np.searchsorted(t, 4.0)] == pytest.approx(0.5, abs=1e-9)


surrogate_present = any(__import__("os").path.isfile(p) for p in surrogate.candidate_paths())


@pytest.mark.skipif(surrogate_present, reason="the NRHybSur3dq8_CCE data file is present")
def test_surrogate_missing_data_says_where_and_how():
    pytest.importorskip("gwsurrogate")
    with pytest.raises(surrogate.SurrogateDataMissing) as info:
        generate_modes("NRHybSur3dq8_CCE", 2.0, 0.0, 0.0)
    message = str(info.value)
    assert "NRHybSur3dq8_CCE.h5" in message
    assert "surrogate_downloads" in message  # gwsurrogate's download directory
    assert "MEMFORECAST_SURROGATE_DIR" in message and "zenodo" in message


@pytest.mark.needs_surrogate_data
@pytest.mark.skipif(not surrogate_present, reason="needs the NRHybSur3dq8_CCE data file (cannot be downloaded here)")
def test_surrogate_modes_follow_the_convention():
    times, modes = generate_modes("NRHybSur3dq8_CCE", 2.0, 0.3, 0.3)
    assert (2, 0) not in modes and all(m > 0 for _, m in modes)
    assert abs(times[np.argmax(np.abs(modes[(2, 2)]))]) <= waveforms.DEFAULT_DT
    _, eob = generate_modes("SEOBNRv5HM", 2.0, 0.3, 0.3)
    assert np.abs(modes[(2, 2)]).max() == pytest.approx(np.abs(eob[(2, 2)]).max(), rel=0.03)


@both_backends
@pytest.mark.parametrize("model", ["SEOBNRv5HM", "IMRPhenomTHM"])
def test_orbital_phase_is_zero_at_the_peak(model):
    """phi_ref is measured from the orbital phase at t = 0: h22(0) ~ -|h22| (LAL sign), h33 on a fixed branch."""
    for q, chi in ((1.5, 0.0), (3.0, 0.6), (8.0, -0.6)):
        times, modes = generate_modes(model, q, chi, chi)
        i = np.searchsorted(times, 0.0)
        assert abs(np.angle(-modes[(2, 2)][i])) < 0.3
        assert abs(np.angle(modes[(3, 3)][i]) + 0.5) < 0.8  # near -0.5 rad at the peak


@both_backends
def test_backends_share_the_phase_convention():
    """At the peak, the relative phase of (3,3) and (2,2) agrees between SEOBNRv5HM and IMRPhenomTHM."""
    for q, chi in ((2.0, 0.2), (5.0, -0.3)):
        rel = []
        for model in ("SEOBNRv5HM", "IMRPhenomTHM"):
            times, modes = generate_modes(model, q, chi, chi)
            i = np.searchsorted(times, 0.0)
            rel.append(np.angle(modes[(3, 3)][i] / modes[(2, 2)][i] ** 1.5))
        assert abs(np.angle(np.exp(1j * (rel[0] - rel[1])))) < 0.3


def _early_odd_coefficients(q, chi1z, chi2z):
    """Early-inspiral (2,1) and (3,3) coefficients over |h22|, after the package's conditioning."""
    times, modes = generate_modes("SEOBNRv5HM", q, chi1z, chi2z, taper=False)
    phi, _ = segment.orbital_phase(times, modes[(2, 2)])
    early = slice(0, max(2, len(times) // 20))
    scale = np.mean(np.abs(modes[(2, 2)][early]))
    return {lm: np.mean(modes[lm][early] * np.exp(1j * lm[1] * phi[early])) / scale for lm in ((2, 1), (3, 3))}


@pytest.mark.parametrize("q,chi1z,chi2z", [(1.05, 0.9, -0.9), (1.05, -0.3, 0.0), (1.15, 0.3, -0.9), (2.0, -0.9, 0.9),
                                           (1.4, 0.9, 0.0), (6.0, 0.9, -0.9)])
def test_odd_modes_keep_their_pn_signs(q, chi1z, chi2z):
    """After the alignment, (3,3) and (2,1) have the signs of their leading PN amplitudes (segment Eq. S1),
    including where the (2,1) spin term wins over delta (it is then negative), whichever mode is stronger."""
    c = _early_odd_coefficients(q, chi1z, chi2z)
    times, modes = generate_modes("SEOBNRv5HM", q, chi1z, chi2z, taper=False)
    phi, _ = segment.orbital_phase(times, modes[(2, 2)])
    v = float(np.mean(np.abs(np.gradient(phi[:len(times) // 20], times[:len(times) // 20])))) ** (1 / 3)
    predicted = segment.odd_mode_amplitudes(q, chi1z, chi2z, v)
    assert c[(3, 3)].real > 0
    assert np.sign(c[(2, 1)].real) == np.sign(predicted[(2, 1)])


def test_odd_mode_convention_is_continuous_in_q():
    """Near q = 1 with unequal spins the (2,1) mode is spin-dominated and negative while (3,3) grows with
    delta: the relative sign of the odd and even modes must not jump as q crosses the point where (3,3)
    becomes the stronger (it did, between q = 1.10 and 1.15 at chi = (0.12, -0.87), before 2026-12-17)."""
    values = [_early_odd_coefficients(q, 0.12, -0.87)[(2, 1)].real for q in (1.0, 1.06, 1.10, 1.15, 1.27, 1.35)]
    assert all(v < 0 for v in values), values
    assert np.all(np.abs(np.diff(values)) < 0.3 * np.abs(values).max()), values

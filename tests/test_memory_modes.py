"""The energy-flux memory of any mode set (memforecast.physics.memory_modes; docs/physics.md §12).

Checks: the exact Wigner 3j symbols (against sympy's), the (2,2)-only coefficient (1/7) sqrt(5/(6 pi)), the
five-term limit (the sum's coefficients of the five products are the paper's, and a mode set that the
truncation covers gives the same (2,0) memory), the conjugate symmetry of the memory of an aligned-spin mode
set, rotation covariance (rotating the input modes with a Wigner D matrix rotates the memory the same way),
and agreement with sxs's ``J_E`` on modes of every m.
"""

import importlib.util
import math

import numpy as np
import pytest

import memforecast as mf
from memforecast.errors import InputError
from memforecast.physics.memory import MEMORY_TERMS, displacement_memory
from memforecast.physics.memory_modes import (coefficient_table, memory_mode_list, memory_mode_rates, pair_coefficient,
                                              wigner_3j)


def chirp_modes(ell_max=4, all_m=False, seed=0, n=3000):
    """Smooth chirping modes ``A_lm(t) exp(-i m phi(t))`` (a toy inspiral, no model needed).

    ``all_m=False``: the m > 0 modes of an aligned binary and their partners ``(-1)^l conj``; ``all_m=True``:
    every m with its own independent amplitude and phase offset (no symmetry, like a precessing binary's)."""
    rng = np.random.default_rng(seed)
    t = np.linspace(-1500.0, 50.0, n)
    tau = 1600.0 - t
    phi = -2.0 * (tau / 5.0) ** (5.0 / 8.0)
    envelope = (tau / 1600.0) ** (-0.25)
    modes = {}
    for l in range(2, ell_max + 1):
        for m in range(-l, l + 1):
            if not all_m and m <= 0:
                continue
            amplitude = (0.4 if (l, abs(m)) == (2, 2) else 0.05 / l) * (1.0 + 0.3 * rng.standard_normal())
            offset = rng.uniform(0, 2 * math.pi)
            modes[(l, m)] = amplitude * envelope * np.exp(-1j * (m if m else 1) * phi + 1j * offset)
    if not all_m:
        for (l, m), h in list(modes.items()):
            modes[(l, -m)] = (-1) ** l * np.conj(h)
    return t, modes


def test_wigner_3j_is_exact():
    """Known closed forms, and every symbol with j1, j2 <= 5 against sympy's exact values."""
    assert wigner_3j(2, 2, 2, 2, -2, 0) == pytest.approx(math.sqrt(2 / 35), rel=1e-15)
    assert wigner_3j(2, 2, 0, 2, -2, 0) == pytest.approx(1 / math.sqrt(5), rel=1e-15)
    assert wigner_3j(2, 2, 5, 2, -2, 0) == 0.0  # triangle
    assert wigner_3j(2, 2, 2, 1, 1, 0) == 0.0  # m1 + m2 + m3 != 0
    sympy_wigner = pytest.importorskip("sympy.physics.wigner", reason="sympy is not installed")
    worst = 0.0
    for j1 in range(2, 6):
        for j2 in range(2, 6):
            for j3 in range(abs(j1 - j2), j1 + j2 + 1):
                for m1 in range(-j1, j1 + 1):
                    for m2 in range(max(-j2, -j3 - m1), min(j2, j3 - m1) + 1):
                        exact = float(sympy_wigner.wigner_3j(j1, j2, j3, m1, m2, -m1 - m2))
                        worst = max(worst, abs(wigner_3j(j1, j2, j3, m1, m2, -m1 - m2) - exact))
    assert worst < 1e-15


def test_22_only_coefficient():
    """With (2, +-2) alone the (2,0) rate is (1/7) sqrt(5/(6 pi)) |dh22|^2: the first term of the five-term formula."""
    both = pair_coefficient(2, 2, 2, 2, 2) + pair_coefficient(2, -2, 2, -2, 2)
    assert both == pytest.approx(math.sqrt(5 / (6 * math.pi)) / 7, rel=1e-15)
    t, modes = chirp_modes(2)
    only22 = {lm: h for lm, h in modes.items() if abs(lm[1]) == 2}
    full = mf.memory_modes(t, only22, ell_max=4)
    five = displacement_memory(t, {(2, 2): only22[(2, 2)]}, "22")
    assert np.max(np.abs(full[(2, 0)] - five)) < 1e-13 * np.max(np.abs(five))
    assert np.max(np.abs(full[(2, 0)].imag)) < 1e-14 * np.max(np.abs(five))


def test_five_term_limit():
    """The sum's coefficients of the five products, folded with their m < 0 partners, are the paper's; and a mode
    set the truncation covers whole ({22, 21}: nothing else feeds (2,0)) gives the five-term (2,0) memory."""
    for name, (a, b, coefficient, kind) in MEMORY_TERMS.items():
        (l1, m1), (l2, m2) = a, b
        parity = (-1) ** (l1 + l2)
        forward = pair_coefficient(l1, m1, l2, m2, 2) + parity * pair_coefficient(l1, -m1, l2, -m2, 2)
        assert forward == pytest.approx(coefficient, rel=1e-14), name
        if kind == "cross":
            backward = pair_coefficient(l2, m2, l1, m1, 2) + parity * pair_coefficient(l2, -m2, l1, -m1, 2)
            assert backward == pytest.approx(coefficient, rel=1e-14), name
    t, modes = chirp_modes(2)
    covered = {lm: h for lm, h in modes.items() if lm[1] != 0}
    full = mf.memory_modes(t, covered)[(2, 0)]
    five = displacement_memory(t, {lm: h for lm, h in covered.items() if lm[1] > 0}, "all")
    assert np.max(np.abs(full - five)) < 1e-13 * np.max(np.abs(five))


def test_conjugate_symmetry_of_an_aligned_mode_set():
    """Input with h_{l,-m} = (-1)^l conj(h_lm) gives memory with the same symmetry; (l, 0) of even l is real."""
    t, modes = chirp_modes(4, seed=3)
    memory = mf.memory_modes(t, modes)
    scale = np.max(np.abs(memory[(2, 0)]))
    for (l, m), h in memory.items():
        assert np.max(np.abs(memory[(l, -m)] - (-1) ** l * np.conj(h))) < 1e-13 * scale, (l, m)
    for l in (2, 4):
        assert np.max(np.abs(memory[(l, 0)].imag)) < 1e-13 * scale


def test_no_symmetry_is_assumed():
    """Every mode given is used as given: changing only an m < 0 mode changes the memory."""
    t, modes = chirp_modes(3, all_m=True, seed=5)
    base = mf.memory_modes(t, modes)
    changed = dict(modes, **{})
    changed[(2, -2)] = 1.5 * modes[(2, -2)]
    after = mf.memory_modes(t, changed)
    assert abs(after[(2, 0)][-1] - base[(2, 0)][-1]) > 1e-3 * abs(base[(2, 0)][-1])
    assert set(base) == set(memory_mode_list(4))


def test_memory_is_electric_for_any_input():
    """The energy-flux memory is ``ethbar^2`` of a real potential, whatever the input: h^mem_{l,-m} = (-1)^m
    conj(h^mem_lm), so every (l, 0) memory mode is real, also for modes without symmetry (a precessing set)."""
    t, modes = chirp_modes(4, all_m=True, seed=5)
    memory = mf.memory_modes(t, modes)
    scale = np.max(np.abs(memory[(2, 0)]))
    for (l, m), h in memory.items():
        assert np.max(np.abs(memory[(l, -m)] - (-1) ** m * np.conj(h))) < 1e-13 * scale, (l, m)
    # the input's own symmetry, (-1)^l, is not what holds: the test can fail
    assert np.max(np.abs(memory[(3, 0)].imag)) < 1e-13 * scale and np.max(np.abs(memory[(3, 0)])) > 1e-3 * scale


def _rotate(modes, wigner, rotor, ell_max):
    """h'_{l m} = sum_m' D^l_{m', m}(R) h_{l m'} (spherical's 𝔇, the rotation of spin-weighted modes)."""
    import quaternionic

    D = wigner.D(quaternionic.array(rotor))
    out = {}
    for l in range(2, ell_max + 1):
        for m in range(-l, l + 1):
            total = 0.0
            for mp in range(-l, l + 1):
                if (l, mp) in modes:
                    total = total + D[wigner.Dindex(l, mp, m)] * modes[(l, mp)]
            out[(l, m)] = np.asarray(total) + np.zeros(len(next(iter(modes.values()))), dtype=complex)
    return out


def test_rotation_covariance():
    """The memory of rotated modes is the rotated memory (Wigner D of ``spherical``; l <= 4 in and out)."""
    spherical = pytest.importorskip("spherical", reason="spherical is not installed")
    pytest.importorskip("quaternionic", reason="quaternionic is not installed")
    t, modes = chirp_modes(4, all_m=True, seed=7)
    wigner = spherical.Wigner(4)
    axis = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    angle = 0.9
    rotor = np.r_[math.cos(angle / 2), math.sin(angle / 2) * axis]
    # the memory of l <= 4 modes has l up to 8: truncated at 4, it rotates within l (each l is closed)
    memory_then_rotate = _rotate(mf.memory_modes(t, modes, ell_max=4), wigner, rotor, 4)
    rotate_then_memory = mf.memory_modes(t, _rotate(modes, wigner, rotor, 4), ell_max=4)
    scale = max(np.max(np.abs(h)) for h in memory_then_rotate.values())
    for lm, h in memory_then_rotate.items():
        assert np.max(np.abs(rotate_then_memory[lm] - h)) < 1e-11 * scale, lm
    # and the test can fail: the conjugate matrix is not the rotation
    wrong = {lm: np.conj(h) for lm, h in modes.items()}
    assert not np.allclose(mf.memory_modes(t, wrong)[(2, 1)], memory_then_rotate[(2, 1)], atol=1e-3 * scale)


def test_coefficients_are_cached_once_per_mode_set():
    t, modes = chirp_modes(3, all_m=True)
    coefficient_table.cache_clear()
    mf.memory_modes(t, modes)
    mf.memory_modes(t, {lm: 2 * h for lm, h in modes.items()})
    info = coefficient_table.cache_info()
    assert info.misses == 1 and info.hits == 1


def test_bad_input_is_refused():
    t, modes = chirp_modes(2)
    with pytest.raises(InputError, match="ell_max"):
        mf.memory_modes(t, modes, ell_max=1)
    with pytest.raises(InputError, match="spin-memory"):
        mf.memory_modes(t, modes, terms="energy-flux+spin")
    with pytest.raises(InputError, match=r"\(2, 5\)"):
        mf.memory_modes(t, {(2, 5): modes[(2, 2)]})


@pytest.mark.skipif(importlib.util.find_spec("sxs") is None, reason="sxs is not installed (pip install sxs)")
def test_agrees_with_sxs_J_E():
    """Ours against sxs.waveforms.memory.J_E on modes of every m (no symmetry), per (l, m), final value and L2."""
    from memforecast.physics.validation import sxs_memory_modes

    t, modes = chirp_modes(4, all_m=True, seed=11, n=4000)
    ours = mf.memory_modes(t, modes, ell_max=4)
    theirs = sxs_memory_modes(t, modes, ell_max=4)
    final20 = abs(ours[(2, 0)][-1])
    for (l, m), h in ours.items():
        other = theirs[(l, m)]
        # relative to the mode's own size, or to the (2,0) memory for modes that hardly grow
        size = max(abs(other[-1]), 1e-2 * final20)
        assert abs(h[-1] - other[-1]) < 5e-3 * size, (l, m)
        assert np.linalg.norm(h - other) < 5e-3 * max(np.linalg.norm(other), 1e-2 * np.linalg.norm(ours[(2, 0)])), (l, m)


def test_sxs_harmonics_are_lal_harmonics():
    """sxs (through spherical) evaluates modes with the same -2Y_lm as LAL's convention (strain.py), so the modes can
    be handed to sxs as they are."""
    spherical = pytest.importorskip("spherical", reason="spherical is not installed")
    import quaternionic

    from memforecast.physics.strain import spin_weighted_harmonic

    wigner = spherical.Wigner(4)
    for theta, phi in ((0.3, 1.1), (1.2, -0.4), (2.9, 2.0)):
        rotor = quaternionic.array.from_spherical_coordinates(theta, phi)
        values = wigner.sYlm(-2, rotor)
        for l in range(2, 5):
            for m in range(-l, l + 1):
                assert values[wigner.Yindex(l, m)] == pytest.approx(
                    complex(spin_weighted_harmonic(-2, l, m, theta, phi)), abs=1e-12), (l, m)


def test_rates_feed_every_memory_mode_of_a_precessing_set():
    """Products of modes with m1 != m2 feed m != 0 memory: (2,2) x conj(2,1) reaches (2,1), (3,1), (4,1)."""
    fed = {(l, m) for i, j, f in coefficient_table(((2, 1), (2, 2)), 4) for l, m, _ in f}
    assert {(2, 1), (3, 1), (4, 1), (2, -1), (3, -1), (4, -1), (2, 0), (4, 0)} <= fed
    t, modes = chirp_modes(2, all_m=True)
    rates = memory_mode_rates(t, {(2, 2): modes[(2, 2)], (2, 1): modes[(2, 1)]})
    assert np.max(np.abs(rates[(3, 1)])) > 0 and np.max(np.abs(rates[(3, 3)])) == 0

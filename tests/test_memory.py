"""Displacement memory: agreement with gwmemory, term structure, scalings."""

import numpy as np
import pytest
from conftest import needs, require

from memforecast.physics.memory import MEMORY_TERMS, displacement_memory, memory_rate, memory_terms_used
from memforecast.physics.validation import gwmemory_h20
from memforecast.physics.waveforms import generate_modes


@pytest.fixture(scope="module")
def fine_modes():
    """SEOBNRv5HM modes at dt = 0.1 M, so that gwmemory's 2nd-order np.gradient is accurate too."""
    require("pyseobnr")
    cache = {}

    def get(q, chi):
        if (q, chi) not in cache:
            cache[(q, chi)] = generate_modes("SEOBNRv5HM", q, chi, chi, dt=0.1, taper=False)
        return cache[(q, chi)]

    return get


@pytest.mark.parametrize("q", [1.0, 3.0, 8.0])
@pytest.mark.parametrize("chi", [0.0, 0.6, -0.6])
@needs("gwmemory")
def test_memory_agrees_with_gwmemory(fine_modes, q, chi):
    times, modes = fine_modes(q, chi)
    ours = displacement_memory(times, modes)
    theirs = gwmemory_h20(times, modes)
    assert ours[-1] == pytest.approx(theirs[-1], rel=0.01)
    assert np.linalg.norm(ours - theirs) / np.linalg.norm(theirs) < 0.02


@needs("gwmemory")
def test_each_term_coefficient_against_gwmemory(fine_modes):
    """Isolate every balance-law term in both codes (cross terms by inclusion-exclusion)."""
    times, modes = fine_modes(3.0, 0.6)

    def ours(lms):
        sub = {lm: modes[lm] for lm in lms}
        return displacement_memory(times, sub)[-1] if memory_terms_used(sub) else 0.0

    def theirs(lms):
        return gwmemory_h20(times, {lm: modes[lm] for lm in lms})[-1]

    for name, (a, b, _, _) in MEMORY_TERMS.items():
        if a == b:
            mine, reference = ours([a]), theirs([a])
        else:
            mine = ours([a, b]) - ours([a]) - ours([b])
            reference = theirs([a, b]) - theirs([a]) - theirs([b])
        assert abs(mine) > 0, name
        assert mine == pytest.approx(reference, rel=0.01), name


def test_memory_rises_monotonically_through_merger(fine_modes):
    times, modes = fine_modes(1.5, 0.4)
    memory = displacement_memory(times, modes)
    window = (times > -300) & (times < 60)
    assert np.all(np.diff(memory[window]) > 0)
    # most of it builds up around the merger: from t = -100 M to +50 M
    rise = memory[np.searchsorted(times, 50)] - memory[np.searchsorted(times, -100)]
    assert rise > 0.5 * memory[-1]


def test_memory_is_quadratic_and_phase_invariant(fine_modes):
    times, modes = fine_modes(2.0, 0.0)
    base = displacement_memory(times, modes)
    doubled = displacement_memory(times, {lm: 2 * h for lm, h in modes.items()})
    assert np.allclose(doubled, 4 * base, rtol=1e-12, atol=0)
    # an orbital-phase rotation h_lm -> h_lm exp(-i m alpha) leaves the (2,0) memory unchanged
    rotated = {lm: h * np.exp(-1j * lm[1] * 0.7) for lm, h in modes.items()}
    assert np.allclose(displacement_memory(times, rotated), base, rtol=1e-10, atol=1e-14)


def test_first_term_only_uses_22(fine_modes):
    times, modes = fine_modes(1.5, 0.4)
    only22 = displacement_memory(times, {(2, 2): modes[(2, 2)]})
    assert np.allclose(displacement_memory(times, modes, terms="22"), only22)
    # the (2,2)x(3,2) cross term adds ~10 % at q = 1.5
    assert displacement_memory(times, modes)[-1] > 1.05 * only22[-1]


def test_terms_used_follow_available_modes():
    assert memory_terms_used([(2, 2), (2, 1), (3, 3), (4, 4), (5, 5)]) == ["22", "21", "44"]
    assert memory_terms_used([(2, 2), (3, 2)], "22") == ["22"]
    with pytest.raises(ValueError, match="unknown memory terms 'some'"):
        memory_terms_used([(2, 2)], "some")
    with pytest.raises(ValueError, match=r"\(2,2\) mode is missing"):
        memory_rate(np.arange(10.0), {(3, 3): np.ones(10, complex)})

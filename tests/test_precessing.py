"""Precessing backends (SEOBNRv5PHM, IMRPhenomTPHM) through the response, and spin vectors (issue 32 item 2).

Checks: for spins along L each precessing model agrees with its aligned sibling (the same binary, the same
full energy-flux memory); z-only spins keep today's numbers bit for bit; the aligned models refuse in-plane
spins, naming their precessing sibling; spin vectors are validated; every mode, m < 0 included, and every
memory mode reach the TDI channels (a precessing binary's m != 0 memory is on, an aligned one's m = +-1 is
not); the CLI takes --chi1 X Y Z.
"""

import json
import math

import numpy as np
import pytest

import memforecast as mf
from memforecast.errors import InputError
from memforecast.physics import strain
from memforecast.physics.params import REFERENCE_BINARY
from memforecast.physics.signals import binary_signal, channel_signals
from memforecast.physics.waveforms import generate_modes, is_precessing

pytest.importorskip("lalsimulation", reason="the precessing models need lalsuite")
pytest.importorskip("pyseobnr", reason="SEOBNRv5PHM needs pyseobnr")

#: The reference binary without its z spins (given as vectors below).
BINARY = {k: v for k, v in REFERENCE_BINARY.items() if k not in ("chi1z", "chi2z")}
SIBLINGS = {"SEOBNRv5PHM": "SEOBNRv5HM", "IMRPhenomTPHM": "IMRPhenomTHM"}


def tilted(degrees, magnitude=0.4):
    theta = math.radians(degrees)
    return (magnitude * math.sin(theta), 0.0, magnitude * math.cos(theta))


@pytest.mark.parametrize("model", list(SIBLINGS))
def test_spins_along_L_agree_with_the_aligned_sibling(model):
    """Measured on the reference binary: SEOBNRv5PHM vs SEOBNRv5HM 1e-5 (SNR_tot) and 1e-5 (SNR_mem);
    IMRPhenomTPHM vs IMRPhenomTHM 3e-4 and 2e-3 (docs/validation.md §10); asserted at 1e-3 and 5e-3."""
    precessing = mf.compute_snr(**BINARY, chi1=(0.0, 0.0, 0.4), chi2=(0.0, 0.0, 0.4), model=model)
    aligned = mf.compute_snr(**REFERENCE_BINARY, model=SIBLINGS[model], memory_terms="energy-flux")
    assert precessing.memory_terms == "energy-flux"
    assert precessing.snr_tot == pytest.approx(aligned.snr_tot, rel=1e-3)
    assert precessing.snr_mem == pytest.approx(aligned.snr_mem, rel=5e-3)
    assert precessing.snr_mem_modes[(2, 0)] == pytest.approx(aligned.snr_mem_modes[(2, 0)], rel=5e-3)


def test_z_only_spins_are_todays_numbers():
    """One number per spin is the z spin: the reference binary's SNRs bit for bit, as chi1z/chi2z or as chi1/chi2."""
    today = mf.compute_snr(**REFERENCE_BINARY)
    assert (today.snr_tot, today.snr_mem) == (1912.4139760862777, 16.336193853881582)
    as_vectors = mf.compute_snr(**BINARY, chi1=(0.0, 0.0, 0.4), chi2=0.4)
    assert (as_vectors.snr_tot, as_vectors.snr_mem) == (today.snr_tot, today.snr_mem)
    assert "snr_mem_modes" not in today.to_dict() and today.snr_mem_modes == {(2, 0): today.snr_mem}


@pytest.mark.parametrize("model", list(SIBLINGS.values()))
def test_aligned_models_refuse_in_plane_spins(model):
    with pytest.raises(InputError, match=[k for k, v in SIBLINGS.items() if v == model][0]):
        mf.compute_snr(**BINARY, chi1=tilted(30), chi2=0.4, model=model)


@pytest.mark.parametrize("spin, match", [((0.8, 0.8, 0.0), r"\|chi\| = 1.13"), ((0.1, math.nan, 0.0), "y component"),
                                         ((0.1, 0.2), "three components"), ("0.4", "spin vector")])
def test_spin_vectors_are_checked(spin, match):
    with pytest.raises(InputError, match=match) as caught:
        mf.compute_snr(**BINARY, chi1=spin, chi2=0.4, model="SEOBNRv5PHM")
    assert "chi1" in caught.value.parameters


def test_modes_of_every_m_in_the_L0_frame():
    """The precessing backends give every (l, m), conditioned like the aligned ones (t = 0 at the |h22| peak)."""
    for model, l_max in (("SEOBNRv5PHM", 4), ("IMRPhenomTPHM", 5)):
        assert is_precessing(model)
        times, modes = generate_modes(model, 1.5, 0.3, 0.1, chi1_inplane=(0.2, 0.0), chi2_inplane=(0.0, -0.2))
        assert set(modes) == {(l, m) for l in range(2, l_max + 1) for m in range(-l, l + 1)}
        assert abs(times[np.argmax(np.abs(modes[(2, 2)]))]) <= times[1] - times[0]
        # precession breaks the symmetry h_{l,-m} = (-1)^l conj(h_lm) of aligned binaries
        h, mirror = modes[(2, 1)], np.conj(modes[(2, -1)]) * (-1) ** 2
        assert np.max(np.abs(h - mirror)) > 0.05 * np.max(np.abs(h))


def test_every_mode_reaches_the_response():
    """A complete mode set enters h+, hx as given: the aligned m > 0 set with its mirrors is the same strain as the
    symmetric sum, and for a precessing binary dropping the m < 0 modes changes the strain."""
    times, modes = generate_modes("SEOBNRv5HM", 1.5, 0.4, 0.4)
    half = strain.polarizations(modes, 1.0, 0.3)
    whole = strain.polarizations(strain.complete_modes(modes), 1.0, 0.3)
    assert np.max(np.abs(half[0] - whole[0])) < 1e-13 * np.max(np.abs(half[0]))
    times, modes = generate_modes("SEOBNRv5PHM", 1.5, 0.2, 0.2, chi1_inplane=(0.35, 0.0), chi2_inplane=(0.35, 0.0))
    whole = strain.polarizations(modes, 1.0, 0.3)
    positive = strain.polarizations(strain.complete_modes({lm: h for lm, h in modes.items() if lm[1] > 0}), 1.0, 0.3)
    assert np.max(np.abs(whole[0] - positive[0])) > 0.01 * np.max(np.abs(whole[0]))


def test_memory_modes_go_through_the_response():
    """Each memory mode's channel spectra add up to the memory's; precession turns on the m = +-1 memory."""
    values = dict(BINARY, t_c=0.0)
    binary, signal, _ = binary_signal(**values, chi1z=0.2, chi2z=0.2, model="SEOBNRv5PHM",
                                      chi1_inplane=(0.35, 0.0), chi2_inplane=(0.35, 0.0))
    c = channel_signals(signal, binary)
    total = np.sum(list(c.memory_modes.values()), axis=0)
    assert np.max(np.abs(total - c.memory)) < 1e-12 * np.max(np.abs(c.memory))
    tilted_result = mf.compute_snr(**BINARY, chi1=tilted(60), chi2=tilted(60), model="SEOBNRv5PHM")
    along_l = mf.compute_snr(**BINARY, chi1=tilted(0), chi2=tilted(0), model="SEOBNRv5PHM")
    m1 = lambda r: math.hypot(r.snr_mem_modes[(2, 1)], r.snr_mem_modes[(2, -1)])  # noqa: E731
    assert m1(along_l) < 1e-3 * along_l.snr_mem_modes[(2, 0)]
    assert m1(tilted_result) > 0.1 * tilted_result.snr_mem_modes[(2, 0)]
    assert set(tilted_result.snr_mem_modes) == {(l, m) for l in range(2, 5) for m in range(-l, l + 1)}


def test_precessing_models_take_all_modes_only():
    with pytest.raises(InputError, match="modes='all' only"):
        mf.compute_snr(**REFERENCE_BINARY, model="SEOBNRv5PHM", modes="22")


def test_cli_takes_spin_vectors(capsys):
    from memforecast.cli import main

    assert main(["snr", "--waveform", "IMRPhenomTPHM", "--chi1", "0.2", "0", "0.3", "--chi2", "0", "0.2", "0.3",
                 "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    direct = mf.compute_snr(**BINARY, chi1=(0.2, 0.0, 0.3), chi2=(0.0, 0.2, 0.3), model="IMRPhenomTPHM")
    assert out["snr_tot"] == direct.snr_tot and out["memory_terms"] == "energy-flux"
    assert out["snr_mem_modes"]["2,0"] == direct.snr_mem_modes[(2, 0)] and len(out["snr_mem_modes"]) == 21
    assert main(["snr", "--chi1", "0.2", "0.3"]) != 0
    assert "one number" in capsys.readouterr().err


def test_precessing_memory_modes_agree_with_lisagwresponse_and_pytdi():
    """Every oscillatory and memory mode of a precessing binary, through the fast static response, against the
    time-domain link responses of lisagwresponse and TDI 2.0 of pytdi on the same strain (validation.md §4's
    chain): SNR_tot, SNR_osc and SNR_mem within 3 %, spectra overlap > 0.999."""
    pytest.importorskip("pytdi")
    pytest.importorskip("lisagwresponse")
    from memforecast.physics import response, validation
    from memforecast.physics.params import Binary
    from memforecast.physics.snr import prepare_signal

    chi = tilted(60)
    signal = prepare_signal("SEOBNRv5PHM", 1.5, chi[2], chi[2], "all", "energy-flux",
                            chi1_inplane=chi[:2], chi2_inplane=chi[:2])
    binary = Binary.from_equatorial(0.74, 0.29, mass_msun=1e6, q=1.5, chi1z=chi[2], chi2z=chi[2], distance_mpc=1e4,
                                    inclination=1.047, phase=1.0, psi=0.4)
    result = validation.compare_with_time_domain(signal, binary, response.constellation_at(0.0))
    for part in ("tot", "osc", "mem"):
        assert result[part]["ratio"] == pytest.approx(1.0, abs=0.03), part
        assert result[part]["overlap"] > 0.999, part


@pytest.mark.parametrize("options, match", [(dict(memory_terms="energyflux"), "unknown memory_terms"),
                                            (dict(memory_terms="energy-flux"), "not built into grids yet"),
                                            (dict(waveform="SEOBNRv5PHM"), "aligned spins only")])
def test_grid_configurations_refuse_what_a_grid_cannot_hold(options, match):
    """A grid holds aligned spins and the one (2,0) memory mode: the full sum and the precessing models are
    refused with the option named (never a grid with part of the memory)."""
    with pytest.raises(InputError, match=match) as caught:
        mf.grid_config("grids/default.toml", **options)
    assert set(options) & set(caught.value.parameters)

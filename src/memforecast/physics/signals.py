"""One binary's signal: its modes and memory rate in units of ``M``, then its spectra in the TDI channels.

:func:`prepare_signal` caches the modes and the memory rate of one ``(q, chi1z, chi2z)``
(:class:`GeometricSignal`, the paper's segment: docs/conventions.md §7), so every mass and angle
reuses them; :func:`mask_gaps` applies data gaps (docs/gaps.md §3); :func:`binary_signal`
validates a binary and prepares its signal.  :func:`polarization_spectra` gives the strain's
``h+``, ``hx`` and the memory's in the frequency domain (physics.md §2-§4), and
:func:`channel_signals` their TDI A, E, T spectra with the noise that weighs them
(:class:`ChannelSignals`, physics.md §5-§8): the inputs of every inner product.  The memory is a
step: its transform is ``FT(dh20/dt) / (2 pi i f)``, with ``dh20/dt`` the windowed balance-law
rate (:mod:`memforecast.physics.memory`).  With ``memory_terms="energy-flux"`` (the precessing
models' default) every memory mode ``(l, m)`` of the full sum (:mod:`memforecast.physics.memory_modes`)
is a step of its own, with its own ``-2Y_lm``, through the same response (:func:`memory_mode_spectra`).
Re-exported by :mod:`memforecast.physics.snr`.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, replace

import numpy as np

from . import response, strain
from ..constants import F_MAX_HZ, F_MIN_HZ, MPC_M, MSUN_M, MSUN_S
from .fourier import FrequencyGrid, fourier_transform, frequency_grid, noise_psd_reduced
from .memory import memory_rate, memory_terms_used
from .memory_modes import memory_mode_rates
from .params import Binary, check_parameters, redshift_from_distance
from .waveforms import DEFAULT_DT, DEFAULT_MODEL, default_memory_terms, generate_modes, model_modes
from .waveforms.segment import PAPER_N_CYCLES, gap_window, planck_taper
from ..errors import InputError


@dataclass(frozen=True)
class GeometricSignal:
    """Oscillatory modes and memory rate of one binary in units of ``M``.

    Attributes
    ----------
    times : ndarray
        Uniform sample times [M], ``t = 0`` at the peak of ``|h22|``.
    modes : dict
        Tapered modes ``{(l, m): complex ndarray}`` (``r h / M``).
    memory_rate : ndarray
        Tapered ``d h20_mem / dt`` [1/M] (with ``memory_terms="energy-flux"``, the real part of the
        (2,0) mode of the full sum; all its modes are in ``memory_modes``).
    model, mode_set, memory_terms : str
    terms_used : tuple of str
        Balance-law terms that entered the memory.
    taper_m : float, optional
        Length of the segment's Planck rise at its start [M] (one (2,2) cycle there); the
        default taper of a gap's edges (:func:`mask_gaps`).
    memory_modes : dict, optional
        With ``memory_terms="energy-flux"``: the tapered rate ``d h^mem_lm / dt`` [1/M] of every memory
        mode (complex, ``l <= 4``, every m; docs/physics.md §12); None for the five-term formula.
    """

    times: np.ndarray
    modes: dict
    memory_rate: np.ndarray
    model: str
    mode_set: str
    memory_terms: str
    terms_used: tuple
    taper_m: float | None = None
    memory_modes: dict | None = None

    @property
    def dt(self):
        """Sampling step [M]."""
        return float(self.times[1] - self.times[0])


@functools.lru_cache(maxsize=64)
def prepare_signal(
    model=DEFAULT_MODEL,
    q=1.0,
    chi1z=0.0,
    chi2z=0.0,
    modes="all",
    memory_terms="all",
    n_cycles=PAPER_N_CYCLES,
    f_start_hz=None,
    mass_msun=None,
    dt=DEFAULT_DT,
    chi1_inplane=(0.0, 0.0),
    chi2_inplane=(0.0, 0.0),
):
    """Generate the modes and the memory rate of one binary (cached).

    The memory rate is computed from the untapered modes and then multiplied
    by the same Planck window as the modes (the paper's segment; docs/conventions.md §7).  Returned arrays
    are shared by the cache: do not modify them.  ``chi1_inplane, chi2_inplane`` are the spins' x, y
    components (L0 frame; precessing models only, :func:`memforecast.physics.waveforms.generate_modes`).

    Returns
    -------
    GeometricSignal
    """
    times, raw, taper = generate_modes(
        model, q, chi1z, chi2z, modes=modes, n_cycles=n_cycles, f_start_hz=f_start_hz,
        mass_msun=mass_msun, dt=dt, taper=False, return_taper=True,
        chi1_inplane=tuple(chi1_inplane), chi2_inplane=tuple(chi2_inplane),
    )
    return tapered_signal(times, raw, taper, model, modes, memory_terms)


def tapered_signal(times, raw, taper, model, modes, memory_terms):
    """The paper's segment of untapered modes ``raw``: the memory rate of the untapered modes, then the
    modes and the rate multiplied by the same Planck window (docs/conventions.md §7).

    Parameters
    ----------
    times : ndarray
        Sample times [M].
    raw : dict
        Untapered modes ``{(l, m): complex ndarray}`` (``r h / M``).
    taper : (float, float)
        Start and length of the Planck taper [M] (``generate_modes(..., return_taper=True)``).
    model, modes, memory_terms : str
        Recorded in the signal; ``memory_terms`` also chooses the terms of the rate.

    Returns
    -------
    GeometricSignal
    """
    t_taper, taper_length = taper
    window = planck_taper(times, t_taper, taper_length)
    tapered = {lm: h * window for lm, h in raw.items()}
    if memory_terms == "energy-flux":
        if (2, 2) not in raw:
            raise InputError("no memory can be formed: the (2,2) mode is missing from the modes given")
        rates = memory_mode_rates(times, strain.complete_modes(raw))
        mode_rates = {lm: r * window for lm, r in rates.items()}
        return GeometricSignal(times, tapered, mode_rates[(2, 0)].real.copy(), model, modes, memory_terms,
                               ("energy-flux",), float(taper_length), mode_rates)
    rate = memory_rate(times, raw, memory_terms) * window
    return GeometricSignal(
        times, tapered, rate, model, modes, memory_terms, tuple(memory_terms_used(raw, memory_terms)),
        float(taper_length),
    )


def mask_gaps(signal, mass_msun, gaps_s, taper_s=None):
    """The signal with data gaps: every mode and the memory rate multiplied by a gap window.

    The window (:func:`memforecast.physics.waveforms.segment.gap_window`) is 0 inside each gap and
    Planck-tapered over ``taper_s`` outside it.  Masking the modes masks ``h+, hx``; masking
    the memory *rate* rather than the memory strain is what zeroing the TDI data does to a
    step: the TDI channels respond to a step in ``h`` with a pulse at the step (their
    response is ``~ 2 pi i f L/c`` times the strain below ``c / (2 pi L)``, ~0.02 Hz), so a
    gap after the ringdown removes nothing of the memory, and a gap over the merger removes
    the pulse (docs/gaps.md §3).  The response's delays (up to ``8 L/c``, ~70 s) are
    neglected beside the gaps' lengths.

    Parameters
    ----------
    signal : GeometricSignal
    mass_msun : float
        Detector-frame total mass [Msun] (converts the segment's times to seconds).
    gaps_s : sequence of (start, end)
        Gaps relative to the merger (the (2,2) peak) [s]; parts outside the segment change nothing.
    taper_s : float, optional
        Length of each edge's taper [s]; default the segment's own start taper
        (``signal.taper_m``, one (2,2) cycle there); 0 cuts sharply.

    Returns
    -------
    GeometricSignal
    """
    m_s = float(mass_msun) * MSUN_S
    if taper_s is None:
        taper_s = (signal.taper_m or 0.0) * m_s
    if not taper_s >= 0:
        raise InputError(f"gap taper {taper_s!r} s: give a length >= 0 (0 cuts sharply)")
    window = gap_window(signal.times * m_s, gaps_s, float(taper_s))
    masked = None if signal.memory_modes is None else {lm: r * window for lm, r in signal.memory_modes.items()}
    return replace(signal, modes={lm: h * window for lm, h in signal.modes.items()},
                   memory_rate=signal.memory_rate * window, memory_modes=masked)


def channel_spectra(transfer, h_plus, h_cross):
    """TDI channel spectra ``T[:, 0] H+ + T[:, 1] Hx``, shape (3, F)."""
    return transfer[:, 0] * h_plus + transfer[:, 1] * h_cross


def spectrum_scale(mass_msun, distance_mpc):
    """Factor from the geometric transform ``H~(M f)`` to the strain transform ``h~(f)`` [s].

    ``h(t) = (G M / c^2 d_L) H(t / M)`` gives ``h~(f) = (G M / c^2 d_L)(G M / c^3) H~(M f)``
    (:mod:`memforecast.physics.fourier`); ``G M / c^2 d_L`` alone scales the time series.
    """
    return mass_msun * MSUN_M / (distance_mpc * MPC_M) * (mass_msun * MSUN_S)


def polarization_spectra(signal, binary, grid):
    """Oscillatory h+, hx and the memory's h+ in the frequency domain [1/Hz].

    Returns
    -------
    h_plus, h_cross, memory_plus, memory_cross : complex ndarray, shape (F,)
        Strain Fourier transforms at ``grid.f_hz``, after the polarization
        rotation; the memory's pair is separate so that SNR_mem and SNR_tot
        come from one evaluation.
    """
    return _spectra(signal, binary, grid)[:4]


def _spectra(signal, binary, grid):
    """:func:`polarization_spectra` and, with every memory mode, their spectra (:func:`memory_mode_spectra`; else None)."""
    scale = spectrum_scale(binary.mass_msun, binary.distance_mpc)
    h_plus_t, h_cross_t = strain.polarizations(signal.modes, binary.inclination, binary.phase, psi=0.0)
    if signal.memory_modes is not None:
        transforms = fourier_transform(np.stack([h_plus_t, h_cross_t]), signal.times, grid)
        h_plus, h_cross = strain.rotate_polarization(transforms[0] * scale, transforms[1] * scale, binary.psi)
        per_mode = memory_mode_spectra(signal, binary, grid)
        memory_plus = np.sum([p for p, _ in per_mode.values()], axis=0)
        memory_cross = np.sum([c for _, c in per_mode.values()], axis=0)
        return h_plus, h_cross, memory_plus, memory_cross, per_mode
    transforms = fourier_transform(np.stack([h_plus_t, h_cross_t, signal.memory_rate]), signal.times, grid)
    h_plus, h_cross = strain.rotate_polarization(transforms[0] * scale, transforms[1] * scale, binary.psi)
    mf = grid.f_hz * binary.mass_msun * MSUN_S
    memory = transforms[2] / (2j * math.pi * mf) * scale * strain.memory_coefficient(binary.inclination)
    memory_plus, memory_cross = strain.rotate_polarization(memory, np.zeros_like(memory), binary.psi)
    return h_plus, h_cross, memory_plus, memory_cross, None


def memory_mode_spectra(signal, binary, grid):
    """The h+ and hx spectra of each memory mode alone [1/Hz] (``memory_terms="energy-flux"``).

    Memory mode ``(l, m)`` contributes ``-2Y_lm(iota, pi/2 - phi_ref) h^mem_lm`` to ``h+ - i hx``
    (docs/physics.md §2); its rate's real and imaginary parts are transformed and divided by ``2 pi i f``, as the
    (2,0) step of the five-term path is (docs/physics.md §4).

    Returns
    -------
    dict
        ``{(l, m): (memory_plus, memory_cross)}``, complex arrays of shape (F,) after the polarization rotation.
    """
    if signal.memory_modes is None:
        raise InputError("memory_mode_spectra() needs a signal with memory_terms='energy-flux' (every memory mode)")
    scale = spectrum_scale(binary.mass_msun, binary.distance_mpc)
    keys = list(signal.memory_modes)
    series = []
    for lm in keys:
        rate = strain.complex_strain({lm: signal.memory_modes[lm]}, binary.inclination, binary.phase)
        series.extend([rate.real, -rate.imag])
    transforms = fourier_transform(np.stack(series), signal.times, grid)
    mf = grid.f_hz * binary.mass_msun * MSUN_S
    transforms = transforms / (2j * math.pi * mf) * scale
    return {lm: strain.rotate_polarization(transforms[2 * i], transforms[2 * i + 1], binary.psi)
            for i, lm in enumerate(keys)}


@dataclass(frozen=True)
class ChannelSignals:
    """TDI A, E, T spectra of one binary and the noise they are weighed with.

    Attributes
    ----------
    f_hz, weights_hz : ndarray, shape (F,)
        Frequencies and trapezoid weights [Hz] of the inner product.
    oscillatory, memory : complex ndarray, shape (3, F)
        Channel spectra of the oscillatory signal and of the memory [1/Hz].
    psd : ndarray, shape (3, F)
        Reduced noise PSDs of A, E, T.
    grid : FrequencyGrid, optional
        Where the spectra were evaluated.
    transfer : complex ndarray, shape (3, 2, F), optional
        Reduced TDI transfer of (h+, hx) (:func:`memforecast.physics.response.tdi_transfer`).
    constellation : memforecast.physics.response.Constellation, optional
        The static constellation of the response.
    memory_modes : dict, optional
        ``{(l, m): complex ndarray (3, F)}``: each memory mode's channel spectra alone
        (``memory_terms="energy-flux"``; their sum is ``memory``); None for the five-term formula.
    """

    f_hz: np.ndarray
    weights_hz: np.ndarray
    oscillatory: np.ndarray
    memory: np.ndarray
    psd: np.ndarray
    grid: FrequencyGrid | None = None
    transfer: np.ndarray | None = None
    constellation: object = None
    memory_modes: dict | None = None


def channel_signals(signal, binary, galactic=False, observation_years=4.0, constellation=None, orbits=None,
                    f_min_hz=F_MIN_HZ, f_max_hz=F_MAX_HZ, galactic_convention=None, noise_budget=None):
    """Oscillatory and memory spectra in the TDI channels, with their PSDs (the inputs of every inner product)."""
    grid = frequency_grid(signal.times.size, signal.dt, binary.mass_msun, f_min_hz, f_max_hz)
    if constellation is None:
        constellation = response.constellation_at(binary.t_c, orbits)
    k, u, v = response.sky_basis(binary.ecliptic_longitude, binary.ecliptic_latitude)
    transfer = response.tdi_transfer(grid.f_hz, k, u, v, constellation)
    psd = noise_psd_reduced(grid.f_hz, galactic, observation_years, constellation.arm_length_m, galactic_convention,
                            noise_budget)
    h_plus, h_cross, m_plus, m_cross, per_mode = _spectra(signal, binary, grid)
    osc = channel_spectra(transfer, h_plus, h_cross)
    mem = channel_spectra(transfer, m_plus, m_cross)
    modes = None if per_mode is None else {lm: channel_spectra(transfer, p, c) for lm, (p, c) in per_mode.items()}
    return ChannelSignals(grid.f_hz, grid.weights_hz, osc, mem, psd, grid, transfer, constellation, modes)


def binary_signal(mass_msun, q, chi1z, chi2z, distance_mpc, inclination, phase, psi, ra=None, dec=None,
                  ecliptic_longitude=None, ecliptic_latitude=None, t_c=0.0, model=DEFAULT_MODEL, modes="all",
                  memory_terms=None, mass_frame="detector", n_cycles=PAPER_N_CYCLES, f_start_hz=None, dt=DEFAULT_DT,
                  chi1_inplane=(0.0, 0.0), chi2_inplane=(0.0, 0.0)):
    """Validated :class:`Binary` (detector-frame mass) and its prepared signal.

    Parameters
    ----------
    mass_msun, q, chi1z, chi2z, distance_mpc, inclination, phase, psi, ra, dec, ecliptic_longitude, ecliptic_latitude, t_c
        The binary, as in :func:`~memforecast.physics.snr.compute_snr`.
    model : str
        Waveform model (:func:`memforecast.physics.waveforms.available_models`).
    modes : {"all", "22"}
    memory_terms : {"all", "22", "energy-flux"}, optional
        Five-term balance law, its first term, or the full energy-flux sum; default the model's
        (:func:`memforecast.physics.waveforms.default_memory_terms`: ``"energy-flux"`` for the precessing
        models, ``"all"`` for the aligned ones).
    mass_frame : {"detector", "source"}
        With ``"source"`` the mass is redshifted by ``1 + z(d_L)`` (Planck15).
    n_cycles, f_start_hz, dt
        Segment and sampling (:func:`memforecast.physics.waveforms.generate_modes`).
    chi1_inplane, chi2_inplane : (float, float)
        The spins' x, y components in the L0 frame (precessing models only).

    Returns
    -------
    binary : Binary
    signal : GeometricSignal
    redshift : float
        ``z(d_L)`` in Planck15.
    """
    if (ra is None) != (dec is None) or (ecliptic_longitude is None) != (ecliptic_latitude is None):
        raise InputError("give the sky position as both ra and dec, or both ecliptic_longitude and ecliptic_latitude")
    if ra is not None and ecliptic_longitude is not None:
        raise InputError("give the sky position either as (ra, dec) or as (ecliptic_longitude, ecliptic_latitude), not both")
    if ra is None and ecliptic_longitude is None:
        raise InputError("a sky position is needed: ra and dec, or ecliptic_longitude and ecliptic_latitude")
    if mass_frame not in ("detector", "source"):
        raise InputError(f"mass_frame={mass_frame!r} must be 'detector' or 'source'")
    check_parameters({"mass_msun": mass_msun, "distance_mpc": distance_mpc})
    redshift = redshift_from_distance(distance_mpc)
    detector_mass = mass_msun * (1.0 + redshift) if mass_frame == "source" else float(mass_msun)
    common = dict(mass_msun=detector_mass, q=float(q), chi1z=float(chi1z), chi2z=float(chi2z),
                  distance_mpc=float(distance_mpc), inclination=float(inclination), phase=float(phase),
                  psi=float(psi), t_c=float(t_c))
    if ra is not None:
        binary = Binary.from_equatorial(ra, dec, **common)
    else:
        binary = Binary(ecliptic_longitude=float(ecliptic_longitude), ecliptic_latitude=float(ecliptic_latitude), **common)
    model_modes(model, modes)  # validates model and mode selection before any waveform work
    if memory_terms is None:
        memory_terms = default_memory_terms(model)
    memory_terms_used((), memory_terms)  # an unknown selection: InputError before any waveform work
    inplane = {} if not any((*chi1_inplane, *chi2_inplane)) else dict(
        chi1_inplane=tuple(float(c) for c in chi1_inplane), chi2_inplane=tuple(float(c) for c in chi2_inplane))
    signal = prepare_signal(
        model=model, q=binary.q, chi1z=binary.chi1z, chi2z=binary.chi2z, modes=modes, memory_terms=memory_terms,
        n_cycles=n_cycles, f_start_hz=f_start_hz, mass_msun=detector_mass if f_start_hz is not None else None, dt=dt,
        **inplane,
    )
    return binary, signal, redshift

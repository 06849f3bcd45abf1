"""Direct SNR of one binary: inner products, SNR_tot, SNR_mem, Bayes factor.

The noise-weighted inner product over the TDI channels (the paper's, Sec. II; docs/physics.md §8)::

    <a|b> = 4 Re sum_{alpha in A,E,T} int_{f_min}^{f_max} a_alpha*(f) b_alpha(f) / S_alpha(f) df

with ``f`` in [1e-4, 1e-1] Hz.  ``SNR_tot`` is the SNR of the oscillatory
signal plus its memory, ``SNR_mem`` that of the memory alone.  The mean
log10 Bayes factor for memory in the peaked-likelihood approximation (paper
Sec. III C) is ``SNR_mem^2 / (2 ln 10)`` (the paper's fitted 0.2172 SNR_mem^2).

Fourier transforms.  Modes are sampled in units of ``M``; for a detector
frame mass ``M`` the strain is ``h(t) = (G M / c^2 d_L) H(t / M)``, so
``h~(f) = (G M / c^2 d_L) (G M / c^3) H~(M f)``.  The spectrum is evaluated
with a zero-padded FFT (padding x4, which samples ``|h~|^2`` above its
Nyquist rate) and, below ten FFT bins, by a direct Fourier sum on log-spaced
frequencies, where only the smooth memory and the taper's leakage live.  The
memory is a step: its transform is ``FT(dh20/dt) / (2 pi i f)``, with
``dh20/dt`` the windowed balance-law rate (:mod:`memforecast.physics.memory`).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass, replace
from typing import Any

import numba
import numpy as np

from . import noise, response, strain
from ..constants import F_MAX_HZ, F_MIN_HZ, MPC_M, MSUN_M, MSUN_S
from .dispersion import log10_bayes_factor
from .memory import memory_rate, memory_terms_used
from .params import Binary, binary_keywords, check_parameters, redshift_from_distance
from .waveforms import DEFAULT_DT, DEFAULT_MODEL, check_waveform_keywords, generate_modes, model_modes, model_version
from .waveforms.segment import PAPER_N_CYCLES, planck_taper
from ..errors import InputError

#: Zero-padding factor of the FFT (>= 2 samples ``|h~|^2`` at or above its Nyquist rate).
PAD_FACTOR = 4
#: Below this many FFT bins the spectrum is evaluated by a direct Fourier sum.
LOW_FREQUENCY_BINS = 10
#: Log-spaced frequencies per decade for the direct Fourier sum.
LOW_FREQUENCY_PER_DECADE = 60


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
        Tapered ``d h20_mem / dt`` [1/M].
    model, mode_set, memory_terms : str
    terms_used : tuple of str
        Balance-law terms that entered the memory.
    taper_m : float, optional
        Length of the segment's Planck rise at its start [M] (one (2,2) cycle there); the
        default taper of a gap's edges (:func:`mask_gaps`).
    """

    times: np.ndarray
    modes: dict
    memory_rate: np.ndarray
    model: str
    mode_set: str
    memory_terms: str
    terms_used: tuple
    taper_m: float | None = None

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
):
    """Generate the modes and the memory rate of one binary (cached).

    The memory rate is computed from the untapered modes and then multiplied
    by the same Planck window as the modes (the paper's segment; docs/conventions.md §7).  Returned arrays
    are shared by the cache: do not modify them.

    Returns
    -------
    GeometricSignal
    """
    times, raw, taper = generate_modes(
        model, q, chi1z, chi2z, modes=modes, n_cycles=n_cycles, f_start_hz=f_start_hz,
        mass_msun=mass_msun, dt=dt, taper=False, return_taper=True,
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
    rate = memory_rate(times, raw, memory_terms) * window
    tapered = {lm: h * window for lm, h in raw.items()}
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
    from .waveforms.segment import gap_window

    m_s = float(mass_msun) * MSUN_S
    if taper_s is None:
        taper_s = (signal.taper_m or 0.0) * m_s
    if not taper_s >= 0:
        raise InputError(f"gap taper {taper_s!r} s: give a length >= 0 (0 cuts sharply)")
    window = gap_window(signal.times * m_s, gaps_s, float(taper_s))
    return replace(signal, modes={lm: h * window for lm, h in signal.modes.items()},
                   memory_rate=signal.memory_rate * window)


@dataclass(frozen=True)
class FrequencyGrid:
    """Physical frequencies of one evaluation and their trapezoid weights.

    Attributes
    ----------
    f_hz : ndarray
        Sorted frequencies in the band [Hz].
    weights_hz : ndarray
        Trapezoid weights (sum = band width) [Hz].
    low_mf : ndarray
        Geometric frequencies ``M f`` evaluated by direct Fourier sum.
    fft_bins : ndarray of int
        rfft bins used above them.
    n_fft : int
        FFT length.
    """

    f_hz: np.ndarray
    weights_hz: np.ndarray
    low_mf: np.ndarray
    fft_bins: np.ndarray
    n_fft: int


def trapezoid_weights(x):
    """Weights ``w`` with ``sum(w * y) = trapz(y, x)`` for sorted ``x``."""
    x = np.asarray(x, dtype=float)
    w = np.empty_like(x)
    if x.size == 1:
        w[0] = 0.0
        return w
    dx = np.diff(x)
    w[0] = 0.5 * dx[0]
    w[-1] = 0.5 * dx[-1]
    w[1:-1] = 0.5 * (dx[1:] + dx[:-1])
    return w


def frequency_grid(n_samples, dt, mass_msun, f_min_hz=F_MIN_HZ, f_max_hz=F_MAX_HZ):
    """Choose where to evaluate the spectrum for one mass.

    Parameters
    ----------
    n_samples : int
        Length of the time series.
    dt : float
        Sampling step [M].
    mass_msun : float
        Detector-frame total mass [Msun].
    f_min_hz, f_max_hz : float
        Band [Hz].

    Returns
    -------
    FrequencyGrid
    """
    if not 0 < f_min_hz < f_max_hz:
        raise InputError(f"band must satisfy 0 < f_min_hz < f_max_hz, got {f_min_hz!r}, {f_max_hz!r}")
    m_s = mass_msun * MSUN_S
    n_fft = 1 << int(math.ceil(math.log2(PAD_FACTOR * n_samples)))
    d_mf = 1.0 / (n_fft * dt)
    nyquist = 0.5 / dt
    mf_lo = f_min_hz * m_s
    mf_hi = min(f_max_hz * m_s, 0.9 * nyquist)
    if mf_hi <= mf_lo:
        raise InputError(
            f"for M={mass_msun:g} Msun the band [{f_min_hz:g}, {f_max_hz:g}] Hz lies above the waveform's "
            f"Nyquist frequency; reduce dt (now {dt:g} M)"
        )
    mf_switch = max(LOW_FREQUENCY_BINS * d_mf, mf_lo)
    k_first = int(math.ceil(mf_switch / d_mf))
    k_last = int(math.floor(mf_hi / d_mf))
    bins = np.arange(k_first, k_last + 1)
    low_top = bins[0] * d_mf if bins.size else mf_hi
    n_low = max(2, int(math.ceil(LOW_FREQUENCY_PER_DECADE * math.log10(low_top / mf_lo))) + 1) if low_top > mf_lo else 1
    low = np.geomspace(mf_lo, low_top, n_low)[:-1] if bins.size else np.geomspace(mf_lo, mf_hi, n_low)
    if bins.size and bins[-1] * d_mf < mf_hi:
        # close the band with one direct-sum point at its top edge
        low = np.append(low, mf_hi)
    mf = np.concatenate([low, bins * d_mf])
    f_hz = np.sort(mf) / m_s
    return FrequencyGrid(f_hz, trapezoid_weights(f_hz), low, bins, n_fft)


@numba.njit(cache=True)
def direct_fourier_sum(series, t0, dt, mf):
    """``sum_n x_n exp(-2 pi i mf (t0 + n dt))`` for each series and frequency.

    The phasor advances by multiplication (rounding grows as ~N eps, 1e-12 for
    the longest segments); the sum runs in a fixed order, so the result is the
    same bit for bit in every process and for every BLAS thread count.
    """
    n_series, n = series.shape
    out = np.zeros((n_series, mf.size), dtype=np.complex128)
    for k in range(mf.size):
        step = np.exp(-2j * np.pi * mf[k] * dt)
        phasor = np.exp(-2j * np.pi * mf[k] * t0)
        for i in range(n):
            for s in range(n_series):
                out[s, k] += series[s, i] * phasor
            phasor *= step
    return out


def fourier_transform(series, times, grid):
    """Geometric Fourier transform ``X(Mf) = int x(t) exp(-2 pi i Mf t) dt`` on a grid.

    Parameters
    ----------
    series : ndarray, shape (..., N)
        Real or complex samples on ``times`` [M].
    times : ndarray, shape (N,)
    grid : FrequencyGrid

    Returns
    -------
    complex ndarray, shape (..., F)
        On the sorted frequencies of ``grid``.
    """
    dt = times[1] - times[0]
    t0 = times[0]
    series = np.asarray(series)
    parts = []
    mf_all = []
    if grid.low_mf.size:
        flat = np.ascontiguousarray(series.reshape(-1, series.shape[-1]), dtype=np.complex128)
        low = direct_fourier_sum(flat, float(t0), float(dt), np.ascontiguousarray(grid.low_mf))
        parts.append(low.reshape(series.shape[:-1] + (grid.low_mf.size,)) * dt)
        mf_all.append(grid.low_mf)
    if grid.fft_bins.size:
        transform = np.fft.rfft(series, n=grid.n_fft) if np.isrealobj(series) else np.fft.fft(series, n=grid.n_fft)
        mf = grid.fft_bins / (grid.n_fft * dt)
        parts.append(transform[..., grid.fft_bins] * dt * np.exp(-2j * math.pi * mf * t0))
        mf_all.append(mf)
    values = np.concatenate(parts, axis=-1)
    order = np.argsort(np.concatenate(mf_all), kind="stable")
    return values[..., order]


def noise_psd_reduced(f_hz, galactic=False, observation_years=4.0, arm_length_m=None, galactic_convention=None,
                      noise_budget=None):
    """Reduced PSDs of A, E, T, shape (3, F) (see :func:`memforecast.physics.noise.reduced_psd`).

    The instrument noise is ``noise_budget`` (:func:`memforecast.physics.noise.as_instrument_noise`; None:
    SciRD).  With ``galactic``, plus the Galactic confusion noise of ``observation_years`` in the
    ``galactic_convention`` (:data:`memforecast.physics.noise.GALACTIC_CONVENTIONS`; None: the default,
    :data:`memforecast.physics.noise.DEFAULT_GALACTIC_CONVENTION`).
    """
    arm = arm_length_m or noise.LISA_ARM_LENGTH_M
    convention = noise.DEFAULT_GALACTIC_CONVENTION if galactic_convention is None else galactic_convention
    instrument = noise.as_instrument_noise(noise_budget)
    out = np.empty((3, len(f_hz)))
    for i, channel in enumerate(response.CHANNELS):
        out[i] = instrument.reduced_psd(f_hz, channel, arm)
        if galactic:
            out[i] += noise.galactic_psd(f_hz, channel, observation_years, arm, reduced=True, convention=convention)
    return out


def inner_product(a, b, psd, weights_hz):
    """``<a|b> = 4 Re sum_alpha sum_f w a* b / S`` over the last two axes (channels, frequencies).

    A float for spectra of shape (3, F); an array over the leading axes for stacks of them
    (e.g. noise realisations of shape (n, 3, F)).
    """
    out = 4.0 * np.sum(np.real(np.conj(a) * b) / psd * weights_hz, axis=(-2, -1))
    return float(out) if np.ndim(out) == 0 else out


def channel_spectra(transfer, h_plus, h_cross):
    """TDI channel spectra ``T[:, 0] H+ + T[:, 1] Hx``, shape (3, F)."""
    return transfer[:, 0] * h_plus + transfer[:, 1] * h_cross


@dataclass(frozen=True)
class SNRResult:
    """SNRs of one binary.

    Attributes
    ----------
    snr_tot, snr_mem, snr_osc : float
        SNR of oscillatory + memory, memory only, oscillatory only.
    log10_bayes_factor : float
        Mean ``log10 B = SNR_mem^2 / (2 ln 10)`` (paper Sec. III C).
    mass_msun : float
        Detector-frame total mass used [Msun].
    redshift : float
        From ``d_L`` (Planck15).
    model, modes, memory_terms, tdi : str
    terms_used : tuple of str
    galactic : bool
    galactic_convention : str or None
        What the Galactic fit was read as a term of (:data:`memforecast.physics.noise.GALACTIC_CONVENTIONS`);
        None without the foreground.
    noise : dict or None
        The instrument noise (:meth:`memforecast.physics.noise.InstrumentNoise.to_dict`); None for the
        default SciRD budget (and then left out of :meth:`to_dict`).
    """

    snr_tot: float
    snr_mem: float
    snr_osc: float
    log10_bayes_factor: float
    mass_msun: float
    redshift: float
    model: str
    model_version: str
    modes: str
    memory_terms: str
    terms_used: tuple[str, ...]
    tdi: str
    galactic: bool
    galactic_convention: str | None = None
    noise: dict[str, Any] | None = None

    def to_dict(self) -> dict[str, Any]:
        """Plain-JSON dictionary."""
        out = asdict(self)
        out["terms_used"] = list(self.terms_used)
        if self.noise is None:
            del out["noise"]  # the default SciRD budget: the output of before budgets existed
        return out


def spectrum_scale(mass_msun, distance_mpc):
    """Factor from the geometric transform ``H~(M f)`` to the strain transform ``h~(f)`` [s].

    ``h(t) = (G M / c^2 d_L) H(t / M)`` gives ``h~(f) = (G M / c^2 d_L)(G M / c^3) H~(M f)``
    (module docstring); ``G M / c^2 d_L`` alone scales the time series.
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
    scale = spectrum_scale(binary.mass_msun, binary.distance_mpc)
    h_plus_t, h_cross_t = strain.polarizations(signal.modes, binary.inclination, binary.phase, psi=0.0)
    transforms = fourier_transform(np.stack([h_plus_t, h_cross_t, signal.memory_rate]), signal.times, grid)
    h_plus, h_cross = strain.rotate_polarization(transforms[0] * scale, transforms[1] * scale, binary.psi)
    mf = grid.f_hz * binary.mass_msun * MSUN_S
    memory = transforms[2] / (2j * math.pi * mf) * scale * strain.memory_coefficient(binary.inclination)
    memory_plus, memory_cross = strain.rotate_polarization(memory, np.zeros_like(memory), binary.psi)
    return h_plus, h_cross, memory_plus, memory_cross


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
    """

    f_hz: np.ndarray
    weights_hz: np.ndarray
    oscillatory: np.ndarray
    memory: np.ndarray
    psd: np.ndarray
    grid: FrequencyGrid | None = None
    transfer: np.ndarray | None = None
    constellation: object = None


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
    h_plus, h_cross, m_plus, m_cross = polarization_spectra(signal, binary, grid)
    osc = channel_spectra(transfer, h_plus, h_cross)
    mem = channel_spectra(transfer, m_plus, m_cross)
    return ChannelSignals(grid.f_hz, grid.weights_hz, osc, mem, psd, grid, transfer, constellation)


def snr_of_signal(signal, binary, tdi="2.0", galactic=False, observation_years=4.0,
                  constellation=None, orbits=None, f_min_hz=F_MIN_HZ, f_max_hz=F_MAX_HZ, galactic_convention=None,
                  noise_budget=None):
    """SNR_tot, SNR_mem and SNR_osc of a prepared signal for one binary.

    ``tdi`` only labels the result: TDI 1.5 and 2.0 give identical SNRs for
    a static equal-arm constellation, the common factor being cancelled
    analytically (:func:`memforecast.physics.noise.reduced_psd`).

    Returns
    -------
    tuple of float
        ``(snr_tot, snr_mem, snr_osc)``.
    """
    noise.check_tdi(tdi)
    c = channel_signals(signal, binary, galactic, observation_years, constellation, orbits, f_min_hz, f_max_hz,
                        galactic_convention, noise_budget)
    snr_mem = math.sqrt(inner_product(c.memory, c.memory, c.psd, c.weights_hz))
    snr_osc = math.sqrt(inner_product(c.oscillatory, c.oscillatory, c.psd, c.weights_hz))
    tot = c.oscillatory + c.memory
    snr_tot = math.sqrt(inner_product(tot, tot, c.psd, c.weights_hz))
    return snr_tot, snr_mem, snr_osc


def binary_signal(mass_msun, q, chi1z, chi2z, distance_mpc, inclination, phase, psi, ra=None, dec=None,
                  ecliptic_longitude=None, ecliptic_latitude=None, t_c=0.0, model=DEFAULT_MODEL, modes="all",
                  memory_terms="all", mass_frame="detector", n_cycles=PAPER_N_CYCLES, f_start_hz=None, dt=DEFAULT_DT):
    """Validated :class:`Binary` (detector-frame mass) and its prepared signal.

    Parameters
    ----------
    mass_msun, q, chi1z, chi2z, distance_mpc, inclination, phase, psi, ra, dec, ecliptic_longitude, ecliptic_latitude, t_c
        The binary, as in :func:`compute_snr`.
    model : str
        Waveform model (:func:`memforecast.physics.waveforms.available_models`).
    modes : {"all", "22"}
    memory_terms : {"all", "22"}
        Five-term balance law or its first term.
    mass_frame : {"detector", "source"}
        With ``"source"`` the mass is redshifted by ``1 + z(d_L)`` (Planck15).
    n_cycles, f_start_hz, dt
        Segment and sampling (:func:`memforecast.physics.waveforms.generate_modes`).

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
    signal = prepare_signal(
        model=model, q=binary.q, chi1z=binary.chi1z, chi2z=binary.chi2z, modes=modes, memory_terms=memory_terms,
        n_cycles=n_cycles, f_start_hz=f_start_hz, mass_msun=detector_mass if f_start_hz is not None else None, dt=dt,
    )
    return binary, signal, redshift


def compute_snr(mass_msun: float | Binary, q: float | None = None, chi1z: float | None = None,
                chi2z: float | None = None, distance_mpc: float | None = None, inclination: float | None = None,
                phase: float | None = None, psi: float | None = None, ra: float | None = None, dec: float | None = None,
                ecliptic_longitude: float | None = None, ecliptic_latitude: float | None = None,
                t_c: float | None = None, *, tdi: str = "2.0", galactic: bool = False, observation_years: float = 4.0,
                galactic_convention: str | None = None, noise_budget: str | dict | noise.InstrumentNoise | None = None,
                f_min_hz: float = F_MIN_HZ, f_max_hz: float = F_MAX_HZ, orbits: object = None,
                constellation: response.Constellation | None = None, gaps_s: Sequence[tuple[float, float]] | None = None,
                gap_taper_s: float | None = None, **waveform: Any) -> SNRResult:
    """SNR_tot, SNR_mem and the mean log10 Bayes factor of one binary.

    ``compute_snr(binary)`` with a :class:`~memforecast.physics.params.Binary` gives the same numbers as its
    parameters spelt out (``compute_snr(1e6, 1.5, ..., ecliptic_longitude=..., ecliptic_latitude=...)``).

    Parameters
    ----------
    mass_msun : float or Binary
        Total mass [Msun], detector frame unless ``mass_frame="source"``; or a
        :class:`~memforecast.physics.params.Binary` (detector frame), and then no other parameter of the binary.
    q, chi1z, chi2z : float
        Mass ratio ``>= 1`` and aligned spins (needed without a Binary, as ``distance_mpc``, ``inclination``,
        ``phase``, ``psi`` and a sky position).
    distance_mpc : float
        Luminosity distance [Mpc].
    inclination, phase, psi : float
        ``iota``, ``phi_ref`` (LAL meaning), polarization [rad].
    ra, dec : float, optional
        ICRS sky position [rad] (converted with astropy).
    ecliptic_longitude, ecliptic_latitude : float, optional
        Sky position [rad]; give either these or ``ra, dec``.
    t_c : float, optional
        Merger time [s]: the constellation is frozen there (lisaorbits); default 0.
    tdi : {"2.0", "1.5"}
    galactic : bool
        Add the Galactic confusion noise for ``observation_years``.
    galactic_convention : {"tn-6link", "one-channel"}, optional
        What the Galactic fit is a term of (:data:`memforecast.physics.noise.GALACTIC_CONVENTIONS`;
        default :data:`memforecast.physics.noise.DEFAULT_GALACTIC_CONVENTION`).
    noise_budget : str, dict or memforecast.physics.noise.InstrumentNoise, optional
        The instrument noise: a name of :data:`memforecast.physics.noise.NOISE_BUDGETS`, a dict of
        :func:`memforecast.physics.noise.instrument_noise` keywords (amplitudes, scales, ``psd_file``, whose
        PSDs are read as TDI ``tdi``) or a resolved one; default the SciRD requirement (docs/noise.md).
    f_min_hz, f_max_hz : float
        Band of the inner product [Hz].
    orbits : lisaorbits.Orbits, optional
        Default ``lisaorbits.EqualArmlengthOrbits()``.
    constellation : memforecast.physics.response.Constellation, optional
        Overrides ``orbits`` and ``t_c``.
    gaps_s : sequence of (start, end), optional
        Data gaps relative to the merger [s]: the strain and the memory rate are zeroed there
        (:func:`mask_gaps`; docs/gaps.md §3). Default: none.
    gap_taper_s : float, optional
        Taper of each gap's edges [s] (:func:`mask_gaps`).
    **waveform
        ``model``, ``modes``, ``memory_terms``, ``mass_frame``, ``n_cycles``, ``f_start_hz``, ``dt``:
        the waveform and its conditioning, with their defaults, as in :func:`binary_signal`
        (:data:`memforecast.physics.waveforms.WAVEFORM_KEYWORDS`). The model is ``model``, the command
        line's ``--waveform``.

    Returns
    -------
    SNRResult

    Raises
    ------
    memforecast.errors.InputError
        For a parameter out of its range or missing, a Binary with other parameters of the binary, or a
        keyword that is not a waveform keyword (``waveform=``: the model is ``model``).
    """
    check_waveform_keywords(waveform, "compute_snr")
    given = dict(q=q, chi1z=chi1z, chi2z=chi2z, distance_mpc=distance_mpc, inclination=inclination, phase=phase,
                 psi=psi, ra=ra, dec=dec, ecliptic_longitude=ecliptic_longitude,
                 ecliptic_latitude=ecliptic_latitude, t_c=t_c)
    binary, signal, redshift = binary_signal(
        **binary_keywords(mass_msun, given, waveform.get("mass_frame", "detector")), **waveform)
    if gaps_s is not None:
        signal = mask_gaps(signal, binary.mass_msun, gaps_s, gap_taper_s)
    convention = noise.check_galactic_convention(
        noise.DEFAULT_GALACTIC_CONVENTION if galactic_convention is None else galactic_convention)
    instrument = noise.as_instrument_noise(noise_budget, tdi=str(tdi))
    snr_tot, snr_mem, snr_osc = snr_of_signal(
        signal, binary, tdi=tdi, galactic=galactic, observation_years=observation_years,
        constellation=constellation, orbits=orbits, f_min_hz=f_min_hz, f_max_hz=f_max_hz,
        galactic_convention=convention, noise_budget=instrument,
    )
    return SNRResult(
        snr_tot=snr_tot, snr_mem=snr_mem, snr_osc=snr_osc,
        log10_bayes_factor=float(log10_bayes_factor(snr_mem)),
        mass_msun=binary.mass_msun, redshift=redshift, model=signal.model, model_version=model_version(signal.model),
        modes=signal.mode_set, memory_terms=signal.memory_terms, terms_used=signal.terms_used, tdi=str(tdi),
        galactic=bool(galactic), galactic_convention=convention if galactic else None,
        noise=None if instrument.is_default else instrument.to_dict(),
    )

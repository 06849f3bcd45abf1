"""Fourier transforms on a per-mass frequency grid, and the noise-weighted inner product.

The inner product over the TDI channels (the paper's, Sec. II; docs/physics.md §8)::

    <a|b> = 4 Re sum_{alpha in A,E,T} int_{f_min}^{f_max} a_alpha*(f) b_alpha(f) / S_alpha(f) df

is :func:`inner_product`, a trapezoid sum on the frequencies of :func:`frequency_grid`, weighted
by the reduced PSDs of :func:`noise_psd_reduced`.

Fourier transforms.  Modes are sampled in units of ``M``; for a detector
frame mass ``M`` the strain is ``h(t) = (G M / c^2 d_L) H(t / M)``, so
``h~(f) = (G M / c^2 d_L) (G M / c^3) H~(M f)`` (:func:`memforecast.physics.signals.spectrum_scale`).
The spectrum is evaluated with a zero-padded FFT (padding x4, which samples ``|h~|^2`` above its
Nyquist rate) and, below ten FFT bins, by a direct Fourier sum on log-spaced
frequencies, where only the smooth memory and the taper's leakage live (docs/physics.md §4).
Re-exported by :mod:`memforecast.physics.snr`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from . import noise, response
from ..constants import F_MAX_HZ, F_MIN_HZ, MSUN_S
from ..errors import InputError

#: Zero-padding factor of the FFT (>= 2 samples ``|h~|^2`` at or above its Nyquist rate).
PAD_FACTOR = 4
#: Below this many FFT bins the spectrum is evaluated by a direct Fourier sum.
LOW_FREQUENCY_BINS = 10
#: Log-spaced frequencies per decade for the direct Fourier sum.
LOW_FREQUENCY_PER_DECADE = 60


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

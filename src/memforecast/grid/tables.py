"""Gram tables of one binary over the mass axis (the grid's content).

For the modes' positive-frequency spectra ``F_j(f) = FT(conj h_lm)(f)``
(for f > 0 a m > 0 mode in LAL's convention, ``h_lm ~ exp(-i m Phi)``,
contributes through its conjugate only, to 0.5 % in SNR above 5e4 Msun and
far less where the SNR is large; memforecast's measurement, see
grids/README.md) and the memory ``F_mem = FT(h20)``, the polarizations are
(docs/grid.md §3; docs/conventions.md §5)::

    H+ = sum_j P_j(iota) e^{-i m_j phi'} F_j,   Hx = i sum_j X_j(iota) e^{-i m_j phi'} F_j
    P_j = ((-1)^l a_{l,-m} + a_lm) / 2,        X_j = ((-1)^l a_{l,-m} - a_lm) / 2

with ``-2Y_lm(iota, phi') = a_lm(iota) e^{i m phi'}``, ``phi' = pi/2 - phi_ref``
(memory: ``P = a_20``, ``X = 0``).  With ``T ~ sum_n U_n(k) V_n(f)`` each
channel is ``A = sum_{j,n} gamma_{jn} V_n F_j`` with
``gamma_{jn} = e^{-i m_j phi'} (U~+_n P_j + i U~x_n X_j)`` and ``U~`` the sky
coefficients rotated by the polarization angle, so::

    SNR^2 = sum_alpha gamma_alpha^H Q_group(alpha) gamma_alpha,
    Q_{(jn),(j'n')} = 4 sum_f w(f) conj(V_n F_j) V_n' F_j' / S(f)

Only this ``Q`` depends on the binary and its mass; it is computed here at
``d_L = 1 Mpc`` (SNR scales exactly as 1/d_L).
"""

from __future__ import annotations

import math

import numpy as np

import numba

from ..constants import MSUN_S
from ..errors import InputError
from ..physics.noise import LISA_ARM_LENGTH_M, as_instrument_noise
from ..physics.snr import fourier_transform, frequency_grid, noise_psd_reduced, spectrum_scale
from .sky import GROUPS

REFERENCE_DISTANCE_MPC = 1.0


@numba.njit(cache=True)
def weighted_gram(phi, weight):
    """``G_ab = sum_f conj(phi_a(f)) w(f) phi_b(f)``, Hermitian, summed in a fixed order.

    A plain sequential loop (no SIMD reassociation, no BLAS): the result is
    bit-for-bit the same in any process, on any thread count and for any
    memory alignment, so grids built by different executors are identical.
    """
    dim, n = phi.shape
    out = np.empty((dim, dim), dtype=np.complex128)
    for a in range(dim):
        for b in range(a, dim):
            acc_re = 0.0
            acc_im = 0.0
            for f in range(n):
                xr, xi = phi[a, f].real, -phi[a, f].imag
                yr, yi = phi[b, f].real, phi[b, f].imag
                acc_re += weight[f] * (xr * yr - xi * yi)
                acc_im += weight[f] * (xr * yi + xi * yr)
            out[a, b] = complex(acc_re, acc_im)
            out[b, a] = complex(acc_re, -acc_im)
    return out


def mode_spectra(signal, grid, mass_msun):
    """Strain spectra ``F_j`` [1/Hz] at ``d_L = 1 Mpc`` of the modes (conjugated) and the memory.

    Returns
    -------
    complex ndarray, shape (n_modes + 1, F)
        Oscillatory modes in ``signal.modes`` order, memory last.
    """
    m_s = mass_msun * MSUN_S
    scale = spectrum_scale(mass_msun, REFERENCE_DISTANCE_MPC)
    series = np.stack([np.conj(h) for h in signal.modes.values()])
    osc = fourier_transform(series, signal.times, grid) * scale
    memory = fourier_transform(signal.memory_rate, signal.times, grid) / (2j * math.pi * grid.f_hz * m_s) * scale
    return np.concatenate([osc, memory[None, :]], axis=0)


def gram_tables(signal, masses_msun, basis, layouts, galactic=False, observation_years=4.0,
                f_min_hz=None, f_max_hz=None, galactic_convention=None, noise_budget=None):
    """Gram matrices of one binary at each mass, per channel group.

    Parameters
    ----------
    signal : memforecast.physics.snr.GeometricSignal
    masses_msun : array_like
        Detector-frame total masses [Msun].
    basis : memforecast.grid.sky.FrequencyBasis
    layouts : dict
        ``{"AE": GroupLayout, "T": GroupLayout}``.
    galactic, observation_years, galactic_convention
        The Galactic confusion noise (:func:`memforecast.physics.snr.noise_psd_reduced`).
    noise_budget : str, dict or memforecast.physics.noise.InstrumentNoise, optional
        The instrument noise (default SciRD).  The A/E group weighs both channels with A's PSD,
        so a noise whose A and E PSDs differ is refused.

    Returns
    -------
    dict
        ``{group: complex ndarray (n_mass, D, D)}`` Hermitian matrices.
    """
    kwargs = {}
    if f_min_hz is not None:
        kwargs["f_min_hz"] = f_min_hz
    if f_max_hz is not None:
        kwargs["f_max_hz"] = f_max_hz
    out = {group: [] for group in GROUPS}
    instrument = as_instrument_noise(noise_budget)  # resolved once (a table is read once, not per mass)
    for mass in np.atleast_1d(masses_msun):
        grid = frequency_grid(signal.times.size, signal.dt, float(mass), **kwargs)
        spectra = mode_spectra(signal, grid, float(mass))
        psd = noise_psd_reduced(grid.f_hz, galactic, observation_years, galactic_convention=galactic_convention,
                                noise_budget=instrument)
        # the A/E group weighs both channels with A's PSD: exact for the analytic budgets (one formula for A and
        # E), refused for a table whose A and E differ in the band; the Galactic term's A and E projections are
        # equal for an isotropic background and differ here only by the numerical sky average (< 0.5 %)
        if instrument.tabulated and not np.array_equal(instrument.reduced_psd(grid.f_hz, "A", LISA_ARM_LENGTH_M),
                                                       instrument.reduced_psd(grid.f_hz, "E", LISA_ARM_LENGTH_M)):
            raise InputError("the grid's A/E group needs the A and E noise PSDs equal, but this instrument noise's "
                             "differ: give a table with equal A and E columns (docs/noise.md)")
        for group, channels in GROUPS.items():
            layout = layouts[group]
            v = basis.basis_at(group, grid.f_hz, max(layout.ranks))
            phi = v[layout.slot_rank] * spectra[layout.slot_mode]  # (D, F)
            weight = 4.0 * grid.weights_hz / psd[channels[0]]
            out[group].append(weighted_gram(np.ascontiguousarray(phi), np.ascontiguousarray(weight)))
    return {group: np.stack(values) for group, values in out.items()}

"""Fisher matrix of the memory amplitude and every other parameter of one binary.

The signal model is the one :func:`memforecast.physics.snr.compute_snr` evaluates, with the memory
scaled by an amplitude ``gamma`` (``gamma = 1`` in GR; paper Sec. IV D)::

    h_alpha(f; theta) = T_alpha(f) . R(psi) [h_osc(f) + gamma h_mem(f)] exp(-2 pi i f dt),

in the TDI channels ``alpha`` = A, E, T (``T`` the reduced transfer of the static
constellation, ``R(psi)`` the polarization rotation, ``dt`` an arrival-time shift).  The
Fisher matrix is ``F_ij = <d_i h | d_j h>`` with the inner product of
:func:`memforecast.physics.snr.inner_product` (Fisher matrix in the linear-signal limit: Vallisneri 2008, arXiv:gr-qc/0703086, Sec. II), on the
frequencies, noise and response of :func:`memforecast.physics.snr.channel_signals`.  Its inverse is
the covariance of the parameters in the linear-signal (high-SNR) limit.

Parameters (:data:`PARAMETERS`) and how each derivative is taken:

``ln_mass``
    Analytic.  With the paper's 10-cycle segment the modes are mass-independent in units
    of ``M``, ``h~(f) = s(M) H~(M f)`` with ``s = (G M/c^2 d_L)(G M/c^3)``, so
    ``d h~/d ln M = 2 h~ + s (M f) H~'(M f)`` with ``H~' = FT[-2 pi i t H(t)]``; for the
    memory (``H~ = R~ / (2 pi i M f)``, ``R`` the memory rate) this is
    ``h~_mem - s FT[t R](M f)``.
``q``, ``chi1z``, ``chi2z``
    Central differences of regenerated waveforms (second-order one-sided at the edges
    ``q = 1``, ``|chi| = 1``), evaluated on the same frequencies; the step is checked by
    halving it (:attr:`FisherResult.step_check`).  The modes keep ``t = 0`` and the
    orbital phase zero at the peak of ``|h22|``, so these derivatives are taken at fixed
    peak time and ``phi_ref``.
``ln_distance``, ``gamma``, ``time_shift``
    Analytic: ``-h``, ``h_mem``, ``-2 pi i f h``.
``phase``
    Analytic through the mode coefficients: ``-2Y_lm(iota, pi/2 - phi_ref)`` carries
    ``exp(-i m phi_ref)`` (observer at azimuth ``pi/2 - phi_ref``, :mod:`memforecast.physics.strain`).
``cos_inclination``
    Through the mode coefficients by central differences in ``iota`` (no new waveform),
    times ``-1 / sin iota``; the memory's ``-2Y_20 ~ sin^2 iota`` analytically.
``psi``
    Analytic: ``d(h+, hx)/d psi = (-2 hx, 2 h+)`` after the rotation.
``ecliptic_longitude``, ``sin_ecliptic_latitude``
    Central differences of the transfer functions (no new waveform); ``psi`` stays
    defined in the sky basis of :func:`memforecast.physics.response.sky_basis`.

The spectra of the ``m > 0`` modes are computed once (their real and imaginary parts,
:class:`ModeSpectra`); the polarizations for any inclination and phase are linear
combinations of them, which makes every angle derivative, and the cheap extrinsic
likelihood of :class:`ExtrinsicModel`, free of new Fourier transforms.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from . import response, strain
from ..constants import MSUN_S
from ..errors import InputError
from .params import FISHER_PARAMETERS as PARAMETERS
from .waveforms import DEFAULT_DT, check_waveform_keywords
from .waveforms.segment import PAPER_N_CYCLES
from .snr import (binary_signal, channel_signals, channel_spectra, fourier_transform, inner_product,
                  polarization_spectra, prepare_signal, spectrum_scale)

if TYPE_CHECKING:
    from .noise import InstrumentNoise

#: Parameters whose derivatives need regenerated waveforms.
INTRINSIC = ("q", "chi1z", "chi2z")
#: The extrinsic set of the sampler comparison (intrinsic parameters, mass and sky known).
EXTRINSIC = ("ln_distance", "cos_inclination", "phase", "psi", "time_shift", "gamma")
#: Default finite-difference steps of the intrinsic parameters (halved for the check).
DEFAULT_STEPS = {"q": 2e-2, "chi1z": 2e-2, "chi2z": 2e-2}
#: Steps of the cheap differences (angles [rad], sin beta).
ANGLE_STEP = 1e-5
#: Largest accepted condition number of the normalised Fisher matrix ``F_ij / sqrt(F_ii F_jj)``.
MAX_CONDITION = 1e10
#: Largest accepted upper limit of the intrinsic parameters' ranges (spin magnitude).
MAX_SPIN = 1.0


@dataclass
class FisherResult:
    """Fisher matrix, covariance and memory-amplitude precision of one binary.

    Attributes
    ----------
    parameters : tuple of str
        Free parameters, in the order of the matrices.
    values : dict
        Value of every parameter (free and fixed) at the binary.
    fixed : tuple of str
        Parameters held known.
    fisher, covariance, correlation : ndarray, shape (P, P)
    sigma : dict
        1-sigma error of each free parameter, ``sqrt(C_ii)``.
    delta_gamma : float
        Marginalised error of ``gamma`` (nan without memory in the model).
    delta_gamma_fixed : float
        ``1 / sqrt(F_gamma gamma)``: every other parameter known; equals ``1 / SNR_mem``.
    snr_tot, snr_mem : float
    condition_number : float
        Of the normalised matrix ``F_ij / sqrt(F_ii F_jj)``.
    step_check : dict
        For each intrinsic parameter, the relative change ``||d(h) - d(h/2)|| / ||d(h/2)||``
        (noise-weighted norm) of its derivative when the step is halved, and under ``"sigma"``
        the relative change of every marginalised error (``delta_gamma`` included).
    timings : dict
        Seconds per stage.
    memory : bool
        Whether the memory is part of the signal model.
    """

    parameters: tuple[str, ...]
    values: dict[str, float]
    fixed: tuple[str, ...]
    fisher: np.ndarray
    covariance: np.ndarray
    correlation: np.ndarray
    sigma: dict[str, float]
    delta_gamma: float
    delta_gamma_fixed: float
    snr_tot: float
    snr_mem: float
    condition_number: float
    step_check: dict[str, Any] = field(default_factory=dict)
    timings: dict[str, float] = field(default_factory=dict)
    memory: bool = True

    def gamma_correlations(self) -> dict[str, float]:
        """Correlation of ``gamma`` with each other free parameter, ``{name: rho}``."""
        if "gamma" not in self.parameters:
            return {}
        g = self.parameters.index("gamma")
        return {p: float(self.correlation[g, i]) for i, p in enumerate(self.parameters) if p != "gamma"}

    def correlation_of(self, a: str, b: str) -> float:
        """Correlation coefficient of two free parameters."""
        return float(self.correlation[self.parameters.index(a), self.parameters.index(b)])

    def to_dict(self) -> dict[str, Any]:
        """Plain-JSON dictionary (the ``memforecast fisher --json`` record)."""
        return {"snr_tot": self.snr_tot, "snr_mem": self.snr_mem, "delta_gamma": self.delta_gamma,
                "delta_gamma_fixed": self.delta_gamma_fixed, "parameters": list(self.parameters),
                "fixed": list(self.fixed), "values": self.values, "sigma": self.sigma,
                "gamma_correlation": self.gamma_correlations(), "condition_number": self.condition_number,
                "step_check": self.step_check, "memory": self.memory}


class ModeSpectra:
    """Fourier transforms of each mode's real and imaginary parts, and of the memory rate.

    For a mode ``h_lm = a + i b`` with coefficients ``Y = -2Y_lm``, ``Y' = -2Y_{l,-m}``
    the complex strain gets ``alpha a + i beta b`` with ``alpha = Y + (-1)^l Y'``,
    ``beta = Y - (-1)^l Y'`` (:func:`memforecast.physics.strain.polarizations`), so
    ``H+ = sum Re(alpha) A - Im(beta) B`` and ``Hx = -sum Im(alpha) A + Re(beta) B``
    with ``A, B`` the transforms of ``a, b``.  The same holds for ``t a, t b`` (the
    ``ln M`` derivative).

    Parameters
    ----------
    signal : memforecast.physics.snr.GeometricSignal
    grid : memforecast.physics.snr.FrequencyGrid
    with_time_moments : bool
        Also transform ``t x(t)`` (for the mass derivative).
    """

    def __init__(self, signal, grid, with_time_moments=True):
        self.modes = tuple(signal.modes)
        series = [part for lm in self.modes for part in (signal.modes[lm].real, signal.modes[lm].imag)]
        series.append(signal.memory_rate)
        n = len(series)
        if with_time_moments:
            series = series + [signal.times * x for x in series]
        transforms = fourier_transform(np.stack(series), signal.times, grid)
        self.parts = np.ascontiguousarray(transforms[:n - 1].reshape(len(self.modes), 2, -1))
        self.rate = transforms[n - 1]
        self.moment_parts = transforms[n:2 * n - 1].reshape(len(self.modes), 2, -1) if with_time_moments else None
        self.moment_rate = transforms[2 * n - 1] if with_time_moments else None

    def coefficients(self, inclination, phase, phase_derivative=False):
        """``(Re alpha, Im alpha, Re beta, Im beta)`` of each mode, shape (modes, 4)."""
        out = np.empty((len(self.modes), 4))
        for i, ((l, m), (y_pos, y_neg)) in enumerate(strain.mode_coefficients(self.modes, inclination, phase).items()):
            if phase_derivative:
                y_pos, y_neg = -1j * m * y_pos, 1j * m * y_neg
            sign = (-1) ** l
            alpha, beta = y_pos + sign * y_neg, y_pos - sign * y_neg
            out[i] = alpha.real, alpha.imag, beta.real, beta.imag
        return out

    @staticmethod
    def combine(coefficients, parts):
        """Geometric ``(H+, Hx)`` from coefficients (modes, 4) and part transforms (modes, 2, F)."""
        a, b = parts[:, 0], parts[:, 1]
        c = coefficients[:, :, None]
        # broadcast sums rather than BLAS matrix products: no thread pool for (modes x F) work
        h_plus = np.sum(c[:, 0] * a - c[:, 3] * b, axis=0)
        h_cross = -np.sum(c[:, 1] * a + c[:, 2] * b, axis=0)
        return h_plus, h_cross


def _central_or_one_sided(evaluate, x, step, lower, upper):
    """Derivative of ``evaluate`` at ``x``: central differences, or second order one-sided at a bound."""
    if x - step >= lower and x + step <= upper:
        return (evaluate(x + step) - evaluate(x - step)) / (2.0 * step)
    if x + 2 * step <= upper:
        return (-3.0 * evaluate(x) + 4.0 * evaluate(x + step) - evaluate(x + 2 * step)) / (2.0 * step)
    return (3.0 * evaluate(x) - 4.0 * evaluate(x - step) + evaluate(x - 2 * step)) / (2.0 * step)


def _rotated_channels(transfer, h_plus, h_cross, psi):
    """TDI channel spectra of a polarization pair after the rotation by ``psi``."""
    return channel_spectra(transfer, *strain.rotate_polarization(h_plus, h_cross, psi))


def signal_derivatives(signal, binary, channels, parameters=PARAMETERS, memory=True, steps=None,
                       check_steps=True, waveform=None, timings=None):
    """Derivatives of the channel spectra with respect to each parameter.

    Parameters
    ----------
    signal : memforecast.physics.snr.GeometricSignal
    binary : memforecast.physics.params.Binary
    channels : memforecast.physics.snr.ChannelSignals
        The binary's spectra (:func:`memforecast.physics.snr.channel_signals`).
    parameters : sequence of str
        Which derivatives (names of :data:`PARAMETERS`).
    memory : bool
        Include the memory in the signal model (``h = h_osc + gamma h_mem``); without it
        ``gamma`` cannot be a parameter.
    steps : dict, optional
        Finite-difference steps of the intrinsic parameters (default :data:`DEFAULT_STEPS`).
    check_steps : bool
        Also difference with half the step and record the change.
    waveform : dict, optional
        ``model, modes, memory_terms, n_cycles, dt`` that made ``signal`` (to regenerate it);
        default: the model, modes and memory terms of ``signal`` with the paper's segment and
        the default sampling step.
    timings : dict, optional
        Accumulates seconds per stage.

    Returns
    -------
    derivatives : complex ndarray, shape (P, 3, F)
        With the nominal steps.
    halved : complex ndarray, shape (P, 3, F) or None
        The same with the intrinsic steps halved (``check_steps``).
    step_check : dict
        ``||d(h) - d(h/2)|| / ||d(h/2)||`` of each intrinsic parameter (noise-weighted norm).
    """
    timings = {} if timings is None else timings
    steps = {**DEFAULT_STEPS, **(steps or {})}
    waveform = {"model": signal.model, "modes": signal.mode_set, "memory_terms": signal.memory_terms,
                "n_cycles": PAPER_N_CYCLES, "dt": DEFAULT_DT, **(waveform or {})}
    start = time.perf_counter()
    spectra = ModeSpectra(signal, channels.grid, with_time_moments="ln_mass" in parameters)
    timings["mode spectra"] = timings.get("mode spectra", 0.0) + time.perf_counter() - start
    start = time.perf_counter()
    out = _analytic_derivatives(parameters, _Expansion.of(spectra, binary, channels, memory), signal, binary,
                                channels, memory)
    timings["analytic and angle derivatives"] = (timings.get("analytic and angle derivatives", 0.0)
                                                 + time.perf_counter() - start)
    start = time.perf_counter()
    halved, step_check = _intrinsic_derivatives(out, parameters, binary, channels, steps, check_steps, waveform,
                                                memory)
    timings["intrinsic derivatives (new waveforms)"] = (timings.get("intrinsic derivatives (new waveforms)", 0.0)
                                                        + time.perf_counter() - start)
    derivatives = np.stack([out[p] for p in parameters])
    halved_stack = None
    if check_steps and halved:
        halved_stack = np.stack([halved.get(p, out[p]) for p in parameters])
    return derivatives, halved_stack, step_check


@dataclass(frozen=True)
class _Expansion:
    """What the analytic and angle derivatives share: the mode expansion at the binary (module docstring).

    ``unit_memory`` is the memory ``h+`` before ``-2Y_20`` and the rotation,
    ``R~ / (2 pi i M f)`` times the spectrum scale; ``mem_weight`` is 1 with the memory in
    the model, else 0.
    """

    spectra: ModeSpectra
    transfer: np.ndarray
    f: np.ndarray
    mf: np.ndarray
    scale: float
    iota: float
    phase: float
    psi: float
    mem_weight: float
    mem_coefficient: complex
    unit_memory: np.ndarray

    @classmethod
    def of(cls, spectra, binary, channels, memory):
        """The expansion of ``binary`` on the frequencies of ``channels`` (``h~ = s(M) H~(M f)``, module doc)."""
        f = channels.grid.f_hz
        scale = spectrum_scale(binary.mass_msun, binary.distance_mpc)
        mf = f * binary.mass_msun * MSUN_S
        iota = binary.inclination
        unit_memory = spectra.rate / (2j * math.pi * mf) * scale
        return cls(spectra, channels.transfer, f, mf, scale, iota, binary.phase, binary.psi,
                   1.0 if memory else 0.0, strain.memory_coefficient(iota), unit_memory)


def _psi_derivative(e):
    """``d(h+, hx)/d psi = (-2 hx, 2 h+)`` after the rotation (module docstring, ``psi``)."""
    osc_plus, osc_cross = strain.rotate_polarization(*e.spectra.combine(e.spectra.coefficients(e.iota, e.phase),
                                                                         e.spectra.parts), e.psi)
    mem_plus, mem_cross = strain.rotate_polarization(e.mem_weight * e.mem_coefficient * e.unit_memory, 0.0 * e.f,
                                                     e.psi)
    return e.scale * channel_spectra(e.transfer, -2.0 * osc_cross, 2.0 * osc_plus) + channel_spectra(
        e.transfer, -2.0 * mem_cross, 2.0 * mem_plus)


def _phase_derivative(e):
    """Through the mode coefficients' ``exp(-i m phi_ref)`` (module docstring, ``phase``)."""
    h_plus, h_cross = e.spectra.combine(e.spectra.coefficients(e.iota, e.phase, phase_derivative=True),
                                        e.spectra.parts)
    return e.scale * _rotated_channels(e.transfer, h_plus, h_cross, e.psi)


def _cos_inclination_derivative(e):
    """Coefficients differenced in ``iota``, times ``-1 / sin iota`` (module docstring, ``cos_inclination``)."""
    iota, phase = e.iota, e.phase
    sin_iota = math.sin(iota)
    if sin_iota < 1e-8:
        raise InputError(f"inclination={iota!r}: the derivative in cos iota is infinite at iota = 0 or pi "
                         "(odd-m modes grow as sin(iota/2)); move the binary off the pole or fix cos_inclination")
    d_coeff = (e.spectra.coefficients(iota + ANGLE_STEP, phase)
               - e.spectra.coefficients(iota - ANGLE_STEP, phase)) / (2.0 * ANGLE_STEP)
    h_plus, h_cross = e.spectra.combine(d_coeff, e.spectra.parts)
    d_mem = e.mem_weight * 2.0 * sin_iota * math.cos(iota) * strain.memory_coefficient(math.pi / 2)
    d_iota = e.scale * _rotated_channels(e.transfer, h_plus, h_cross, e.psi) + _rotated_channels(
        e.transfer, d_mem * e.unit_memory, 0.0 * e.f, e.psi)
    return -d_iota / sin_iota


def _ln_mass_derivative(e, channels):
    """``d h~/d ln M = 2 h~ + s (M f) H~'(M f)``, memory ``h~_mem - s FT[t R](M f)`` (module docstring)."""
    coeff = e.spectra.coefficients(e.iota, e.phase)
    t_plus, t_cross = e.spectra.combine(coeff, e.spectra.moment_parts)
    osc = 2.0 * channels.oscillatory + e.scale * _rotated_channels(
        e.transfer, -2j * math.pi * e.mf * t_plus, -2j * math.pi * e.mf * t_cross, e.psi)
    mem = channels.memory - _rotated_channels(
        e.transfer, e.scale * e.mem_coefficient * e.spectra.moment_rate, 0.0 * e.f, e.psi)
    return osc + e.mem_weight * mem


def _analytic_derivatives(parameters, e, signal, binary, channels, memory):
    """The derivatives that need no new waveform, ``{name: (3, F)}`` (module docstring, per parameter)."""
    total = channels.oscillatory + e.mem_weight * channels.memory
    out = {}
    for name in parameters:
        if name == "gamma":
            if not memory:
                raise InputError("gamma is a parameter only with the memory in the signal model (memory=True)")
            out[name] = channels.memory
        elif name == "ln_distance":
            out[name] = -total
        elif name == "time_shift":
            out[name] = -2j * math.pi * e.f * total
        elif name == "psi":
            out[name] = _psi_derivative(e)
        elif name == "phase":
            out[name] = _phase_derivative(e)
        elif name == "cos_inclination":
            out[name] = _cos_inclination_derivative(e)
        elif name == "ln_mass":
            out[name] = _ln_mass_derivative(e, channels)
        elif name in ("ecliptic_longitude", "sin_ecliptic_latitude"):
            out[name] = _sky_derivative(name, binary, channels, total, signal, channels.grid, memory)
        elif name in INTRINSIC:
            continue
        else:
            raise InputError(f"unknown Fisher parameter {name!r}; choose from {', '.join(PARAMETERS)}")
    return out


def _intrinsic_derivatives(out, parameters, binary, channels, steps, check_steps, waveform, memory):
    """Add the ``q``, ``chi1z``, ``chi2z`` differences of regenerated waveforms to ``out`` (module docstring).

    Returns the halved-step derivatives and the step check, ``({name: (3, F)}, {name: change})``.
    """
    halved = {}
    step_check = {}
    for name in (p for p in parameters if p in INTRINSIC):
        out[name], halved[name], step_check[name] = _intrinsic_derivative(
            name, binary, channels, steps[name], check_steps, waveform, memory)
    return halved, step_check


def _sky_derivative(name, binary, channels, total, signal, grid, memory):
    """Derivative in the ecliptic longitude or sin(latitude) through the transfer functions."""
    h_plus, h_cross, m_plus, m_cross = polarization_spectra(signal, binary, grid)
    if memory:
        h_plus, h_cross = h_plus + m_plus, h_cross + m_cross
    constellation = channels.constellation
    lam, beta = binary.ecliptic_longitude, binary.ecliptic_latitude

    def spectra_at(lam_, beta_):
        k, u, v = response.sky_basis(lam_, beta_)
        return channel_spectra(response.tdi_transfer(grid.f_hz, k, u, v, constellation), h_plus, h_cross)

    if name == "ecliptic_longitude":
        return _central_or_one_sided(lambda x: spectra_at(x, beta), lam, ANGLE_STEP, -np.inf, np.inf)
    if math.cos(beta) < 1e-8:
        raise InputError(f"ecliptic_latitude={beta!r}: at an ecliptic pole the longitude is undefined; "
                         "move the binary off the pole or fix the sky")
    return _central_or_one_sided(lambda s: spectra_at(lam, math.asin(s)), math.sin(beta), ANGLE_STEP, -1.0, 1.0)


def refined_peak(signal, half_width=4):
    """Peak time of ``|h22|`` and orbital phase there, from cubic splines through ``2 half_width + 1`` samples.

    The segment's alignment (:func:`memforecast.physics.waveforms.segment.align_and_cut`) puts the peak at
    ``t = 0`` with a 3-point parabola and the phase with linear interpolation; their errors
    (~1e-3 M, ~1e-4 rad at ``dt = 0.5 M``) jump as the samples slide past the peak when ``q`` or a
    spin changes.  Differencing regenerated waveforms without removing them would add a jittering
    time and phase shift to the intrinsic derivatives.

    Returns
    -------
    t_peak : float
        [M], close to 0.
    orbital_phase : float
        ``Phi(t_peak)`` [rad] on the branch closest to 0.
    """
    from scipy.interpolate import CubicSpline

    h22 = signal.modes[(2, 2)]
    i = int(np.argmax(np.abs(h22)))
    window = slice(max(i - half_width, 0), i + half_width + 1)
    t = signal.times[window]
    amplitude = CubicSpline(t, np.abs(h22[window]))
    roots = [r for r in amplitude.derivative().roots(extrapolate=False) if t[0] < r < t[-1]]
    t_peak = min(roots, key=lambda r: -amplitude(r)) if roots else float(signal.times[i])
    raw = -0.5 * np.unwrap(np.angle(-h22[window]))
    phi = float(CubicSpline(t, raw)(t_peak))
    return float(t_peak), phi - math.pi * round(phi / math.pi)


def _intrinsic_derivative(name, binary, channels, step, check_steps, waveform, memory):
    """Central (or one-sided) difference of regenerated waveforms, and its change under step halving."""
    bounds = {"q": (1.0, np.inf), "chi1z": (-MAX_SPIN, MAX_SPIN), "chi2z": (-MAX_SPIN, MAX_SPIN)}
    mem_weight = 1.0 if memory else 0.0

    def spectrum(value):
        intrinsic = {"q": binary.q, "chi1z": binary.chi1z, "chi2z": binary.chi2z, name: float(value)}
        signal = prepare_signal(model=waveform["model"], q=intrinsic["q"], chi1z=intrinsic["chi1z"],
                                chi2z=intrinsic["chi2z"], modes=waveform["modes"], memory_terms=waveform["memory_terms"],
                                n_cycles=waveform["n_cycles"], f_start_hz=None, mass_msun=None, dt=waveform["dt"])
        if signal.times.size > channels.grid.n_fft:
            raise InputError(f"{name}={value:g}: the regenerated segment is longer than the FFT; "
                             "use a smaller finite-difference step")
        t_peak, orbital_phase = refined_peak(signal)
        h_plus, h_cross, m_plus, m_cross = polarization_spectra(signal, binary.with_(phase=binary.phase - orbital_phase),
                                                                channels.grid)
        shift = np.exp(2j * math.pi * channels.f_hz * t_peak * binary.mass_msun * MSUN_S)
        return channel_spectra(channels.transfer, h_plus + mem_weight * m_plus, h_cross + mem_weight * m_cross) * shift

    lower, upper = bounds[name]
    value = getattr(binary, name)
    coarse = _central_or_one_sided(spectrum, value, step, lower, upper)
    if not check_steps:
        return coarse, None, float("nan")
    fine = _central_or_one_sided(spectrum, value, 0.5 * step, lower, upper)
    norm = inner_product(fine, fine, channels.psd, channels.weights_hz)
    diff = fine - coarse
    change = math.sqrt(inner_product(diff, diff, channels.psd, channels.weights_hz) / norm) if norm > 0 else 0.0
    return coarse, fine, change


def degenerate_direction(normalised, parameters):
    """The least-constrained combination of the normalised matrix, as text (e.g. ``0.71 phase + 0.71 psi``)."""
    eigenvalues, eigenvectors = np.linalg.eigh(normalised)
    vector = eigenvectors[:, 0]
    vector = vector * np.sign(vector[np.argmax(np.abs(vector))])
    order = np.argsort(-np.abs(vector))
    terms = [f"{vector[i]:+.2f} {parameters[i]}" for i in order if abs(vector[i]) >= 0.2]
    return " ".join(terms).lstrip("+")


def invert_fisher(fisher, parameters, max_condition=MAX_CONDITION):
    """Covariance ``F^-1``, correlation matrix and condition number, refusing a degenerate matrix.

    The matrix is normalised to ``N_ij = F_ij / sqrt(F_ii F_jj)`` before the inversion, so that
    the condition number measures degeneracy rather than the parameters' units.

    Raises
    ------
    memforecast.errors.InputError
        When a parameter carries no information or ``cond(N) > max_condition``, naming the
        degenerate direction.
    """
    diagonal = np.diag(fisher).copy()
    empty = [p for p, d in zip(parameters, diagonal) if not d > 0]
    if empty:
        raise InputError(f"the signal does not depend on {', '.join(empty)} here (zero Fisher information); "
                         f"fix {'it' if len(empty) == 1 else 'them'} (`fix={' '.join(empty)}`)", parameter="fix")
    root = np.sqrt(diagonal)
    normalised = fisher / np.outer(root, root)
    eigenvalues = np.linalg.eigvalsh(normalised)
    condition = float(eigenvalues[-1] / eigenvalues[0]) if eigenvalues[0] > 0 else math.inf
    if not condition <= max_condition:
        direction = degenerate_direction(normalised, parameters)
        raise InputError(f"the Fisher matrix is singular or ill-conditioned (condition number {condition:.3g} > "
                         f"{max_condition:.3g}): the combination {direction} is unconstrained, so these parameters "
                         f"are degenerate here (e.g. phase and psi for a face-on binary); fix one of them with `fix`", parameter="fix")
    inverse = np.linalg.inv(normalised)
    inverse = 0.5 * (inverse + inverse.T)
    covariance = inverse / np.outer(root, root)
    sd = np.sqrt(np.diag(inverse))
    correlation = inverse / np.outer(sd, sd)
    return covariance, correlation, condition


def parameter_values(binary):
    """Every parameter of :data:`PARAMETERS` at a binary (``time_shift = 0``, ``gamma = 1``)."""
    return {"ln_mass": math.log(binary.mass_msun), "q": binary.q, "chi1z": binary.chi1z, "chi2z": binary.chi2z,
            "ln_distance": math.log(binary.distance_mpc), "cos_inclination": math.cos(binary.inclination),
            "phase": binary.phase, "psi": binary.psi, "ecliptic_longitude": binary.ecliptic_longitude,
            "sin_ecliptic_latitude": math.sin(binary.ecliptic_latitude), "time_shift": 0.0, "gamma": 1.0}


def free_parameters(fix=(), memory=True):
    """The parameters left free by ``fix`` (and without ``gamma`` when there is no memory)."""
    unknown = [p for p in fix if p not in PARAMETERS]
    if unknown:
        raise InputError(f"cannot fix {', '.join(unknown)}: not a Fisher parameter; choose from {', '.join(PARAMETERS)}")
    free = tuple(p for p in PARAMETERS if p not in fix and (memory or p != "gamma"))
    if not free:
        raise InputError("every parameter is fixed: leave at least one free")
    return free


def _gram(derivatives, channels):
    """``F_ij = <d_i h | d_j h>`` of a stack of derivatives, symmetrised."""
    fisher = inner_product(derivatives[:, None], derivatives[None, :], channels.psd, channels.weights_hz)
    return 0.5 * (fisher + fisher.T)


def fisher_matrix(mass_msun: float, q: float, chi1z: float, chi2z: float, distance_mpc: float, inclination: float,
                  phase: float, psi: float, ra: float | None = None, dec: float | None = None,
                  ecliptic_longitude: float | None = None, ecliptic_latitude: float | None = None, t_c: float = 0.0,
                  *, fix: Sequence[str] = (), memory: bool = True, steps: dict[str, float] | None = None,
                  check_steps: bool = True, max_condition: float = MAX_CONDITION, galactic: bool = False,
                  observation_years: float = 4.0, orbits: object = None,
                  constellation: response.Constellation | None = None, galactic_convention: str | None = None,
                  noise_budget: str | dict | InstrumentNoise | None = None, **waveform: Any) -> FisherResult:
    """Fisher matrix, covariance and ``delta_gamma`` of one binary (module docstring).

    Parameters
    ----------
    mass_msun, q, chi1z, chi2z, distance_mpc, inclination, phase, psi, ra, dec, ecliptic_longitude, ecliptic_latitude, t_c
        The binary, as in :func:`memforecast.physics.snr.compute_snr`.
    fix : sequence of str
        Parameters held known (removed from the matrix before the inversion).
    memory : bool
        With the memory in the model (``gamma`` a parameter); ``False`` for the oscillatory
        signal alone (to see what the memory adds to the other parameters).
    steps : dict, optional
        Finite-difference steps of ``q``, ``chi1z``, ``chi2z``.
    check_steps : bool
        Halve the intrinsic steps and record the change in :attr:`FisherResult.step_check`.
    max_condition : float
        Refuse a normalised matrix with a larger condition number.
    galactic, observation_years, orbits, constellation, galactic_convention, noise_budget
        Noise and response, as in :func:`memforecast.physics.snr.compute_snr`.
    **waveform
        ``model``, ``modes``, ``memory_terms``, ``mass_frame``, ``n_cycles``, ``dt``
        (:func:`memforecast.physics.snr.binary_signal`; the model is ``model``, the command line's
        ``--waveform``).  A longer inspiral (``f_start_hz``) is refused: its segment depends on the
        mass, which the analytic mass derivative assumes it does not.

    Returns
    -------
    FisherResult

    Raises
    ------
    memforecast.errors.InputError
        For bad parameters, a pole of the inclination or sky with that angle free, or a
        singular / ill-conditioned matrix (naming the degenerate direction).
    """
    check_waveform_keywords(waveform, "fisher_matrix")
    if waveform.get("f_start_hz") is not None:
        raise InputError("the Fisher matrix uses the paper's n-cycle segment; drop `f_start_hz`", parameter="f_start_hz")
    free = free_parameters(fix, memory)
    timings: dict[str, float] = {}
    binary, signal, channels = _binary_channels(
        dict(mass_msun=mass_msun, q=q, chi1z=chi1z, chi2z=chi2z, distance_mpc=distance_mpc, inclination=inclination,
             phase=phase, psi=psi, ra=ra, dec=dec, ecliptic_longitude=ecliptic_longitude,
             ecliptic_latitude=ecliptic_latitude, t_c=t_c),
        dict(galactic=galactic, observation_years=observation_years, constellation=constellation, orbits=orbits,
             galactic_convention=galactic_convention, noise_budget=noise_budget), waveform, timings)
    regenerate = dict(model=signal.model, modes=signal.mode_set, memory_terms=signal.memory_terms,
                      n_cycles=waveform.get("n_cycles", PAPER_N_CYCLES), dt=waveform.get("dt", DEFAULT_DT))
    derivatives, halved, step_check = signal_derivatives(signal, binary, channels, free, memory, steps,
                                                         check_steps, regenerate, timings)
    return _fisher_result(free, binary, channels, derivatives, halved, step_check, memory, max_condition, timings)


def _binary_channels(source, noise, waveform, timings):
    """The binary, its modes and its TDI spectra (:func:`~memforecast.physics.snr.binary_signal`, ``channel_signals``)."""
    start = time.perf_counter()
    try:
        binary, signal, _ = binary_signal(**source, **waveform)
    except ValueError as error:  # the binary's checks raise ValueError; InputError is one
        raise error if isinstance(error, InputError) else InputError(str(error)) from error
    timings["waveform"] = time.perf_counter() - start
    start = time.perf_counter()
    channels = channel_signals(signal, binary, **noise)
    timings["channel spectra"] = time.perf_counter() - start
    return binary, signal, channels


def _fisher_result(free, binary, channels, derivatives, halved, step_check, memory, max_condition, timings):
    """``F_ij = <d_i h | d_j h>``, its inverse and ``delta_gamma`` (module docstring; Vallisneri 2008, Sec. II)."""
    start = time.perf_counter()
    fisher = _gram(derivatives, channels)
    snr_mem = math.sqrt(inner_product(channels.memory, channels.memory, channels.psd, channels.weights_hz))
    total = channels.oscillatory + channels.memory
    snr_tot = math.sqrt(inner_product(total, total, channels.psd, channels.weights_hz))
    timings["inner products"] = time.perf_counter() - start
    start = time.perf_counter()
    covariance, correlation, condition = invert_fisher(fisher, free, max_condition)
    timings["inversion"] = time.perf_counter() - start
    sigma = {p: float(math.sqrt(covariance[i, i])) for i, p in enumerate(free)}
    if halved is not None:
        # how much the marginalised errors move when the intrinsic steps are halved
        halved_covariance = invert_fisher(_gram(halved, channels), free, math.inf)[0]
        changes = np.abs(np.sqrt(np.diag(halved_covariance)) / np.sqrt(np.diag(covariance)) - 1.0)
        step_check["sigma"] = {p: float(c) for p, c in zip(free, changes)}
    delta_gamma, delta_gamma_fixed = _delta_gamma(free, sigma, fisher, memory, snr_mem)
    return FisherResult(parameters=free, values=parameter_values(binary), fixed=tuple(p for p in PARAMETERS
                        if p not in free), fisher=fisher, covariance=covariance, correlation=correlation, sigma=sigma,
                        delta_gamma=float(delta_gamma), delta_gamma_fixed=float(delta_gamma_fixed), snr_tot=snr_tot,
                        snr_mem=snr_mem, condition_number=condition, step_check=step_check, timings=timings,
                        memory=memory)


def _delta_gamma(free, sigma, fisher, memory, snr_mem):
    """Marginalised and all-else-known ``delta_gamma`` (``1 / sqrt(F_gamma gamma) = 1 / SNR_mem``; paper Sec. IV D)."""
    if "gamma" in free:
        g = free.index("gamma")
        return sigma["gamma"], 1.0 / math.sqrt(fisher[g, g])
    if memory:
        delta_gamma = 1.0 / snr_mem if snr_mem > 0 else math.inf
        return delta_gamma, delta_gamma
    return math.nan, math.nan


class ExtrinsicModel:
    """The channel spectra as a function of the extrinsic parameters alone, on cached modes.

    Mass, mass ratio, spins and sky are those of ``binary``; the parameters are
    :data:`EXTRINSIC` (``ln_distance, cos_inclination, phase, psi, time_shift, gamma``).  The
    spectra are linear combinations of the mode transforms of :class:`ModeSpectra`, so one
    evaluation costs no Fourier transform: the cheap, noise-free likelihood that the
    sampler comparison of the Fisher matrix runs on.

    Parameters
    ----------
    signal : memforecast.physics.snr.GeometricSignal
    binary : memforecast.physics.params.Binary
    channels : memforecast.physics.snr.ChannelSignals
        Of ``binary`` (their grid, transfer, noise and the injection).
    """

    parameters = EXTRINSIC

    def __init__(self, signal, binary, channels):
        self.binary = binary
        self.channels = channels
        self.spectra = ModeSpectra(signal, channels.grid, with_time_moments=False)
        self.scale = spectrum_scale(binary.mass_msun, binary.distance_mpc)
        mf = channels.f_hz * binary.mass_msun * MSUN_S
        self.unit_memory = self.spectra.rate / (2j * math.pi * mf)
        self.injection = channels.oscillatory + channels.memory
        self.theta0 = np.array([parameter_values(binary)[p] for p in EXTRINSIC])

    def spectrum(self, theta):
        """Channel spectra (3, F) at ``theta = (ln d_L, cos iota, phi_ref, psi, dt [s], gamma)``."""
        ln_distance, cos_iota, phase, psi, time_shift, gamma = theta
        iota = math.acos(cos_iota)
        h_plus, h_cross = self.spectra.combine(self.spectra.coefficients(iota, phase), self.spectra.parts)
        h_plus = h_plus + gamma * strain.memory_coefficient(iota) * self.unit_memory
        amplitude = self.scale * math.exp(self.theta0[0] - ln_distance)
        shift = np.exp(-2j * math.pi * self.channels.f_hz * time_shift)
        return amplitude * _rotated_channels(self.channels.transfer, h_plus, h_cross, psi) * shift

    def log_likelihood(self, theta):
        """Noise-free ``ln L = -<h(theta) - h_0 | h(theta) - h_0> / 2`` inside flat prior bounds, ``-inf`` outside.

        Bounds: ``|cos iota| <= 1``; ``phi_ref`` within ``pi`` and ``psi`` within ``pi/2`` of the
        injection (one period each); ``|ln d_L - ln d_L,0| <= 10``.  Elsewhere unbounded.
        """
        offset = np.abs(np.asarray(theta) - self.theta0)
        if not (-1.0 <= theta[1] <= 1.0 and offset[2] <= math.pi and offset[3] <= 0.5 * math.pi and offset[0] <= 10):
            return -math.inf
        residual = self.spectrum(theta) - self.injection
        return -0.5 * inner_product(residual, residual, self.channels.psd, self.channels.weights_hz)

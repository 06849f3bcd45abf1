"""Derivatives of one binary's TDI A, E, T spectra with respect to every Fisher parameter.

The signal model is :mod:`memforecast.physics.fisher`'s, ``h = T . R(psi) [h_osc + gamma h_mem]
exp(-2 pi i f dt)`` (docs/fisher.md); :func:`signal_derivatives` gives ``d h / d theta_i`` on the
frequencies, noise and response of :func:`memforecast.physics.snr.channel_signals`.
Re-exported by :mod:`memforecast.physics.fisher`.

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
    halving it (``memforecast.physics.fisher.FisherResult.step_check``).  The modes keep ``t = 0`` and the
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
likelihood of :class:`memforecast.physics.fisher.ExtrinsicModel`, free of new Fourier transforms.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from . import response, strain
from ..constants import MSUN_S
from ..errors import InputError
from .fourier import fourier_transform, inner_product
from .params import FISHER_PARAMETERS as PARAMETERS
from .signals import channel_spectra, polarization_spectra, prepare_signal, spectrum_scale
from .waveforms import DEFAULT_DT
from .waveforms.segment import PAPER_N_CYCLES

#: Parameters whose derivatives need regenerated waveforms.
INTRINSIC = ("q", "chi1z", "chi2z")
#: Default finite-difference steps of the intrinsic parameters (halved for the check).
DEFAULT_STEPS = {"q": 2e-2, "chi1z": 2e-2, "chi2z": 2e-2}
#: Steps of the cheap differences (angles [rad], sin beta).
ANGLE_STEP = 1e-5
#: Largest accepted upper limit of the intrinsic parameters' ranges (spin magnitude).
MAX_SPIN = 1.0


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

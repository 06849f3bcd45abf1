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

How each derivative is taken (the mass analytically, ``q`` and the spins by differences of
regenerated waveforms, the angles through the mode coefficients and the transfer functions) is
:mod:`memforecast.physics.derivatives`; the matrix, its inverse and the free parameters are
:mod:`memforecast.physics.covariance`.  Their names are re-exported here (``__all__``), so that
``fisher.invert_fisher``, ``fisher.ModeSpectra`` and the rest keep their names.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from . import strain
from ..constants import MSUN_S
from ..errors import InputError
from .covariance import MAX_CONDITION, _gram, degenerate_direction, free_parameters, invert_fisher, parameter_values
from .derivatives import (ANGLE_STEP, DEFAULT_STEPS, INTRINSIC, MAX_SPIN, ModeSpectra, _rotated_channels,
                          refined_peak, signal_derivatives)
from .params import FISHER_PARAMETERS as PARAMETERS
from .params import binary_keywords, check_names, check_number
from .waveforms import DEFAULT_DT, check_waveform_keywords
from .waveforms.segment import PAPER_N_CYCLES
from .snr import binary_signal, channel_signals, check_options, inner_product, spectrum_scale

if TYPE_CHECKING:
    from .instrument import InstrumentNoise
    from .response import Constellation

#: Defined here, in :mod:`~memforecast.physics.derivatives` and in :mod:`~memforecast.physics.covariance`
#: (``PARAMETERS``: :data:`memforecast.physics.params.FISHER_PARAMETERS`); every name is importable from here.
__all__ = [
    "PARAMETERS", "EXTRINSIC", "FisherResult", "fisher_matrix", "ExtrinsicModel",
    "INTRINSIC", "DEFAULT_STEPS", "ANGLE_STEP", "MAX_SPIN", "ModeSpectra", "signal_derivatives", "refined_peak",
    "MAX_CONDITION", "degenerate_direction", "invert_fisher", "parameter_values", "free_parameters",
]

#: The extrinsic set of the sampler comparison (intrinsic parameters, mass and sky known).
EXTRINSIC = ("ln_distance", "cos_inclination", "phase", "psi", "time_shift", "gamma")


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


def fisher_matrix(mass_msun: float, q: float, chi1z: float, chi2z: float, distance_mpc: float, inclination: float,
                  phase: float, psi: float, ra: float | None = None, dec: float | None = None,
                  ecliptic_longitude: float | None = None, ecliptic_latitude: float | None = None, t_c: float = 0.0,
                  *, fix: Sequence[str] = (), memory: bool = True, steps: dict[str, float] | None = None,
                  check_steps: bool = True, max_condition: float = MAX_CONDITION, galactic: bool = False,
                  observation_years: float = 4.0, orbits: object = None,
                  constellation: Constellation | None = None, galactic_convention: str | None = None,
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
        Halve the intrinsic steps and record the change in ``FisherResult.step_check``.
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
    check_fisher_arguments(mass_msun, dict(q=q, chi1z=chi1z, chi2z=chi2z, distance_mpc=distance_mpc,
                                           inclination=inclination, phase=phase, psi=psi, ra=ra, dec=dec,
                                           ecliptic_longitude=ecliptic_longitude, ecliptic_latitude=ecliptic_latitude,
                                           t_c=t_c), fix, steps, max_condition,
                           dict(observation_years=observation_years, galactic_convention=galactic_convention,
                                **waveform))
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


def check_fisher_arguments(mass_msun: Any, given: dict[str, Any], fix: Any, steps: Any, max_condition: Any,
                           options: dict[str, Any]) -> None:
    """Check the arguments of :func:`fisher_matrix` before any waveform is made.

    The binary (:func:`memforecast.physics.params.binary_keywords`: one number each, in range), ``fix`` (a
    list of :data:`~memforecast.physics.params.FISHER_PARAMETERS`), ``steps`` (finite numbers > 0 by parameter),
    ``max_condition`` (a finite number > 1) and the options (:func:`memforecast.physics.snr.check_options`).

    Raises
    ------
    memforecast.errors.InputError
        Naming the parameter as the caller typed it.
    """
    binary_keywords(mass_msun, given, options.get("mass_frame", "detector") if isinstance(
        options.get("mass_frame", "detector"), str) else "detector")
    for name in check_names(fix, "fix", optional=False):
        if name not in PARAMETERS:
            raise InputError(f"`fix`: cannot fix {name}: not a Fisher parameter; choose from {', '.join(PARAMETERS)}",
                             parameter="fix")
    if steps is not None:
        if not isinstance(steps, dict):
            raise InputError(f"`steps` must be a dict of parameter: step, got {steps!r}", parameter="steps")
        for name, step in steps.items():
            try:
                check_number(step, "steps", above=0)
            except InputError:
                raise InputError(f"`steps` {name}={step!r}: a step must be a finite number > 0",
                                 parameter="steps") from None
    check_number(max_condition, "max_condition", above=1)
    check_options(**options)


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

"""Waveform backends behind one interface, :func:`~memforecast.physics.waveforms.generate_modes`.

All backends return uniformly sampled modes as ``r h / M`` against time in
units of the total mass ``M``, with ``t = 0`` at the peak of ``|h22|``, for
m > 0 only, in LAL's sign convention (``h+ - i hx = sum -2Y_lm h_lm``, see
:mod:`memforecast.physics.strain`).  Backend packages are imported only when their
model is asked for.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Iterable
from typing import ParamSpec, TypeVar

import numpy as np

from ...constants import MSUN_S
from . import phenom, seobnr, surrogate
from .segment import PAPER_N_CYCLES, align_and_cut, check_static_duration, cycles_before_peak, planck_taper
from ...errors import InputError
from ..params import check_parameters

BACKENDS = {seobnr.NAME: seobnr, phenom.NAME: phenom, surrogate.NAME: surrogate}
DEFAULT_MODEL = seobnr.NAME
MODE_SELECTIONS = ("all", "22")

#: Default sampling step [M]; fine enough for 4th-order spline derivatives of the (4,4) ringdown.
DEFAULT_DT = 0.5

#: The keywords of a binary's waveform and its conditioning, as :func:`memforecast.physics.snr.binary_signal`
#: takes them (the ``**waveform`` of ``compute_snr`` and ``fisher_matrix``).
WAVEFORM_KEYWORDS = ("model", "modes", "memory_terms", "mass_frame", "n_cycles", "f_start_hz", "dt")

_P = ParamSpec("_P")
_R = TypeVar("_R")

#: First orbital frequency tried for the 10-cycle segment [1/M] (about 2.5 orbits more than needed).
_OMEGA_SEGMENT_START = 0.022


def available_models() -> tuple[str, ...]:
    """Names of the waveform models memforecast knows."""
    return tuple(BACKENDS)


def _waveform_is_model(function: str, fix: str | None = None) -> str:
    """The message for ``waveform=`` given to ``function``: the command line's ``--waveform`` is the API's ``model``."""
    return (f"{function}() takes no `waveform`: the waveform model is `model` in Python (the command line's "
            f"--waveform); {fix or 'give e.g. model=' + repr(phenom.NAME)}")


def check_waveform_keywords(keywords: Iterable[str], function: str,
                            accepted: tuple[str, ...] = WAVEFORM_KEYWORDS) -> None:
    """Refuse a keyword of a ``**waveform`` that ``function`` does not take.

    Parameters
    ----------
    keywords : iterable of str
        The keywords given.
    function : str
        The function's name, for the message.
    accepted : tuple of str
        The keywords it takes (default :data:`WAVEFORM_KEYWORDS`).

    Raises
    ------
    InputError
        For ``waveform`` (the model is ``model``), or for any other keyword not in ``accepted``, naming it
        and the accepted ones.
    """
    keywords = list(keywords)
    if "waveform" in keywords:
        raise InputError(_waveform_is_model(function), parameter="waveform")
    unknown = [k for k in keywords if k not in accepted]
    if unknown:
        raise InputError(f"{function}() takes no keyword {', '.join(f'`{k}`' for k in unknown)}; its waveform "
                         f"keywords are {', '.join(accepted)}", parameter=tuple(unknown))


def refuse_waveform_keyword(fix: str | None = None) -> Callable[[Callable[_P, _R]], Callable[_P, _R]]:
    """A decorator: the function refuses ``waveform=`` with an :class:`InputError` naming ``model``
    (instead of Python's ``TypeError``), ``fix`` saying what to do instead (default: give ``model=``)."""
    def decorate(function: Callable[_P, _R]) -> Callable[_P, _R]:
        @functools.wraps(function)
        def checked(*args: _P.args, **kwargs: _P.kwargs) -> _R:
            if "waveform" in kwargs:
                raise InputError(_waveform_is_model(function.__name__, fix), parameter="waveform")
            return function(*args, **kwargs)
        return checked
    return decorate


def backend(model):
    """The backend module of a waveform model.

    Raises
    ------
    InputError
        For an unknown model name, listing the known ones.
    """
    try:
        return BACKENDS[model]
    except KeyError:
        raise InputError(f"unknown waveform model {model!r}; choose one of {', '.join(BACKENDS)}") from None


def model_modes(model, modes="all"):
    """The (l, m) modes, m > 0, that ``model`` provides under a mode selection."""
    if modes not in MODE_SELECTIONS:
        raise InputError(f"unknown mode selection {modes!r}; use 'all' or '22'")
    return ((2, 2),) if modes == "22" else backend(model).MODES


def _check_intrinsic(q, chi1z, chi2z):
    check_parameters({"q": q, "chi1z": chi1z, "chi2z": chi2z})


def generate_modes(model=DEFAULT_MODEL, q=1.0, chi1z=0.0, chi2z=0.0, modes="all", n_cycles=PAPER_N_CYCLES,
                   f_start_hz=None, mass_msun=None, dt=DEFAULT_DT, taper=True, return_taper=False):
    """Oscillatory modes of an aligned-spin binary, conditioned as in the paper.

    Parameters
    ----------
    model : {"SEOBNRv5HM", "IMRPhenomTHM", "NRHybSur3dq8_CCE"}
        Waveform model.
    q : float
        Mass ratio ``m1/m2 >= 1``.
    chi1z, chi2z : float
        Dimensionless aligned spins of the heavier and lighter black hole.
    modes : {"all", "22"}
        All modes of the model, or (2,2) only.
    n_cycles : float
        Cycles of (2,2) kept before its peak (paper: 10).  Ignored when
        ``f_start_hz`` is given.
    f_start_hz : float, optional
        Start a longer inspiral at this (2,2) frequency [Hz] instead; needs
        ``mass_msun`` and is refused where the signal would stay in band
        longer than the static-constellation response allows
        (:data:`~memforecast.physics.waveforms.segment.MAX_STATIC_DURATION_S`).
    mass_msun : float, optional
        Detector-frame total mass [Msun], only to convert ``f_start_hz``.
    dt : float
        Sampling step [M].
    taper : bool
        Multiply the modes by the Planck window of the first (2,2) cycle.
    return_taper : bool
        Also return ``(taper_start, taper_length)`` [M], so that callers can
        apply the same window to the memory rate.

    Returns
    -------
    times : ndarray
        Uniform times [M], ``t = 0`` at the peak of ``|h22|``.
    modes : dict
        ``{(l, m): complex ndarray}`` as ``r h / M`` (LAL convention, m > 0).
    taper : tuple, optional
        ``(taper_start, taper_length)`` when ``return_taper``.
    """
    _check_intrinsic(q, chi1z, chi2z)
    module = backend(model)
    wanted = model_modes(model, modes)
    if f_start_hz is not None:
        times, raw, t_taper, taper_length = _long_inspiral(module, wanted, q, chi1z, chi2z, f_start_hz, mass_msun, dt)
    else:
        times, raw, t_taper, taper_length = _paper_segment(module, wanted, q, chi1z, chi2z, n_cycles, dt)
    if taper:
        window = planck_taper(times, t_taper, taper_length)
        raw = {lm: h * window for lm, h in raw.items()}
    if return_taper:
        return times, raw, (t_taper, taper_length)
    return times, raw


def _long_inspiral(module, wanted, q, chi1z, chi2z, f_start_hz, mass_msun, dt):
    """Modes from the (2,2) frequency ``f_start_hz`` to the end of ringdown, aligned and cut (docs/conventions.md §7)."""
    if mass_msun is None or not mass_msun > 0:
        raise InputError(f"f_start_hz needs the detector-frame total mass (mass_msun > 0), got {mass_msun!r}")
    if not f_start_hz > 0:
        raise InputError(f"f_start_hz={f_start_hz!r} must be > 0 Hz")
    check_static_duration(mass_msun, q, f_start_hz)
    omega_start = math.pi * f_start_hz * mass_msun * MSUN_S
    times, raw = module.raw_modes(q, chi1z, chi2z, omega_start, dt, wanted)
    return align_and_cut(times, raw, (q, chi1z, chi2z), n_cycles=None)


def _paper_segment(module, wanted, q, chi1z, chi2z, n_cycles, dt):
    """Modes of the paper's segment, ``n_cycles`` (2,2) cycles before the peak to the end (docs/conventions.md §7).

    The backend starts at an orbital frequency scaled from :data:`_OMEGA_SEGMENT_START` by
    ``(10 / n_cycles)^(3/5)`` and, while it yields fewer than ``n_cycles + 1`` cycles, again
    at 0.8 times that frequency (at most six tries).
    """
    if not (n_cycles and n_cycles > 0):
        raise InputError(f"n_cycles={n_cycles!r} must be > 0")
    omega_start = _OMEGA_SEGMENT_START * (PAPER_N_CYCLES / n_cycles) ** (3.0 / 5.0)
    for _attempt in range(6):
        times, raw = module.raw_modes(q, chi1z, chi2z, omega_start, dt, wanted)
        shifted = times - times[np.argmax(np.abs(raw[(2, 2)]))]
        if cycles_before_peak(shifted, raw[(2, 2)]) > n_cycles + 1.0:
            break
        omega_start *= 0.8
    return align_and_cut(times, raw, (q, chi1z, chi2z), n_cycles=n_cycles)


def model_version(model):
    """Version of the package behind ``model`` (for metadata)."""
    return backend(model).package_version()

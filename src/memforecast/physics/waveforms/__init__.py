"""Waveform backends behind one interface, :func:`~memforecast.physics.waveforms.generate_modes`.

All backends return uniformly sampled modes as ``r h / M`` against time in
units of the total mass ``M``, with ``t = 0`` at the peak of ``|h22|``, in LAL's
sign convention; the aligned-spin models give m > 0 only (``h_{l,-m} = (-1)^l conj(h_lm)``), the
precessing ones (``PRECESSING``: SEOBNRv5PHM, IMRPhenomTPHM) every m, in the L0 frame (``h+ - i hx = sum -2Y_lm h_lm``, see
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
from . import phenom, phenom_tphm, seobnr, seobnr_phm, surrogate
from .segment import PAPER_N_CYCLES, align_and_cut, check_static_duration, cycles_before_peak, planck_taper
from ...errors import InputError
from ..params import check_parameters, check_spin_vector

BACKENDS = {seobnr.NAME: seobnr, phenom.NAME: phenom, surrogate.NAME: surrogate, seobnr_phm.NAME: seobnr_phm,
            phenom_tphm.NAME: phenom_tphm}
DEFAULT_MODEL = seobnr.NAME
#: The precessing models (full spin vectors, modes of every m in the L0 frame); the others take z spins only.
PRECESSING_MODELS = tuple(name for name, module in BACKENDS.items() if getattr(module, "PRECESSING", False))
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
#: The reference orbital frequency ``M omega_ref`` of a precessing binary's spin vectors in the paper's
#: segment (``M f22_ref = 0.022 / pi = 0.0070``; docs/conventions.md §11): the first start tried, kept
#: fixed when the start is lowered, so that the same spins give the same binary.
REFERENCE_OMEGA = _OMEGA_SEGMENT_START


def is_precessing(model):
    """Whether ``model`` takes full spin vectors and gives modes of every m (in the L0 frame)."""
    return bool(getattr(backend(model), "PRECESSING", False))


def default_memory_terms(model):
    """The memory terms a model uses by default: ``"energy-flux"`` (the full sum, docs/physics.md §12) for the precessing
    models, the paper's five-term ``"all"`` (docs/physics.md §3) for the aligned ones."""
    return "energy-flux" if is_precessing(model) else "all"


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
    """The (l, m) modes that ``model`` provides under a mode selection (m > 0 for the aligned models, every m
    for the precessing ones, which take ``"all"`` only)."""
    if modes not in MODE_SELECTIONS:
        raise InputError(f"unknown mode selection {modes!r}; use 'all' or '22'")
    module = backend(model)
    if getattr(module, "PRECESSING", False) and modes != "all":
        raise InputError(f"{model} is precessing: its (2,2) mode feeds every l = 2 mode of the L0 frame, so it takes "
                         f"modes='all' only (modes='22' is for the aligned models, e.g. {module.ALIGNED_SIBLING})",
                         parameter="modes")
    return ((2, 2),) if modes == "22" else module.MODES


def _check_intrinsic(q, chi1z, chi2z):
    check_parameters({"q": q, "chi1z": chi1z, "chi2z": chi2z})


def _spin_vectors(module, chi1z, chi2z, chi1_inplane, chi2_inplane):
    """The two spin vectors a backend is called with; an aligned model refuses in-plane spins."""
    chi1 = check_spin_vector((*chi1_inplane, chi1z), "chi1")
    chi2 = check_spin_vector((*chi2_inplane, chi2z), "chi2")
    if not getattr(module, "PRECESSING", False) and any((*chi1[:2], *chi2[:2])):
        raise InputError(f"{module.NAME} is an aligned-spin model: it takes no in-plane spin (chi1={chi1}, "
                         f"chi2={chi2}); use its precessing sibling model={module.PRECESSING_SIBLING!r}"
                         if hasattr(module, "PRECESSING_SIBLING") else
                         f"{module.NAME} is an aligned-spin model: it takes no in-plane spin (chi1={chi1}, "
                         f"chi2={chi2}); use a precessing model, SEOBNRv5PHM or IMRPhenomTPHM",
                         parameter=("chi1", "chi2"))
    return chi1, chi2


def _raw(module, q, spins, omega_start, dt, wanted, omega_ref):
    """One call of a backend: the aligned ones with the z spins, the precessing ones with the vectors and
    the reference frequency."""
    chi1, chi2 = spins
    if getattr(module, "PRECESSING", False):
        return module.raw_modes(q, chi1, chi2, omega_start, dt, wanted, omega_ref=omega_ref)
    return module.raw_modes(q, chi1[2], chi2[2], omega_start, dt, wanted)


def generate_modes(model=DEFAULT_MODEL, q=1.0, chi1z=0.0, chi2z=0.0, modes="all", n_cycles=PAPER_N_CYCLES,
                   f_start_hz=None, mass_msun=None, dt=DEFAULT_DT, taper=True, return_taper=False,
                   chi1_inplane=(0.0, 0.0), chi2_inplane=(0.0, 0.0)):
    """Oscillatory modes of a binary, conditioned as in the paper.

    Parameters
    ----------
    model : {"SEOBNRv5HM", "IMRPhenomTHM", "NRHybSur3dq8_CCE", "SEOBNRv5PHM", "IMRPhenomTPHM"}
        Waveform model.
    q : float
        Mass ratio ``m1/m2 >= 1``.
    chi1z, chi2z : float
        Dimensionless spins along the orbital angular momentum of the heavier and lighter black hole.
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
    chi1_inplane, chi2_inplane : (float, float)
        The spins' x and y components in the L0 frame at the reference frequency (:data:`REFERENCE_OMEGA`;
        docs/conventions.md §11); only the precessing models take non-zero ones.

    Returns
    -------
    times : ndarray
        Uniform times [M], ``t = 0`` at the peak of ``|h22|``.
    modes : dict
        ``{(l, m): complex ndarray}`` as ``r h / M`` (LAL convention; m > 0 for the aligned models, every m
        in the L0 frame for the precessing ones).
    taper : tuple, optional
        ``(taper_start, taper_length)`` when ``return_taper``.
    """
    _check_intrinsic(q, chi1z, chi2z)
    module = backend(model)
    spins = _spin_vectors(module, chi1z, chi2z, chi1_inplane, chi2_inplane)
    wanted = model_modes(model, modes)
    if f_start_hz is not None:
        times, raw, t_taper, taper_length = _long_inspiral(module, wanted, q, spins, f_start_hz, mass_msun, dt)
    else:
        times, raw, t_taper, taper_length = _paper_segment(module, wanted, q, spins, n_cycles, dt)
    if taper:
        window = planck_taper(times, t_taper, taper_length)
        raw = {lm: h * window for lm, h in raw.items()}
    if return_taper:
        return times, raw, (t_taper, taper_length)
    return times, raw


def _long_inspiral(module, wanted, q, spins, f_start_hz, mass_msun, dt):
    """Modes from the (2,2) frequency ``f_start_hz`` to the end of ringdown, aligned and cut (docs/conventions.md §7).

    A precessing binary's spins are given at :data:`REFERENCE_OMEGA`, or at the start if it lies above."""
    if mass_msun is None or not mass_msun > 0:
        raise InputError(f"f_start_hz needs the detector-frame total mass (mass_msun > 0), got {mass_msun!r}")
    if not f_start_hz > 0:
        raise InputError(f"f_start_hz={f_start_hz!r} must be > 0 Hz")
    check_static_duration(mass_msun, q, f_start_hz)
    omega_start = math.pi * f_start_hz * mass_msun * MSUN_S
    times, raw = _raw(module, q, spins, omega_start, dt, wanted, max(omega_start, REFERENCE_OMEGA))
    return align_and_cut(times, raw, (q, spins[0][2], spins[1][2]), n_cycles=None)


def _paper_segment(module, wanted, q, spins, n_cycles, dt):
    """Modes of the paper's segment, ``n_cycles`` (2,2) cycles before the peak to the end (docs/conventions.md §7).

    The backend starts at an orbital frequency scaled from :data:`_OMEGA_SEGMENT_START` by
    ``(10 / n_cycles)^(3/5)`` and, while it yields fewer than ``n_cycles + 1`` cycles, again
    at 0.8 times that frequency (at most six tries).  A precessing binary's spins are given at the
    first frequency tried (:data:`REFERENCE_OMEGA` for 10 cycles), whatever the start.
    """
    if not (n_cycles and n_cycles > 0):
        raise InputError(f"n_cycles={n_cycles!r} must be > 0")
    omega_start = _OMEGA_SEGMENT_START * (PAPER_N_CYCLES / n_cycles) ** (3.0 / 5.0)
    omega_ref = omega_start
    for _attempt in range(6):
        times, raw = _raw(module, q, spins, omega_start, dt, wanted, omega_ref)
        shifted = times - times[np.argmax(np.abs(raw[(2, 2)]))]
        if cycles_before_peak(shifted, raw[(2, 2)]) > n_cycles + 1.0:
            break
        omega_start *= 0.8
    return align_and_cut(times, raw, (q, spins[0][2], spins[1][2]), n_cycles=n_cycles)


def model_version(model):
    """Version of the package behind ``model`` (for metadata)."""
    return backend(model).package_version()

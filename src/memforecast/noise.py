"""LISA instrumental noise: SciRD analytic PSDs of TDI A, E, T.

All PSDs are one-sided, in fractional-frequency units [1/Hz], as seen by the
TDI channels built in :mod:`memforecast.response`.  The formulas are those of
the LISA Science Requirements Document (SciRD, ESA-L3-EST-MIS-RS-001) in the
TDI form of Babak, Hewitson & Petiteau (2021), arXiv:2108.01167, with
``x = 2 pi f L / c`` (docs/physics.md §6)::

    Sa   = (3e-15)^2 (1 + (0.4e-3/f)^2)(1 + (f/8e-3)^4)    Spm = Sa / (2 pi f c)^2
    Soms = (15e-12)^2 (1 + (2e-3/f)^4)                     Sop = Soms (2 pi f / c)^2
    S_A = S_E = 8 sin^2 x [2 Spm (3 + 2 cos x + cos 2x) + Sop (2 + cos x)]
    S_T = 32 sin^2 x sin^2(x/2) [4 Spm sin^2(x/2) + Sop]        (TDI 1.5)
    TDI 2.0: times 4 sin^2(2x)

Common factors.  Both ``4 sin^2 x = |1 - D^2|^2`` (TDI 1.5) and the extra
``4 sin^2 2x = |1 - D^4|^2`` (TDI 2.0) multiply the signal and the noise of
every channel alike, and both vanish inside the band (0.030, 0.060, 0.090 Hz).
Inner products therefore use :func:`reduced_psd`, the PSD divided by
:func:`common_tdi_factor`, together with the reduced transfer functions of
:mod:`memforecast.response`: the factor is cancelled analytically, never
divided.
"""

from __future__ import annotations

import numpy as np

from .constants import (
    LISA_ARM_LENGTH_M,
    SCIRD_ACC_ASD,
    SCIRD_OMS_ASD,
    SPEED_OF_LIGHT,
)
from .errors import InputError
from .response import (
    CHANNELS,
    TDI_GENERATIONS,
    arm_phase,
    check_channel,
    check_tdi,
    common_tdi_factor,
    sky_averaged_response,
)

__all__ = [
    "CHANNELS", "TDI_GENERATIONS", "check_channel", "check_tdi", "common_tdi_factor",
    "single_link_noises", "arm_phase", "reduced_psd", "psd", "galactic_strain_psd", "galactic_psd",
    "GALACTIC_CONVENTIONS", "DEFAULT_GALACTIC_CONVENTION", "LEGACY_GALACTIC_CONVENTION",
    "check_galactic_convention", "galactic_channel_factor",
]

#: What the Galactic fit :func:`galactic_strain_psd` is a term of, and so how it enters a channel
#: (docs/galactic.md): ``{name: (factor k, the sensitivity S_n the fit is read as a term of)}``.
#: A term ``S_gal`` of a sky-averaged sensitivity ``S_n = S_alpha / (k R_alpha)`` enters channel
#: ``alpha`` as ``k R_alpha S_gal`` (the same factor as the instrumental noise), ``R_alpha`` the
#: channel's sky- and polarisation-averaged response (:func:`memforecast.response.sky_averaged_response`).
#:
#: ``"tn-6link"``: the LISA technical note (LISA-LCST-SGS-TN-001, arXiv:2108.01167) adds its fit
#: (Eq. 85-86) to its 6-link sky-averaged sensitivity (Eq. 42-43; its SciRD form, Eq. 114, carries
#: 10/3): ``S_n = S_A / (2 R_A)``, so ``k = 2`` and ``P_gal,A = 7.2 x^2 sin^2 x S_gal`` (TDI 1.5, low f).
#: ``"one-channel"``: the fit read as a term of the one-channel (20/3) sensitivity ``S_A / R_A``:
#: ``k = 1``, ``3.6 x^2 sin^2 x S_gal``; what memforecast used before (grid files without a
#: ``galactic_convention`` were built with it).
GALACTIC_CONVENTIONS = {
    "tn-6link": (2.0, "the TN's 6-link sensitivity S_n = S_A / (2 R_A) (10/3 normalisation)"),
    "one-channel": (1.0, "a one-channel sensitivity S_n = S_A / R_A (20/3 normalisation)"),
}
#: The convention of new computations and grids.
DEFAULT_GALACTIC_CONVENTION = "tn-6link"
#: The convention of grid files written before the convention was recorded (they were built with it).
LEGACY_GALACTIC_CONVENTION = "one-channel"


def check_galactic_convention(convention):
    """Return ``convention`` if it is one of :data:`GALACTIC_CONVENTIONS`, else raise :class:`InputError`."""
    if convention not in GALACTIC_CONVENTIONS:
        raise InputError(f"unknown Galactic convention {convention!r}; use one of "
                         f"{', '.join(map(repr, GALACTIC_CONVENTIONS))} (docs/galactic.md)")
    return convention


def galactic_channel_factor(convention=DEFAULT_GALACTIC_CONVENTION):
    """The factor ``k`` of a convention: the Galactic PSD of channel alpha is ``k R_alpha S_gal``.

    Parameters
    ----------
    convention : {"tn-6link", "one-channel"}
        See :data:`GALACTIC_CONVENTIONS`.

    Returns
    -------
    float
        2 for ``"tn-6link"`` (the fit is a term of ``S_n = S_alpha / (2 R_alpha)``), 1 for
        ``"one-channel"`` (a term of ``S_alpha / R_alpha``).
    """
    return GALACTIC_CONVENTIONS[check_galactic_convention(convention)][0]



def _check_frequency(f_hz):
    f = np.asarray(f_hz, dtype=float)
    if np.any(~np.isfinite(f)) or np.any(f <= 0):
        bad = f[~(np.isfinite(f) & (f > 0))].ravel()[0]
        raise InputError(f"noise PSD needs finite frequencies > 0 Hz, got {bad!r}")
    return f


def single_link_noises(f_hz):
    """Test-mass and optical-metrology noise of one link, SciRD model.

    Parameters
    ----------
    f_hz : array_like
        Frequency [Hz], > 0.

    Returns
    -------
    s_pm, s_op : ndarray
        Acceleration noise ``Spm = Sa / (2 pi f c)^2`` and OMS noise
        ``Sop = Soms (2 pi f / c)^2`` in fractional frequency [1/Hz]
        (SciRD allocations, docs/physics.md §6).
    """
    f = _check_frequency(f_hz)
    s_acc = SCIRD_ACC_ASD**2 * (1.0 + (0.4e-3 / f) ** 2) * (1.0 + (f / 8.0e-3) ** 4)
    s_oms = SCIRD_OMS_ASD**2 * (1.0 + (2.0e-3 / f) ** 4)
    s_pm = s_acc / (2.0 * np.pi * f * SPEED_OF_LIGHT) ** 2
    s_op = s_oms * (2.0 * np.pi * f / SPEED_OF_LIGHT) ** 2
    return s_pm, s_op


def reduced_psd(f_hz, channel, arm_length_m=LISA_ARM_LENGTH_M):
    """Instrumental PSD of a channel divided by :func:`common_tdi_factor`.

    The same for TDI 1.5 and 2.0.  Never zero in the band, so it is safe as
    the weight of an inner product.

    Parameters
    ----------
    f_hz : array_like
        Frequency [Hz].
    channel : {"A", "E", "T"}
    arm_length_m : float
        Arm length [m].

    Returns
    -------
    ndarray
        ``S_channel / common_tdi_factor`` [1/Hz].
    """
    check_channel(channel)
    f = _check_frequency(f_hz)
    s_pm, s_op = single_link_noises(f)
    x = arm_phase(f, arm_length_m)
    if channel in ("A", "E"):
        return 2.0 * (2.0 * s_pm * (3.0 + 2.0 * np.cos(x) + np.cos(2.0 * x)) + s_op * (2.0 + np.cos(x)))
    half = np.sin(0.5 * x) ** 2
    return 8.0 * half * (4.0 * s_pm * half + s_op)


def psd(f_hz, channel, tdi="2.0", galactic=False, observation_years=4.0, arm_length_m=LISA_ARM_LENGTH_M,
        galactic_convention=DEFAULT_GALACTIC_CONVENTION):
    """One-sided noise PSD of a TDI channel (SciRD model), fractional frequency.

    Parameters
    ----------
    f_hz : array_like
        Frequency [Hz], > 0.
    channel : {"A", "E", "T"}
        TDI channel (A and E have the same PSD).
    tdi : {"2.0", "1.5"}
        TDI generation; 2.0 (the paper's) multiplies the 1.5 PSD by ``4 sin^2 2x``.
    galactic : bool
        Add the Galactic confusion foreground (:func:`galactic_psd`).
    observation_years : float
        Observation time entering the confusion-noise fit (only with ``galactic``).
    arm_length_m : float
        Arm length [m].
    galactic_convention : {"tn-6link", "one-channel"}
        What the fit is a term of (:data:`GALACTIC_CONVENTIONS`; only with ``galactic``).

    Returns
    -------
    ndarray
        PSD [1/Hz] (module docstring formulas).
    """
    total = reduced_psd(f_hz, channel, arm_length_m)
    if galactic:
        total = total + galactic_psd(f_hz, channel, observation_years, arm_length_m, reduced=True,
                                     convention=galactic_convention)
    return total * common_tdi_factor(f_hz, tdi, arm_length_m)


def galactic_strain_psd(f_hz, observation_years=4.0):
    """The Galactic confusion-noise fit of the LISA technical note, a term of its sensitivity [1/Hz].

    LISA-LCST-SGS-TN-001 (Babak, Hewitson & Petiteau 2021, arXiv:2108.01167), Eq. 85-86,
    as a function of the observation time ``T`` (docs/galactic.md, docs/physics.md §7)::

        S_gal = 0.5 * 1.14e-44 f^(-7/3) exp(-(f/f1)^1.8) (1 + tanh((fk - f)/0.31e-3))
        log10 f1 = -0.25 log10 T - 2.70,   log10 fk = -0.27 log10 T - 2.47

    (A = 1.14e-44, alpha = 1.8, f2 = 0.31 mHz, a1 = -0.25, b1 = -2.70, ak = -0.27, bk = -2.47;
    not a row of Karnesis et al. 2021, Table 1).

    Parameters
    ----------
    f_hz : array_like
        Frequency [Hz].
    observation_years : float
        Observation time ``T`` [yr], > 0.

    Returns
    -------
    ndarray
        ``S_gal`` [1/Hz], in the units of a sky-averaged strain sensitivity.

    Notes
    -----
    The fit is a term of a sky-averaged sensitivity ``S_n``, not by itself a channel's PSD:
    which ``S_n`` fixes how it enters a channel (:data:`GALACTIC_CONVENTIONS`,
    :func:`galactic_psd`).  The TN adds it, as it is, to its 6-link (10/3) sensitivity
    ``S_n = S_A / (2 R_A)`` (pycbc ``pycbc/psd/analytical_space.py``, 39db77cb, l.1141, 1260,
    1483, 1625, which follows the TN equation by equation), so that a physical isotropic
    background of total strain PSD ``2 S_gal`` gives the same channel PSD.
    """
    f = _check_frequency(f_hz)
    if not observation_years > 0:
        raise InputError(f"observation_years must be > 0, got {observation_years!r}")
    log_t = np.log10(observation_years)
    f1 = 10.0 ** (-0.25 * log_t - 2.70)
    fk = 10.0 ** (-0.27 * log_t - 2.47)
    return 0.5 * 1.14e-44 * f ** (-7.0 / 3.0) * np.exp(-((f / f1) ** 1.8)) * (1.0 + np.tanh((fk - f) / 0.31e-3))


def galactic_psd(f_hz, channel, observation_years=4.0, arm_length_m=LISA_ARM_LENGTH_M, reduced=False, tdi="2.0",
                 convention=DEFAULT_GALACTIC_CONVENTION):
    """Galactic confusion noise in a TDI channel [1/Hz]: ``k R_alpha(f) S_gal(f)``.

    ``S_gal`` is the TN fit (:func:`galactic_strain_psd`), a term of a sky-averaged
    sensitivity ``S_n = S_alpha / (k R_alpha)``; added to ``S_n``, it enters channel ``alpha``
    with the factor of the instrumental noise, ``S_alpha / S_n = k R_alpha``
    (:data:`GALACTIC_CONVENTIONS`; :func:`galactic_channel_factor` is the one source of ``k``):

    - ``"tn-6link"`` (default), ``k = 2``: the TN's 6-link sensitivity (TN Eq. 42-43, 85-86);
      TDI 1.5 A and E at low frequency ``2 * 1.5 * 16 x^2 sin^2 x * 3/20 = 7.2 x^2 sin^2 x``;
    - ``"one-channel"``, ``k = 1``: a one-channel (20/3) sensitivity, ``3.6 x^2 sin^2 x``.

    ``R_alpha = <(|T_alpha,+|^2 + |T_alpha,x|^2) / 2>_sky``
    (:func:`memforecast.response.sky_averaged_response`) is how an isotropic, unpolarised
    background of total strain PSD ``S_h`` appears in the channel: this projection is checked
    against a simulated background (lisagwresponse's ``StochasticBackground`` and pytdi on the
    same static orbits, :func:`memforecast.validation.stochastic_projection_check`,
    ``scripts/validate_galactic.py``); the convention says that ``S_h = k S_gal``.  For T the
    response is suppressed as ``x^6``, so its foreground is negligible.  TDI 2.0 multiplies
    signal and noise alike by ``4 sin^2 2x``.  See docs/galactic.md.

    Parameters
    ----------
    f_hz : array_like
        Frequency [Hz].
    channel : {"A", "E", "T"}
    observation_years : float
        Observation time of the fit [yr].
    arm_length_m : float
        Arm length [m].
    reduced : bool
        Return it divided by :func:`common_tdi_factor` (to add to
        :func:`reduced_psd`); otherwise for the generation ``tdi``.
    tdi : {"2.0", "1.5"}
    convention : {"tn-6link", "one-channel"}
        What the fit is a term of (:data:`GALACTIC_CONVENTIONS`).

    Returns
    -------
    ndarray
        PSD [1/Hz].
    """
    check_channel(channel)
    factor = galactic_channel_factor(convention)
    response = sky_averaged_response(f_hz, channel, arm_length_m=arm_length_m, reduced=True)
    out = factor * galactic_strain_psd(f_hz, observation_years) * response
    if not reduced:
        out = out * common_tdi_factor(f_hz, tdi, arm_length_m)
    return out

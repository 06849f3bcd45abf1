"""The Galactic confusion noise: the LISA technical note's fit and how it enters each TDI channel.

:func:`galactic_strain_psd` is the fit (LISA-LCST-SGS-TN-001, arXiv:2108.01167, Eq. 85-86), a term
of a sky-averaged sensitivity; :data:`GALACTIC_CONVENTIONS` says which sensitivity, and so the
factor with which it enters a channel (:func:`galactic_channel_factor`); :func:`galactic_psd` is
the channel's PSD (docs/physics.md §7, docs/galactic.md).  Re-exported by
:mod:`memforecast.physics.noise`, whose :func:`~memforecast.physics.noise.psd` adds it to the
instrument's.
"""

from __future__ import annotations

import numpy as np

from ..constants import LISA_ARM_LENGTH_M
from ..errors import InputError
from .instrument import _check_frequency
from .response import check_channel, common_tdi_factor, sky_averaged_response

#: What the Galactic fit :func:`galactic_strain_psd` is a term of, and so how it enters a channel
#: (docs/galactic.md): ``{name: (factor k, the sensitivity S_n the fit is read as a term of)}``.
#: A term ``S_gal`` of a sky-averaged sensitivity ``S_n = S_alpha / (k R_alpha)`` enters channel
#: ``alpha`` as ``k R_alpha S_gal`` (the same factor as the instrumental noise), ``R_alpha`` the
#: channel's sky- and polarisation-averaged response (:func:`memforecast.physics.response.sky_averaged_response`).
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
    (:func:`memforecast.physics.response.sky_averaged_response`) is how an isotropic, unpolarised
    background of total strain PSD ``S_h`` appears in the channel: this projection is checked
    against a simulated background (lisagwresponse's ``StochasticBackground`` and pytdi on the
    same static orbits, :func:`memforecast.physics.validation.stochastic_projection_check`,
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
        Return it divided by :func:`~memforecast.physics.response.common_tdi_factor` (to add to
        :func:`~memforecast.physics.noise.reduced_psd`); otherwise for the generation ``tdi``.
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

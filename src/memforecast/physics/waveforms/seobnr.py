"""SEOBNRv5HM through pyseobnr (Pompili et al. 2023, arXiv:2303.18039).

``pyseobnr.generate_waveform.generate_modes_opt`` returns the m > 0 modes as
``r h / M`` against time in ``M`` in pyseobnr's internal convention, which
differs from LAL's by an overall sign: ``GenerateWaveform.generate_td_modes``
multiplies them by ``-M/d_L`` "to satisfy LAL convention".  We apply the same
sign, so that the modes here are LAL's.  We keep the six modes
22, 21, 33, 32, 44, 43 (the paper's set; its (5,5) is not calibrated).
"""

from __future__ import annotations

import numpy as np

from ...errors import MissingDependencyError

NAME = "SEOBNRv5HM"
MODES = ((2, 2), (2, 1), (3, 3), (3, 2), (4, 4), (4, 3))
#: A precessing model gives every m; this one the m > 0 half (``h_{l,-m} = (-1)^l conj(h_lm)``).
PRECESSING = False
#: Its precessing sibling (full spin vectors).
PRECESSING_SIBLING = "SEOBNRv5PHM"


def package_version():
    """Version string of pyseobnr."""
    import pyseobnr

    return str(pyseobnr.__version__)


def raw_modes(q, chi1z, chi2z, omega_start, dt, modes=MODES):
    """Modes from pyseobnr starting at orbital frequency ``omega_start`` [1/M].

    Parameters
    ----------
    q, chi1z, chi2z : float
        Mass ratio ``m1/m2 >= 1`` and aligned spins.
    omega_start : float
        Initial orbital angular frequency ``M omega``.
    dt : float
        Sampling step [M].
    modes : tuple of (l, m)

    Returns
    -------
    times : ndarray
        Uniform times [M] (pyseobnr's own origin).
    modes : dict
        ``{(l, m): complex ndarray}``.
    """
    return pyseobnr_modes(NAME, q, float(chi1z), float(chi2z), omega_start, dt, modes)


def pyseobnr_modes(approximant, q, chi1, chi2, omega_start, dt, modes, omega_ref=None):
    """``pyseobnr.generate_waveform.generate_modes_opt`` at ``M = 1``, its modes in LAL's convention.

    Parameters
    ----------
    approximant : {"SEOBNRv5HM", "SEOBNRv5PHM"}
    q : float
    chi1, chi2 : float or ndarray
        z spins (aligned) or spin vectors (precessing).
    omega_start, dt, modes
        As in :func:`raw_modes`.
    omega_ref : float, optional
        Reference orbital frequency of a precessing model's spins.

    Returns
    -------
    times, modes
    """
    try:
        from pyseobnr.generate_waveform import generate_modes_opt
    except ImportError as error:  # pragma: no cover - depends on the install
        raise MissingDependencyError(
            f"{approximant} needs pyseobnr; install it with `bash scripts/install_pyseobnr.sh` "
            "(it builds pygsl_lite, which PyPI ships only as a broken sdist)"
        ) from error
    # pyseobnr takes dt in seconds together with a total mass M in Msun; any M
    # gives the same geometric waveform, so use M = 1 and dt [s] = dt [M] * M_sun [s].
    import lal

    settings = {"M": 1.0, "dt": float(dt) * lal.MTSUN_SI}
    if approximant == NAME:
        settings["return_modes"] = list(modes)
        times, raw = generate_modes_opt(float(q), chi1, chi2, float(omega_start), settings=settings)
    else:
        times, raw = generate_modes_opt(float(q), chi1, chi2, float(omega_start), float(omega_ref),
                                        approximant=approximant, settings=settings)
    # the minus sign of GenerateWaveform.generate_td_modes (LAL convention)
    return np.asarray(times, dtype=float), {lm: -np.asarray(raw[f"{lm[0]},{lm[1]}"]) for lm in modes}

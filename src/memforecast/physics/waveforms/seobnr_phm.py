"""SEOBNRv5PHM through pyseobnr (Ramos-Buades et al. 2023, arXiv:2303.18046): precessing spins.

``pyseobnr.generate_waveform.generate_modes_opt(..., approximant="SEOBNRv5PHM")`` returns every
mode with ``l <= 4`` (all ``m``, zero and negative included) in the inertial L0 frame: ``z`` along
the Newtonian orbital angular momentum at the reference frequency, ``x`` along the separation from
the lighter to the heavier hole there (docs/conventions.md §11).  As for SEOBNRv5HM
(:mod:`memforecast.physics.waveforms.seobnr`), the modes are multiplied by -1, the sign of
``GenerateWaveform.generate_td_modes`` "to satisfy LAL convention".  The co-precessing modes are
22, 21, 33, 32, 44, 43, those of SEOBNRv5HM; rotated to the L0 frame they fill all ``m``.
"""

from __future__ import annotations

import numpy as np

from ...errors import MissingDependencyError

NAME = "SEOBNRv5PHM"
#: The model's modes in the L0 frame: every (l, m) with 2 <= l <= 4.
MODES = tuple((l, m) for l in range(2, 5) for m in range(-l, l + 1))
#: A precessing model: full spin vectors, modes of every m (no m > 0 symmetry).
PRECESSING = True
#: The aligned-spin model it reduces to for spins along L.
ALIGNED_SIBLING = "SEOBNRv5HM"


def package_version():
    """Version string of pyseobnr."""
    import pyseobnr

    return str(pyseobnr.__version__)


def raw_modes(q, chi1, chi2, omega_start, dt, modes=MODES, omega_ref=None):
    """Modes from pyseobnr's SEOBNRv5PHM starting at orbital frequency ``omega_start`` [1/M].

    Parameters
    ----------
    q : float
        Mass ratio ``m1/m2 >= 1``.
    chi1, chi2 : sequence of 3 floats
        Dimensionless spin vectors in the L0 frame at ``omega_ref``.
    omega_start, omega_ref : float
        Initial and reference orbital angular frequencies ``M omega`` (``omega_ref`` default: ``omega_start``).
    dt : float
        Sampling step [M].
    modes : tuple of (l, m)

    Returns
    -------
    times : ndarray
        Uniform times [M] (pyseobnr's own origin).
    modes : dict
        ``{(l, m): complex ndarray}``, LAL convention.
    """
    try:
        from pyseobnr.generate_waveform import generate_modes_opt
    except ImportError as error:  # pragma: no cover - depends on the install
        raise MissingDependencyError(
            "SEOBNRv5PHM needs pyseobnr; install it with `bash scripts/install_pyseobnr.sh`") from error
    import lal

    settings = {"M": 1.0, "dt": float(dt) * lal.MTSUN_SI}
    times, raw = generate_modes_opt(
        float(q), np.asarray(chi1, dtype=float), np.asarray(chi2, dtype=float), float(omega_start),
        float(omega_start if omega_ref is None else omega_ref), approximant=NAME, settings=settings)
    # the minus sign of GenerateWaveform.generate_td_modes (LAL convention)
    return np.asarray(times, dtype=float), {lm: -np.asarray(raw[f"{lm[0]},{lm[1]}"]) for lm in modes}

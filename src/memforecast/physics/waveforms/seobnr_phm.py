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

from . import seobnr

NAME = "SEOBNRv5PHM"
#: The model's modes in the L0 frame: every (l, m) with 2 <= l <= 4.
MODES = tuple((l, m) for l in range(2, 5) for m in range(-l, l + 1))
#: A precessing model: full spin vectors, modes of every m (no m > 0 symmetry).
PRECESSING = True
#: The aligned-spin model it reduces to for spins along L.
ALIGNED_SIBLING = seobnr.NAME


def package_version():
    """Version string of pyseobnr (:func:`memforecast.physics.waveforms.seobnr.package_version`)."""
    return seobnr.package_version()


def raw_modes(q, chi1, chi2, omega_start, dt, modes=MODES, omega_ref=None):
    """Modes from pyseobnr's SEOBNRv5PHM starting at orbital frequency ``omega_start`` [1/M].

    As :func:`memforecast.physics.waveforms.seobnr.raw_modes`, with ``chi1, chi2`` the spin vectors (3 floats
    each) in the L0 frame at the reference orbital frequency ``omega_ref`` (default ``omega_start``), and every
    (l, m) of :data:`MODES` returned, in LAL's convention.
    """
    return seobnr.pyseobnr_modes(NAME, q, np.asarray(chi1, dtype=float), np.asarray(chi2, dtype=float), omega_start,
                                 dt, modes, omega_start if omega_ref is None else omega_ref)

"""IMRPhenomTPHM through lalsimulation (Estellés et al. 2022, arXiv:2105.05872): precessing spins.

``SimInspiralChooseTDModes`` returns the modes of every ``m`` with ``l <= 5`` in the inertial L0
frame (``z`` along the Newtonian orbital angular momentum at the reference frequency, ``x`` along the
separation from the lighter to the heavier hole there; docs/conventions.md §11), converted to
``r h / M`` against time in ``M`` as for IMRPhenomTHM (:mod:`memforecast.physics.waveforms.phenom`).
Its co-precessing modes are 22, 21, 33, 44, 55, those of IMRPhenomTHM.
"""

from __future__ import annotations

from . import phenom

NAME = "IMRPhenomTPHM"
#: The model's modes in the L0 frame: every (l, m) with 2 <= l <= 5.
MODES = tuple((l, m) for l in range(2, 6) for m in range(-l, l + 1))
#: A precessing model: full spin vectors, modes of every m (no m > 0 symmetry).
PRECESSING = True
#: The aligned-spin model it reduces to for spins along L.
ALIGNED_SIBLING = phenom.NAME

def package_version():
    """Version string of lalsimulation (:func:`memforecast.physics.waveforms.phenom.package_version`)."""
    return phenom.package_version()


def raw_modes(q, chi1, chi2, omega_start, dt, modes=MODES, omega_ref=None):
    """Modes from IMRPhenomTPHM starting at orbital frequency ``omega_start`` [1/M].

    See :func:`memforecast.physics.waveforms.seobnr_phm.raw_modes` for the parameters.
    """
    return phenom.lal_modes(NAME, q, chi1, chi2, omega_start, dt, modes,
                            omega_start if omega_ref is None else omega_ref)

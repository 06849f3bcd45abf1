"""IMRPhenomTHM through lalsimulation (Estellés et al. 2022, arXiv:2012.11923).

``SimInspiralChooseTDModes`` returns strain modes of a physical binary; they
are converted to ``r h / M`` against time in ``M``.  The model has the modes
22, 21, 33, 44, 55 (no 32 or 43: its memory has three of the five terms).
"""

from __future__ import annotations

import numpy as np

from ...errors import MissingDependencyError

NAME = "IMRPhenomTHM"
MODES = ((2, 2), (2, 1), (3, 3), (4, 4), (5, 5))

#: Total mass used to call lalsimulation [Msun]; the model is exactly scale-free.
_REFERENCE_MASS_MSUN = 100.0


def package_version():
    """Version string of lalsimulation."""
    import lalsimulation

    return str(lalsimulation.__version__)


#: A precessing model gives every m; this one the m > 0 half (``h_{l,-m} = (-1)^l conj(h_lm)``).
PRECESSING = False
#: Its precessing sibling (full spin vectors).
PRECESSING_SIBLING = "IMRPhenomTPHM"


def raw_modes(q, chi1z, chi2z, omega_start, dt, modes=MODES):
    """Modes from IMRPhenomTHM starting at orbital frequency ``omega_start`` [1/M].

    See :func:`memforecast.physics.waveforms.seobnr.raw_modes` for the parameters.
    """
    return lal_modes(NAME, q, (0.0, 0.0, chi1z), (0.0, 0.0, chi2z), omega_start, dt, modes, omega_start)


def lal_modes(approximant, q, chi1, chi2, omega_start, dt, modes, omega_ref):
    """Modes of a LAL time-domain model through ``SimInspiralChooseTDModes``, as ``r h / M`` against ``t / M``.

    Parameters
    ----------
    approximant : str
        The LAL approximant's name (``"IMRPhenomTHM"``, ``"IMRPhenomTPHM"``).
    q : float
        Mass ratio ``m1/m2 >= 1``.
    chi1, chi2 : sequence of 3 floats
        Spin vectors in the L0 frame at the reference frequency.
    omega_start, omega_ref : float
        Starting and reference orbital frequencies ``M omega`` (LAL's ``f_min``, ``f_ref`` of the (2,2) mode).
    dt : float
        Sampling step [M].
    modes : tuple of (l, m)
        The modes kept: for an aligned model each is activated with its ``-m`` partner; a precessing
        model (whose mode array selects co-precessing modes) gives its default set, of which these are kept.

    Returns
    -------
    times : ndarray
    modes : dict
    """
    try:
        import lal
        import lalsimulation as ls
    except ImportError as error:  # pragma: no cover - depends on the install
        raise MissingDependencyError(f"{approximant} needs lalsuite; install memforecast[build]") from error
    mass = _REFERENCE_MASS_MSUN
    m_s = mass * lal.MTSUN_SI
    m1 = mass * q / (1.0 + q)
    m2 = mass / (1.0 + q)
    f22_start = omega_start / (np.pi * m_s)
    f22_ref = f22_start if omega_ref == omega_start else omega_ref / (np.pi * m_s)
    params = lal.CreateDict()
    if all(m > 0 for _, m in modes):
        mode_array = ls.SimInspiralCreateModeArray()
        for l, m in modes:
            ls.SimInspiralModeArrayActivateMode(mode_array, l, m)
            ls.SimInspiralModeArrayActivateMode(mode_array, l, -m)
        ls.SimInspiralWaveformParamsInsertModeArray(params, mode_array)
    distance = lal.PC_SI * 1.0e6
    series = ls.SimInspiralChooseTDModes(
        0.0,
        float(dt) * m_s,
        m1 * lal.MSUN_SI,
        m2 * lal.MSUN_SI,
        float(chi1[0]), float(chi1[1]), float(chi1[2]),
        float(chi2[0]), float(chi2[1]), float(chi2[2]),
        f22_start,
        f22_ref,
        distance,
        params,
        5,
        getattr(ls, approximant),
    )
    scale = distance / (mass * lal.MRSUN_SI)
    out = {}
    epoch = None
    while series is not None:
        l, m = series.l, series.m
        if (l, m) in modes:
            data = series.mode.data.data
            out[(l, m)] = np.array(data, dtype=complex) * scale
            epoch = float(series.mode.epoch)
            n = len(data)
        series = series.next
    missing = [lm for lm in modes if lm not in out]
    if missing:
        raise RuntimeError(f"lalsimulation returned no {missing} mode(s) for {approximant}")
    times = (epoch + np.arange(n) * float(dt) * m_s) / m_s
    return times, out

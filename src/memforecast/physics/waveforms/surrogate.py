"""NRHybSur3dq8_CCE through gwsurrogate (Yoo et al. 2023, arXiv:2306.03148).

The surrogate's data file (about 1 GB, from Zenodo) is not shipped with
gwsurrogate.  memforecast never downloads it: it looks for
``NRHybSur3dq8_CCE.h5`` in ``$MEMFORECAST_SURROGATE_DIR`` and then in
gwsurrogate's own download directory, ``gwsurrogate.catalog.download_path()``,
and fails with instructions when the file is in neither.  The surrogate's own
(2,0) (and other m = 0) modes are dropped: memory is recomputed from the
oscillatory modes as in the paper.
"""

from __future__ import annotations

import os

import numpy as np

from ...errors import InputError, MissingDependencyError, SurrogateDataMissing  # noqa: F401 (re-exported)

NAME = "NRHybSur3dq8_CCE"
MODES = ((2, 2), (2, 1), (3, 3), (3, 2), (3, 1), (4, 4), (4, 3), (4, 2), (5, 5))
DATA_FILE = "NRHybSur3dq8_CCE.h5"
DATA_URL = "https://zenodo.org/record/8246990/files/NRHybSur3dq8_CCE.h5"
ENV_DIR = "MEMFORECAST_SURROGATE_DIR"

_loaded = {}


def package_version():
    """Version string of gwsurrogate."""
    import gwsurrogate

    return str(gwsurrogate.__version__)


def candidate_paths():
    """Where the data file is looked for, in order."""
    paths = []
    if os.environ.get(ENV_DIR):
        paths.append(os.path.join(os.environ[ENV_DIR], DATA_FILE))
    try:
        import gwsurrogate.catalog

        paths.append(os.path.join(gwsurrogate.catalog.download_path(), DATA_FILE))
    except ImportError:
        pass
    return paths


def data_path():
    """Path of the NRHybSur3dq8_CCE data file.

    Raises
    ------
    SurrogateDataMissing
        If the file is in none of :func:`candidate_paths`, with how to get it.
    """
    paths = candidate_paths()
    for path in paths:
        if os.path.isfile(path):
            return path
    raise SurrogateDataMissing(
        f"the NRHybSur3dq8_CCE data file {DATA_FILE} was not found (looked in: {', '.join(paths) or 'nowhere'}). "
        f"Download it ({DATA_URL}, ~1 GB) on a machine with internet access, e.g. with "
        "`python -c \"import gwsurrogate; gwsurrogate.catalog.pull('NRHybSur3dq8_CCE')\"`, "
        f"and put it in gwsurrogate's download directory or in a directory named by ${ENV_DIR}"
    )


def load():
    """Load (once) the surrogate from its data file."""
    path = data_path()
    if path not in _loaded:
        try:
            import gwsurrogate
        except ImportError as error:  # pragma: no cover - depends on the install
            raise MissingDependencyError("NRHybSur3dq8_CCE needs gwsurrogate; install memforecast[build]") from error
        _loaded[path] = gwsurrogate.LoadSurrogate(path)
    return _loaded[path]


def raw_modes(q, chi1z, chi2z, omega_start, dt, modes=MODES):
    """Modes of NRHybSur3dq8_CCE from orbital frequency ``omega_start`` [1/M].

    See :func:`memforecast.physics.waveforms.seobnr.raw_modes` for the parameters.
    The surrogate's hybridisation starts at ``M f22 ~ 3e-3``; ``omega_start``
    is converted to its ``f_low`` (geometric (2,2) frequency).
    """
    surrogate = load()
    f_low = omega_start / np.pi
    times, h, _ = surrogate(
        float(q), [0.0, 0.0, float(chi1z)], [0.0, 0.0, float(chi2z)], dt=float(dt), f_low=f_low, units="dimensionless"
    )
    return np.asarray(times, dtype=float), {lm: np.asarray(h[lm]) for lm in modes if lm in h}

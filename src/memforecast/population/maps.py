"""Waterfall and detectability maps: SNR_tot, SNR_mem and P(log10 B > 2) over (M, q) or (M, z).

Two planes, the other parameters held at the paper's reference binary
(:data:`memforecast.physics.params.REFERENCE_BINARY`; docs/conventions.md §3) unless given:

``y = "q"``
    detector-frame total mass M in [1e4, 1e8] Msun (log) against q in [1, 8], at fixed d_L;
``y = "redshift"``
    source-frame total mass against redshift z in [0.1, 20] (log), q = 1, d_L = d_L(z)
    (Planck15) and detector-frame mass ``M (1 + z)``.  Points whose detector-frame mass
    leaves the grid are NaN and drawn as "outside the grid", never extrapolated.

Values come from an SNR grid (fast) or from the direct computation (``direct=True``;
needs the waveform packages).  ``p_detect`` is the detection probability of a dispersion model
(:meth:`memforecast.physics.dispersion.DispersionModel.detection_probability`).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from ..physics.dispersion import dispersion_model
from ..errors import InputError
from ..grid.interp import GridRangeWarning
from ..physics.params import REFERENCE_BINARY, distance_from_redshift
from ..physics.waveforms import DEFAULT_MODEL

Y_AXES = ("q", "redshift")
"""The quantities a waterfall map may have on its y axis (the x axis is the total mass)."""
QUANTITIES = ("snr_mem", "snr_tot", "p_detect")
MASS_RANGE_MSUN = (1e4, 1e8)
Q_RANGE = (1.0, 8.0)
REDSHIFT_RANGE = (0.1, 20.0)


@dataclass
class WaterfallMap:
    """Values on a (mass, y) plane.

    Attributes
    ----------
    y_axis : {"q", "redshift"}
    mass_msun : ndarray, shape (nx,)
        Detector-frame (``y_axis="q"``) or source-frame (``"redshift"``) total mass [Msun].
    y : ndarray, shape (ny,)
    snr_tot, snr_mem, p_detect : ndarray, shape (ny, nx)
    detector_mass_msun, distance_mpc : ndarray, shape (ny, nx)
    fixed : dict
        The parameters held fixed.
    source : str
        ``"grid <checksum>"`` or ``"direct <model>"``.
    bf_noise : str
    n_outside : int
        Points outside the grid (NaN).
    """

    y_axis: str
    mass_msun: np.ndarray
    y: np.ndarray
    snr_tot: np.ndarray
    snr_mem: np.ndarray
    p_detect: np.ndarray
    detector_mass_msun: np.ndarray
    distance_mpc: np.ndarray
    fixed: dict
    source: str
    bf_noise: str
    n_outside: int = 0

    @property
    def mass_frame(self):
        return "source" if self.y_axis == "redshift" else "detector"

    def quantity(self, name):
        if name not in QUANTITIES:
            raise InputError(f"unknown quantity {name!r}; choose one of {QUANTITIES}")
        return getattr(self, name)

    def with_bf_noise(self, bf_noise):
        """The same map with ``p_detect`` under another dispersion model (the SNRs are reused)."""
        from dataclasses import replace

        p = dispersion_model(bf_noise).detection_probability(self.snr_mem, self.detector_mass_msun)
        return replace(self, p_detect=np.where(np.isnan(self.snr_mem), np.nan, p), bf_noise=bf_noise)

    def to_frame(self):
        """Long table: one row per plane point."""
        import pandas as pd

        yy, xx = np.meshgrid(self.y, self.mass_msun, indexing="ij")
        return pd.DataFrame({f"mass_{self.mass_frame}_msun": xx.ravel(), self.y_axis: yy.ravel(),
                             "mass_detector_msun": self.detector_mass_msun.ravel(),
                             "distance_mpc": self.distance_mpc.ravel(), "snr_tot": self.snr_tot.ravel(),
                             "snr_mem": self.snr_mem.ravel(), f"p_detect_{self.bf_noise}": self.p_detect.ravel()})


def plane(y_axis, n_mass, n_y, fixed):
    """Axes and the per-point (detector mass, q, distance) of a plane."""
    if y_axis not in Y_AXES:
        raise InputError(f"`y_axis={y_axis!r}`: choose one of {Y_AXES}", parameter="y_axis")
    if n_mass < 2 or n_y < 2:
        raise InputError(f"a map needs at least 2 x 2 points, got {n_mass} x {n_y}")
    mass = np.geomspace(*MASS_RANGE_MSUN, n_mass)
    if y_axis == "q":
        y = np.linspace(*Q_RANGE, n_y)
        det_mass, q = np.meshgrid(mass, y)
        distance = np.full(det_mass.shape, float(fixed["distance_mpc"]))
    else:
        y = np.geomspace(*REDSHIFT_RANGE, n_y)
        src_mass, z = np.meshgrid(mass, y)
        det_mass = src_mass * (1.0 + z)
        q = np.full(det_mass.shape, float(fixed["q"]))
        distance = distance_from_redshift(z)
    return mass, y, det_mass, q, distance


def waterfall(y_axis="q", grid=None, direct=False, n_mass=61, n_y=36, bf_noise="gaussian", fixed=None,
              model=DEFAULT_MODEL, progress=None):
    """SNR_tot, SNR_mem and P(log10 B > 2) on a (mass, y) plane.

    Parameters
    ----------
    y_axis : {"q", "redshift"}
    grid : memforecast.grid.SNRGrid, optional
        Grid to look the SNRs up in (needed unless ``direct``).
    direct : bool
        Compute every point with :func:`memforecast.physics.snr.compute_snr` instead.
    n_mass, n_y : int
        Points per axis.
    bf_noise : {"gaussian", "paper", "mean"}
        Dispersion model of ``p_detect``.
    fixed : dict, optional
        Overrides of :data:`memforecast.physics.params.REFERENCE_BINARY` (``q`` is the fixed mass ratio of the redshift plane,
        default 1 there).
    model : str
        Waveform model of the direct computation.
    progress : bool or tqdm-like, optional
        (docs/usage.md, "Progress") ``update(1)`` after each directly computed point. The old
        ``progress(n)`` warns.

    Returns
    -------
    WaterfallMap
    """
    fixed = {**REFERENCE_BINARY, **({"q": 1.0} if y_axis == "redshift" else {}), **(fixed or {})}
    mass, y, det_mass, q, distance = plane(y_axis, n_mass, n_y, fixed)
    angles = {k: fixed[k] for k in ("inclination", "phase", "psi", "ra", "dec", "t_c")}
    if direct:
        from ..physics.snr import compute_snr
        from ..runtime.progress import as_progress

        tot = np.empty(det_mass.shape)
        mem = np.empty(det_mass.shape)
        with as_progress(progress, total=det_mass.size, desc=f"waterfall {y_axis}", unit="point", legacy="n",
                         where="memforecast.population.maps.waterfall") as bar:
            for idx in np.ndindex(det_mass.shape):
                r = compute_snr(det_mass[idx], q[idx], fixed["chi1z"], fixed["chi2z"], distance[idx], model=model,
                                **angles)
                tot[idx], mem[idx] = r.snr_tot, r.snr_mem
                bar.update(1)
        source = f"direct {model}"
        n_outside = 0
    else:
        if grid is None:
            raise InputError("give a grid, or direct=True")
        with warnings.catch_warnings():
            # points off the grid are NaN by design: counted in n_outside and drawn hatched
            warnings.simplefilter("ignore", GridRangeWarning)
            tot, mem = grid.snr(det_mass, q, fixed["chi1z"], fixed["chi2z"], distance, **angles)
        source = f"grid {grid.checksum[:12]}"
        n_outside = int(np.count_nonzero(np.isnan(tot)))
    empty = np.full(mem.shape, np.nan)
    return WaterfallMap(y_axis=y_axis, mass_msun=mass, y=y, snr_tot=tot, snr_mem=mem, p_detect=empty,
                        detector_mass_msun=det_mass, distance_mpc=distance, fixed=fixed, source=source,
                        bf_noise=bf_noise, n_outside=n_outside).with_bf_noise(bf_noise)

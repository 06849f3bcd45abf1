"""A grid's accuracy: its SNRs against the direct computation with the grid's own settings.

:func:`measure_accuracy` draws binaries over the grid's whole range (:data:`SAMPLE_LAW`: log-uniform
detector-frame mass over the mass axis, q and the spins uniform over their axes, isotropic sky and
inclination, uniform phase, polarisation and merger time, log-uniform distance), computes SNR_tot and
SNR_mem of each with :func:`memforecast.physics.snr.compute_snr` under exactly the grid's settings
(:func:`direct_options`: waveform model, modes, memory terms, sampling, segment, noise, TDI, band) and
looks them up in the grid.  The relative error ``|grid / direct - 1|`` is summarised over the points
loud enough to matter (:data:`THRESHOLDS`) against the targets (:data:`TARGETS`); the oscillatory-only
SNR_osc (:meth:`memforecast.grid.SNRGrid.evaluate_osc`, what the orphan-memory count cuts on) is
summarised the same way and reported, outside the verdict (the targets are SNR_tot's and SNR_mem's).

:func:`store_accuracy` writes the summary into the grid file's metadata under ``accuracy``
(:func:`memforecast.grid.schema.rewrite_metadata`: the data, and so the data checksum, unchanged);
``memforecast grids validate NAME`` does both, ``memforecast grids list`` shows it
(:func:`summary_line`).  docs/grid.md §10.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from ..constants import YEAR_S
from ..errors import InputError, whole_number
from ..runtime.executors import OLD_EXECUTOR_KEYWORDS, as_executor, make_executor
from ..runtime.moved import renamed
from .schema import rewrite_metadata
from .. import __version__
from ..physics.noise import as_instrument_noise
from ..runtime.progress import as_progress
from ..runtime.provenance import platform_fingerprint
from ..runtime.threads import limited_blas_threads

#: Distances of the sample [Mpc]: log-uniform between these.
DISTANCE_RANGE_MPC = (3e3, 3e4)
#: Points counted in each summary: direct SNR above these.
THRESHOLDS = {"snr_tot": 8.0, "snr_mem": 1.0, "snr_osc": 1.0}
#: The SNRs measured, in the order of the columns of ``GridAccuracy.direct`` and ``looked_up``.
QUANTITIES = tuple(THRESHOLDS)
#: Targets for ``|grid / direct - 1|`` over those points (issue 22): 95th percentile and maximum.
TARGETS = {"p95": 0.01, "max": 0.03}
#: The sample's law, as stored with the result (``{axis}`` is filled in from the grid's axes).
SAMPLE_LAW = {
    "mass_msun": "detector-frame total mass, log-uniform over the grid's mass axis {mass}",
    "q": "uniform over the grid's q axis {q}",
    "chi1z": "uniform over the grid's chi1z axis {chi1z}",
    "chi2z": "uniform over the grid's chi2z axis {chi2z}",
    "distance_mpc": f"log-uniform in [{DISTANCE_RANGE_MPC[0]:g}, {DISTANCE_RANGE_MPC[1]:g}] Mpc",
    "inclination": "isotropic: cos(iota) uniform in [-1, 1]",
    "phase": "uniform in [0, 2 pi)",
    "psi": "uniform in [0, pi)",
    "ecliptic_longitude": "isotropic sky: uniform in [0, 2 pi)",
    "ecliptic_latitude": "isotropic sky: sin(beta) uniform in [-1, 1]",
    "t_c": "uniform over the grid's observation time [0, observation_years]",
}
#: Order of the sampled parameters (the order they are drawn in: fixed, so a seed fixes the sample).
PARAMETERS = tuple(SAMPLE_LAW)
#: Column name, with its unit, of each parameter in :meth:`GridAccuracy.frame`.
COLUMNS = {"mass_msun": "mass_msun", "q": "q", "chi1z": "chi1z", "chi2z": "chi2z", "distance_mpc": "distance_mpc",
           "inclination": "inclination_rad", "phase": "phase_rad", "psi": "psi_rad",
           "ecliptic_longitude": "ecliptic_longitude_rad", "ecliptic_latitude": "ecliptic_latitude_rad",
           "t_c": "t_c_s"}
#: Worst points kept per quantity.
N_WORST = 3
#: Points per job when the direct SNRs are spread over processes (any count gives the same numbers).
POINTS_PER_JOB = 8
#: Direct SNRs per second and core on the development machine (for the time estimate shown before the work).
DIRECT_POINTS_PER_SECOND = 4.0


def direct_options(meta):
    """Keyword arguments of :func:`memforecast.physics.snr.compute_snr` that reproduce a grid's settings.

    Parameters
    ----------
    meta : dict
        The grid's metadata (:func:`memforecast.grid.schema.read_grid`).

    Returns
    -------
    dict
        ``model, modes, memory_terms, dt, n_cycles, tdi, galactic, observation_years, f_min_hz, f_max_hz``
        (detector-frame masses, the grid's own segment), and ``noise_budget`` (the recorded
        instrument noise as a dict) unless it is the default SciRD budget.

    Raises
    ------
    InputError
        If the metadata hold a noise setting that :func:`~memforecast.physics.snr.compute_snr` has no option for (the direct
        SNRs would then not be those the grid stands for), or a noise table that is missing or changed.
    """
    waveform, noise = meta["waveform"], dict(meta["noise"])
    config = (meta.get("build") or {}).get("config") or {}
    if "n_cycles" not in config:
        raise InputError("the grid's metadata do not record its segment (build.config.n_cycles): rebuild it with "
                         "this memforecast to measure its accuracy")
    options = {"model": waveform["model"], "modes": waveform["modes"], "memory_terms": waveform["memory_terms"],
               "dt": float(waveform["dt_M"]), "n_cycles": float(config["n_cycles"]), "mass_frame": "detector",
               "f_min_hz": float(meta["band_hz"][0]), "f_max_hz": float(meta["band_hz"][1])}
    noise.pop("model", None)  # a label of the instrument noise, which "instrument" records

    instrument = noise.pop("instrument", None)  # files without it: the SciRD budget (interp.instrument_record)
    if instrument is not None and not as_instrument_noise(instrument, tdi=str(noise.get("tdi", "2.0"))).is_default:
        options["noise_budget"] = {k: v for k, v in instrument.items() if k != "source"}
    import inspect

    from ..physics.snr import compute_snr

    accepted = inspect.signature(compute_snr).parameters
    unknown = sorted(set(noise) - set(accepted))
    if unknown:
        raise InputError(f"the grid's noise settings {unknown} have no compute_snr option: this memforecast cannot "
                         "reproduce them directly; measure the grid with the memforecast that built it")
    options.update({key: value for key, value in noise.items()})
    options["tdi"] = str(options.get("tdi", "2.0"))
    return options


def sample_law(grid):
    """:data:`SAMPLE_LAW` with the grid's ranges filled in."""
    lo, hi = grid.mass_range_msun
    ranges = {"mass": f"[{lo:.6g}, {hi:.6g}] Msun", "q": f"[{grid.q[0]:g}, {grid.q[-1]:g}]",
              "chi1z": f"[{grid.chi1z[0]:g}, {grid.chi1z[-1]:g}]", "chi2z": f"[{grid.chi2z[0]:g}, {grid.chi2z[-1]:g}]"}
    law = {key: text.format(**ranges) for key, text in SAMPLE_LAW.items()}
    law["t_c"] = law["t_c"].replace("observation_years", f"{grid.meta['noise']['observation_years']:g} yr")
    return law


def sample_points(grid, n_points, seed):
    """The ``n_points`` binaries of :data:`SAMPLE_LAW` over ``grid``'s range (the same for the same seed).

    Returns
    -------
    dict
        One float array per name of :data:`PARAMETERS` (units: Msun, Mpc, rad, s).
    """
    n = whole_number(n_points, "the number of points")
    rng = np.random.default_rng(seed)
    years = float(grid.meta["noise"]["observation_years"])
    draws = {
        "mass_msun": lambda: 10.0 ** rng.uniform(grid.log10_mass[0], grid.log10_mass[-1], n),
        "q": lambda: rng.uniform(grid.q[0], grid.q[-1], n),
        "chi1z": lambda: rng.uniform(grid.chi1z[0], grid.chi1z[-1], n),
        "chi2z": lambda: rng.uniform(grid.chi2z[0], grid.chi2z[-1], n),
        "distance_mpc": lambda: 10.0 ** rng.uniform(*np.log10(DISTANCE_RANGE_MPC), n),
        "inclination": lambda: np.arccos(rng.uniform(-1.0, 1.0, n)),
        "phase": lambda: rng.uniform(0.0, 2 * math.pi, n),
        "psi": lambda: rng.uniform(0.0, math.pi, n),
        "ecliptic_longitude": lambda: rng.uniform(0.0, 2 * math.pi, n),
        "ecliptic_latitude": lambda: np.arcsin(rng.uniform(-1.0, 1.0, n)),
        "t_c": lambda: rng.uniform(0.0, years * YEAR_S, n),
    }
    return {name: draws[name]() for name in PARAMETERS}


def direct_snrs(options, points, first, last):
    """``(last - first, 3)`` array of direct SNR_tot, SNR_mem, SNR_osc (:data:`QUANTITIES`) of points ``first..last - 1``.

    One BLAS thread, so that the numbers do not depend on the process (or worker count) that computes them.
    """
    from ..physics.snr import compute_snr, prepare_signal

    out = np.empty((last - first, len(QUANTITIES)))
    with limited_blas_threads(1):
        for row, i in enumerate(range(first, last)):
            result = compute_snr(**{name: float(points[name][i]) for name in PARAMETERS}, **options)
            out[row] = [getattr(result, name) for name in QUANTITIES]
            prepare_signal.cache_clear()  # every point is another waveform: keep no cache of them
    return out


@dataclass
class GridAccuracy:
    """A measurement of :func:`measure_accuracy`.

    Attributes
    ----------
    points : dict of ndarray
        The sampled binaries (:data:`PARAMETERS`).
    direct, looked_up : ndarray, shape (n, 3)
        SNR_tot, SNR_mem and SNR_osc (:data:`QUANTITIES`) from :func:`memforecast.physics.snr.compute_snr` and
        from the grid.
    record : dict
        The summary, as stored in the grid's metadata (:func:`store_accuracy`): sample law, points,
        seed, thresholds, targets, per quantity ``count, median, p95, max, passed, worst``, ``passed``,
        the direct settings, the grid's data checksum, package version and platform fingerprint.
    seconds : float
        Wall time of the measurement.
    """

    points: dict
    direct: np.ndarray
    looked_up: np.ndarray
    record: dict
    seconds: float

    @property
    def relative_error(self):
        """``(n, 3)`` array of ``|grid / direct - 1|`` (:data:`QUANTITIES`), at every point."""
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.abs(self.looked_up / self.direct - 1.0)

    def frame(self):
        """One row per point: the parameters, both SNRs both ways and the errors (units in the column names)."""
        import pandas as pd

        error = self.relative_error
        columns = {COLUMNS[name]: self.points[name] for name in PARAMETERS}
        for j, name in enumerate(QUANTITIES):
            columns[f"{name}_direct"] = self.direct[:, j]
            columns[f"{name}_grid"] = self.looked_up[:, j]
            columns[f"{name}_rel_error"] = error[:, j]
            columns[f"{name}_counted"] = self.direct[:, j] > THRESHOLDS[name]
        return pd.DataFrame(columns)


def _summary(points, direct, looked_up, j, name):
    keep = np.nonzero(direct[:, j] > THRESHOLDS[name])[0]
    error = np.abs(looked_up[keep, j] / direct[keep, j] - 1.0)
    out = {"threshold": THRESHOLDS[name], "count": int(keep.size), "median": None, "p95": None, "max": None,
           "passed": None, "worst": []}
    if keep.size:
        out.update(median=float(np.median(error)), p95=float(np.percentile(error, 95)), max=float(error.max()))
        out["passed"] = bool(out["p95"] <= TARGETS["p95"] and out["max"] <= TARGETS["max"])
        for k in np.argsort(error, kind="stable")[::-1][:N_WORST]:
            i = keep[k]
            out["worst"].append({**{COLUMNS[p]: float(points[p][i]) for p in PARAMETERS},
                                 f"{name}_direct": float(direct[i, j]), f"{name}_grid": float(looked_up[i, j]),
                                 "rel_error": float(error[k])})
    return out


def _direct_and_looked_up(grid, options, points, n, progress, executor):
    """Direct SNRs of the points in workers while the grid looks them up here (docs/grid.md §10), each (n, 3);
    ``progress`` is a :class:`memforecast.runtime.progress.Progress`."""
    direct = np.empty((n, len(QUANTITIES)))
    # the first point here: the waveform package, orbits and compiled functions are loaded once and
    # inherited by the forked workers (pyseobnr's first import alone takes ~40 s)
    direct[:1] = direct_snrs(options, points, 0, 1)
    progress.update(1)
    bounds = list(range(1, n, POINTS_PER_JOB)) + [n]
    jobs = [(direct_snrs, options, points, a, b) for a, b in zip(bounds[:-1], bounds[1:])]
    looked_up = []

    def look_up():  # in this process while the workers compute (or after, without them)
        if not looked_up:
            prepared = grid.prepare(points["mass_msun"], points["q"], points["chi1z"], points["chi2z"])
            draws = (prepared, np.arange(n), *(points[name] for name in PARAMETERS[4:]))
            tot, mem = grid.evaluate(*draws)
            looked_up.append(np.stack([tot, mem, grid.evaluate_osc(*draws)], axis=1))

    def arrived(number, rows):
        a = bounds[number]
        direct[a:a + rows.shape[0]] = rows
        progress.update(rows.shape[0])

    as_executor(executor, default=make_executor).run(jobs, on_result=arrived, while_waiting=look_up)
    look_up()
    looked_up = looked_up[0]
    if not np.all(np.isfinite(looked_up)):  # drawn inside the axes: a NaN is a bug, never a skipped point
        raise RuntimeError(f"{int(np.sum(~np.isfinite(looked_up)))} grid SNRs of points drawn inside the grid "
                           "are not finite")
    return direct, looked_up


@renamed(**OLD_EXECUTOR_KEYWORDS)
def measure_accuracy(grid, n_points=500, seed=0, *, progress=None, executor=None):
    """Measure a grid against the direct SNRs with its own settings, over its whole range.

    Parameters
    ----------
    grid : SNRGrid
    n_points : int
        Binaries drawn (:func:`sample_points`); the direct SNRs take ~0.25 s each per core.
    seed : int
        Seed of the sample: the same seed gives the same binaries and the same numbers.
    progress : bool or tqdm-like, optional
        (docs/usage.md, "Progress") in points, after each finished batch. The old ``progress(done,
        total)`` warns.
    executor : object with a ``.map``, optional
        Where the direct SNRs are computed (:func:`memforecast.runtime.executors.as_executor`; default:
        :func:`memforecast.runtime.executors.make_executor`, processes on the package's threads). The
        numbers do not depend on it. Until 0.3 ``workers=n`` is ``executor=make_executor(workers=n)``.

    Returns
    -------
    GridAccuracy

    Raises
    ------
    InputError
        For ``n_points`` < 1, or a grid whose settings cannot be reproduced directly.
    """
    n = whole_number(n_points, "the number of points")
    options = direct_options(grid.meta)
    points = sample_points(grid, n, seed)
    start = time.perf_counter()
    with as_progress(progress, total=n, desc="validate", unit="point", legacy="done, total",
                     where="memforecast.grid.accuracy.measure_accuracy") as bar:
        direct, looked_up = _direct_and_looked_up(grid, options, points, n, bar, executor)
    record = {
        "sample": sample_law(grid), "n_points": n, "seed": int(seed),
        "thresholds": dict(THRESHOLDS), "targets": dict(TARGETS),
        "snr_tot": _summary(points, direct, looked_up, 0, "snr_tot"),
        "snr_mem": _summary(points, direct, looked_up, 1, "snr_mem"),
        "snr_osc": _summary(points, direct, looked_up, 2, "snr_osc"),
        "direct_options": options, "data_checksum": grid.checksum,
        "package_version": __version__, "platform": platform_fingerprint(),
    }
    record["passed"] = bool(record["snr_tot"]["passed"] and record["snr_mem"]["passed"])
    return GridAccuracy(points, direct, looked_up, record, time.perf_counter() - start)


def store_accuracy(path, record):
    """Write ``record`` (``GridAccuracy.record``) into the grid file's metadata under ``accuracy``.

    The file is rewritten atomically with its data, auxiliary tables and other metadata as they
    were, so its data checksum does not change (:func:`memforecast.grid.schema.rewrite_metadata`).

    Raises
    ------
    GridFileError
        If the file's data checksum is not the one the record was measured on.
    """
    return rewrite_metadata(path, {"accuracy": record}, expected_checksum=record["data_checksum"])


def stored_accuracy(meta):
    """The accuracy record in a grid's metadata, or None if not measured (or measured on other data)."""
    record = (meta or {}).get("accuracy")
    if not isinstance(record, dict) or record.get("data_checksum") != meta.get("data_checksum"):
        return None
    return record


def summary_line(record):
    """One line on a measured accuracy (:func:`stored_accuracy`; None: ``"accuracy not measured"``), e.g.
    ``"accuracy (500 pts, seed 0): SNR_tot p95 0.60 % max 2.10 % (454 pts > 8); SNR_mem ...; meets the targets ..."``."""
    if record is None:
        return "accuracy not measured"
    parts = []
    for name, label in (("snr_tot", "SNR_tot"), ("snr_mem", "SNR_mem"), ("snr_osc", "SNR_osc")):
        if name not in record:  # measured before SNR_osc was
            continue
        s = record[name]
        if not s["count"]:
            parts.append(f"{label}: no point > {s['threshold']:g}")
            continue
        parts.append(f"{label} p95 {100 * s['p95']:.2f} % max {100 * s['max']:.2f} % ({s['count']} pts > {s['threshold']:g})")
    verdict = "meets" if record["passed"] else "misses"
    targets = f"p95 <= {100 * record['targets']['p95']:g} %, max <= {100 * record['targets']['max']:g} %"
    return (f"accuracy ({record['n_points']} pts, seed {record['seed']}): {'; '.join(parts)}; "
            f"{verdict} the targets ({targets})")

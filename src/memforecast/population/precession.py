"""The precession study: what tilted spins do to a population's memory forecast (docs/precession.md).

``memforecast precession`` (:func:`memforecast.commands.run_precession`) takes population models, a
waveform model and a tilt distribution (:mod:`memforecast.population.tilts`) and, for each model:

1. gives every event its spin vectors (:func:`~memforecast.population.tilts.file_spin_vectors`) and
   forecasts the *flattened* population (``chi_z`` of the vectors) on the grid, as ``forecast``
   does, for each duration: the aligned Table I and Table V;
2. picks the events that can matter: those whose largest grid SNR_mem over every draw of every
   duration exceeds ``threshold`` (:data:`DEFAULT_THRESHOLD`; docs/precession.md §3 shows when
   that is safe);
3. computes for each picked event the direct SNR_tot and SNR_mem of the precessing binary and of
   its flattened twin, with the same waveform model, at :data:`DEFAULT_ORIENTATIONS` orientations
   of their own stream (:func:`event_orientations`), through :func:`direct_snrs` (the one place a
   study's SNR is computed); the event's ratios are the root-mean-square ratios over those
   orientations (docs/precession.md Eq. P2);
4. forecasts the same universes again with every draw of a picked event scaled by its event's
   ratios (SNR_tot by ``ratio_tot``, SNR_mem by ``ratio_mem``): the corrected Table I and Table V.

Step 3 runs on an executor (processes by default, Dask where given) with a progress bar; each
event's result is written to ``parts_dir`` as it arrives (:class:`EventStore`), so a study
interrupted and started again computes only the events it lacks.  Before it, the first event is
computed here, timed, and the study's run time estimated from it.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
import time
import zlib

import numpy as np

from . import stats
from ..errors import InputError
from ..runtime.executors import as_executor, make_executor
from ..runtime.progress import as_progress
from ..physics.waveforms import PRECESSING_MODELS, available_models
from .tilts import chi_p, check_tilts, file_spin_vectors, tilt_angles
from .forecast import ForecastResult
from .universes import DEFAULT_UNIVERSES, draw_extrinsic, prepare_population, simulate

#: Default waveform model of the study.
DEFAULT_MODEL = "SEOBNRv5PHM"
#: Default threshold on an event's largest grid SNR_mem: safe for ratios up to 2 (docs/precession.md §3).
DEFAULT_THRESHOLD = 1.5
#: The lowest SNR_mem cut of Table I and Table V (``SNR_mem > 3``): ``ratio_max * threshold`` must stay below it.
MEMORY_CUT = min(stats.MEMORY_SNR_THRESHOLDS)
#: Orientations per event over which its ratios are averaged.
DEFAULT_ORIENTATIONS = 8
#: Durations of the study [yr] (the paper's 4 and 10).
DEFAULT_YEARS = (4, 10)
#: Columns of the per-event table, ``precession.csv``.
EVENT_COLUMNS = ("population", "tilts", "waveform", "file", "row", "mass_msun", "q", "redshift", "distance_mpc",
                 "chi1x", "chi1y", "chi1z", "chi2x", "chi2y", "chi2z", "chi_p", "tilt1_deg", "tilt2_deg",
                 "max_snr_mem_grid", "snr_tot_aligned", "snr_mem_aligned", "snr_tot_precessing",
                 "snr_mem_precessing", "ratio_tot", "ratio_mem", "ratio_mem_min", "ratio_mem_max", "seconds", "error")
#: The Table I and Table V statistics of ``precession_forecast.csv``.
TABLE_I_KEYS = tuple(c.key for c in (stats.STATISTICS.detection, *stats.STATISTICS.memory))


def check_waveform(model, tilts):
    """Refuse a waveform model the study cannot run with ``tilts``.

    An aligned model (:func:`memforecast.physics.waveforms.available_models`) takes z spins only, so
    only ``tilts="aligned"`` (or ``"catalogue"`` for files of z spins: :func:`check_in_plane` refuses the
    others); a precessing model (``physics.waveforms.PRECESSING_MODELS``) takes any.

    Raises
    ------
    InputError
        Naming the model, what it takes and the fix (``parameter="model"``).
    """
    check_tilts(tilts)
    known = available_models()
    if not isinstance(model, str) or model not in known:
        raise InputError(f"`model={model!r}` is not a waveform model; choose one of {', '.join(known)}",
                         parameter="model")
    if model not in PRECESSING_MODELS and tilts not in ("aligned", "catalogue"):
        raise InputError(f"`model={model!r}` is an aligned-spin model: it takes z spins only, so it cannot compute "
                         f"tilts={tilts!r}; give a precessing model ({', '.join(PRECESSING_MODELS)}) or "
                         "tilts='aligned'", parameter=("model", "tilts"))
    return model


def check_in_plane(model, waveform, vectors):
    """Refuse an aligned ``waveform`` for a model whose spin ``vectors`` (per file) have in-plane parts."""
    if waveform in PRECESSING_MODELS:
        return
    for f, pair in enumerate(vectors):
        for k, v in enumerate(pair, start=1):
            bad = np.flatnonzero(np.any(v[:, :2] != 0.0, axis=1))
            if bad.size:
                raise InputError(f"`model={waveform!r}` is an aligned-spin model, but {model.years[f].path} gives "
                                 f"{bad.size} spins chi{k} with in-plane parts (the first at event {int(bad[0])}); "
                                 f"give a precessing model ({', '.join(PRECESSING_MODELS)}) or tilts='aligned'",
                                 parameter=("model", "tilts"))


def direct_snrs(mass_msun, q, chi1, chi2, distance_mpc, angles, model):
    """Direct SNR_tot and SNR_mem of one binary with spin vectors, at one orientation: the study's one SNR.

    A precessing model gets the vectors (``compute_snr(..., chi1=(x, y, z), chi2=(x, y, z))``, its
    default memory terms); an aligned model gets their z components, which must then be all
    there is (:func:`check_waveform` refuses the rest before any work).

    Parameters
    ----------
    mass_msun, q, distance_mpc : float
        Detector-frame total mass [Msun], ``m1 / m2``, luminosity distance [Mpc].
    chi1, chi2 : sequence of 3 float
        Spin vectors in the ``L0`` frame (:mod:`memforecast.population.tilts`).
    angles : dict
        ``inclination, phase, psi, ecliptic_longitude, ecliptic_latitude, t_c`` of
        :func:`memforecast.physics.snr.compute_snr`.
    model : str

    Returns
    -------
    snr_tot, snr_mem : float
    """
    from ..physics.snr import compute_snr

    chi1, chi2 = tuple(float(c) for c in chi1), tuple(float(c) for c in chi2)
    if model in PRECESSING_MODELS:
        r = compute_snr(float(mass_msun), float(q), chi1=chi1, chi2=chi2, distance_mpc=float(distance_mpc),
                        model=model, **angles)
    else:
        if any(c != 0.0 for c in chi1[:2] + chi2[:2]):
            raise InputError(f"the aligned model {model} takes z spins only, got chi1={chi1}, chi2={chi2}",
                             parameter="model")
        r = compute_snr(float(mass_msun), float(q), chi1[2], chi2[2], float(distance_mpc), model=model, **angles)
    return float(r.snr_tot), float(r.snr_mem)


def event_orientations(seed, model_name, file_index, row, orientations):
    """The orientations of one event's ratio: its own stream, ``SeedSequence(seed, spawn_key=(crc32("precession"),
    crc32(model name), file, row))``, drawn as the universes draw theirs (isotropic sky and ``cos iota``, uniform
    ``psi``, ``phi_ref``, ``t_c`` over 4 years)."""
    key = (zlib.crc32(b"precession"), zlib.crc32(str(model_name).encode()), int(file_index), int(row))
    angles = draw_extrinsic(np.random.default_rng(np.random.SeedSequence(int(seed), spawn_key=key)), orientations, 4)
    return {k: [float(x) for x in v] for k, v in angles.items()}


def event_precession(job):
    """Ratios of one event (a job of :func:`event_jobs`): precessing against flattened, over its orientations.

    ``ratio_x = sqrt(sum_k SNR_x,prec(k)^2 / sum_k SNR_x,flat(k)^2)`` (docs/precession.md Eq. P2).  Never
    raises for an event the waveform refuses: ``error`` says why and the ratios are NaN.
    """
    start = time.perf_counter()
    chi1, chi2 = job["chi1"], job["chi2"]
    flat1, flat2 = (0.0, 0.0, chi1[2]), (0.0, 0.0, chi2[2])
    out = dict(snr_tot_aligned=math.nan, snr_mem_aligned=math.nan, snr_tot_precessing=math.nan,
               snr_mem_precessing=math.nan, ratio_tot=math.nan, ratio_mem=math.nan, ratio_mem_min=math.nan,
               ratio_mem_max=math.nan, error="")
    orientations = job["orientations"]
    n = len(orientations["inclination"])
    values = np.empty((n, 4))
    try:
        for k in range(n):
            angles = {name: v[k] for name, v in orientations.items()}
            common = (job["mass_msun"], job["q"])
            values[k, :2] = direct_snrs(*common, flat1, flat2, job["distance_mpc"], angles, job["model"])
            values[k, 2:] = direct_snrs(*common, chi1, chi2, job["distance_mpc"], angles, job["model"])
    except (InputError, ValueError, RuntimeError) as error:
        out["error"] = str(error).splitlines()[0] if str(error) else type(error).__name__
        out["seconds"] = time.perf_counter() - start
        return out
    rms = np.sqrt(np.mean(values ** 2, axis=0))
    with np.errstate(invalid="ignore", divide="ignore"):  # a flattened SNR of 0: a NaN or inf ratio, counted as failed
        per_orientation = values[:, 3] / values[:, 1]
        ratio_tot, ratio_mem = rms[2] / rms[0], rms[3] / rms[1]
    out.update(snr_tot_aligned=float(rms[0]), snr_mem_aligned=float(rms[1]), snr_tot_precessing=float(rms[2]),
               snr_mem_precessing=float(rms[3]), ratio_tot=float(ratio_tot), ratio_mem=float(ratio_mem),
               ratio_mem_min=float(np.min(per_orientation)), ratio_mem_max=float(np.max(per_orientation)))
    out["seconds"] = time.perf_counter() - start
    return out


class EventStore:
    """Per-event results of a study, one JSON file each in ``directory``, written as they arrive (resume).

    ``directory/study.json`` records the study's settings; a directory holding another study's
    results is refused (its events would not belong to this one).
    """

    def __init__(self, directory, settings):
        self.directory = directory
        self.settings = settings
        if directory is None:
            return
        os.makedirs(directory, exist_ok=True)
        record = os.path.join(directory, "study.json")
        if os.path.exists(record):
            with open(record) as handle:
                earlier = json.load(handle)
            if earlier != settings:
                changed = sorted(k for k in set(earlier) | set(settings) if earlier.get(k) != settings.get(k))
                raise InputError(f"{directory} holds the events of another precession study (its {', '.join(changed)} "
                                 "differ); remove the directory, or give the same settings to continue it",
                                 parameter="parts_dir")
        else:
            self._write(record, settings)

    @staticmethod
    def _write(path, value):
        temporary = f"{path}.tmp-{os.getpid()}"
        with open(temporary, "w") as handle:
            json.dump(value, handle, sort_keys=True)
        os.replace(temporary, path)

    def _path(self, key):
        return os.path.join(self.directory, f"event-{key}.json")

    def load(self, key):
        """The stored result of ``key``, or None."""
        if self.directory is None or not os.path.exists(self._path(key)):
            return None
        with open(self._path(key)) as handle:
            return json.load(handle)

    def save(self, key, result):
        if self.directory is not None:
            self._write(self._path(key), result)


def settings_record(model_name, tilts, waveform, threshold, orientations, seed, years, universes, grid_checksum):
    """What a stored event belongs to (:class:`EventStore`)."""
    return {"population": model_name, "tilts": tilts, "waveform": waveform, "threshold": float(threshold),
            "orientations": int(orientations), "seed": int(seed), "years": [int(y) for y in years],
            "universes": int(universes), "grid_checksum": grid_checksum}


def flattened_model(model, tilts, seed):
    """The model with each event's spin vectors (:func:`~memforecast.population.tilts.file_spin_vectors`) and, as
    its catalogues' ``chi1z``, ``chi2z``, their z components: ``(flat_model, [(chi1, chi2) per file])``.
    Under ``aligned`` and ``catalogue`` the model itself is returned (its forecast is today's, bit for bit)."""
    vectors = [file_spin_vectors(seed, model.name, tilts, f, cat.chi1z, cat.chi2z, getattr(cat, "spins", None))
               for f, cat in enumerate(model.years)]
    if tilts in ("aligned", "catalogue"):  # the catalogue's own chi_z: today's population
        return model, vectors
    years = [dataclasses.replace(cat, chi1z=v1[:, 2].copy(), chi2z=v2[:, 2].copy())
             for cat, (v1, v2) in zip(model.years, vectors)]
    return dataclasses.replace(model, years=years), vectors


def population_rows(model, grid):
    """``(file, row)`` in the model's files of each event of ``prepare_population(model, grid)``, in its order."""
    cats = model.years
    z, m1, m2, chi1, chi2 = (np.concatenate([np.empty(0)] + [getattr(c, n) for c in cats])
                             for n in ("z", "m1", "m2", "chi1z", "chi2z"))
    sizes = np.array([len(c) for c in cats], dtype=np.int64)
    keep = np.flatnonzero(grid.locate((m1 + m2) * (1.0 + z), m1 / m2, chi1, chi2) == 0)
    starts = np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(np.int64)
    file_index = np.repeat(np.arange(len(cats)), sizes)[keep]
    return file_index, keep - starts[file_index]


def _forecast(population, grid, years, universes, seed, bf_noise, orderings, ratios=None, on_batch=None):
    """The forecast of one duration (as :func:`memforecast.population.forecast.forecast_model`), every draw's
    SNRs scaled by its event's ``ratios`` ``(ratio_tot, ratio_mem)`` arrays when given; ``on_batch(batch)`` sees
    each batch before the scaling."""
    summaries = []
    for batch in simulate(population, grid, years, universes, seed):
        if on_batch is not None:
            on_batch(batch)
        if ratios is not None:
            batch = dataclasses.replace(batch, snr_tot=batch.snr_tot * ratios[0][batch.event],
                                        snr_mem=batch.snr_mem * ratios[1][batch.event],
                                        snr_osc=batch.snr_osc * ratios[0][batch.event])  # osc as tot
        summaries.append(stats.summarise_batch(batch, population.mass_msun, bf_noise, orderings))
    per_universe = stats.concatenate_batches(summaries)
    return ForecastResult(population=population, years=int(years), n_universes=int(universes), seed=int(seed),
                          bf_noise=bf_noise, per_universe=per_universe, summary=stats.summarise(per_universe))


@dataclasses.dataclass
class PrecessionStudy:
    """A precession study of one or more population models (module docstring).

    Attributes
    ----------
    events : pandas.DataFrame
        One row per event computed (:data:`EVENT_COLUMNS`): ``precession.csv``.
    forecast : pandas.DataFrame
        Per model, duration and ``spins`` (``aligned``: the flattened population on the grid;
        ``precessing``: the same universes with the ratios applied): Table I (median and 2.5 / 97.5 %)
        and Table V (P(max SNR_mem > x)): ``precession_forecast.csv``.
    summary : dict
        Settings, the ratios' quantiles, the threshold's check, counts and timings.
    results : dict
        ``{"catalogue", "aligned", "precessing"}`` -> list of
        :class:`~memforecast.population.forecast.ForecastResult` (per model and duration): the catalogue's own
        forecast (z spins as the files give them), the flattened population's (the same under ``aligned``
        and ``catalogue`` tilts) and the corrected one; the columns of the systematics table.
    """

    events: object
    forecast: object
    summary: dict
    results: dict = dataclasses.field(default_factory=dict)


def event_jobs(model_name, vectors, population, rows, picked, waveform, orientations, seed):
    """The jobs of :func:`event_precession` for the picked events (indices into ``population``)."""
    files, file_rows = rows
    jobs = []
    for i in picked:
        f, r = int(files[i]), int(file_rows[i])
        chi1, chi2 = vectors[f][0][r], vectors[f][1][r]
        jobs.append(dict(key=f"{f:05d}-{r:08d}", file=f, row=r, mass_msun=float(population.mass_msun[i]),
                         q=float(population.q[i]), redshift=float(population.redshift[i]),
                         distance_mpc=float(population.distance_mpc[i]), chi1=[float(c) for c in chi1],
                         chi2=[float(c) for c in chi2], model=waveform,
                         orientations=event_orientations(seed, model_name, f, r, orientations)))
    return jobs


def _summary_rows(model, years, spins, summary, extra):
    row = {"population": model.name, "label": model.label, "years": int(years), "spins": spins, **extra}
    for key in TABLE_I_KEYS:
        for part in ("median", "lo", "hi"):
            row[f"{key}_{part}"] = summary[f"{key}_{part}"]
    for x in stats.STATISTICS.max_snr_levels:
        key, err_key = stats.STATISTICS.p_max_keys(x)
        row[key], row[err_key] = summary[key], summary[err_key]
    return row


def ratio_quantiles(values):
    """Median, 2.5 / 16 / 84 / 97.5 % quantiles, min and max of the finite ``values`` (NaN when none)."""
    values = np.asarray(values, dtype=float)
    values = values[np.isfinite(values)]
    names = ("median", "q2_5", "q16", "q84", "q97_5")
    if not values.size:
        return {**{n: math.nan for n in names}, "min": math.nan, "max": math.nan, "n": 0}
    q = np.quantile(values, (0.5, 0.025, 0.16, 0.84, 0.975))
    return {**dict(zip(names, map(float, q))), "min": float(values.min()), "max": float(values.max()),
            "n": int(values.size)}


#: Bins of the ratio's dependence in ``precession.json``: (column, edges).
RATIO_BINS = (("q", (1.0, 2.0, 4.0, 10.0)), ("chi_p", (0.0, 0.2, 0.5, 1.0)), ("tilt1_deg", (0.0, 10.0, 45.0, 90.0, 180.0)))


def ratio_dependence(events):
    """Median and count of ``ratio_mem`` and ``ratio_tot`` in the bins of :data:`RATIO_BINS` (``precession.json``)."""
    ok = events[events["error"] == ""]
    out = {}
    for column, edges in RATIO_BINS:
        rows = []
        for lo, hi in zip(edges[:-1], edges[1:]):
            inside = ok[(ok[column] >= lo) & ((ok[column] < hi) | ((hi == edges[-1]) & (ok[column] <= hi)))]
            rows.append({"low": lo, "high": hi, "n": int(len(inside)),
                         "ratio_mem_median": float(inside["ratio_mem"].median()) if len(inside) else math.nan,
                         "ratio_tot_median": float(inside["ratio_tot"].median()) if len(inside) else math.nan})
        out[column] = rows
    return out


def precession_study(models, grid, waveform=DEFAULT_MODEL, tilts="isotropic", years=DEFAULT_YEARS,
                     universes=DEFAULT_UNIVERSES, seed=0, *, threshold=DEFAULT_THRESHOLD,
                     orientations=DEFAULT_ORIENTATIONS, bf_noise="mean", orderings=stats.N_ORDERINGS, progress=None,
                     executor=None, parts_dir=None, notify=None):
    """Run the precession study of ``models`` (module docstring).

    Parameters
    ----------
    models : list of memforecast.population.catalogs.PopulationModel
    grid : memforecast.grid.SNRGrid
    waveform : str
        The waveform model of the direct SNRs (:func:`check_waveform`).
    tilts : {"aligned", "wet", "isotropic", "catalogue"}
        :data:`memforecast.population.tilts.TILT_DISTRIBUTIONS`.
    years : sequence of int
    universes, seed : int
    threshold : float
        An event is computed when its largest grid SNR_mem over the draws exceeds it.
    orientations : int
        Orientations per event (:func:`event_orientations`).
    bf_noise, orderings
        As in ``forecast``.
    progress : bool or tqdm-like, optional
        (docs/usage.md, "Progress") in events computed.
    executor : object with a ``.map``, optional
        Where the events are computed (:func:`memforecast.runtime.executors.as_executor`; default local
        processes on every core); the numbers do not depend on it.
    parts_dir : str, optional
        Where each event's result is stored as it arrives (:class:`EventStore`); a study run again
        with the same ``parts_dir`` and settings computes only the events it lacks.
    notify : callable, optional
        ``notify(text)`` with the run-time estimate, before the events are computed.

    Returns
    -------
    PrecessionStudy
    """
    import pandas as pd

    check_waveform(waveform, tilts)
    if not (isinstance(threshold, (int, float)) and math.isfinite(threshold) and threshold > 0):
        raise InputError(f"`threshold={threshold!r}` must be a positive number (an SNR_mem)", parameter="threshold")
    if isinstance(orientations, bool) or not isinstance(orientations, (int, np.integer)) or orientations < 1:
        raise InputError(f"`orientations={orientations!r}` must be a whole number >= 1", parameter="orientations")
    years = [int(y) for y in years]
    event_rows, forecast_rows, per_model, timings = [], [], {}, {"grid_forecasts_s": 0.0, "events_s": 0.0}
    executor = as_executor(executor, default=make_executor)
    plans = []
    for model in models:
        start = time.perf_counter()
        flat, vectors = flattened_model(model, tilts, seed)
        check_in_plane(model, waveform, vectors)
        population = prepare_population(flat, grid)
        largest = np.zeros(population.mass_msun.size)
        aligned, own = {}, {}
        if flat is not model:  # the catalogue's own forecast, beside the flattened population's
            own_population = prepare_population(model, grid)
            own = {y: _forecast(own_population, grid, y, universes, seed, bf_noise, orderings) for y in years}
        for y in years:
            aligned[y] = _forecast(population, grid, y, universes, seed, bf_noise, orderings,
                                   on_batch=lambda b: np.maximum.at(largest, b.event, b.snr_mem))
        picked = np.flatnonzero(largest > threshold)
        jobs = event_jobs(model.name, vectors, population, population_rows(flat, grid), picked, waveform,
                          int(orientations), seed)
        store = EventStore(None if parts_dir is None else os.path.join(parts_dir, _safe_name(model.name)),
                           settings_record(model.name, tilts, waveform, threshold, orientations, seed, years,
                                           universes, grid.checksum))
        results = [store.load(job["key"]) for job in jobs]
        timings["grid_forecasts_s"] += time.perf_counter() - start
        plans.append((model, flat, population, largest, aligned, picked, jobs, store, results, own))
    todo = [(p, j) for p, plan in enumerate(plans) for j, r in enumerate(plan[8]) if r is None]
    n_stored = sum(len(plan[6]) for plan in plans) - len(todo)
    start = time.perf_counter()
    with as_progress(progress, total=len(todo), desc=f"precession {tilts}", unit="event",
                     where="memforecast.population.precession.precession_study") as bar:
        serial = todo[:2]  # here, timed: the first pays the imports, the second gives the estimate
        for p, j in serial:
            plans[p][8][j] = event_precession(plans[p][6][j])
            plans[p][7].save(plans[p][6][j]["key"], plans[p][8][j])
            bar.update(1)
        rest = todo[len(serial):]
        if serial:
            per_event = plans[serial[-1][0]][8][serial[-1][1]]["seconds"]
            workers = executor.workers or 1
            text = (f"precession study: {len(todo)} events to compute ({n_stored} stored) x {orientations} "
                    f"orientations with {waveform}; {per_event:.2f} s per event measured here, so about "
                    f"{per_event * len(rest) / min(workers, max(len(rest), 1)):.0f} s more on {workers} worker(s)")
            if notify is not None:
                notify(text)
            timings["seconds_per_event_measured"] = per_event

        def arrived(number, result):
            p, j = rest[number]
            plans[p][8][j] = result
            plans[p][7].save(plans[p][6][j]["key"], result)
            bar.update(1)

        if rest:
            executor.map(event_precession, [plans[p][6][j] for p, j in rest], on_result=arrived)
    timings["events_s"] = time.perf_counter() - start
    start = time.perf_counter()
    runs = {"catalogue": [], "aligned": [], "precessing": []}
    for model, flat, population, largest, aligned, picked, jobs, store, results, own in plans:
        ratio_tot, ratio_mem = np.ones(population.mass_msun.size), np.ones(population.mass_msun.size)
        failed = 0
        for i, job, result in zip(picked, jobs, results):
            if result["error"] or not (math.isfinite(result["ratio_tot"]) and math.isfinite(result["ratio_mem"])):
                failed += 1  # kept aligned, counted (n_failed)
                continue
            ratio_tot[i], ratio_mem[i] = result["ratio_tot"], result["ratio_mem"]
            v1, v2 = np.array([job["chi1"]]), np.array([job["chi2"]])
            event_rows.append({"population": model.name, "tilts": tilts, "waveform": waveform, "file": job["file"],
                               "row": job["row"], "mass_msun": job["mass_msun"], "q": job["q"],
                               "redshift": job["redshift"], "distance_mpc": job["distance_mpc"],
                               **{f"chi{k}{c}": job[f"chi{k}"][n] for k in (1, 2) for n, c in enumerate("xyz")},
                               "chi_p": float(chi_p(job["q"], v1, v2)[0]),
                               "tilt1_deg": float(np.rad2deg(tilt_angles(v1))[0]),
                               "tilt2_deg": float(np.rad2deg(tilt_angles(v2))[0]),
                               "max_snr_mem_grid": float(largest[i]), **result})
        for i, job, result in zip(picked, jobs, results):
            if result["error"] or not math.isfinite(result["ratio_mem"]):
                event_rows.append({**{k: math.nan for k in EVENT_COLUMNS}, "population": model.name, "tilts": tilts,
                                   "waveform": waveform, "file": job["file"], "row": job["row"],
                                   "mass_msun": job["mass_msun"], "q": job["q"], "max_snr_mem_grid": float(largest[i]),
                                   "seconds": result.get("seconds", math.nan), "error": result["error"] or "NaN ratio"})
        mem = ratio_quantiles([r["ratio_mem"] for r in results if not r["error"]])
        tot = ratio_quantiles([r["ratio_tot"] for r in results if not r["error"]])
        extra = {"tilts": tilts, "waveform": waveform, "threshold": float(threshold), "n_events_computed": len(jobs),
                 "n_failed": failed}
        studied = np.zeros(population.mass_msun.size, dtype=bool)
        studied[picked] = True
        detected = {}
        for y in years:
            counts = [0, 0]

            def count(batch, counts=counts):
                loud = batch.snr_tot > stats.DETECTION_SNR
                counts[0] += int(np.count_nonzero(loud))
                counts[1] += int(np.count_nonzero(loud & studied[batch.event]))

            corrected = _forecast(population, grid, y, universes, seed, bf_noise, orderings, (ratio_tot, ratio_mem),
                                  on_batch=count)
            detected[y] = counts[1] / counts[0] if counts[0] else math.nan
            for spins, result in (("aligned", aligned[y]), ("precessing", corrected)):
                forecast_rows.append(_summary_rows(model, y, spins, result.summary,
                                                   {**extra, "detected_draws_corrected_fraction": detected[y]}))
            runs["catalogue"].append(own.get(y, aligned[y]))
            runs["aligned"].append(aligned[y])
            runs["precessing"].append(corrected)
        per_model[model.name] = {
            "n_events_in_grid": int(population.mass_msun.size), "n_events_computed": len(jobs), "n_failed": failed,
            "ratio_mem": mem, "ratio_tot": tot, "detected_draws_corrected_fraction": detected,
            "threshold_safe": bool(not mem["n"] or mem["max"] * threshold < MEMORY_CUT),
            "largest_unstudied_snr_mem": float(largest[~studied].max()) if (~studied).any() else 0.0}
    timings["corrected_forecasts_s"] = time.perf_counter() - start
    events = pd.DataFrame(event_rows, columns=list(EVENT_COLUMNS))
    forecast = pd.DataFrame(forecast_rows)
    for name in per_model:
        per_model[name]["ratio_dependence"] = ratio_dependence(events[events["population"] == name])
    summary = {"tilts": tilts, "waveform": waveform, "threshold": float(threshold), "orientations": int(orientations),
               "years": years, "universes": int(universes), "seed": int(seed), "grid_checksum": grid.checksum,
               "memory_cut": MEMORY_CUT, "n_events_stored_before": n_stored, "models": per_model, "timings": timings,
               "executor": repr(executor)}
    return PrecessionStudy(events=events, forecast=forecast, summary=summary, results=runs)


def _safe_name(name):
    """A model's name as a directory name (its own, when it is one; else a hash of it)."""
    text = str(name)
    if text and all(c.isalnum() or c in "-_." for c in text) and not text.startswith("."):
        return text
    return "model-" + hashlib.sha256(text.encode()).hexdigest()[:16]

"""Memory-amplitude precision of a population from the Fisher matrix, beside the paper's law.

``memforecast precision`` draws the forecast's universes of one model (:mod:`memforecast.population.universes`,
the same random streams as ``memforecast forecast``), keeps the draws with grid ``SNR_mem > 3``,
picks ``N`` of them at random and computes each one's Fisher ``delta_gamma``
(:func:`memforecast.physics.fisher.fisher_matrix`, all twelve parameters, direct SEOBNRv5HM waveforms) in
parallel on an executor (:mod:`memforecast.runtime.executors`: local processes, or the Dask scheduler that
``build-grid --scheduler`` uses).  The result
is set beside the law ``delta_gamma = 2.5 SNR_mem^-1.1`` (paper Sec. IV D,
:func:`memforecast.population.stats.amplitude_precision`) that the forecast's precision counts use.

The sampled draws are a uniform random sample of all ``SNR_mem > 3`` draws over the universes, so
the fraction of them reaching a precision, times the mean number of ``SNR_mem > 3`` events per
universe, estimates the mean per-universe precision count; it is given both from the Fisher
``delta_gamma`` and from the law on the same events.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from . import stats
from ..errors import InputError
from ..runtime.executors import OLD_EXECUTOR_KEYWORDS, as_executor, make_executor
from ..runtime.moved import renamed
from .universes import (DEFAULT_UNIVERSES, UNIVERSE_BATCH, draw_extrinsic, model_seed_sequence, prepare_population,
                        simulate)
from ..runtime.progress import as_progress

#: SNR_mem above which a draw enters the study.
SNR_MEM_CUT = 3.0
#: Default number of events.
DEFAULT_EVENTS = 200
#: Columns of the per-event table.
EVENT_COLUMNS = ("universe", "event", "mass_msun", "q", "chi1z", "chi2z", "redshift", "distance_mpc",
                 "inclination", "phase", "psi", "ecliptic_longitude", "ecliptic_latitude", "t_c",
                 "snr_mem_grid")


def batch_angles(seed, model_name, years, universes, batch_index, n_draws):
    """The extrinsic parameters :func:`memforecast.population.universes.simulate` drew for one batch.

    ``simulate`` does not return its angles; they are drawn again from the same streams
    (``children[b + 1].spawn(2)[0]`` of :func:`memforecast.population.draws.model_seed_sequence`).
    """
    n_batches = -(-universes // UNIVERSE_BATCH)
    children = model_seed_sequence(seed, model_name, years).spawn(n_batches + 1)
    extrinsic_seed, _ = children[batch_index + 1].spawn(2)
    return draw_extrinsic(np.random.default_rng(extrinsic_seed), n_draws, years)


def draw_loud_events(model, grid, events=DEFAULT_EVENTS, years=4, universes=DEFAULT_UNIVERSES, seed=0):
    """``events`` draws with grid ``SNR_mem > 3`` from a model's forecast universes.

    Returns
    -------
    events : dict of ndarray
        :data:`EVENT_COLUMNS` of the chosen draws.
    n_loud : int
        All draws with ``SNR_mem > 3`` over the universes.
    universes : int
    """
    population = prepare_population(model, grid)
    parts = []
    for b, batch in enumerate(simulate(population, grid, years, universes, seed)):
        loud = np.flatnonzero(batch.snr_mem > SNR_MEM_CUT)
        if not loud.size:
            continue
        angles = batch_angles(seed, model.name, years, universes, b, batch.event.size)
        ev = batch.event[loud]
        parts.append(dict(universe=batch.first + batch.universe[loud], event=ev, mass_msun=population.mass_msun[ev],
                          q=population.q[ev], chi1z=population.chi1z[ev], chi2z=population.chi2z[ev],
                          redshift=population.redshift[ev], distance_mpc=population.distance_mpc[ev],
                          snr_mem_grid=batch.snr_mem[loud], **{k: v[loud] for k, v in angles.items()}))
    if not parts:
        raise InputError(f"model {model.name!r} has no draw with SNR_mem > {SNR_MEM_CUT:g} in {universes} "
                         f"universes of {years} years; nothing to study")
    loud = {k: np.concatenate([p[k] for p in parts]) for k in EVENT_COLUMNS}
    n_loud = loud["event"].size
    if events > n_loud:
        raise InputError(f"`events={events}`: model {model.name!r} has only {n_loud} draws with SNR_mem > "
                         f"{SNR_MEM_CUT:g} over {universes} universes; ask for fewer events or more `universes`",
                         parameter=("events", "universes"))
    rng = np.random.default_rng(np.random.SeedSequence(int(seed), spawn_key=(0x46495348,)))
    chosen = np.sort(rng.choice(n_loud, size=events, replace=False))
    return {k: v[chosen] for k, v in loud.items()}, n_loud, universes


def event_fisher(event, options=None):
    """Fisher ``delta_gamma`` of one event (a row of :func:`draw_loud_events`); never raises on a bad matrix.

    Returns
    -------
    dict
        ``snr_tot, snr_mem, delta_gamma, delta_gamma_fixed, condition_number, sigma_change_gamma,
        gamma_max_correlation, gamma_max_partner, error``.
    """
    from ..physics.fisher import fisher_matrix

    out = dict(snr_tot=math.nan, snr_mem=math.nan, delta_gamma=math.nan, delta_gamma_fixed=math.nan,
               condition_number=math.nan, step_change_gamma=math.nan, gamma_max_correlation=math.nan,
               gamma_max_partner="", error="")
    try:
        r = fisher_matrix(float(event["mass_msun"]), float(event["q"]), float(event["chi1z"]), float(event["chi2z"]),
                          float(event["distance_mpc"]), float(event["inclination"]), float(event["phase"]),
                          float(event["psi"]), ecliptic_longitude=float(event["ecliptic_longitude"]),
                          ecliptic_latitude=float(event["ecliptic_latitude"]), t_c=float(event["t_c"]),
                          **(options or {}))
    except (InputError, ValueError) as error:
        out["error"] = str(error)
        return out
    correlations = r.gamma_correlations()
    partner = max(correlations, key=lambda p: abs(correlations[p]))
    out.update(snr_tot=r.snr_tot, snr_mem=r.snr_mem, delta_gamma=r.delta_gamma, delta_gamma_fixed=r.delta_gamma_fixed,
               condition_number=r.condition_number, step_change_gamma=r.step_check.get("sigma", {}).get("gamma", math.nan),
               gamma_max_correlation=correlations[partner], gamma_max_partner=partner)
    return out


def _rows(events):
    n = events["event"].size
    return [{k: events[k][i] for k in EVENT_COLUMNS} for i in range(n)]


@renamed(**OLD_EXECUTOR_KEYWORDS)
def run_fisher_events(events, *, progress=None, options=None, executor=None):
    """:func:`event_fisher` of every event, in parallel, in input order.

    Parameters
    ----------
    events : dict of ndarray
    progress : bool or tqdm-like, optional
        (docs/usage.md, "Progress") ``update(1)`` after each event. The old ``progress(n)`` warns.
    options : dict, optional
        :func:`event_fisher`'s.
    executor : object with a ``.map``, optional
        Where the events are computed (:func:`memforecast.runtime.executors.as_executor`; default:
        :func:`memforecast.runtime.executors.make_executor`, local processes on all cores); the results
        do not depend on it. Until 0.3 ``workers=n`` and ``scheduler=address`` are
        ``executor=make_executor(workers=n)`` and ``executor=make_executor(scheduler=address)``.
    """
    import functools

    rows = _rows(events)
    with as_progress(progress, total=len(rows), desc="precision", unit="event", legacy="n",
                     where="memforecast.population.precision.run_fisher_events") as bar:
        return as_executor(executor, default=make_executor).map(functools.partial(event_fisher, options=options),
                                                                rows, on_result=lambda number, result: bar.update(1))


@dataclass
class PrecisionStudy:
    """Fisher ``delta_gamma`` of a model's loud events beside the paper's law.

    Attributes
    ----------
    model : str
    years, n_universes, seed : int
    n_loud : int
        Draws with grid ``SNR_mem > 3`` over all universes.
    table : pandas.DataFrame
        One row per event: its parameters, the grid and direct SNRs, ``delta_gamma`` (Fisher,
        marginalised), ``delta_gamma_fixed``, ``delta_gamma_law`` (of the direct SNR_mem),
        ``ratio`` (Fisher / law), the parameter most correlated with ``gamma``, ``error``
        (why a matrix was refused; empty otherwise).
    summary : dict
        Median and 16 / 84 % and 2.5 / 97.5 % quantiles of the ratio, precision counts.
    """

    model: str
    years: int
    n_universes: int
    seed: int
    n_loud: int
    table: object
    summary: dict = field(default_factory=dict)


def summarise_precision(table, n_loud, universes):
    """Ratio quantiles and the precision counts by Fisher and by the law (module docstring)."""
    ok = table["error"] == ""
    ratio = table.loc[ok, "ratio"].to_numpy()
    loud_per_universe = n_loud / universes
    summary = {"n_events": int(len(table)), "n_refused": int((~ok).sum()), "n_loud": int(n_loud),
               "loud_per_universe": loud_per_universe}
    if ratio.size:
        q = np.quantile(ratio, [0.5, 0.16, 0.84, 0.025, 0.975])
        summary.update(ratio_median=float(q[0]), ratio_16=float(q[1]), ratio_84=float(q[2]), ratio_2_5=float(q[3]),
                       ratio_97_5=float(q[4]),
                       ratio_fixed_median=float(np.median(table.loc[ok, "delta_gamma_fixed"]
                                                          / table.loc[ok, "delta_gamma_law"])))
    counts = []
    for level in stats.PRECISION_LEVELS:
        fisher_fraction = float(np.mean(table.loc[ok, "delta_gamma"] <= level)) if ok.any() else math.nan
        law_fraction = float(np.mean(table.loc[ok, "delta_gamma_law"] <= level)) if ok.any() else math.nan
        counts.append({"precision": level, "fraction_fisher": fisher_fraction, "fraction_law": law_fraction,
                       "per_universe_fisher": fisher_fraction * loud_per_universe,
                       "per_universe_law": law_fraction * loud_per_universe})
    summary["precision_counts"] = counts
    return summary


@renamed(n_events="events", n_universes="universes", **OLD_EXECUTOR_KEYWORDS)
def precision_study(model, grid, events=DEFAULT_EVENTS, years=4, universes=DEFAULT_UNIVERSES, seed=0, *,
                    progress=None, options=None, executor=None):
    """Draw a model's loud events and compute their Fisher ``delta_gamma`` (module docstring).

    ``progress`` (bool or tqdm-like, docs/usage.md, "Progress"; in events), ``options`` and ``executor``
    are :func:`run_fisher_events`'s (until 0.3 also ``workers=`` and ``scheduler=``).

    Returns
    -------
    PrecisionStudy
    """
    import pandas as pd

    if events < 1:
        raise InputError(f"`events` must be >= 1, got {events}", parameter="events")
    loud, n_loud, universes = draw_loud_events(model, grid, events, years, universes, seed)
    results = run_fisher_events(loud, progress=progress, options=options, executor=executor)
    table = pd.DataFrame({k: loud[k] for k in EVENT_COLUMNS})
    for key in results[0]:
        table[key] = [r[key] for r in results]
    table["delta_gamma_law"] = stats.amplitude_precision(table["snr_mem"].to_numpy())
    table["ratio"] = table["delta_gamma"] / table["delta_gamma_law"]
    return PrecisionStudy(model=model.name, years=int(years), n_universes=int(universes), seed=int(seed),
                          n_loud=n_loud, table=table, summary=summarise_precision(table, n_loud, universes))



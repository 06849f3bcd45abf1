"""Systematics: the same universes on several grids, so that differences come from the assumptions.

:func:`run_systematics` runs :func:`memforecast.population.forecast.run_forecasts` once per grid with the
same models, durations, number of universes and seed.  The universes' random streams depend
only on the model's name, the duration and the seed (:func:`memforecast.population.draws.model_seed_sequence`),
so every grid sees the same 1-year files and the same extrinsic draws per event, provided the
grids keep the same events (the same axes).  A grid with other axes (``wide-q``: q up to 30)
keeps other events: its universes have the same 1-year files but other extrinsic draws (their
number differs), which the caption then says (:func:`differing_events`); how many events each
grid could not place is :func:`outside_grid`.
:func:`memforecast.report.systematics_outputs.systematics_frame` puts the counts side by side, one
row per model and duration, with the ratios to the first grid.
"""

from __future__ import annotations

from dataclasses import dataclass

from . import stats
from ..errors import InputError
from .forecast import check_run_values, run_forecasts
from ..runtime.moved import renamed
from ..runtime.progress import as_progress

#: The level x of the P(max SNR_mem > x) column.
P_MAX_LEVEL = 20
#: How the captions write the draws' SNR attributes.
SNR_NAMES = {"snr_tot": "SNR_tot", "snr_mem": "SNR_mem"}


@dataclass(frozen=True)
class Quantity:
    """A quantity compared across grids: its column stem, summary key and heading."""

    stem: str
    summary_key: str
    heading: str
    is_probability: bool = False


def quantities(table=None):
    """The quantities of the systematics table, read from the forecast's statistics table.

    The detected events, each loud-memory count, the events needed for the cumulative Bayes
    factor, P(max SNR_mem > :data:`P_MAX_LEVEL`) and the orphan memories; changing a threshold in
    :data:`memforecast.population.stats.STATISTICS` changes this table with it.
    """
    table = table or stats.STATISTICS
    detection, bf = table.detection, table.bayes_factor
    return (Quantity("detected", f"{detection.key}_median", "detected"),
            *(Quantity(f"mem_gt_{c.threshold:g}", f"{c.key}_median", f"SNR_mem>{c.threshold:g}") for c in table.memory),
            Quantity("n_det", f"{bf.key}_median", "N_det"),
            Quantity(f"p_max_gt_{P_MAX_LEVEL}", table.p_max_keys(P_MAX_LEVEL)[0], f"P(max SNR_mem>{P_MAX_LEVEL})",
                     is_probability=True),
            Quantity("orphan", f"{table.orphan.key}_median", "orphans"))


def caption_template(table=None):
    """The caption, with the cuts of the statistics table written in."""
    table = table or stats.STATISTICS
    memory = " and ".join(f"> {c.threshold:g}" for c in table.memory)
    return ("Systematics of the forecast: median over {n} universes of {years} years, per model and grid ({grids}), "
            f"of the detected events ({SNR_NAMES[table.detection.quantity]} > {table.detection.threshold:g}), "
            f"the events with SNR_mem {memory}, the detected events needed for "
            f"log10 B > {table.bayes_factor.target:g} (N_det), P(max SNR_mem > {P_MAX_LEVEL}) and the orphan memories "
            f"(SNR_mem > {table.orphan.threshold:g} with SNR_osc < {table.orphan.below[0][1]:g}); in parentheses the "
            "ratio to the first grid ({first}). Every grid sees the same universes (seed "
            "{seed}: the same 1-year files and the same extrinsic draws per event), so the differences come from "
            "the assumptions behind the grids, not from Monte Carlo noise.")


@dataclass
class SystematicsRun:
    """Forecasts of the same universes on several grids.

    Attributes
    ----------
    labels : list of str
        One label per grid (its registry name, or its file name).
    provenance : list of dict
        Per grid: name, configuration, checksum, how built (:mod:`memforecast.grid.registry`).
    runs : list of memforecast.population.forecast.ForecastRun
        One per grid, in the order of ``labels``.
    """

    labels: list
    provenance: list
    runs: list

    @property
    def first(self):
        return self.runs[0]


def gaps_label(first, gaps):
    """The systematics label of the first grid's run with data gaps: ``<first>+gaps:<gap label>``."""
    return f"{first}+gaps:{gaps.label}"


@renamed(years_list="years", n_universes="universes", n_orderings="orderings")
def run_systematics(models, grids, labels, provenance, years, universes, seed=0, bf_noise="mean",
                    orderings=stats.N_ORDERINGS, progress=None, gaps=None, executor=None, chunk=None):
    """Run the same forecasts on each grid.

    Parameters
    ----------
    models : list of memforecast.population.catalogs.PopulationModel
    grids : list of memforecast.grid.SNRGrid
    labels, provenance : list
        See :class:`SystematicsRun`.
    years, universes, seed, bf_noise, orderings, executor, chunk
        See :func:`memforecast.population.forecast.run_forecasts`.
    progress : bool or tqdm-like, optional
        (docs/usage.md, "Progress") one count over every grid's universes; descriptions ``"<grid>: <model>
        <years> yr"``. The old ``progress(n, label)`` warns.
    gaps : memforecast.physics.gaps.GapSetting, optional
        Data gaps as one more assumption: the grids run without them, and the first grid once more
        with them, labelled :func:`gaps_label` (docs/gaps.md §5). Gaps draw from their own streams,
        so this run's universes are the others'.

    Raises
    ------
    InputError
        If two labels repeat.

    Notes
    -----
    Grids with other axes keep other events of a model (:func:`differing_events`): their
    universes share the 1-year files but not the extrinsic draws, and the caption says so.
    """
    if len(set(labels)) != len(labels):
        raise InputError(f"each grid of a systematics table needs its own name; got {labels}")
    years = check_run_values(years, universes, seed, bf_noise, orderings)
    n_runs = len(grids) + (gaps is not None)
    runs = []
    labels, provenance = list(labels), list(provenance)
    with as_progress(progress, total=n_runs * len(models) * len(years) * universes, desc="systematics",
                     unit="universe", legacy="n, label",
                     where="memforecast.population.systematics.run_systematics") as bar:
        for grid, label in zip(grids, labels):
            runs.append(run_forecasts(models, grid, years, universes, seed, bf_noise, orderings,
                                      progress=as_progress(bar, prefix=f"{label}: "), executor=executor,
                                      chunk=chunk))
        if gaps is not None:
            label = gaps_label(labels[0], gaps)
            runs.append(run_forecasts(models, grids[0], years, universes, seed, bf_noise, orderings,
                                      progress=as_progress(bar, prefix=f"{label}: "), gaps=gaps, executor=executor,
                                      chunk=chunk))
            labels.append(label)
            provenance.append({**provenance[0], "gaps": gaps.to_dict()})
    return SystematicsRun(labels=labels, provenance=provenance, runs=runs)


def outside_grid(srun):
    """How many events of each model each grid could not place (outside its axes).

    Returns
    -------
    dict
        ``{grid label: {model name: {"outside_grid": total, "outside_grid_<axis>": count, ...}}}``,
        the ``outside_grid_*`` entries of :meth:`memforecast.population.universes.PopulationEvents.drop_summary`
        (the first axis out of range), in the models' order.
    """
    out = {}
    for label, run in zip(srun.labels, srun.runs):
        per_model = {}
        for r in run.results:
            if r.model.name in per_model:
                continue  # one population per model, whatever the durations
            counts = {k: v for k, v in r.population.drop_summary().items() if k.startswith("outside_grid_")}
            per_model[r.model.name] = {"outside_grid": int(sum(counts.values())), **dict(sorted(counts.items()))}
        out[label] = per_model
    return out


def differing_events(srun):
    """``{grid label: [model names]}``: the later grids that keep other events of a model than the first.

    Those grids' universes have the first grid's 1-year files but other extrinsic draws (the
    streams are split by the number of draws), so their differences include Monte Carlo noise.
    """
    out = {}
    for run, label in zip(srun.runs[1:], srun.labels[1:]):
        names = [a.model.name for a, b in zip(srun.first.results, run.results)
                 if a.population.mass_msun.size != b.population.mass_msun.size]
        names = list(dict.fromkeys(names))
        if names:
            out[label] = names
    return out


def outside_grid_text(srun):
    """Lines for the terminal: per grid, the events of each model it could not place (:func:`outside_grid`)."""
    lines = ["Events each grid could not place (outside its axes; first axis out of range):"]
    for label, per_model in outside_grid(srun).items():
        parts = []
        for name, counts in per_model.items():
            axes = ", ".join(f"{k[len('outside_grid_'):]} {v}" for k, v in counts.items() if k != "outside_grid")
            parts.append(f"{name} {counts['outside_grid']}" + (f" ({axes})" if axes else ""))
        lines.append(f"  {label}: " + "; ".join(parts))
    return "\n".join(lines)


def caption(srun, years):
    """The table's caption for one duration."""
    r = srun.first.results[0]
    text = caption_template().format(n=r.n_universes, years=years, grids=", ".join(srun.labels), first=srun.labels[0],
                                     seed=r.seed)
    differing = differing_events(srun)
    if differing:
        text += (" Except: " + "; ".join(f"grid {label} keeps other events of {', '.join(names)} (other axes)"
                                          for label, names in differing.items())
                 + f", so there the universes have the same 1-year files as on {srun.labels[0]} but other extrinsic "
                 "draws, and the differences include Monte Carlo noise.")
    return text

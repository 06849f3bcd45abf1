"""The precession study: what tilted spins do to the memory forecast, what ``memforecast precession`` runs
(docs/precession.md)."""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from ..errors import InputError
from ..physics.params import check_count, check_number, check_seed
from ..population.precession import (DEFAULT_MODEL, DEFAULT_ORIENTATIONS, DEFAULT_THRESHOLD, DEFAULT_YEARS,
                                     check_waveform, precession_study)
from ..population.tilts import check_tilts
from ..population.universes import DEFAULT_UNIVERSES
from ..report.precession_outputs import precession_figure, write_precession
from .grids import check_grid_spec, resolve_grid

if TYPE_CHECKING:
    from collections.abc import Callable

    import pandas as pd
    from matplotlib.figure import Figure

    from ..grid.registry import GridChoice
    from ..population.catalogs import PopulationModel
    from ..population.precession import PrecessionStudy
    from ..population.systematics import SystematicsRun
    from ..runtime.executors import Executor
    from .grids import GridSpec


@dataclass
class Precession:
    """A precession study with its tables, figure and files.

    Attributes
    ----------
    study : memforecast.population.precession.PrecessionStudy
    grid : memforecast.grid.registry.GridChoice
        The grid of the aligned forecasts, its label and provenance.
    """

    study: PrecessionStudy
    grid: GridChoice

    def systematics(self) -> SystematicsRun:
        """The study as columns of the systematics table (docs/systematics.md): the grid's forecast of the
        catalogue, the flattened population's (``<grid>+flattened:<tilts>``, for ``wet`` and ``isotropic``) and
        the corrected one (``<grid>+precessing:<tilts>:<waveform>``), on the same universes."""
        from ..population.forecast import ForecastRun
        from ..population.systematics import SystematicsRun

        s, label = self.study.summary, self.grid.label
        labels, runs = [label], [self.study.results["catalogue"]]
        if s["tilts"] in ("wet", "isotropic"):
            labels.append(f"{label}+flattened:{s['tilts']}")
            runs.append(self.study.results["aligned"])
        labels.append(f"{label}+precessing:{s['tilts']}:{s['waveform']}")
        runs.append(self.study.results["precessing"])
        record = {k: s[k] for k in ("tilts", "waveform", "threshold", "orientations")}
        provenance = [self.grid.provenance] + [{**self.grid.provenance, "precession": record}] * (len(labels) - 1)
        return SystematicsRun(labels=labels, provenance=provenance,
                              runs=[ForecastRun(results=r, grid=self.grid.grid) for r in runs])

    @property
    def events(self) -> pd.DataFrame:
        """One row per event computed: the aligned and precessing SNR_tot and SNR_mem (``precession.csv``)."""
        return self.study.events

    @property
    def forecast(self) -> pd.DataFrame:
        """The aligned and corrected Table I and Table V per model and duration (``precession_forecast.csv``)."""
        return self.study.forecast

    def to_dict(self) -> dict[str, Any]:
        """The record ``precession.json`` keeps: settings, ratio quantiles, the threshold's check, timings."""
        return dict(self.study.summary)

    def plot(self) -> Figure:
        """The ratios' distribution and their dependence on q, chi_p and the tilt: a matplotlib Figure."""
        return precession_figure(self.study)

    def write(self, out_dir: str | os.PathLike[str]) -> list[str]:
        """Write ``precession.csv``, ``precession_forecast.csv``, ``precession.json``, ``.png`` and ``.pdf``, and the
        systematics table (:meth:`systematics`: ``systematics.csv``, ``.md``, ``.tex``, ``.txt``, ``.json``, its
        figure); return the paths."""
        from ..report.systematics_outputs import write_systematics

        paths = write_precession(self.study, os.fspath(out_dir))
        options = {k: self.study.summary[k] for k in ("tilts", "waveform", "threshold", "orientations", "years",
                                                      "universes", "seed")}
        return paths + write_systematics(self.systematics(), os.fspath(out_dir), options)[0]

    def text(self) -> str:
        """The corrected Table I beside the aligned one, and the ratios, as text."""
        s = self.study.summary
        lines = [f"precession study: tilts {s['tilts']}, waveform {s['waveform']}, events with grid SNR_mem > "
                 f"{s['threshold']:g}, {s['orientations']} orientations each, {s['universes']} universes"]
        for name, m in s["models"].items():
            r = m["ratio_mem"]
            safe = "safe" if m["threshold_safe"] else f"NOT safe: largest ratio x threshold >= {s['memory_cut']:g}"
            lines.append(f"{name}: {m['n_events_computed']} of {m['n_events_in_grid']} events computed "
                         f"({m['n_failed']} refused by the waveform, kept aligned); SNR_mem ratio median "
                         f"{r['median']:.4g} [2.5 %, 97.5 %: {r['q2_5']:.4g}, {r['q97_5']:.4g}], max {r['max']:.4g} "
                         f"(threshold {safe})")
        for _, row in self.forecast.iterrows():
            lines.append(f"  {row['population']} {row['years']} yr {row['spins']:>10s}: detected "
                         f"{row['n_detected_median']:g} [{row['n_detected_lo']:g}, {row['n_detected_hi']:g}], "
                         f"SNR_mem > 3 {row['n_snr_mem_gt_3_median']:g} [{row['n_snr_mem_gt_3_lo']:g}, "
                         f"{row['n_snr_mem_gt_3_hi']:g}], SNR_mem > 5 {row['n_snr_mem_gt_5_median']:g}, "
                         f"P(max > 10) {row['p_max_snr_mem_gt_10']:.3f}, P(max > 30) {row['p_max_snr_mem_gt_30']:.3f}")
        return "\n".join(lines)


def run_precession(models: Sequence[PopulationModel], model: str = DEFAULT_MODEL, tilts: str = "isotropic",
                   grid: GridSpec = "default", years: Sequence[int] = DEFAULT_YEARS, universes: int | None = None,
                   seed: int = 0, *, threshold: float = DEFAULT_THRESHOLD, orientations: int = DEFAULT_ORIENTATIONS,
                   progress: Any = None, executor: Executor | None = None,
                   parts_dir: str | os.PathLike[str] | None = None,
                   notify: Callable[[str], object] | None = None) -> Precession:
    """What tilted spins do to the forecast: direct precessing SNRs of the events that can matter, applied to the
    universes (docs/precession.md).

    Parameters
    ----------
    models : sequence of memforecast.population.catalogs.PopulationModel
        The population models (``mf.load_models()``).
    model : str
        The waveform model of the direct SNRs: a precessing one (``"SEOBNRv5PHM"``, ``"IMRPhenomTPHM"``), or an
        aligned one with ``tilts="aligned"`` only.
    tilts : {"aligned", "wet", "isotropic", "catalogue"}
        The spin directions (:mod:`memforecast.population.tilts`; ``catalogue``: the files' own vectors).
    grid : str, os.PathLike or SNRGrid
        The grid of the aligned forecast (:func:`memforecast.commands.load_grid`).
    years : sequence of int
        Durations (default 4 and 10).
    universes, seed : int
        The universes, as in ``forecast`` (default 1000, 0).
    threshold : float
        Events whose largest grid SNR_mem exceeds it are computed directly (default 1.5, docs/precession.md §3).
    orientations : int
        Orientations per event (default 8).
    progress : bool or tqdm-like, optional
        (docs/usage.md, "Progress") in events.
    executor : object with a ``.map``, optional
        Where the events are computed (:func:`memforecast.runtime.executors.as_executor`; default local processes);
        the numbers do not depend on it.
    parts_dir : str or os.PathLike, optional
        Each event's result is stored there as it arrives; the same call again continues where it stopped.
    notify : callable, optional
        ``notify(text)`` with the run-time estimate before the events are computed.

    Returns
    -------
    Precession

    Raises
    ------
    memforecast.errors.InputError
        For a bad ``model``, ``tilts``, ``years``, ``universes``, ``seed``, ``threshold``, ``orientations`` or
        ``models``.
    """
    from ..population.catalogs import PopulationModel

    check_tilts(tilts)
    check_waveform(model, tilts)
    if isinstance(years, (int, float)):
        years = [years]
    if isinstance(years, (str, bytes)) or not isinstance(years, Sequence) or not years:
        raise InputError(f"`years` must be a list of whole numbers of years, got {years!r}", parameter="years")
    for y in years:
        check_count(y, "years")
    if universes is not None:
        check_count(universes, "universes")
    check_seed(seed)
    check_number(threshold, "threshold", above=0)
    check_count(orientations, "orientations")
    if isinstance(models, PopulationModel):
        models = [models]
    if isinstance(models, (str, bytes)) or not isinstance(models, Sequence) or not models \
            or not all(isinstance(m, PopulationModel) for m in models):
        raise InputError(f"`models` must be a non-empty list of PopulationModel (from mf.load_models()), got "
                         f"{type(models).__name__} {models!r:.80}", parameter="models")
    check_grid_spec(grid, "grid")
    choice = resolve_grid(grid)
    study = precession_study(list(models), choice.grid, model, tilts, [int(y) for y in years],
                             DEFAULT_UNIVERSES if universes is None else int(universes), seed, threshold=float(threshold),
                             orientations=int(orientations), progress=progress, executor=executor,
                             parts_dir=None if parts_dir is None else os.fspath(parts_dir), notify=notify)
    return Precession(study, choice)


"""The Fisher precision of a population's loud memories against the paper's law: what ``memforecast precision``
runs (docs/fisher.md)."""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any
from ..errors import InputError
from ..physics.params import check_count, check_number, check_seed
from .grids import check_grid_spec, load_grid
from ..population.precision import DEFAULT_EVENTS, SNR_MEM_CUT, precision_study
from ..population.universes import DEFAULT_UNIVERSES
from ..report.figures import plot_precision, precision_figure
from ..runtime.progress import as_progress

if TYPE_CHECKING:
    import pandas as pd
    from matplotlib.figure import Figure

    from ..population.catalogs import PopulationModel
    from ..population.precision import PrecisionStudy
    from ..runtime.executors import Executor
    from .grids import GridSpec


@dataclass
class Precision:
    """A precision study with its table, figure and files.

    Attributes
    ----------
    study : memforecast.population.precision.PrecisionStudy
    grid_checksum : str
        The data checksum of the grid the events were drawn on.
    """

    study: PrecisionStudy
    grid_checksum: str

    @property
    def table(self) -> pd.DataFrame:
        """One row per event (``precision_{model}.csv``)."""
        return self.study.table

    def to_dict(self) -> dict[str, Any]:
        """The record ``precision_{model}.json`` keeps: model, duration, universes, seed, grid, the summary."""
        s = self.study
        return {"model": s.model, "years": s.years, "universes": s.n_universes, "seed": s.seed,
                "grid_checksum": self.grid_checksum, **s.summary}

    def plot(self) -> Figure:
        """Fisher ``delta_gamma`` against SNR_mem with the law, and their ratio: a matplotlib Figure."""
        return precision_figure(self.study, SNR_MEM_CUT)

    def write(self, out_dir: str | os.PathLike[str]) -> list[str]:
        """Write ``precision_{model}.csv``, ``.json``, ``.png`` and ``.pdf`` into ``out_dir``; return the paths."""
        os.makedirs(out_dir, exist_ok=True)
        stem = os.path.join(out_dir, f"precision_{self.study.model}")
        with open(stem + ".csv", "w") as handle:
            handle.write(self.table.to_csv(index=False, float_format="%.8g", lineterminator="\n"))
        with open(stem + ".json", "w") as handle:
            json.dump(self.to_dict(), handle, indent=1, sort_keys=True)
        return [stem + ".csv", stem + ".json"] + plot_precision(self.study, stem, SNR_MEM_CUT)


def run_precision(model: PopulationModel, grid: GridSpec = "default", events: int | None = None, years: float = 4,
                  universes: int | None = None, seed: int = 0, progress: Any = None,
                  executor: Executor | None = None) -> Precision:
    """Fisher ``delta_gamma`` of a model's loud events (grid SNR_mem > 3) beside the law 2.5 SNR_mem^-1.1.

    Parameters
    ----------
    model : memforecast.population.catalogs.PopulationModel
    grid : str, os.PathLike or SNRGrid
        Where the events' SNRs are looked up (:func:`memforecast.commands.load_grid`).
    events : int, optional
        Loud draws to compute (default :data:`memforecast.population.precision.DEFAULT_EVENTS`).
    years, universes, seed
        The universes the draws come from.
    progress : bool or tqdm-like, optional
        (docs/usage.md, "Progress") in events. The old ``progress(n)`` warns.
    executor : object with a ``.map``, optional
        Where the Fisher matrices are computed (they need the waveform model;
        :func:`memforecast.runtime.executors.as_executor`); the numbers do not depend on it.

    Returns
    -------
    Precision
    """
    from ..population.catalogs import PopulationModel

    for name, value in (("events", events), ("universes", universes)):
        if value is not None:
            check_count(value, name)
    check_number(years, "years", above=0)
    check_seed(seed)
    if not isinstance(model, PopulationModel):
        raise InputError(f"`model` must be a PopulationModel (one of mf.load_models()), got "
                         f"{type(model).__name__} {model!r}", parameter="model")
    check_grid_spec(grid, "grid")
    grid = load_grid(grid)
    with as_progress(progress, desc=f"precision {model.name}", unit="event", legacy="n",
                     where="memforecast.run_precision") as bar:
        study = precision_study(model, grid, DEFAULT_EVENTS if events is None else events, years,
                                DEFAULT_UNIVERSES if universes is None else universes, seed, progress=bar,
                                executor=executor)
    return Precision(study, grid.checksum)

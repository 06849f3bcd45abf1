"""Waterfall maps: SNRs and the detection probability on a (mass, q) or (mass, redshift) plane
(what ``memforecast waterfall`` draws; frames: docs/conventions.md §2)."""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from ..physics.params import check_count, check_name, check_number
from ..physics.waveforms import DEFAULT_MODEL
from .grids import check_grid_spec, load_grid
from ..errors import InputError
from ..population.maps import waterfall
from ..report.figures import plot_waterfall, waterfall_figure
from ..runtime.progress import as_progress

if TYPE_CHECKING:
    import pandas as pd
    from matplotlib.figure import Figure

    from ..population.maps import WaterfallMap
    from .grids import GridSpec

#: The quantities a map holds (``memforecast.population.maps.WaterfallMap.quantity``).
QUANTITIES = ("snr_mem", "snr_tot", "p_detect")


@dataclass
class Waterfall:
    """A waterfall map with its figures and files.

    Attributes
    ----------
    map : memforecast.population.maps.WaterfallMap
        The plane's axes, SNRs and detection probability.
    """

    map: WaterfallMap

    @property
    def table(self) -> pd.DataFrame:
        """One row per point of the plane (the CSV that ``memforecast waterfall`` writes)."""
        return self.map.to_frame()

    def plot(self, quantity: str = "snr_mem", title: str | None = None) -> Figure:
        """Filled contours of ``quantity`` (``"snr_mem"``, ``"snr_tot"`` or ``"p_detect"``): a matplotlib Figure."""
        if quantity not in QUANTITIES:
            raise InputError(f"quantity={quantity!r}: use one of {', '.join(QUANTITIES)}")
        return waterfall_figure(self.map, quantity, title)

    def with_bf_noise(self, bf_noise: str) -> Waterfall:
        """The same plane with ``p_detect`` under another dispersion model (the SNRs are reused)."""
        return Waterfall(self.map.with_bf_noise(bf_noise))

    def write_table(self, path: str) -> str:
        """Write :attr:`table` as CSV (6 significant digits) to ``path``; return the path."""
        with open(path, "w") as handle:
            handle.write(self.table.to_csv(index=False, float_format="%.6g", lineterminator="\n"))
        return path

    def file_stem(self, quantity: str) -> str:
        """``waterfall_{quantity}_mass_{y}`` (with the spread model for ``p_detect``): the files' common name."""
        return (f"waterfall_{quantity}_mass_{self.map.y_axis}"
                + (f"_{self.map.bf_noise}" if quantity == "p_detect" else ""))

    def write(self, out_dir: str | os.PathLike[str], quantity: str = "snr_mem") -> list[str]:
        """Write the figure (PNG, PDF) and the map's CSV into ``out_dir``; return the paths."""
        os.makedirs(out_dir, exist_ok=True)
        path_stem = os.path.join(out_dir, self.file_stem(quantity))
        if quantity not in QUANTITIES:
            self.plot(quantity)  # the error naming the choices
        paths = plot_waterfall(self.map, quantity, path_stem)
        return paths + [self.write_table(path_stem + ".csv")]


def check_points(points):
    """``points`` = (mass points, y points) of a map, refused with :class:`~memforecast.errors.InputError`
    below 2 x 2 or not two whole numbers; return them as a tuple."""
    if isinstance(points, (str, bytes)) or not isinstance(points, (list, tuple)) or len(points) != 2:
        raise InputError(f"`points` must be two whole numbers (mass points, y points), got {points!r}",
                         parameter="points")
    n_x, n_y = (check_count(n, "points") for n in points)
    if min(n_x, n_y) < 2:
        raise InputError(f"points=({n_x}, {n_y}): a map needs at least 2 x 2 points")
    return n_x, n_y


def run_waterfall(y_axis: str = "q", grid: GridSpec = "default", direct: bool = False,
                  points: tuple[int, int] | None = None, bf_noise: str = "gaussian",
                  fixed: Mapping[str, float] | None = None, model: str = DEFAULT_MODEL,
                  progress: Any = None) -> Waterfall:
    """SNR_tot, SNR_mem and P(log10 B > 2) over a (mass, q) or (mass, redshift) plane.

    >>> wf = mf.run_waterfall("q")      # on the default grid, the paper's reference binary off the axes
    >>> wf.plot("snr_mem")

    Parameters
    ----------
    y_axis : {"q", "redshift"}
    grid : str, os.PathLike or SNRGrid
        Where to look the SNRs up (:func:`memforecast.commands.load_grid`); ignored with ``direct``.
    direct : bool
        Compute every point with :func:`memforecast.physics.snr.compute_snr` (minutes) instead.
    points : (int, int), optional
        Points along mass and y (default 61 x 36 on a grid, 21 x 12 direct).
    bf_noise : {"gaussian", "paper", "mean"}
        Dispersion model of the detection probability.
    fixed : dict, optional
        Parameters held off the axes (default the paper's reference binary, :data:`memforecast.physics.params.REFERENCE_BINARY`).
    model : str
        Waveform model of ``direct``.
    progress : bool or tqdm-like, optional
        (docs/usage.md, "Progress") in points, of a ``direct`` map (a grid's takes a second and reports
        nothing). The old ``progress(n)`` warns.

    Returns
    -------
    Waterfall
    """
    n_x, n_y = check_points(points or ((21, 12) if direct else (61, 36)))
    check_name(y_axis, "y_axis")
    check_name(bf_noise, "bf_noise")
    if fixed is not None:
        if not isinstance(fixed, Mapping):
            raise InputError(f"`fixed` must be a dict of parameter: value, got {fixed!r}", parameter="fixed")
        for name, value in fixed.items():
            try:
                check_number(value, "fixed")
            except InputError:
                raise InputError(f"`fixed` {name}={value!r}: give a finite number (angles in rad)",
                                 parameter="fixed") from None
    if not direct:
        check_grid_spec(grid, "grid")
    loaded = None if direct else load_grid(grid)
    with as_progress(progress, desc=f"waterfall {y_axis}", unit="point", legacy="n",
                     where="memforecast.run_waterfall") as bar:
        return Waterfall(waterfall(y_axis, grid=loaded, direct=direct, n_mass=n_x, n_y=n_y, bf_noise=bf_noise,
                                   fixed=fixed, model=model, progress=bar))

"""Compile every numba kernel of forecasts and reports into numba's cache: what ``memforecast compile`` (and
scripts/install.sh) runs, so that no later run waits for a compiler (docs/performance.md)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any
from .grids import check_grid_spec, load_grid
from ..population.forecast import compile_kernels
from ..runtime.resources import numba_cache_location

if TYPE_CHECKING:
    from .grids import GridSpec

#: What a forecast imports besides the kernels: imported once, so that their byte code is written and read once.
FORECAST_IMPORTS = ("memforecast.population.catalogs", "memforecast.report.outputs", "memforecast.report.figures", "pandas",
                    "pyarrow.parquet", "matplotlib.backends.backend_agg", "matplotlib.backends.backend_pdf")


@dataclass(frozen=True)
class Compilation:
    """Where the compiled kernels went and how long it took.

    Attributes
    ----------
    seconds : float
        Of the compilation and the imports (the grid given already loaded).
    cache_path : str or None
        numba's cache directory; ``None``: beside the package's modules
        (:func:`memforecast.runtime.resources.numba_cache_location`).
    cache_reason : str
        Why that directory.
    """

    seconds: float
    cache_path: str | None
    cache_reason: str

    def to_dict(self) -> dict[str, Any]:
        """The fields as a dict."""
        return {"seconds": self.seconds, "cache_path": self.cache_path, "cache_reason": self.cache_reason}

    def text(self) -> str:
        """One line: the time and the cache (what ``memforecast compile`` prints)."""
        where = ("beside the package's modules" if self.cache_path is None
                 else f"{self.cache_path} ({self.cache_reason})")
        return f"kernels compiled and cached in {self.seconds:.1f} s: {where}"


def run_compile(grid: GridSpec = "default") -> Compilation:
    """Compile (or load from numba's cache) every kernel of forecasts and reports, build matplotlib's font list,
    and import what a forecast imports (:func:`memforecast.population.forecast.compile_kernels`).

    Parameters
    ----------
    grid : str, os.PathLike or SNRGrid
        The grid to compile against (:func:`memforecast.commands.load_grid`; the kernels are the same for
        every grid).

    Returns
    -------
    Compilation
    """
    import importlib
    import time

    start = time.perf_counter()
    check_grid_spec(grid, "grid")
    compile_kernels(load_grid(grid))
    for name in FORECAST_IMPORTS:
        importlib.import_module(name)
    path, reason = numba_cache_location()
    return Compilation(time.perf_counter() - start, path, reason)

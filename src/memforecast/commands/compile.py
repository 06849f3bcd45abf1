"""Compile every numba kernel of forecasts and reports into numba's cache: what ``memforecast compile`` (and
scripts/install.sh) runs, so that no later run waits for a compiler (docs/performance.md)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any
from .grids import check_grid_spec, load_grid
from ..population.forecast import compile_kernels
from ..runtime.resources import CACHE_ENV, NUMBA_CACHE_ENV, PACKAGE_DIR, numba_cache_location

#: What ``memforecast compile`` tells a site's administrator where the kernels' cache is not shared by every user.
ADMIN_ADVICE = (f"for every user of this installation: run `memforecast compile` as the owner of {PACKAGE_DIR} (the "
                f"kernels are then cached beside its modules), or set ${NUMBA_CACHE_ENV} (or ${CACHE_ENV}) in the "
                "users' environment to a shared directory they can write, and run `memforecast compile` once with it")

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
        """The time and the cache (what ``memforecast compile`` prints); where the cache is not beside the package's
        modules, a second line: where a site's administrator should put it, for every user of the installation."""
        if self.cache_path is None and self.cache_reason.startswith("not cached"):
            line = f"kernels compiled in {self.seconds:.1f} s but not cached: no directory for numba's cache is writable"
        else:
            where = ("beside the package's modules" if self.cache_path is None
                     else f"{self.cache_path} ({self.cache_reason})")
            line = f"kernels compiled and cached in {self.seconds:.1f} s: {where}"
        return line if self.shared else line + "\n" + ADMIN_ADVICE

    @property
    def shared(self) -> bool:
        """Whether every user of the installation finds the kernels (beside the modules, or ``$NUMBA_CACHE_DIR``)."""
        return (self.cache_path is None and not self.cache_reason.startswith("not cached")) or \
            self.cache_reason == f"${NUMBA_CACHE_ENV}"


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

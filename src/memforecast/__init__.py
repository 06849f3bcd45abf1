"""memforecast: forecasts of LISA detections of gravitational-wave displacement memory.

The Python API (the command line runs the same functions, docs/design.md §4)::

    import memforecast as mf

    mf.compute_snr(1e6, 1.5, 0.4, 0.4, 1e4, 1.0, 0.0, 0.0, ra=1.0, dec=0.3)   # one binary, directly
    grid = mf.load_grid()                        # "default", a registered name, or a path
    mf.snr_from_grid(grid, 1e6, 1.5, 0.4, 0.4, 1e4, 1.0, 0.0, 0.0, ra=1.0, dec=0.3)
    fc = mf.run_forecasts(years=[4, 10])         # the shipped presets (or catalog=..., models=...)
    fc.table, fc.plot(), fc.write("forecast/")
    mf.run_systematics(["default", "modes-22"]).table
    mf.fisher_matrix(1e6, 1.5, 0.4, 0.4, 1e4, 1.0, 0.0, 0.0, ra=1.0, dec=0.3)

The pipeline runs one way (docs/design.md §1, §3):

``waveforms -> memory -> strain -> response -> snr`` (direct, per binary), with
``noise`` feeding ``snr``.  Importing :mod:`memforecast` needs no waveform or
LISA-simulation package; those are imported only by the backends that use them, and the
names below are imported on first use.
"""

from __future__ import annotations

import logging
from typing import TYPE_CHECKING, Any

from . import errors  # noqa: F401 (mf.errors: every public error, one place to catch them)
from .runtime import moved as _moved
from .runtime import resources as _resources

__version__ = "0.1.0"

logging.getLogger(__name__).addHandler(logging.NullHandler())
# before any module imports numba: its cache of our kernels goes to the user's cache directory
# where the package directory is read-only (resources.configure_numba_cache)
_resources.configure_numba_cache()
# the flat module names of 0.1 (memforecast.snr, ...) still import, with a DeprecationWarning
_moved.install()

#: The top-level API: name -> (module, attribute), imported on first use (PEP 562), so that
#: ``import memforecast`` stays light.
_API = {
    "compute_snr": ("memforecast.physics.snr", "compute_snr"),
    "SNRResult": ("memforecast.physics.snr", "SNRResult"),
    "load_grid": ("memforecast.commands", "load_grid"),
    "resolve_grid": ("memforecast.commands", "resolve_grid"),
    "GridChoice": ("memforecast.commands", "GridChoice"),
    "SNRGrid": ("memforecast.grid.interp", "SNRGrid"),
    "list_grids": ("memforecast.commands", "list_grids"),
    "GridList": ("memforecast.commands", "GridList"),
    "grid_config": ("memforecast.commands", "grid_config"),
    "build_grid_file": ("memforecast.commands", "build_grid_file"),
    "build_named_grid": ("memforecast.commands", "build_named_grid"),
    "GridBuild": ("memforecast.commands", "GridBuild"),
    "register_grid": ("memforecast.commands", "register_grid"),
    "validate_grid": ("memforecast.commands", "validate_grid"),
    "Accuracy": ("memforecast.commands", "Accuracy"),
    "snr_from_grid": ("memforecast.commands", "snr_from_grid"),
    "GridSNR": ("memforecast.commands", "GridSNR"),
    "load_models": ("memforecast.population.catalogs", "load_models"),
    "PopulationModel": ("memforecast.population.catalogs", "PopulationModel"),
    "run_forecasts": ("memforecast.commands", "run_forecasts"),
    "estimate_forecast": ("memforecast.commands", "estimate_forecast"),
    "Forecast": ("memforecast.commands", "Forecast"),
    "run_systematics": ("memforecast.commands", "run_systematics"),
    "Systematics": ("memforecast.commands", "Systematics"),
    "run_waterfall": ("memforecast.commands", "run_waterfall"),
    "Waterfall": ("memforecast.commands", "Waterfall"),
    "run_noise_study": ("memforecast.commands", "run_noise_study"),
    "NoiseStudyResult": ("memforecast.commands", "NoiseStudyResult"),
    "run_precision": ("memforecast.commands", "run_precision"),
    "Precision": ("memforecast.commands", "Precision"),
    "run_precession": ("memforecast.commands", "run_precession"),
    "Precession": ("memforecast.commands", "Precession"),
    "run_fisher": ("memforecast.commands", "run_fisher"),
    "Fisher": ("memforecast.commands", "Fisher"),
    "run_thresholds": ("memforecast.commands", "run_thresholds"),
    "Thresholds": ("memforecast.commands", "Thresholds"),
    "run_synth_catalogs": ("memforecast.commands", "run_synth_catalogs"),
    "SyntheticCatalogs": ("memforecast.commands", "SyntheticCatalogs"),
    "run_compile": ("memforecast.commands", "run_compile"),
    "Compilation": ("memforecast.commands", "Compilation"),
    "run_report": ("memforecast.commands", "run_report"),
    "Report": ("memforecast.commands", "Report"),
    "memory_modes": ("memforecast.physics.memory_modes", "memory_modes"),
    "fisher_matrix": ("memforecast.physics.fisher", "fisher_matrix"),
    "FisherResult": ("memforecast.physics.fisher", "FisherResult"),
    "InputError": ("memforecast.errors", "InputError"),
}

if TYPE_CHECKING:  # the names of _API as type checkers see them (imported on first use at run time)
    from .commands import (Accuracy, Compilation, Fisher, Forecast, GridBuild, GridChoice, GridList, GridSNR,
                           NoiseStudyResult, Precession, Precision, Report, SyntheticCatalogs, Systematics, Thresholds,
                           Waterfall, build_grid_file, build_named_grid, estimate_forecast, grid_config, list_grids,
                           load_grid, register_grid, resolve_grid, run_compile, run_fisher, run_forecasts,
                           run_noise_study, run_precession, run_precision,
                           run_report, run_synth_catalogs, run_systematics, run_thresholds, run_waterfall,
                           snr_from_grid, validate_grid)
    from .errors import InputError
    from .grid.interp import SNRGrid
    from .physics.fisher import FisherResult, fisher_matrix
    from .physics.memory_modes import memory_modes
    from .physics.snr import SNRResult, compute_snr
    from .population.catalogs import PopulationModel, load_models


def __getattr__(name: str) -> Any:
    if name in _API:
        import importlib

        module, attribute = _API[name]
        value = getattr(importlib.import_module(module), attribute)
        globals()[name] = value
        return value
    if name in _moved.MOVED:  # memforecast.snr after a bare `import memforecast`: the moved module, warned
        import importlib

        new = _moved.new_name(f"{__name__}.{name}")
        _moved.warn(f"{__name__}.{name}", new)
        globals()[name] = importlib.import_module(new)  # warned once
        return globals()[name]
    raise AttributeError(f"module 'memforecast' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_API))


__all__ = ["__version__", *_API]

"""The application layer: one function per command, shared by the command line, the report and notebooks.

Each function takes typed options and returns a result object; ``memforecast.cli`` only maps
arguments onto them, and the top-level API (``import memforecast as mf``) re-exports them:

==============================  ==========================================  =============================
function                        command                                     result
==============================  ==========================================  =============================
:func:`load_grid`               ``--grid NAME|PATH``                        :class:`~memforecast.grid.SNRGrid`
:func:`grid_config`             ``memforecast build-grid`` (its options)    ``grid.build.GridConfig``
:func:`build_grid_file`         ``memforecast build-grid``                  :class:`GridBuild`
:func:`build_named_grid`        ``memforecast grids build``                 :class:`GridBuild`
:func:`validate_grid`           ``memforecast grids validate``              :class:`Accuracy`
:func:`list_grids`              ``memforecast grids list``                  :class:`GridList`
:func:`register_grid`           ``memforecast grids register``              ``grid.registry.NamedGrid``
:func:`snr_from_grid`           ``memforecast snr --grid``                  :class:`GridSNR`
:func:`run_forecasts`           ``memforecast forecast``                    :class:`Forecast`
:func:`run_systematics`         ``memforecast forecast --grid A --grid B``  :class:`Systematics`
:func:`run_waterfall`           ``memforecast waterfall``                   :class:`Waterfall`
:func:`run_noise_study`         ``memforecast bf-noise``                    :class:`NoiseStudyResult`
:func:`run_precision`           ``memforecast precision``                   :class:`Precision`
:func:`run_precession`          ``memforecast precession``                  :class:`Precession`
:func:`run_fisher`              ``memforecast fisher``                      :class:`Fisher`
:func:`run_thresholds`          ``memforecast thresholds``                  :class:`Thresholds`
:func:`run_synth_catalogs`      ``memforecast synth-catalogs``              :class:`SyntheticCatalogs`
:func:`run_compile`             ``memforecast compile``                     :class:`Compilation`
:func:`run_report`              ``memforecast report``                      :class:`Report`
==============================  ==========================================  =============================

docs/design.md §4.

May import: everything below it (``runtime/``, ``physics/``, ``grid/``, ``population/``, ``report/``)
and its own modules; nothing of ``cli/`` (docs/design.md §3).
"""

from .bfnoise import NoiseStudyResult, run_noise_study
from .catalogs import SyntheticCatalogs, run_synth_catalogs
from .compile import Compilation, run_compile
from .fisher import Fisher, run_fisher
from .forecast import Forecast, Systematics, check_run_bounds, check_run_size, estimate_forecast, run_forecasts, run_systematics
from .grids import (Accuracy, GridBuild, GridChoice, GridList, build_grid_file, build_named_grid, check_validation,
                    grid_config, list_grids, load_grid, register_grid, resolve_grid, validate_grid)
from .precession import Precession, run_precession
from .precision import Precision, run_precision
from .report import Report, run_report
from .snr import GridSNR, OutsideGridError, grid_contradictions, snr_from_grid
from .thresholds import Thresholds, run_thresholds
from .waterfall import Waterfall, run_waterfall

__all__ = ["Precession", "run_precession", "Precision", "run_precision", "NoiseStudyResult", "run_noise_study", "Forecast", "GridChoice", "GridSNR", "OutsideGridError", "Systematics", "grid_contradictions", "load_grid",
           "resolve_grid", "Report", "run_report", "run_forecasts", "estimate_forecast", "run_systematics", "check_run_bounds", "check_run_size", "run_waterfall", "snr_from_grid", "Waterfall",
           "Fisher", "run_fisher", "Thresholds", "run_thresholds", "SyntheticCatalogs", "run_synth_catalogs",
           "Compilation", "run_compile",
           "Accuracy", "GridBuild", "GridList", "build_grid_file", "build_named_grid", "check_validation", "grid_config", "list_grids", "register_grid", "validate_grid"]

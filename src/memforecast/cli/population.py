"""The arguments of the commands that draw universes (``forecast``, ``report``, ``precision``): their
inputs, their checks before any work and what they read."""

from __future__ import annotations

from .common import _check_seed, _print_warning, _progress, _resolve_grid
from ..commands import forecast as forecast_commands
from ..commands.forecast import check_catalogue_size, check_run_bounds, check_run_size
from ..physics.gaps import gap_setting
from ..population.forecast import check_durations, shared_file_warnings
from ..runtime.threads import set_threads


def _add_input_arguments(p):
    """Catalogues, grid and lookup threads: what :func:`_population_inputs` reads, for every command that
    draws universes (``forecast``, ``report``, ``precision``)."""
    p.add_argument("--catalog", metavar="DIR",
                   help="a model directory of 1-year files, or a directory of model directories "
                        "(default: the shipped synthetic presets, catalogs/)")
    p.add_argument("--columns", metavar="MAP",
                   help="column map: indices for headerless text (z=0,m1=1,m2=2,a1=3,a2=4,thS1=5,thS2=6), or header "
                        "names to rename (z=Redshift,m1=Mass1,m2=Mass2), frame=detector for detector-frame masses, "
                        "table=PATH for the table of an HDF5 file, and units: angles=deg, masses=log10|msun, "
                        "redshift=Mpc|Gpc|z (values that look like another unit are refused otherwise)")
    p.add_argument("--strict", action="store_true",
                   help="refuse a catalogue with a faulty event instead of dropping and counting it")
    p.add_argument("--grid", metavar="NAME|PATH", action="append", default=None,
                   help="SNR grid: a name of `memforecast grids list` or a file (default: the shipped grid); "
                        "forecast: repeat for a systematics table of the same universes on each grid")
    p.add_argument("--build-missing", action="store_true",
                   help="build a named grid that is not in the cache yet (instead of stopping with the command)")
    p.add_argument("--threads", type=int, default=None, metavar="N",
                   help="threads of the grid lookups (default: every core, or $NUMBA_NUM_THREADS); "
                        "results do not depend on it")


def _add_population_arguments(p, default_years):
    """Inputs (:func:`_add_input_arguments`) and forecast settings: the arguments ``forecast`` and ``report``
    share."""
    _add_input_arguments(p)
    p.add_argument("--years", type=int, nargs="+", default=default_years, metavar="T",
                   help=f"mission durations in years, one forecast each (default {' '.join(map(str, default_years))})")
    p.add_argument("--universes", type=int, default=1000, help="universes per model and duration (default 1000)")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--bf-noise", choices=("mean", "gaussian", "paper"), default="mean",
                   help="log10 B per event: its mean SNR_mem^2/(2 ln 10), or drawn with the Gaussian-noise "
                        "spread SNR_mem/ln 10, or with the paper's mass-dependent spread (default mean)")


def _population_inputs(args):
    """Check the population arguments and read what they name.

    One place for ``forecast`` and ``report``: ``--universes``, ``--years``, then the models
    (``--catalog``, ``--model``, ``--columns``, ``--strict``) and the grid (``--grid``); a warning
    on stderr for each duration whose universes must share files.

    Returns
    -------
    root, columns, models, grid
    """
    from ..population.catalogs import default_catalog_root, load_models, parse_column_map
    from ..population.catalogs.sizes import catalogue_bytes

    _check_population_values(args)
    if args.threads is not None:
        set_threads(args.threads)
    columns = parse_column_map(args.columns) if args.columns else None
    root = args.catalog or default_catalog_root()
    specs = args.grid if isinstance(args.grid, list) else [args.grid]
    build_missing = getattr(args, "build_missing", False)
    # the grids load on a thread while the catalogues are read (both mostly outside the GIL); a
    # catalogue error still comes first, as in a serial read; a grid that must be built is built after
    grids = None
    if not build_missing:
        from ..runtime.executors import ThreadExecutor

        grids = ThreadExecutor(1, name="memforecast-grid-load").start([(_resolve_grids, specs)])
    loaded = None
    try:
        names = getattr(args, "model", None)
        if hasattr(args, "chunk") and catalogue_bytes(root, names) > forecast_commands.SIZE_CHECK_BYTES:
            # a large catalogue (forecast): the grid first, then its size against the memory, before any read
            loaded = grids.results()[0] if grids is not None else _load_grids(args, specs)
            grids = None
            check_catalogue_size(root, names, columns, loaded[0][1], sorted(set(args.years)), args.universes,
                                 len(specs), args.chunk)
        models = load_models(root, names=names, columns=columns, strict=args.strict)
        years = sorted(set(args.years))
        check_durations(models, years)
    except BaseException:
        if grids is not None:
            grids.cancel()  # a loader that has started finishes before the error propagates
        raise
    args.grids = grids.results()[0] if grids is not None else loaded or _load_grids(args, specs)
    for message in shared_file_warnings(models, years):
        _print_warning(args.command, message)
    return root, columns, models, args.grids[0][1]


def _load_grids(args, specs):
    """Each ``--grid``, loaded here (building a missing named grid with ``--build-missing``)."""
    return [_resolve_grid(spec, True, _progress(args)) for spec in specs]


def _resolve_grids(specs):
    return [_resolve_grid(spec) for spec in specs]


def _check_population_values(args):
    """``--seed``, ``--universes`` and ``--years`` of the commands that draw universes, before any work
    (:func:`memforecast.commands.forecast.check_run_bounds`)."""
    _check_seed(args)
    check_run_bounds(args.universes, args.years)


def _check_run_size(args, models, years, n_grids=1):
    """Say up front what a run will cost (:func:`memforecast.commands.forecast.check_run_size`): refuse it when
    its memory estimate passes the available memory, warn when its time estimate passes a minute."""
    cost, size = check_run_size(models, args.grids[0][1], years, args.universes, n_grids, getattr(args, "chunk", None))
    if cost["seconds"] > LONG_RUN_SECONDS:
        _print_warning(args.command, f"{size}: expect about {cost['seconds']:.0f} s and "
                       f"{cost['memory_bytes'] / 1e9:.1f} GB of memory on this machine")


#: A run predicted to take longer than this [s] is announced with its estimate.
LONG_RUN_SECONDS = 60.0


def _gap_setting(args):
    """The :class:`memforecast.physics.gaps.GapSetting` of ``--gaps`` / ``--duty-cycle`` (None: no gaps)."""
    if not hasattr(args, "gap_setting"):
        args.gap_setting = gap_setting(getattr(args, "gaps", None), getattr(args, "duty_cycle", None))
    return args.gap_setting

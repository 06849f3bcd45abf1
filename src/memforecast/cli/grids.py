"""``memforecast build-grid``, ``memforecast grids list|build|validate|register`` and ``memforecast compile``
(:mod:`memforecast.commands.grids`, :func:`memforecast.commands.run_compile`)."""

from __future__ import annotations

import sys

from ..commands.snr import NOISE_OPTIONS
from ..errors import InputError
from ..physics.waveforms import DEFAULT_MODEL
from .common import (CliError, _add_executor_arguments, _add_galactic_convention_argument, _add_noise_budget_arguments,
                     _add_progress_argument, _executor_from_args, _progress, _resolve_grid)
from .. import commands
from ..commands import build_grid_file, check_validation, grid_config, run_compile
from ..grid import registry
from ..grid.accuracy import DIRECT_POINTS_PER_SECOND
from ..runtime.threads import get_threads


def _add_build_grid_parser(subparsers):
    p = subparsers.add_parser(
        "build-grid", help="build a Parquet SNR grid (offline; needs the [build] extra)",
        description="Build an SNR grid: Gram tables over (M, q, chi1z, chi2z) from real waveforms and the static "
                    "LISA response. Options override the TOML configuration; defaults build the shipped grid.",
    )
    p.add_argument("--config", help="TOML file with GridConfig keys (see grids/default.toml)")
    p.add_argument("--out", default="grid.parquet", help="output Parquet file (default grid.parquet)")
    _add_executor_arguments(p)
    p.add_argument("--resume", action="store_true", help="continue an interrupted build, keeping finished chunks")
    p.add_argument("--waveform", help=f"waveform model (default {DEFAULT_MODEL})")
    p.add_argument("--modes", help="'all' or '22'")
    p.add_argument("--memory-terms", help="'all' or '22'")
    p.add_argument("--galactic", action="store_true", default=None, help="include the Galactic confusion noise")
    p.add_argument("--years", type=float, default=None, help="observation time of the confusion noise [yr]")
    _add_galactic_convention_argument(p)
    _add_noise_budget_arguments(p)
    p.add_argument("--mass-points", type=int, metavar="N",
                   help="N points evenly spaced in log10 M over the configuration's mass range")
    p.add_argument("--q-points", type=int, metavar="N", help="N log-spaced points over the configuration's q range")
    p.add_argument("--chi-points", type=int, metavar="N",
                   help="N evenly spaced points over each spin axis's range in the configuration")
    _add_validate_option(p)
    _add_progress_argument(p)
    p.set_defaults(func=_run_build_grid, parameter_flags=VALIDATE_FLAGS)


def _add_validate_option(p):
    p.add_argument("--validate", type=int, default=None, metavar="N",
                   help="then measure the grid's accuracy on N random binaries and store it in the file, as "
                        "`memforecast grids validate` does (off by default; ~0.25 s per binary per worker)")


#: The parameter ``points`` of :func:`memforecast.commands.check_validation` is ``--validate`` in the
#: commands that build a grid (``parameter_flags`` of :func:`memforecast.cli.common.parameter_flags`).
VALIDATE_FLAGS = {"points": "--validate"}


def _grid_config(args):
    """The build's :class:`~memforecast.grid.build.GridConfig` (:func:`memforecast.commands.grid_config`)."""
    options = {"waveform": args.waveform, "modes": args.modes, "memory_terms": args.memory_terms,
               "galactic": args.galactic, "observation_years": args.years,
               "galactic_convention": args.galactic_convention, "mass_points": args.mass_points,
               "q_points": args.q_points, "chi_points": args.chi_points,
               **{key: getattr(args, key) for key in NOISE_OPTIONS}}
    try:
        return grid_config(args.config, **options)
    except InputError as error:  # a noise option's message starts with the command
        if not set(error.parameters) & set(NOISE_OPTIONS):
            raise
        raise CliError(f"build-grid: {error}") from error


def _run_build_grid(args):
    config = _grid_config(args)
    check_validation(points=args.validate)
    args.grid_parts = f"{args.out}.parts"
    # the bar appears after the checks; an earlier build's parts without --resume: PartsExistError names the fix
    built = build_grid_file(args.out, config, resume=args.resume, progress=_progress(args),
                            executor=_executor_from_args(args))
    print(built.text())
    if args.validate:
        args.grid_parts, args.interrupted_note = None, f"{args.out} is built; its accuracy was not stored"
        _validate_grid(args, args.out, args.validate, seed=0)
    return 0


def _validate_grid(args, spec, n_points, seed=0, store=True):
    """Measure a grid's accuracy (:func:`memforecast.commands.validate_grid`) with a bar; print it."""
    choice = _resolve_grid(spec, progress=_progress(args))
    executor = _executor_from_args(args, scheduler=False)  # the direct SNRs run here, on local processes

    def start(choice):
        processes = executor.workers or get_threads()
        print(commands.grids.grid_heading(choice.label, choice.grid.path, choice.grid.describe()))
        print(f"measuring {n_points} binaries directly with the grid's settings on {processes} process(es), about "
              f"{n_points / DIRECT_POINTS_PER_SECOND / processes:.0f} s (+ ~40 s for the first waveform)",
              file=sys.stderr, flush=True)

    result = commands.validate_grid(choice, n_points, seed=seed, store=store, progress=_progress(args),
                                    executor=executor, on_start=start)
    print(result.text(heading=False))
    return result


def _add_grids_parser(subparsers):
    p = subparsers.add_parser(
        "grids", help="named grids: list them, build one into the cache, register your own configuration, "
                      "measure a grid's accuracy",
        description="Named SNR grids (default, galactic-4yr, galactic-10yr, modes-22, phenomthm and your own): "
                    "`--grid NAME` works wherever `--grid PATH` does. Grids are built into the user cache "
                    "directory ($MEMFORECAST_CACHE overrides it).",
    )
    actions = p.add_subparsers(dest="grids_command", metavar="ACTION", required=True)
    actions.add_parser("list", help="each name: built?, where, checksum, size, description, measured accuracy")
    b = actions.add_parser("build", help="build a named grid into the cache (resumes an interrupted build)")
    b.add_argument("name")
    _add_executor_arguments(b)
    b.add_argument("--force", action="store_true", help="rebuild even if a valid grid is cached (or it is damaged)")
    _add_validate_option(b)
    _add_progress_argument(b)
    b.set_defaults(parameter_flags=VALIDATE_FLAGS)
    v = actions.add_parser(
        "validate", help="measure a grid's accuracy against the direct SNRs and store it in the grid file",
        description="Draw N binaries over the grid's whole range (log-uniform detector-frame M over its mass axis, q "
                    "and spins uniform over their axes, isotropic sky and inclination, uniform phase, psi and t_c "
                    "over the observation time, d_L log-uniform in [3e3, 3e4] Mpc), compute SNR_tot and SNR_mem "
                    "directly with the grid's own settings and from the grid, and print |grid/direct - 1| "
                    "(median, 95th percentile, max; SNR_tot where > 8, SNR_mem where > 1) against the targets "
                    "(p95 <= 1 %, max <= 3 %) with the worst points. The result is stored in the file's metadata "
                    "(key 'accuracy'; the data and their checksum unchanged); `grids list` shows it.")
    v.add_argument("name", metavar="NAME", help="'default', a name of `grids list`, or the path of a grid file")
    v.add_argument("--points", type=int, default=500, metavar="N", help="binaries drawn (default 500)")
    v.add_argument("--seed", type=int, default=0, help="seed of the sample (default 0)")
    v.add_argument("--workers", type=int, default=None,
                   help="processes for the direct SNRs (default: all cores); the numbers do not depend on it")
    v.add_argument("--no-store", action="store_true", help="print the accuracy without writing it into the file")
    _add_progress_argument(v)
    r = actions.add_parser("register", help="register your own TOML configuration under a name")
    r.add_argument("name")
    r.add_argument("config", help="TOML file with GridConfig keys (see grids/default.toml)")
    r.add_argument("--description", default=None, help="one line saying what the grid is")
    r.add_argument("--replace", action="store_true", help="replace a configuration registered under this name")
    p.set_defaults(func=_run_grids)


def _run_grids(args):
    try:
        if args.grids_command == "validate":
            commands.check_validation(args.points, args.workers)
            _validate_grid(args, args.name, args.points, seed=args.seed, store=not args.no_store)
            return 0
        if args.grids_command == "list":
            print(commands.list_grids().text())
            return 0
        if args.grids_command == "register":
            entry = commands.register_grid(args.name, args.config, args.description, args.replace)
            print(f"registered {entry.name!r} ({entry.source}); build it with `{entry.build_command()}`")
            return 0
        commands.check_validation(points=args.validate)
        args.grid_parts = f"{registry.get(args.name).path}.parts"
        built = commands.build_named_grid(args.name, force=args.force, progress=_progress(args),
                                          executor=_executor_from_args(args))
        print(built.text(rebuild="--force"))
        if args.validate:
            args.grid_parts, args.interrupted_note = None, f"{built.path} is built; its accuracy was not stored"
            _validate_grid(args, args.name, args.validate, seed=0)
        return 0
    except InputError:
        raise  # shown by cli.main as it is: one line, status 2
    except (ImportError, FileExistsError) as error:  # not an InputError: a package missing, a file in the way
        raise CliError(str(error)) from error


def _add_compile_parser(subparsers):
    p = subparsers.add_parser(
        "compile", help="compile the grid kernels into numba's cache now, so that no later run waits for it",
        description="Compile (or load) every numba kernel that forecasts and reports use, into numba's cache, "
                    "and build matplotlib's font list. scripts/install.sh runs it; after a plain pip install the "
                    "first forecast does it instead (and says so). The cache is beside the package's modules, or "
                    "in the user cache directory where those are read-only ($MEMFORECAST_CACHE, "
                    "$NUMBA_CACHE_DIR override it).",
    )
    p.add_argument("--grid", default="default", metavar="NAME|PATH", help="grid to compile against (default: the "
                   "shipped one; the kernels are the same for every grid)")
    p.set_defaults(func=_run_compile)


def _run_compile(args):
    import dataclasses
    import time

    start = time.perf_counter()
    result = run_compile(_resolve_grid(args.grid))
    # the time the user waited, the grid's loading (its first numba and pyarrow imports) included
    print(dataclasses.replace(result, seconds=time.perf_counter() - start).text())
    return 0

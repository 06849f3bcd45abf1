"""What every command's arguments share: the flags of the library's parameters, the binary, physics and
noise arguments, grid resolution, ``--out`` staging and the one-line warnings (:mod:`memforecast.cli`)."""

from __future__ import annotations

import sys

from ..commands.snr import PHYSICS_DEFAULTS, instrument_from_options
from ..errors import InputError
from ..physics.noise import (DEFAULT_GALACTIC_CONVENTION, DEFAULT_NOISE_BUDGET, GALACTIC_CONVENTIONS,
                             NOISE_BUDGETS)
from ..physics.params import REFERENCE_BINARY, check_parameters, check_seed
from ..physics.waveforms import DEFAULT_MODEL
from ..commands import resolve_grid
from ..grid.jit import on_first_compile
from ..population.forecast import compile_notice
from ..runtime.executors import make_executor
from ..runtime.resources import numba_cache_notice
from ..runtime.staging import StagedOutput


class CliError(InputError):
    """A bad command-line value or combination of options: printed as one line, exit status 2."""


#: The flag of each library parameter an :class:`~memforecast.errors.InputError` may name (its ``parameter``):
#: :func:`memforecast.cli.main` shows ``"`threads` must be >= 1"`` as ``"--threads must be >= 1"``
#: (:func:`memforecast.errors.name_parameters`). The one table of flag names: the others below are parts of it.
#: A command whose flag for a parameter differs sets ``parameter_flags`` (``build-grid``: ``points`` is
#: ``--validate``).
PARAMETER_FLAGS = {"threads": "--threads", "out": "--out", "catalog": "--catalog", "columns": "--columns",
                   "strict": "--strict", "gaps": "--gaps", "duty_cycle": "--duty-cycle", "y_axis": "--y",
                   "n_events": "--events", "n_universes": "--universes", "fix": "--fix", "f_start_hz": "--f-start",
                   "resume": "--resume", "replace": "--replace",
                   # the binary (keywords of memforecast.physics.snr.compute_snr and memforecast.physics.params)
                   "mass_msun": "--mass", "q": "--q", "chi1z": "--chi1", "chi2z": "--chi2", "distance_mpc": "--distance",
                   "inclination": "--inclination", "phase": "--phase", "psi": "--psi", "t_c": "--tc",
                   "ra": "--ra", "dec": "--dec", "ecliptic_longitude": "--lambda", "ecliptic_latitude": "--beta",
                   # the grid commands (memforecast.commands.grids)
                   "config": "--config", "mass_points": "--mass-points", "q_points": "--q-points",
                   "chi_points": "--chi-points", "points": "--points", "workers": "--workers",
                   "store=False": "--no-store",
                   # the runs of universes (memforecast.commands.forecast.check_run_bounds, check_run_size)
                   "universes": "--universes", "years": "--years", "chunk": "--chunk",
                   # the grid a lookup or a run uses, and building it on load
                   "grid": "--grid", "build_missing=True": "--build-missing"}
#: Keyword (of :func:`memforecast.physics.snr.compute_snr` and :mod:`memforecast.physics.params`) of each binary flag.
BINARY_FLAGS = {key: PARAMETER_FLAGS[key] for key in ("mass_msun", "q", "chi1z", "chi2z", "distance_mpc", "inclination",
                                                      "phase", "psi", "t_c")}
#: Physics options of ``snr`` and ``bf-noise`` (attribute, flag, default of the direct computation), from
#: :data:`memforecast.commands.snr.PHYSICS_DEFAULTS`: each option ``name`` is the flag ``--name-with-dashes``.
PHYSICS_OPTIONS = tuple((name, "--" + name.replace("_", "-"), default) for name, default in PHYSICS_DEFAULTS.items())
#: The flag of each physics option (how the command line names it in messages).
PHYSICS_FLAGS = {name: flag for name, flag, _ in PHYSICS_OPTIONS}
#: The binary flags and the sky flags of ``waterfall`` (keyword: flag).
BINARY_SKY_FLAGS = {**BINARY_FLAGS, "ra": PARAMETER_FLAGS["ra"], "dec": PARAMETER_FLAGS["dec"]}


def parameter_flags(args):
    """``{parameter: flag}`` of the running command: :data:`PARAMETER_FLAGS` with the command's own
    (``parameter_flags`` of its parser's defaults)."""
    return {**PARAMETER_FLAGS, **getattr(args, "parameter_flags", {})}


def _dest(flag):
    """The argparse attribute of a flag (``--n-cycles`` -> ``n_cycles``)."""
    return flag.lstrip("-").replace("-", "_")


#: The paper's reference binary (:data:`memforecast.physics.params.REFERENCE_BINARY`) under the options' attribute names.
REFERENCE_POINT = {_dest(flag): REFERENCE_BINARY[key] for key, flag in BINARY_SKY_FLAGS.items()}


def _add_binary_arguments(p):
    """The binary's parameters (defaults: the paper's reference point), its waveform and its noise."""
    ref = REFERENCE_POINT
    p.add_argument("--mass", type=float, default=ref["mass"], help="total mass [Msun], detector frame (default 1e6)")
    p.add_argument("--source-frame", action="store_true", help="--mass is source-frame: redshift it with z(d_L), Planck15")
    p.add_argument("--q", type=float, default=ref["q"], help="mass ratio m1/m2 >= 1 (default 1.5)")
    p.add_argument("--chi1", type=float, default=ref["chi1"], help="aligned spin of the heavier hole (default 0.4)")
    p.add_argument("--chi2", type=float, default=ref["chi2"], help="aligned spin of the lighter hole (default 0.4)")
    p.add_argument("--distance", type=float, default=ref["distance"], help="luminosity distance [Mpc] (default 1e4)")
    p.add_argument("--inclination", type=float, default=ref["inclination"], help="inclination [rad] (default pi/3)")
    p.add_argument("--phase", type=float, default=ref["phase"], help="reference phase phi_ref [rad], LAL meaning (default 1)")
    p.add_argument("--psi", type=float, default=ref["psi"], help="polarization angle [rad] (default 0)")
    p.add_argument("--ra", type=float, default=None, help="right ascension, ICRS [rad] (default 0.74)")
    p.add_argument("--dec", type=float, default=None, help="declination, ICRS [rad] (default 0.29)")
    p.add_argument("--lambda", dest="ecl_lon", type=float, default=None, help="ecliptic longitude [rad] (instead of --ra/--dec)")
    p.add_argument("--beta", dest="ecl_lat", type=float, default=None, help="ecliptic latitude [rad] (instead of --ra/--dec)")
    p.add_argument("--tc", type=float, default=0.0, help="merger time [s] since the orbits' start (default 0)")
    # physics options default to None, so that a grid lookup can tell which were given (PHYSICS_OPTIONS)
    p.add_argument("--waveform", help=f"{DEFAULT_MODEL} (default), IMRPhenomTHM or NRHybSur3dq8_CCE")
    p.add_argument("--modes", help="'all' modes of the model (default) or '22'")
    p.add_argument("--memory-terms", help="'all' five balance-law terms (default) or '22' (first term)")
    p.add_argument("--galactic", action="store_true", default=None, help="add the Galactic confusion noise")
    p.add_argument("--years", type=float, help="observation time for the confusion noise [yr] (default 4)")
    _add_galactic_convention_argument(p)
    _add_noise_budget_arguments(p)
    p.add_argument("--n-cycles", type=float, help="(2,2) cycles before the peak in the segment (default 10)")
    p.add_argument("--f-start", type=float, default=None, help="start a longer inspiral at this (2,2) frequency [Hz]")


def _add_galactic_convention_argument(p):
    p.add_argument("--galactic-convention", choices=tuple(GALACTIC_CONVENTIONS), default=None,
                   help=f"what the Galactic fit is a term of (with --galactic; default {DEFAULT_GALACTIC_CONVENTION}: "
                        "the LISA TN's 6-link sensitivity; one-channel: half the foreground, docs/galactic.md)")


def _add_noise_budget_arguments(p):
    p.add_argument("--noise-budget", metavar="NAME",
                   help=f"the instrument's noise budget: {', '.join(NOISE_BUDGETS)} (default {DEFAULT_NOISE_BUDGET}, "
                        "the SciRD requirement; sources in docs/noise.md)")
    p.add_argument("--acc-amplitude", type=float, metavar="A",
                   help="test-mass acceleration noise amplitude [m/s^2/sqrt(Hz)] instead of the budget's")
    p.add_argument("--oms-amplitude", type=float, metavar="A",
                   help="optical-metrology noise amplitude [m/sqrt(Hz)] instead of the budget's")
    p.add_argument("--acc-scale", type=float, metavar="X", help="multiply the acceleration amplitude by X (default 1)")
    p.add_argument("--oms-scale", type=float, metavar="X", help="multiply the OMS amplitude by X (default 1)")
    p.add_argument("--noise-psd", metavar="FILE",
                   help="tabulated instrument PSDs instead of a budget: CSV with columns f_hz,A,E,T [1/Hz] for the "
                        "TDI generation of --tdi, interpolated log-log, never extrapolated (docs/noise.md)")


def _instrument_from_options(options):
    """The :class:`memforecast.physics.noise.InstrumentNoise` of the noise options given (:data:`NOISE_OPTIONS`)."""
    return instrument_from_options(options)


def _executor_from_args(args, scheduler=True):
    """The executor of ``--workers``, ``--threads`` and ``--scheduler`` (:func:`memforecast.runtime.executors.make_executor`):
    the one place the CLI reads them (``scheduler=False``: local processes only, as ``grids validate``)."""
    return make_executor(workers=getattr(args, "workers", None), threads=getattr(args, "threads", None),
                         scheduler=getattr(args, "scheduler", None) if scheduler else None)


def _add_executor_arguments(p):
    """``--workers`` and ``--scheduler``, of every command that runs on an executor (read by :func:`_executor_from_args`)."""
    p.add_argument("--workers", type=int, default=None, help="local processes (default: all cores)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS", help="dask.distributed scheduler address")


def _add_progress_argument(p):
    """``--no-progress``, of every long command."""
    p.add_argument("--no-progress", action="store_true", help="no progress bar (bars go to stderr)")


def _progress(args):
    """The ``progress`` a long command passes (docs/usage.md, "Progress"): ``True``, a tqdm bar on stderr made by
    :func:`memforecast.runtime.progress.as_progress` (the one place the CLI's bars are made), or ``False`` with
    ``--no-progress``."""
    return not getattr(args, "no_progress", False)


def _binary_from_args(args):
    """The binary's checked parameters (:data:`BINARY_FLAGS` keywords) and its sky position, as keyword arguments.

    One check for every command: :func:`memforecast.physics.params.check_parameters`, the rules of
    :class:`~memforecast.physics.params.Binary`, with messages naming the flag.
    """
    values = {key: getattr(args, _dest(flag)) for key, flag in BINARY_FLAGS.items()}
    check_parameters(values, flags=BINARY_FLAGS)
    if args.ecl_lon is not None or args.ecl_lat is not None:
        if args.ra is not None or args.dec is not None:
            raise CliError("give either --ra/--dec or --lambda/--beta, not both")
        if args.ecl_lon is None or args.ecl_lat is None:
            raise CliError("--lambda and --beta go together")
        check_parameters({"ecliptic_latitude": args.ecl_lat, "ecliptic_longitude": args.ecl_lon},
                         flags=PARAMETER_FLAGS)
        sky = dict(ecliptic_longitude=args.ecl_lon, ecliptic_latitude=args.ecl_lat)
    else:
        sky = dict(ra=REFERENCE_POINT["ra"] if args.ra is None else args.ra,
                   dec=REFERENCE_POINT["dec"] if args.dec is None else args.dec)
        check_parameters(sky, flags=PARAMETER_FLAGS)
    return values, sky


def _physics_options(args):
    """``{attribute: value}`` of :data:`PHYSICS_OPTIONS`, the defaults filled in where not given."""
    return {name: default if getattr(args, name, None) is None else getattr(args, name)
            for name, _, default in PHYSICS_OPTIONS}


def _check_seed(args, flag="--seed"):
    check_seed(args.seed, flag)


def _resolve_grid(spec, build_missing=False, progress=True):
    """The :class:`memforecast.commands.GridChoice` ``(label, grid, provenance)`` of ``--grid NAME|PATH`` (a bar
    on stderr, if ``progress``, only while a grid is built)."""
    choice = resolve_grid(spec, build_missing=build_missing, progress=progress)
    _watch_compilation()
    return choice


#: The running command's clean-ups (entered by :func:`main`), where :func:`_watch_compilation` puts its listener.
_command_exits = []


def _watch_compilation():
    """From now until the command ends, say once on stderr when numba starts compiling a memforecast
    kernel (after a plain install: the grid lookups and the statistics, about 25 s); and, first, where
    numba's cache fell back to a temporary directory or to none, that (:func:`memforecast.runtime.resources.numba_cache_notice`).

    Called when a grid is loaded, the step before any kernel runs, so that commands that never look
    up a grid import no numba for it; a no-op after the first call and outside :func:`main`.
    """
    if not _command_exits or getattr(_command_exits[-1], "watching", False):
        return
    notice = numba_cache_notice()
    if notice is not None:  # a read-only install: where numba's cache went and what it costs, once
        print(f"memforecast: {notice}", file=sys.stderr, flush=True)

    def say():
        print(f"memforecast: {compile_notice()}", file=sys.stderr, flush=True)

    _command_exits[-1].watching = True
    _command_exits[-1].enter_context(on_first_compile(say))


def _print_warning(command, message):
    """A warning about the user's input, as one line on stderr (``memforecast CMD: warning: ...``)."""
    print(f"memforecast {command}: warning: {message}", file=sys.stderr)


def _command_name(args):
    return f"grids {args.grids_command}" if args.command == "grids" else args.command


def _interrupted_state(args):
    """What an interrupted command leaves, in a few words (``--out results/: nothing written``)."""
    import os

    note = getattr(args, "interrupted_note", None)
    if note is not None:
        return note() if callable(note) else note
    stage = getattr(args, "stage", None)
    if stage is not None:
        return f"--out {stage.out}: {stage.state()}"
    parts = getattr(args, "grid_parts", None)
    if parts is not None:
        from ..grid.build import tidy_parts

        tidy_parts(parts)
        done = len([n for n in os.listdir(parts) if n.startswith("part-") and n.endswith(".parquet")]) \
            if os.path.isdir(parts) else 0
        if not done:
            return "no finished chunk to keep"
        again = (f"`memforecast grids build {args.name}`" if args.command == "grids"
                 else "the same `memforecast build-grid` command with --resume")
        return f"{done} finished chunk(s) kept in {parts} for resuming; {again} continues the build"
    out = getattr(args, "out", None)
    return f"--out {out}: nothing written" if out else "nothing written"


def _staged(args, command=None, mode="replace"):
    """The command's :class:`~memforecast.runtime.staging.StagedOutput` for ``--out`` (checked now, before any work)."""
    args.stage = StagedOutput(args.out, command or args.command, mode)
    return args.stage

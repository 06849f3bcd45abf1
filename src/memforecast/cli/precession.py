"""``memforecast precession``: what tilted spins do to the memory forecast (:func:`memforecast.commands.run_precession`,
docs/precession.md)."""

from __future__ import annotations

import argparse
import os
import sys

from .common import (CliError, _add_executor_arguments, _add_progress_argument, _executor_from_args, _progress,
                     _staged)
from .population import _add_input_arguments, _check_population_values, _population_inputs
from ..commands.precession import run_precession
from ..population.precession import DEFAULT_MODEL, DEFAULT_ORIENTATIONS, DEFAULT_THRESHOLD, check_waveform
from ..population.tilts import TILT_DISTRIBUTIONS


def _add_precession_parser(subparsers):
    p = subparsers.add_parser(
        "precession", help="precessing against flattened spins: direct SNRs of the events that can matter, "
                           "applied to the universes (corrected Table I and Table V)",
        description="Give every event of the population models spin vectors from a tilt distribution, forecast "
                    "the flattened (z-spin) population on the grid, compute the direct precessing and flattened "
                    "SNR_tot and SNR_mem of every event whose grid SNR_mem exceeds --threshold in some draw, and "
                    "forecast the same universes with each such event's draws scaled by its ratios. Writes "
                    "precession.csv (one row per event computed), precession_forecast.csv (aligned and corrected "
                    "Table I and Table V), precession.json and a figure. Resumable: the events computed are kept in "
                    "<--out>.parts until the study is written. docs/precession.md.",
    )
    p.add_argument("--model", "--waveform", dest="waveform", default=DEFAULT_MODEL, metavar="NAME",
                   help=f"waveform model of the direct SNRs (default {DEFAULT_MODEL}); an aligned model "
                        "(SEOBNRv5HM, ...) only with --tilts aligned")
    p.add_argument("--tilts", default="isotropic", metavar="NAME",
                   help=f"spin directions: {', '.join(TILT_DISTRIBUTIONS)} (default isotropic)")
    p.add_argument("--population", action="append", metavar="NAME", default=None,
                   help="population model, a directory under --catalog (repeat; default every model)")
    p.add_argument("--years", type=int, nargs="+", default=[4, 10], help="mission durations [yr] (default 4 10)")
    p.add_argument("--universes", type=int, default=1000, help="universes per duration (default 1000)")
    p.add_argument("--seed", type=int, default=0, help="random seed of the universes and the spin angles (default 0)")
    p.add_argument("--threshold", type=float, default=DEFAULT_THRESHOLD,
                   help=f"events with a grid SNR_mem above it are computed (default {DEFAULT_THRESHOLD:g}; "
                        "docs/precession.md §3)")
    p.add_argument("--orientations", type=int, default=DEFAULT_ORIENTATIONS,
                   help=f"orientations per event of its ratio (default {DEFAULT_ORIENTATIONS})")
    _add_input_arguments(p)
    _add_executor_arguments(p)
    p.add_argument("--out", metavar="DIR", default="precession", help="output directory (default ./precession)")
    _add_progress_argument(p)
    p.set_defaults(func=_run_precession)


def _run_precession(args):
    if args.tilts not in TILT_DISTRIBUTIONS:
        raise CliError(f"--tilts {args.tilts}: choose one of {', '.join(TILT_DISTRIBUTIONS)}")
    try:
        check_waveform(args.waveform, args.tilts)
    except Exception as error:
        raise CliError(f"--model {args.waveform}: {error}") from None
    for flag, value in (("--threshold", args.threshold), ("--orientations", args.orientations)):
        if not value > 0:
            raise CliError(f"{flag} {value}: give a positive value")
    inputs = argparse.Namespace(**{**vars(args), "model": args.population})
    _check_population_values(inputs)
    stage = _staged(args)
    _, _, models, _ = _population_inputs(inputs)
    if len(inputs.grids) > 1:
        raise CliError("precession takes one --grid")
    parts = os.path.abspath(args.out).rstrip(os.sep) + ".parts"
    args.interrupted_note = lambda: _interrupted_note(args, parts)
    result = run_precession(models, args.waveform, args.tilts, inputs.grids[0][1], args.years, args.universes,
                            args.seed, threshold=args.threshold, orientations=args.orientations,
                            progress=_progress(args), executor=_executor_from_args(args), parts_dir=parts,
                            notify=lambda text: print(text, file=sys.stderr, flush=True))
    with stage:
        paths = [stage.final(p) for p in result.write(stage.path)]
        stage.commit()
    _remove_parts(parts)
    print(result.text())
    print(f"wrote {', '.join(paths)}")
    return 0


def _interrupted_note(args, parts):
    """What an interruption leaves: ``--out`` as it was, and the events computed, kept for the same command."""
    done = sum(name.startswith("event-") and name.endswith(".json")
               for _, _, names in os.walk(parts) for name in names) if os.path.isdir(parts) else 0
    kept = (f"; {done} computed event(s) kept in {parts}: the same command continues the study" if done
            else "; no event computed yet")
    return f"--out {args.stage.out}: {args.stage.state()}{kept}"


def _remove_parts(parts):
    """The stored events, once the study is written (nothing else is in that directory)."""
    import shutil

    if os.path.isdir(parts):
        shutil.rmtree(parts, ignore_errors=True)

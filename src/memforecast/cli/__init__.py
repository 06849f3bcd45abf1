"""Command-line interface: ``memforecast <command> ...``.

The only package that parses arguments or prints.  ``main(argv)`` returns the
exit status, so it can be tested directly (gwpy's ``create_parser`` + ``main``
pattern).  Each command's parser and the mapping of its arguments onto
:mod:`memforecast.commands` sit together in one module of this package
(docs/design.md §2.26); what they share is in :mod:`memforecast.cli.common`.

May import: every other layer; it is the top of the one-way graph (docs/design.md §3), and nothing
imports it but ``memforecast.__main__``.
"""

from __future__ import annotations

import argparse
import contextlib
import logging
import sys
import threading
import traceback
import warnings

from .. import __version__
from ..runtime import resources as _resources

_resources.defer_numba_notice()  # the kernels are defined as the commands import; _watch_compilation says it once
from ..errors import (InputError, MemforecastWarning, ResourceError, is_resource_error, name_parameters,
                      named_parameters)
from ..runtime.staging import INTERRUPTED_STATUS
from .catalogs import _add_synth_catalogs_parser
from .common import (BINARY_FLAGS, BINARY_SKY_FLAGS, PARAMETER_FLAGS, PHYSICS_FLAGS, PHYSICS_OPTIONS,  # noqa: F401
                     REFERENCE_POINT, CliError, _command_exits, _command_name, _interrupted_state, _print_warning,
                     parameter_flags)
from .forecast import _add_forecast_parser
from .grids import _add_build_grid_parser, _add_compile_parser, _add_grids_parser
from .maps import _add_waterfall_parser
from .precession import _add_precession_parser
from .report import _add_report_parser
from .snr import _add_snr_parser
from .studies import _add_bf_noise_parser, _add_fisher_parser, _add_precision_parser, _add_thresholds_parser
from ..runtime import parallel, staging

__all__ = ["main", "create_parser", "CliError", "PARAMETER_FLAGS", "PHYSICS_FLAGS", "BINARY_FLAGS",
           "REFERENCE_POINT"]


def create_parser():
    """The argument parser of ``memforecast``."""
    parser = argparse.ArgumentParser(
        prog="memforecast",
        description="Forecasts of LISA detections of gravitational-wave displacement memory from MBHB mergers.",
    )
    parser.add_argument("--version", action="version", version=f"memforecast {__version__}")
    parser.add_argument("-v", "--verbose", action="count", default=0,
                        help="more log output, and the traceback of an input error too")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    _add_snr_parser(subparsers)
    _add_build_grid_parser(subparsers)
    _add_forecast_parser(subparsers)
    _add_synth_catalogs_parser(subparsers)
    _add_thresholds_parser(subparsers)
    _add_waterfall_parser(subparsers)
    _add_bf_noise_parser(subparsers)
    _add_report_parser(subparsers)
    _add_fisher_parser(subparsers)
    _add_precision_parser(subparsers)
    _add_precession_parser(subparsers)
    _add_grids_parser(subparsers)
    _add_compile_parser(subparsers)
    return parser


def main(argv=None):
    """Run ``memforecast``; return the exit status."""
    parser = create_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.WARNING - 10 * min(args.verbose, 2), format="%(levelname)s %(name)s: %(message)s")
    if args.command is None:
        parser.print_help()
        return 0
    show_warning = warnings.showwarning

    def show_package_warning(message, category, filename, lineno, file=None, line=None):
        if issubclass(category, MemforecastWarning):  # our own: one line, like the errors
            _print_warning(args.command, message)
        else:
            show_warning(message, category, filename, lineno, file, line)

    warnings.showwarning = show_package_warning

    def report_interrupt():
        print(f"memforecast {_command_name(args)}: interrupted; {_interrupted_state(args)}", file=sys.stderr,
              flush=True)

    try:
        # the program itself (not a caller's test): a signal after the command's end changes nothing,
        # so it is ignored rather than cutting the exit short
        with staging.interrupt_handlers(report_interrupt, ignore_after=argv is None), \
                contextlib.ExitStack() as exits:
            _command_exits.append(exits)
            try:
                return args.func(args)
            finally:
                _command_exits.pop()
    except KeyboardInterrupt:  # SIGINT or SIGTERM: children stopped, one line, status 130
        return _interrupted(report_interrupt)
    except RuntimeError as error:
        # an interruption inside a class body's __set_name__ (e.g. while matplotlib is imported) reaches us
        # wrapped in a RuntimeError whose cause is the KeyboardInterrupt: it is still an interruption
        if not _caused_by_interrupt(error):
            raise
        return _interrupted(report_interrupt)
    except InputError as error:  # bad input: one line; anything else is a bug and keeps its traceback
        return _report_error(args, error)
    except OSError as error:  # a full disk, a quota, a permission: one line, the path and the fix
        if not is_resource_error(error):
            raise
        return _report_error(args, ResourceError.from_os_error(error))
    finally:
        warnings.showwarning = show_warning



def _caused_by_interrupt(error):
    """Whether ``error``'s chain of causes and contexts holds a ``KeyboardInterrupt`` (SIGINT or SIGTERM)."""
    seen = set()
    while error is not None and id(error) not in seen:
        if isinstance(error, KeyboardInterrupt):
            return True
        seen.add(id(error))
        error = error.__cause__ or error.__context__
    return False


def _interrupted(report_interrupt):
    """Stop the children and report the interruption in one line; exit status 130."""
    parallel.stop_children()
    if not staging.claim_interrupt():  # the watchdog is reporting it and ending the process
        threading.Event().wait(10)
    report_interrupt()
    return INTERRUPTED_STATUS


def _report_error(args, error):
    """Print ``error`` (an :class:`~memforecast.errors.InputError`, or a :class:`~memforecast.errors.ResourceError`
    made from an ``OSError``) as one line, its parameters spelt as the command's flags; return exit status 2."""
    if args.verbose:
        traceback.print_exc()
    named = named_parameters(error)
    flags = {key: flag for key, flag in parameter_flags(args).items() if key.partition("=")[0] in named}
    print(f"memforecast {args.command}: error: {name_parameters(str(error), flags)}", file=sys.stderr)
    return 2

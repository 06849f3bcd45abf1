"""``memforecast snr``: one binary's SNRs, computed directly or looked up in a grid
(:func:`memforecast.physics.snr.compute_snr`, :func:`memforecast.commands.snr_from_grid`)."""

from __future__ import annotations

import json
import math

from .common import (PHYSICS_FLAGS, REFERENCE_POINT, CliError, _add_binary_arguments, _binary_from_args,
                     _instrument_from_options, _physics_options, _resolve_grid)
from ..commands import grid_contradictions, snr_from_grid
from ..physics.noise import TDI_GENERATIONS
from ..errors import InputError
from ..physics.params import check_spin_vector
from ..physics.waveforms import model_modes


def _add_snr_parser(subparsers):
    p = subparsers.add_parser(
        "snr", help="SNR_tot, SNR_mem and log10 Bayes factor of one binary",
        description="Direct SNR of one binary (oscillatory + memory, memory alone) in LISA TDI A, E, T. "
                    "Defaults are the paper's reference point.",
        conflict_handler="resolve",  # --chi1, --chi2 and --memory-terms below replace the shared ones
    )
    _add_binary_arguments(p)
    for flag, number in (("--chi1", "1"), ("--chi2", "2")):
        p.add_argument(flag, nargs="+", type=float, default=[REFERENCE_POINT[flag[2:]]], metavar="X",
                       help=f"spin of the {'heavier' if number == '1' else 'lighter'} hole: one number (along L, "
                            "default 0.4) or the vector X Y Z in the L0 frame at the reference frequency "
                            "(in-plane components need a precessing --waveform, SEOBNRv5PHM or IMRPhenomTPHM)")
    p.add_argument("--memory-terms", help="'all' five balance-law terms (the aligned models' default), '22' (first "
                                          "term) or 'energy-flux' (the full sum, every memory mode; the precessing "
                                          "models' default)")
    p.add_argument("--tdi", help="TDI generation, 2.0 (default) or 1.5")
    p.add_argument("--grid", nargs="?", const="default", default=None, metavar="NAME|PATH",
                   help="look the SNRs up in a grid (a name of `memforecast grids list` or a file; the shipped default "
                        "without a value) instead of computing them; the physics are then the grid's, and an option "
                        "that contradicts them is refused")
    p.add_argument("--build-missing", action="store_true", help="build a named grid that is not in the cache yet")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=_run_snr)


def _spin_flags(args):
    """``--chi1``, ``--chi2`` as given: the z components go back into ``args`` (checked with the binary), and the
    vectors are returned as ``{"chi1": (x, y, z), ...}`` for those given with three components."""
    vectors = {}
    for name in ("chi1", "chi2"):
        given = getattr(args, name)
        if len(given) not in (1, 3):
            raise CliError(f"--{name} takes one number (the spin along L) or three (X Y Z), got {len(given)}")
        if len(given) == 3:
            try:
                vectors[name] = check_spin_vector(tuple(given), name)
            except InputError as error:
                raise CliError(f"--{name} {' '.join(f'{v:g}' for v in given)}: {error}") from None
        setattr(args, name, given[-1])
    return vectors


def _run_snr(args):
    from ..physics.snr import compute_snr

    vectors = _spin_flags(args)
    values, sky = _binary_from_args(args)
    if args.grid is not None:
        inplane = [f"--{name}" for name, v in vectors.items() if v[0] or v[1]]
        if inplane:
            raise CliError(f"{' and '.join(inplane)} in-plane components: a grid holds aligned spins only; "
                           "compute directly (without --grid) with a precessing --waveform")
        return _snr_from_grid(args, values, sky)
    options = _physics_options(args)
    for name, vector in vectors.items():
        del values[name + "z"]
    result = compute_snr(
        **values, **vectors, model=options["waveform"], modes=options["modes"], memory_terms=args.memory_terms,
        tdi=options["tdi"], galactic=options["galactic"], observation_years=options["years"],
        galactic_convention=options["galactic_convention"], noise_budget=_instrument_from_options(options),
        mass_frame="source" if args.source_frame else "detector", n_cycles=options["n_cycles"],
        f_start_hz=options["f_start"], **sky,
    )
    if args.json:
        print(json.dumps(result.to_dict(), sort_keys=True))
    else:
        print(f"waveform          {result.model} {result.model_version} (modes {result.modes}, memory terms {','.join(result.terms_used)})")
        print(f"detector mass     {result.mass_msun:.6g} Msun   (z = {result.redshift:.4g})")
        print(f"SNR_tot           {result.snr_tot:.6g}")
        print(f"SNR_mem           {result.snr_mem:.6g}")
        print(f"SNR_osc           {result.snr_osc:.6g}")
        print(f"log10 B (mean)    {result.log10_bayes_factor:.6g}")
        if result.noise is not None:  # not the default SciRD budget
            print(f"instrument noise  {_instrument_from_options(options).describe()}")
        if result.memory_terms == "energy-flux":
            print("SNR_mem per memory mode (l, m), each alone:")
            for (l, m), value in result.snr_mem_modes.items():
                print(f"  ({l}, {m:+d})        {value:.6g}")
    return 0


def _check_physics_values(args):
    """The physics options given, checked as the direct computation checks them (before a grid is read)."""
    from ..physics.memory import MEMORY_TERM_SETS

    options = _physics_options(args)
    model_modes(options["waveform"], options["modes"])  # unknown model or mode selection: InputError
    if options["memory_terms"] not in MEMORY_TERM_SETS:
        raise CliError(f"--memory-terms {options['memory_terms']!r}: use 'all' (5-term formula), '22' (first term) "
                       "or 'energy-flux' (the full sum)")
    if str(options["tdi"]) not in TDI_GENERATIONS:
        raise CliError(f"--tdi {options['tdi']!r}: unknown TDI generation; use '1.5' or '2.0'")
    for flag, value in (("--years", options["years"]), ("--n-cycles", options["n_cycles"]),
                        ("--f-start", options["f_start"])):
        if value is not None and not (math.isfinite(value) and value > 0):
            raise CliError(f"{flag} {value:g} must be > 0")
    _instrument_from_options(options)  # an unknown budget, a bad amplitude or a bad table: InputError


def _grid_contradictions(args, meta):
    """The physics options given on the command line that a grid's metadata contradicts, named by their flags
    (:func:`memforecast.commands.grid_contradictions`)."""
    return grid_contradictions(meta, {name: getattr(args, name, None) for name in PHYSICS_FLAGS}, PHYSICS_FLAGS)


def _snr_from_grid(args, values, sky):
    """``snr --grid``: :func:`memforecast.commands.snr_from_grid` after the options are checked against the grid."""
    _check_physics_values(args)
    grid = _resolve_grid(args.grid, args.build_missing)[1]
    refused = _grid_contradictions(args, grid.meta)
    if refused:
        raise CliError(f"{refused[0]} ({grid.path}); drop the option, give a grid built with it "
                       f"(--grid PATH), or compute directly without --grid"
                       + (f"; {len(refused) - 1} more option(s) contradict the grid" if len(refused) > 1 else ""))
    result = snr_from_grid(grid, **values, **sky, mass_frame="source" if args.source_frame else "detector")
    if args.json:
        print(json.dumps(result.to_dict(), sort_keys=True))
    else:
        print(f"grid              {grid.describe()}")
        print(f"detector mass     {result.mass_msun:.6g} Msun   (z = {result.redshift:.4g})")
        print(f"SNR_tot           {result.snr_tot:.6g}")
        print(f"SNR_mem           {result.snr_mem:.6g}")
        print(f"SNR_osc           {result.snr_osc:.6g}")
        print(f"log10 B (mean)    {result.log10_bayes_factor:.6g}")
    return 0

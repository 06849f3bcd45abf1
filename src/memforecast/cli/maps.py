"""``memforecast waterfall``: waterfall and detectability maps (:func:`memforecast.commands.run_waterfall`)."""

from __future__ import annotations

import numpy as np

from ..physics.waveforms import DEFAULT_MODEL
from .common import (BINARY_SKY_FLAGS, REFERENCE_POINT, CliError, _add_progress_argument, _dest, _progress,
                     _resolve_grid, _staged)
from ..commands import run_waterfall
from ..physics.params import check_parameters


def _add_waterfall_parser(subparsers):
    p = subparsers.add_parser(
        "waterfall", help="waterfall / detectability map over mass and q (or redshift)",
        description="Filled log-scale contours of SNR_mem, SNR_tot or P(log10 B > 2) over detector-frame mass "
                    "[1e4, 1e8] Msun and q in [1, 8] (or source-frame mass and redshift in [0.1, 20] with --y "
                    "redshift, q = 1), the other parameters at the paper's reference point unless given. Writes "
                    "PNG, PDF and the table as CSV.",
    )
    p.add_argument("--y", choices=("q", "redshift"), default="q", help="vertical axis (default q)")
    p.add_argument("--quantity", choices=("snr_mem", "snr_tot", "p_detect"), default="snr_mem",
                   help="what to draw (default snr_mem); p_detect is the detectability map")
    source = p.add_mutually_exclusive_group()
    source.add_argument("--grid", nargs="?", const="default", default="default", metavar="NAME|PATH",
                        help="look the SNRs up in a grid (default: the shipped grid)")
    p.add_argument("--build-missing", action="store_true", help="build a named grid that is not in the cache yet")
    source.add_argument("--direct", action="store_true", help="compute every point directly (needs pyseobnr)")
    p.add_argument("--bf-noise", choices=("gaussian", "paper", "mean"), default="gaussian",
                   help="spread of log10 B for p_detect (default gaussian)")
    p.add_argument("--points", type=int, nargs=2, metavar=("NX", "NY"), default=None,
                   help="points along mass and y (default 61 36 from a grid, 21 12 direct)")
    p.add_argument("--model", default=DEFAULT_MODEL, help=f"waveform model of --direct (default {DEFAULT_MODEL})")
    ref = REFERENCE_POINT
    for flag, key, unit in (("--mass", "mass", "detector-frame total mass of the reference marker [Msun]"),
                            ("--q", "q", "mass ratio (the fixed q of --y redshift, default 1 there)"),
                            ("--chi1", "chi1", "aligned spin 1"), ("--chi2", "chi2", "aligned spin 2"),
                            ("--distance", "distance", "luminosity distance of --y q [Mpc]"),
                            ("--inclination", "inclination", "[rad]"), ("--phase", "phase", "phi_ref [rad]"),
                            ("--psi", "psi", "[rad]"), ("--ra", "ra", "ICRS right ascension [rad]"),
                            ("--dec", "dec", "ICRS declination [rad]")):
        p.add_argument(flag, type=float, default=None, help=f"{unit} (default {ref[key]:g})")
    p.add_argument("--tc", type=float, default=0.0, help="merger time [s] (constellation orientation; default 0)")
    p.add_argument("--out", metavar="DIR", default="waterfalls", help="output directory (default ./waterfalls)")
    _add_progress_argument(p)
    p.set_defaults(func=_run_waterfall)


def _waterfall_fixed(args):
    """The parameters given off the map's axes, checked as every binary is (:func:`memforecast.physics.params.check_parameters`)."""
    fixed = {"t_c": args.tc}
    for key, flag in BINARY_SKY_FLAGS.items():
        value = getattr(args, _dest(flag))
        if value is not None:
            fixed[key] = value
    check_parameters(fixed, flags=BINARY_SKY_FLAGS)
    return fixed


def _run_waterfall(args):
    fixed = _waterfall_fixed(args)
    n_x, n_y = args.points or ((21, 12) if args.direct else (61, 36))
    if min(n_x, n_y) < 2:
        raise CliError(f"--points {n_x} {n_y}: a map needs at least 2 x 2 points")
    stage = _staged(args, mode="merge")
    grid = None if args.direct else _resolve_grid(args.grid, args.build_missing, _progress(args))
    result = run_waterfall(args.y, grid=grid, direct=args.direct, points=(n_x, n_y), bf_noise=args.bf_noise,
                           fixed=fixed, model=args.model, progress=_progress(args))
    with stage:
        paths = result.write(stage.path, args.quantity)
        stage.commit()
    paths = [stage.final(p) for p in paths]
    wmap = result.map
    values = wmap.quantity(args.quantity)
    print(f"{args.quantity} over {n_x} x {n_y} points from {wmap.source}: range {np.nanmin(values):.3g} .. "
          f"{np.nanmax(values):.3g}" + (f"; {wmap.n_outside} points outside the grid (blank)" if wmap.n_outside else ""))
    print(f"wrote {', '.join(paths)}")
    return 0

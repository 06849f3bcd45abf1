"""``memforecast synth-catalogs``: the synthetic presets' catalogue files
(:func:`memforecast.commands.run_synth_catalogs`)."""

from __future__ import annotations

from .common import CliError, _check_seed, _staged
from ..commands import run_synth_catalogs


def _add_synth_catalogs_parser(subparsers):
    from ..population.catalogs.synthetic import DEFAULT_YEARS, calibration_sentence

    p = subparsers.add_parser(
        "synth-catalogs", help="write the synthetic population presets' 1-year catalogue files",
        description="Draw the synthetic presets {light,heavy}-{short,delays}-{sn,nosn} (memforecast.population.catalogs."
                    "synthetic) as 1-year Parquet files, one directory per model. The defaults regenerate the "
                    "shipped catalogs/ (bit for bit on an AVX-512 CPU, within 1e-14 relative on others; "
                    "docs/reproducibility.md). " + calibration_sentence(),
    )
    p.add_argument("--out", default="catalogs", help="output directory (default catalogs)")
    p.add_argument("--years", type=int, default=None, help=f"1-year files per model (default {DEFAULT_YEARS})")
    p.add_argument("--seed", type=int, default=None, help="random seed (default: the shipped files' seed)")
    p.add_argument("--model", action="append", metavar="NAME", help="only this preset (repeatable)")
    p.set_defaults(func=_run_synth_catalogs)


def _run_synth_catalogs(args):
    if args.years is not None and args.years < 1:
        raise CliError(f"--years must be >= 1, got {args.years}")
    if args.seed is not None:
        _check_seed(args)
    catalogs = run_synth_catalogs(args.model, years=args.years, seed=args.seed)
    stage = _staged(args, mode="merge")
    with stage:
        catalogs.write(stage.path, recorded_out=args.out)
        stage.commit()
    print(catalogs.text(args.out))
    return 0

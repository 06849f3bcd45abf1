"""``memforecast report``: the science-report bundle (:func:`memforecast.commands.run_report`)."""

from __future__ import annotations

from .common import CliError, _add_progress_argument, _progress, _resolve_grid, _staged
from .population import _add_population_arguments, _check_population_values, _check_run_size, _population_inputs
from ..commands.report import run_report


def _add_report_parser(subparsers):
    p = subparsers.add_parser(
        "report", help="the science-report bundle: forecasts, waterfalls, detectability maps, tables, index.md",
        description="Run the forecasts of all models (4 and 10 years), the waterfalls and detectability maps at "
                    "the paper's reference point, the threshold and precision tables and (with pyseobnr) the "
                    "Bayes-factor noise study, and write them into DIR with an index.md.",
    )
    p.add_argument("--out", metavar="DIR", default="report", help="output directory (default ./report)")
    _add_population_arguments(p, default_years=[4, 10])
    p.add_argument("--points", type=int, nargs=2, default=[61, 36], metavar=("NX", "NY"),
                   help="points of each map (default 61 36)")
    p.add_argument("--realizations", type=int, default=5000, help="noise-study realisations per distance (default 5000)")
    p.add_argument("--no-noise-study", action="store_true", help="skip the Bayes-factor noise study")
    p.add_argument("--systematics", nargs="+", metavar="NAME", default=None,
                   help="add a systematics section: the same universes on each of these grids (names or files)")
    p.add_argument("--systematics-model", metavar="NAME", default=None,
                   help="model of the systematics figure (default: the one whose P(max SNR_mem > 20) differs most)")
    _add_progress_argument(p)
    p.set_defaults(func=_run_report)


def _run_report(args):
    import time

    start = time.perf_counter()
    _check_population_values(args)
    stage = _staged(args)
    _, _, models, _ = _population_inputs(args)
    if len(args.grids) > 1:
        raise CliError("report takes one --grid; compare grids with --systematics NAME...")
    years = sorted(set(args.years))
    _check_run_size(args, models, years, 1 + len(args.systematics or ()))
    systematics = [_resolve_grid(s, args.build_missing, _progress(args)) for s in args.systematics] if args.systematics else None
    with stage:
        report = run_report(stage.path, models, args.grids[0], years, args.universes, args.seed, args.bf_noise,
                            tuple(args.points), not args.no_noise_study, args.realizations, catalog=args.catalog,
                            columns=args.columns, strict=args.strict, systematics=systematics,
                            systematics_model=args.systematics_model,
                            progress=_progress(args))
        stage.commit()
    index = stage.final(report.index_path)
    stages = ", ".join(f"{k} {v:.1f} s" for k, v in report.timings.items())
    print(f"wrote {index} and {len(report.files)} files in {time.perf_counter() - start:.0f} s ({stages})")
    return 0

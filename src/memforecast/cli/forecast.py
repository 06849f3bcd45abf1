"""``memforecast forecast``, and with several ``--grid`` its systematics table
(:func:`memforecast.commands.run_forecasts`, :func:`memforecast.commands.run_systematics`)."""

from __future__ import annotations

import numpy as np

from ..physics.gaps import GAP_MODELS
from .common import CliError, _add_progress_argument, _progress, _staged
from .population import (_add_population_arguments, _check_population_values, _check_run_size, _gap_setting,
                         _population_inputs)
from ..commands import run_forecasts, run_systematics
from ..commands.forecast import check_chunk
from ..report.outputs import prepare_writing


def _add_forecast_parser(subparsers):
    p = subparsers.add_parser(
        "forecast", help="population forecast: detections, loud memories, cumulative Bayes factors",
        description="Forecast population models: N universes of T years (distinct 1-year files, fresh extrinsic "
                    "parameters), SNRs from a grid, counts with SNR_tot > 8, SNR_mem > 3 and > 5 (median and 2.5/97.5 "
                    "%), P(max SNR_mem > x), the detected events needed for log10 B > 2. Without arguments: the "
                    "4-year forecast of all shipped synthetic presets on the shipped grid.",
    )
    which = p.add_mutually_exclusive_group()
    which.add_argument("--model", action="append", metavar="NAME",
                       help="model to forecast (a directory name under --catalog; repeat for several)")
    which.add_argument("--all", action="store_true", help="every model under --catalog (the default)")
    _add_population_arguments(p, default_years=[4])
    p.add_argument("--gaps", metavar="MODEL|FILE", default=None,
                   help="data gaps: a named model (lisa-gap-realistic: the lisa-gap package's planned and unplanned "
                        f"gaps, ~{100 * GAP_MODELS['lisa-gap-realistic'].expected_duty_cycle:.0f} %% duty cycle), none (default, the paper's convention), or a CSV file with a "
                        "header start_s,end_s of gaps in mission time [s]; docs/gaps.md")
    p.add_argument("--duty-cycle", type=float, default=None, metavar="F",
                   help="random data gaps with lisa-gap-realistic's length mix, their rates scaled to a duty cycle F "
                        "(e.g. 0.75); docs/gaps.md")
    p.add_argument("--orderings", type=int, default=500,
                   help="random orderings of the detected events per universe (default 500)")
    p.add_argument("--chunk", type=int, default=None, metavar="N",
                   help="catalogue events prepared and evaluated at once (default 50000); fewer hold less memory, "
                        "the numbers do not depend on it")
    p.add_argument("--out", metavar="DIR", default="forecast",
                   help="output directory for tables, figures and the JSON record (default ./forecast)")
    _add_progress_argument(p)
    p.set_defaults(func=_run_forecast)


def _print_population_summary(run, models):
    """What validation and the grid's range did to each model's events: drops, swaps, paths not read."""
    from ..population.catalogs import describe_skipped

    if getattr(models, "skipped", None):
        print(f"{models.root}: not read: {describe_skipped(models.skipped)}")
    reported = set()
    for r in run.results:
        if r.model.name in reported:
            continue
        reported.add(r.model.name)
        drops = r.population.drop_summary()
        line = f"{r.model.name}: {r.model.n_read} events in {r.model.n_files} files"
        if drops:
            details = ", ".join(f"{k} {v}" for k, v in sorted(drops.items()))
            line += (f"; dropped {sum(drops.values())} ({100 * r.population.dropped_fraction:.1f} %): {details}")
        if r.model.n_swapped:
            line += f"; m1 < m2 swapped in {r.model.n_swapped}"
        if r.model.skipped:
            line += f"; not read: {describe_skipped(r.model.skipped)}"
        print(line)


def _run_forecast(args):
    if args.orderings < 1:
        raise CliError(f"--orderings must be >= 1, got {args.orderings}")
    _check_population_values(args)
    check_chunk(args.chunk)
    _gap_setting(args)  # a bad --gaps or --duty-cycle stops here, before any reading
    with _staged(args) as stage:
        return _forecast_into(args, stage)


def _forecast_into(args, stage):
    """``forecast`` after its values are checked: the work, written into ``stage``."""
    import time

    start = time.perf_counter()
    root, columns, models, grid = _population_inputs(args)
    read_time = time.perf_counter() - start
    years = sorted(set(args.years))
    _check_run_size(args, models, years, len(args.grids))
    if len(args.grids) > 1:
        return _run_systematics(args, root, columns, models, years, stage)
    # while the models' processes work, this one sets up the figure drawing that follows
    forecast = run_forecasts(models, args.grids[0], years, args.universes, args.seed, args.bf_noise,
                             args.orderings, gaps=_gap_setting(args), catalog=root, columns=columns,
                             strict=args.strict, progress=_progress(args), while_waiting=prepare_writing,
                             chunk=args.chunk)
    run = forecast.run
    start = time.perf_counter()
    paths = forecast.write(stage.path)
    text = forecast.text()
    stage.commit()
    run.timings["write"] = time.perf_counter() - start
    run.timings["read"] = read_time
    print(f"grid: {grid.describe()}")
    print(text)
    _print_population_summary(run, models)
    for r in (r for r in run.results if r.summary["n_bf_spread_held"]):
        n_held, n_det = r.summary["n_bf_spread_held"], int(r.per_universe["n_detected"].sum())
        print(f"{r.model.name} {r.years} yr: the paper's spread k(M) was held constant outside 1e5-1e7 Msun for "
              f"{n_held} of {n_det} detected events over the universes ({100 * n_held / n_det:.1f} %)")
    for line in _gap_lines(run.results):
        print(line)
    stages = ", ".join(f"{k} {v:.2f} s" for k, v in run.timings.items())
    print(f"time per stage: {stages}")
    print(f"wrote {len(paths)} files to {args.out}/ (forecast.csv, forecast.tex, forecast.json, figures)")
    return 0


def _share(fraction):
    """`` (16.0 %)``, or nothing where there was nothing to lose (0 of 0)."""
    return "" if not np.isfinite(fraction) else f" ({100 * fraction:.1f} %)"


def _gap_lines(results):
    """The summary's lines on data gaps: per model and duration, the draws they touched and removed."""
    lines = []
    for r in results:
        g = r.summary.get("gaps")
        if g is None:
            continue
        lines.append(f"{r.model.name} {r.years} yr, gaps {r.gaps.label} (duty cycle {g['gap_duty_cycle_mean']:.3f} "
                     f"[{g['gap_duty_cycle_lo']:.3f}, {g['gap_duty_cycle_hi']:.3f}]): over {r.n_universes} universes "
                     f"{g['gap_segment_hit']} draws had a gap on their segment, {g['gap_memory_lost']} lost their "
                     f"memory, {g['gap_detected_lost']} fell below SNR_tot 8; SNR_mem > 3 lost "
                     f"{g['gap_mem_gt_3_lost']} of {g['nogap_mem_gt_3']}{_share(g['gap_mem_gt_3_lost_fraction'])}, "
                     f"> 5 lost {g['gap_mem_gt_5_lost']} of {g['nogap_mem_gt_5']}{_share(g['gap_mem_gt_5_lost_fraction'])}")
    return lines


def _run_systematics(args, root, columns, models, years, stage):
    """``forecast --grid A --grid B ...``: the same universes on each grid, side by side."""
    systematics = run_systematics(args.grids, models, years, args.universes, args.seed, args.bf_noise,
                                  args.orderings, gaps=_gap_setting(args), catalog=root, columns=columns,
                                  strict=args.strict, progress=_progress(args), chunk=args.chunk)
    paths, text = systematics.write(stage.path)
    stage.commit()
    for label, grid, _ in args.grids:
        print(f"grid {label}: {grid.describe()}")
    print(text)
    print(f"wrote {len(paths)} files to {args.out}/ (systematics.csv, .md, .tex, .txt, .json, figure)")
    return 0

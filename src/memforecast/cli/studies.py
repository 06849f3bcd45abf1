"""The studies of the paper's approximations: ``memforecast thresholds``, ``bf-noise``, ``fisher`` and
``precision`` (:func:`memforecast.commands.run_thresholds`, :func:`~memforecast.commands.run_noise_study`,
:func:`~memforecast.commands.run_fisher`, :func:`~memforecast.commands.run_precision`)."""

from __future__ import annotations

import argparse
import json
import math

import numpy as np

from .common import (CliError, _add_binary_arguments, _add_executor_arguments, _add_progress_argument, _binary_from_args,
                     _check_seed,
                     _executor_from_args, _instrument_from_options, _physics_options, _progress, _staged)
from .population import _add_input_arguments, _check_population_values, _population_inputs
from ..commands import run_fisher, run_noise_study, run_precision, run_thresholds
from ..physics.params import FISHER_PARAMETERS as PARAMETERS


def _add_thresholds_parser(subparsers):
    p = subparsers.add_parser(
        "thresholds", help="SNR_mem detection thresholds of a log10 B dispersion model (paper Table III)",
        description="For M = 1e5, 1e6, 1e7 Msun: the SNR_mem below which log10 B > 2 happens with probability "
                    "< Phi(-1) = 16 % (< Phi(-2) = 2.3 %) and above which it fails with that probability, for the "
                    "chosen dispersion model; and the SNR_mem needed for 25-5 % amplitude precision "
                    "(delta_gamma = 2.5 SNR_mem^-1.1) beside the paper's Table IV.",
    )
    p.add_argument("--bf-noise", choices=("paper", "gaussian"), default="paper",
                   help="spread of log10 B: the paper's measured k(M) SNR_mem, or SNR_mem / ln 10 (default paper)")
    p.add_argument("--json", action="store_true", help="print JSON instead of Markdown")
    p.add_argument("--out", metavar="DIR", default="thresholds",
                   help="directory for the tables as Markdown, LaTeX and CSV (default ./thresholds)")
    p.set_defaults(func=_run_thresholds)


def _run_thresholds(args):
    stage = _staged(args)
    result = run_thresholds(args.bf_noise)
    print(json.dumps(result.to_dict(), sort_keys=True) if args.json else result.text())
    with stage:
        paths = [stage.final(p) for p in result.write(stage.path)]
        stage.commit()
    if not args.json:
        print(f"\nwrote {', '.join(paths)}")
    return 0


def _add_bf_noise_parser(subparsers):
    p = subparsers.add_parser(
        "bf-noise", help="noise study of the Bayes-factor approximation (needs pyseobnr)",
        description="Draw Gaussian noise realisations coloured by the PSD (independently per TDI channel, in the "
                    "frequency domain), add them to the injected binary, and evaluate Delta log10 L = log10 "
                    "L(o+mem) - log10 L(o) at the injection; over a series of distances fit mean vs SNR_mem^2 and "
                    "sd vs SNR_mem; on memory-free data measure the false-detection rate. Binary defaults: the "
                    "paper's reference point.",
    )
    _add_binary_arguments(p)
    p.add_argument("--realizations", type=int, default=5000, help="noise realisations per distance (default 5000)")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--distances", type=float, nargs="+", default=None, metavar="MPC",
                   help="distance series [Mpc] (default: the distances of SNR_mem = 1, 1.5, 2, 3, 4, 5, 6, 8, 10)")
    p.add_argument("--json", action="store_true", help="print the fitted numbers as one JSON object")
    p.add_argument("--out", metavar="DIR", default="bf-noise", help="output directory of the figure and table "
                   "(default ./bf-noise)")
    _add_progress_argument(p)
    p.set_defaults(func=_run_bf_noise)


def _run_bf_noise(args):
    from ..physics.bfnoise import MIN_REALISATIONS

    values, sky = _binary_from_args(args)
    options = _physics_options(args)
    _check_seed(args)
    if args.realizations < MIN_REALISATIONS:
        raise CliError(f"--realizations {args.realizations}: give at least {MIN_REALISATIONS} (the study fits a mean "
                       "and a spread)")
    stage = _staged(args)
    result = run_noise_study(
        **values, **sky, realisations=args.realizations, seed=args.seed, distances_mpc=args.distances,
        model=options["waveform"], modes=options["modes"], memory_terms=options["memory_terms"],
        mass_frame="source" if args.source_frame else "detector", n_cycles=options["n_cycles"],
        f_start_hz=options["f_start"], galactic=options["galactic"], observation_years=options["years"],
        galactic_convention=options["galactic_convention"], noise_budget=_instrument_from_options(options),
        progress=_progress(args) and not args.json)
    with stage:
        paths = result.write(stage.path)
        stage.commit()
    paths = [stage.final(p) for p in paths]
    study = result.study
    if args.json:
        print(json.dumps(result.to_dict(), sort_keys=True))
        return 0
    print(f"mean slope        {study.mean_slope:.5f} +- {study.mean_slope_err:.5f}   (Gaussian noise: 1/(2 ln 10) = 0.21715)")
    print(f"sd coefficient    {study.sd_coefficient:.5f} +- {study.sd_coefficient_err:.5f}   (Gaussian noise: 1/ln 10 = 0.43429)")
    print(f"memory-free data  mean {np.mean(study.null_delta_log10_l):.4f} at SNR_mem {study.null_snr_mem:.3f} "
          f"(expected {-study.null_snr_mem ** 2 / (2 * math.log(10)):.4f})")
    print(f"false detections  {study.false_detection_rate:.3e} +- {study.false_detection_rate_err:.1e} "
          f"(closed form {study.false_detection_prediction:.3e})")
    print(f"wrote {', '.join(paths)}")
    return 0


def _add_fisher_parser(subparsers):
    p = subparsers.add_parser(
        "fisher", help="Fisher matrix of one binary: memory-amplitude precision delta_gamma and correlations",
        description="Fisher matrix F_ij = <d_i h|d_j h> of the TDI A, E, T signal h = h_osc + gamma h_mem over "
                    f"{', '.join(PARAMETERS)}, with the noise and response of `memforecast snr`; prints "
                    "delta_gamma marginalised and with every other parameter known (= 1/SNR_mem), the 1-sigma "
                    "errors and the correlations of gamma. Defaults are the paper's reference point.",
    )
    _add_binary_arguments(p)
    p.add_argument("--fix", nargs="+", default=[], metavar="PARAM", choices=PARAMETERS,
                   help="parameters held known (any of the names above)")
    p.add_argument("--no-memory", action="store_true",
                   help="the oscillatory signal alone (no gamma): what the other parameters' errors are without memory")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=_run_fisher)


def _run_fisher(args):
    values, sky = _binary_from_args(args)
    options = _physics_options(args)
    if options["f_start"] is not None:
        raise CliError("--f-start: the Fisher matrix uses the paper's n-cycle segment (--n-cycles); drop --f-start")
    result = run_fisher(**values, **sky, fix=args.fix, memory=not args.no_memory, model=options["waveform"],
                        modes=options["modes"], memory_terms=options["memory_terms"],
                        mass_frame="source" if args.source_frame else "detector", n_cycles=options["n_cycles"],
                        galactic=options["galactic"], observation_years=options["years"],
                        galactic_convention=options["galactic_convention"],
                        noise_budget=_instrument_from_options(options))
    print(json.dumps(result.to_dict(), sort_keys=True) if args.json else result.text())
    return 0


def _add_precision_parser(subparsers):
    p = subparsers.add_parser(
        "precision", help="Fisher memory-amplitude precision of a population model's loud events vs the paper's law",
        description="Draw the forecast's universes of one model, pick N draws with SNR_mem > 3 (grid), compute "
                    "each one's Fisher delta_gamma with direct waveforms in parallel, and compare with "
                    "delta_gamma = 2.5 SNR_mem^-1.1: per-event table, figure, ratio quantiles, precision counts.",
    )
    p.add_argument("--model", required=True, metavar="NAME", help="population model (a directory under --catalog)")
    p.add_argument("--events", type=int, default=200, help="events with SNR_mem > 3 to study (default 200)")
    p.add_argument("--seed", type=int, default=0, help="random seed of the universes and the choice (default 0)")
    p.add_argument("--years", type=int, default=4, help="mission duration of the universes [yr] (default 4)")
    p.add_argument("--universes", type=int, default=1000, help="universes drawn from (default 1000)")
    _add_input_arguments(p)
    _add_executor_arguments(p)
    p.add_argument("--out", metavar="DIR", default="precision", help="output directory (default ./precision)")
    _add_progress_argument(p)
    p.set_defaults(func=_run_precision)


def _run_precision(args):
    model_name = args.model
    # the population inputs as forecast reads them: one model, one duration
    inputs = argparse.Namespace(**{**vars(args), "model": [model_name], "years": [args.years]})
    _check_population_values(inputs)
    if args.events < 1:
        raise CliError(f"--events {args.events}: give at least 1 event")
    stage = _staged(args)
    _, _, models, _ = _population_inputs(inputs)
    if len(inputs.grids) > 1:
        raise CliError("precision takes one --grid")
    result = run_precision(models[0], inputs.grids[0], args.events, args.years, args.universes, args.seed,
                           progress=_progress(args), executor=_executor_from_args(args))
    study = result.study
    with stage:
        paths = [stage.final(p) for p in result.write(stage.path)]
        stage.commit()
    s = study.summary
    print(f"{model_name}, {study.years} yr: {s['n_events']} of {s['n_loud']} draws with SNR_mem > 3 over "
          f"{study.n_universes} universes; {s['n_refused']} Fisher matrices refused (reasons in the table)")
    if "ratio_median" in s:
        print(f"delta_gamma Fisher / law: median {s['ratio_median']:.3f}, 16-84 % {s['ratio_16']:.3f}-{s['ratio_84']:.3f}, "
              f"2.5-97.5 % {s['ratio_2_5']:.3f}-{s['ratio_97_5']:.3f} (others known / law: {s['ratio_fixed_median']:.3f})")
    print(f"{'precision':>10s}{'fraction Fisher':>17s}{'fraction law':>14s}{'per universe Fisher':>21s}{'per universe law':>18s}")
    for c in s["precision_counts"]:
        print(f"{100 * c['precision']:9.0f}%{c['fraction_fisher']:17.3f}{c['fraction_law']:14.3f}"
              f"{c['per_universe_fisher']:21.3f}{c['per_universe_law']:18.3f}")
    print(f"wrote {', '.join(paths)}")
    return 0

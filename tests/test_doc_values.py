"""Every number the documentation quotes that the code defines is the code's.

Like ``tests/test_docs.py`` does for section references: each entry below reads a value from a page
(a regular expression with one group per quoted number, on the page's text with its line breaks
folded to spaces) and compares it with the code's value, to the precision the page quotes it ("0.843"
agrees with 0.84345, "~84 %" with 84.3, "~83 %" does not). A quotation that is no longer found
fails too: rephrasing a page means updating its entry here, not losing the check.

The command line's own help (rendered as docs/cli.md's reference) is checked against the same
constants.
"""

import inspect
import math
import os
import re

import pytest

from memforecast import constants
from memforecast.physics import dispersion, gaps
from memforecast.physics.covariance import MAX_CONDITION
from memforecast.physics.galactic import GALACTIC_CONVENTIONS
from memforecast.physics.instrument import NOISE_BUDGETS
from memforecast.physics.waveforms.segment import MAX_STATIC_DURATION_S, PAPER_N_CYCLES

ROOT = os.path.normpath(os.path.join(os.path.dirname(__file__), ".."))
REALISTIC = gaps.GAP_MODELS["lisa-gap-realistic"]


def page(name):
    """A page's text, line breaks and indentation folded to single spaces."""
    with open(os.path.join(ROOT, name), encoding="utf-8") as handle:
        return re.sub(r"\s*\n\s*", " ", handle.read())


def quoted(name, pattern, text=None):
    """The groups of every match of ``pattern`` on page ``name``; at least one match."""
    found = re.findall(pattern, page(name) if text is None else text)
    assert found, f"{name}: the quotation /{pattern}/ is gone; update tests/test_doc_values.py with the new wording"
    return found


def agrees(text, value):
    """``text`` (a number as a page writes it) is ``value`` rounded to the digits it shows."""
    text = text.replace("−", "-")
    mantissa = text.lower().split("e")[0]
    decimals = len(mantissa.split(".")[1]) if "." in mantissa else 0
    exponent = int(text.lower().split("e")[1]) if "e" in text.lower() else 0
    half_unit = 0.5 * 10.0 ** (exponent - decimals)
    return abs(float(text) - value) <= half_unit * (1 + 1e-9)


def check(name, pattern, *values):
    """Every match of ``pattern`` on ``name`` quotes ``values`` (one per group)."""
    for groups in quoted(name, pattern):
        groups = (groups,) if isinstance(groups, str) else groups
        assert len(groups) == len(values)
        for text, value in zip(groups, values):
            assert agrees(text, value), f"{name}: /{pattern}/ quotes {text}, the code gives {value:.6g}"


# ----------------------------------------------------------------------------------------------
# The gap models (docs/gaps.md §1-§3): one duty cycle, the code's


def test_the_gap_model_table_is_the_code_s():
    rows = quoted("docs/gaps.md", r"\| (planned|unplanned) \| ([^|]+?) \| ([\d.]+) \| ([\d.]+) \| ([\d.]+) \|")
    assert [(kind == "planned", name) for kind, name, *_ in rows] == [(c.planned, c.name) for c in REALISTIC.classes]
    for (_, name, rate, hours, per_year), c in zip(rows, REALISTIC.classes):
        assert agrees(rate, c.rate_per_year) and agrees(hours, c.duration_h), name
        assert agrees(per_year, c.rate_per_year * c.duration_h), name


def test_the_duty_cycles_of_lisa_gap_realistic_are_the_code_s():
    covered_h = REALISTIC.covered_fraction * constants.YEAR_S / gaps.HOUR_S
    check("docs/gaps.md", r"The gaps total ([\d.]+) h of the ([\d.]+) h in a year, a duty cycle of ([\d.]+) if no two "
          r"gaps overlapped", covered_h, constants.YEAR_S / gaps.HOUR_S, 1.0 - REALISTIC.covered_fraction)
    # with overlaps merged: the mean duty cycle of a realisation
    expected = REALISTIC.expected_duty_cycle
    check("docs/gaps.md", r"a realisation's mean duty cycle is ([\d.]+)", expected)
    check("docs/usage.md", r"unplanned gaps of the `lisa-gap` package \(~(\d+) % duty cycle\)", 100 * expected)
    check("docs/gaps.md", r"`L = ([\d.]+)` is the model's covered fraction", REALISTIC.covered_fraction)
    check("docs/gaps.md", r"`MERGER_WINDOW_M = \[([-+\d.]+), ([-+\d.]+)\] M`", *gaps.MERGER_WINDOW_M)


def test_the_expected_duty_cycle_is_what_realisations_give():
    import numpy as np

    rng = np.random.default_rng(0)
    measured = [gaps.duty_cycle(gaps.realise_model(REALISTIC, 10, rng), 10) for _ in range(200)]
    # 200 ten-year missions: the mean's standard error is ~1e-3; the mission's end cuts a little
    assert abs(np.mean(measured) - REALISTIC.expected_duty_cycle) < 4e-3


def _help_of(command, flag):
    from memforecast.cli import create_parser

    parser = create_parser()
    sub = next(a for a in parser._actions if a.dest == "command" or getattr(a, "choices", None) and command in a.choices)
    action = next(a for a in sub.choices[command]._actions if flag in a.option_strings)
    return action


def test_the_command_line_quotes_the_code_s_values():
    from memforecast.population.stats import N_ORDERINGS
    from memforecast.population.universes import DEFAULT_UNIVERSES

    help_gaps = re.sub(r"\s+", " ", _help_of("forecast", "--gaps").help.replace("%%", "%"))
    for text in quoted("forecast --gaps help", r"~(\d+) % duty cycle", text=help_gaps):
        assert agrees(text, 100 * REALISTIC.expected_duty_cycle), f"forecast --gaps help quotes ~{text} %"
    for command in ("forecast", "report"):
        universes = _help_of(command, "--universes")
        assert universes.default == DEFAULT_UNIVERSES and f"(default {DEFAULT_UNIVERSES})" in universes.help
        bf_noise = _help_of(command, "--bf-noise")
        assert tuple(bf_noise.choices) == tuple(dispersion.DISPERSION_MODELS)
        assert bf_noise.default == inspect.signature(_run_forecasts()).parameters["bf_noise"].default
    orderings = _help_of("forecast", "--orderings")
    assert orderings.default == N_ORDERINGS and f"(default {N_ORDERINGS})" in orderings.help


def _run_forecasts():
    from memforecast.population.forecast import run_forecasts

    return run_forecasts


# ----------------------------------------------------------------------------------------------
# docs/physics.md


def test_physics_quotes_the_forecast_defaults():
    from memforecast.population.stats import MAX_SNR_LEVELS, N_ORDERINGS
    from memforecast.population.universes import DEFAULT_UNIVERSES, UNIVERSE_BATCH

    check("docs/physics.md", r"The default is (\d+) universes \(`universes.DEFAULT_UNIVERSES`\)", DEFAULT_UNIVERSES)
    check("docs/physics.md", r"`N_ORDERINGS = (\d+)`", N_ORDERINGS)
    check("docs/physics.md", r"of (\d+) universes \(`universes.UNIVERSE_BATCH`\)", UNIVERSE_BATCH)
    (levels,) = quoted("docs/physics.md", r"for \$x\$ = ([\d, ]+) \(`stats.MAX_SNR_LEVELS`\)")
    assert tuple(int(x) for x in levels.split(",")) == tuple(MAX_SNR_LEVELS)
    check("docs/physics.md", r"\$f_\\mathrm\{min\} = 10\^\{(-?\d+)\}\$ Hz, \$f_\\mathrm\{max\} = 10\^\{(-?\d+)\}\$ Hz",
          math.log10(constants.F_MIN_HZ), math.log10(constants.F_MAX_HZ))


def test_physics_quotes_the_orphan_memory_cuts():
    from memforecast.population.stats import ORPHAN_SNR, STATISTICS

    check("docs/physics.md", r"`stats.ORPHAN_SNR = \((\d+\.\d+), (\d+\.\d+)\)`", *ORPHAN_SNR)
    check("docs/physics.md", r"N\(\\mathrm\{SNR\}_\\mathrm\{mem\} > (\d+),\\ \\mathrm\{SNR\}_\\mathrm\{osc\} < (\d+)\)",
          STATISTICS.orphan.threshold, STATISTICS.orphan.below[0][1])


def test_physics_quotes_the_dispersion_models_and_the_paper_s_tables():
    from memforecast.population.stats import detection_thresholds, snr_for_precision
    from memforecast.report.tables import PAPER_TABLE_III, PAPER_TABLE_IV

    # the models of the table of §9, in the code's order, the default first
    names = quoted("docs/physics.md", r"\| `(\w+)`(?: \(default\))? \| (?:0: every|\$)")
    assert tuple(names) == tuple(dispersion.DISPERSION_MODELS)
    (default,) = quoted("docs/physics.md", r"\| `(\w+)` \(default\) \|")
    assert default == inspect.signature(_run_forecasts()).parameters["bf_noise"].default
    check("docs/physics.md", r"\$k\$ = ([\d.]+), ([\d.]+), ([\d.]+) at detector-frame M = 1e5, 1e6, 1e7 Msun",
          *dispersion.PaperSpread.coefficient)
    assert tuple(dispersion.PaperSpread.mass_msun) == (1e5, 1e6, 1e7)
    check("docs/physics.md", r"Memory is claimed when \$\\log_\{10\} B > (\d+)\$ \(`dispersion.BAYES_FACTOR_TARGET`\)",
          dispersion.BAYES_FACTOR_TARGET)
    threshold = math.sqrt(2 * math.log(10) * dispersion.BAYES_FACTOR_TARGET)
    check("docs/physics.md", r"\\mathrm\{SNR\}_\\mathrm\{mem\} > 2 \\sqrt\{\\ln 10\} = ([\d.]+)\$", threshold)
    # Table III as quoted, row by row
    rows = quoted("docs/physics.md", r"\| (1e\d) \| (\d) sigma \| ([\d.]+) \| ([\d.]+) \|")
    assert {(float(m), int(z)): (float(b), float(a)) for m, z, b, a in rows} == PAPER_TABLE_III
    # the Gaussian model's closed-form thresholds, Eq. (28)
    gaussian = {(r["sigma"]): (r["below"], r["above"]) for r in detection_thresholds("gaussian", masses_msun=(1e6,))}
    check("docs/physics.md", r"\(([\d.]+) and ([\d.]+) at z = 1; ([\d.]+) and ([\d.]+) at z = 2\)",
          *gaussian[1], *gaussian[2])
    # the amplitude-precision table of §10: the law and the paper's Table IV
    law = quoted("docs/physics.md", r"\| \$\\mathrm\{SNR\}_\\mathrm\{mem\}\$ from Eq\. \(30\) \|((?: [\d.]+ \|)+)")
    paper = quoted("docs/physics.md", r"\| the paper's Table IV \|((?: [\d.]+ \|)+)")
    levels = (0.25, 0.20, 0.15, 0.10, 0.05)
    for text, value in zip(law[0].strip(" |").split(" | "), (snr_for_precision(d) for d in levels)):
        assert agrees(text, value), f"Eq. (30) table quotes {text}, the code gives {value:.4g}"
    assert [float(x) for x in paper[0].strip(" |").split(" | ")] == [PAPER_TABLE_IV[d] for d in levels]


def test_physics_quotes_the_noise_constants():
    check("docs/physics.md", r"with OMS noise (\d+) pm/sqrt\(Hz\) and test-mass acceleration noise (\d+) fm/s\^2/sqrt\(Hz\)",
          constants.SCIRD_OMS_ASD * 1e12, constants.SCIRD_ACC_ASD * 1e15)
    check("docs/physics.md", r"k = (\d) \\ \(\\texttt\{tn-6link\}\\text\{, default\}\), \\quad (\d) \\ "
          r"\(\\texttt\{one-channel\}\)", GALACTIC_CONVENTIONS["tn-6link"][0], GALACTIC_CONVENTIONS["one-channel"][0])


# ----------------------------------------------------------------------------------------------
# the other explanation pages


def test_the_noise_budget_table_is_the_code_s():
    rows = quoted("docs/noise.md", r"\| `(\w+)`(?: \(default\))? \| ([\d.]+e-\d+) \| ([\d.]+e-\d+) \|")
    assert [name for name, *_ in rows] == list(NOISE_BUDGETS)
    for name, acc, oms in rows:
        assert agrees(acc, NOISE_BUDGETS[name].acc_asd) and agrees(oms, NOISE_BUDGETS[name].oms_asd), name


def test_the_other_pages_quote_the_code_s_constants():
    from memforecast.grid import accuracy

    check("docs/fisher.md", r"a condition number above `MAX_CONDITION = ([\d.e+]+)`", MAX_CONDITION)
    check("docs/conventions.md", r"constant `PAPER_N_CYCLES = (\d+)`", PAPER_N_CYCLES)
    check("docs/conventions.md", r"`MAX_STATIC_DURATION_S = (\d+) days`", MAX_STATIC_DURATION_S / 86400.0)
    signature = inspect.signature(accuracy.measure_accuracy).parameters
    check("docs/grid.md", r"N binaries \(default (\d+), seed (\d+)\)", signature["n_points"].default,
          signature["seed"].default)
    check("docs/grid.md", r"\(95th percentile <= (\d+) %, max <= (\d+) %\)",
          100 * accuracy.TARGETS["p95"], 100 * accuracy.TARGETS["max"])


def test_physics_numbers_its_equations_in_order():
    """physics.md's display equations are labelled, so Sphinx numbers them (1), (2), ... in page
    order; every "Eq. (N)" the documentation cites of it must be one of them."""
    text = page("docs/physics.md")
    count = len(re.findall(r"\$\$ \((eq-[\w-]+)\)", text))
    assert count == 35  # 33, and the two of §12 (the memory of any mode set)
    cited = [int(n) for n in re.findall(r"(?<!et al\., )Eq\. \((\d+)\)", text)]  # not [Z] Eq. (39)
    cited += [int(n) for n in re.findall(r"Eq\. \((\d+)\) of physics\.md", page("docs/validation.md"))]
    assert cited and max(cited) <= count


# ----------------------------------------------------------------------------------------------
# the checker itself


@pytest.mark.parametrize("text, value, good", [
    ("0.843", 0.84345, True), ("0.830", 0.83005, True), ("84", 84.34, True), ("83", 84.34, False),
    ("1e10", 1e10, True), ("1.14e-44", 1.14e-44, True), ("3.035", 3.0349, True), ("3.03", 3.0349, True),
    ("3.04", 3.0349, False), ("500", 499, False),
])
def test_agrees_reads_the_precision_a_page_quotes(text, value, good):
    assert agrees(text, value) is good


def test_the_check_fails_on_the_old_duty_cycle():
    """The CLI reference's old "~83 %" for lisa-gap-realistic is caught."""
    old = "lisa-gap-realistic: the lisa-gap package's planned and unplanned gaps, ~83 % duty cycle"
    (text,) = quoted("old help", r"~(\d+) % duty cycle", text=old)
    assert not agrees(text, 100 * REALISTIC.expected_duty_cycle)

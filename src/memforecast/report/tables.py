"""Forecast tables: one row per (model, duration), written as CSV, Parquet and LaTeX.

The text and LaTeX layouts follow the paper's population table: SN feedback, delays and
seeds, then median [2.5 %, 97.5 %] over universes of each statistic in
``memforecast.population.stats.STATISTICS.population_columns`` (the detected events, ``SNR_tot > 8``;
the events with ``SNR_mem > 3`` and ``> 5``; the number of detected events the cumulative
Bayes factor needs to reach ``log10 B > 2``), titled from that table.  Synthetic presets
are labelled as such in the table and its caption.

Every writer is deterministic: same results, same bytes (no timestamps, fixed float format).
"""

from __future__ import annotations

import hashlib
import math

import numpy as np

from ..population import stats

#: Row order of the paper's population table: (sn_feedback, delays, seeds).
PAPER_ROW_ORDER = [(sn, d, s) for sn in (True, False) for d in ("short", "delays") for s in ("light", "heavy")]
FLOAT_FORMAT = "%.6g"
"""The format of every float in a CSV table the package writes."""


def _row_key(result):
    meta = result.model.meta or {}
    key = (meta.get("sn_feedback"), meta.get("delays"), meta.get("seeds"))
    rank = PAPER_ROW_ORDER.index(key) if key in PAPER_ROW_ORDER else len(PAPER_ROW_ORDER)
    return result.years, rank, result.model.name


def ordered(results):
    """Results sorted by duration, then in the paper's row order (other models after, by name)."""
    return sorted(results, key=_row_key)


def summary_frame(results):
    """One row per (model, duration): inputs, drops and every statistic of :func:`memforecast.population.stats.summarise`."""
    import pandas as pd

    rows = []
    for r in ordered(results):
        meta = r.model.meta or {}
        pop = r.population
        drops = pop.drop_summary()
        row = {"model": r.model.name, "label": r.model.label, "synthetic": bool(r.model.synthetic),
               "sn_feedback": {True: "yes", False: "no"}.get(meta.get("sn_feedback"), ""),
               "delays": meta.get("delays", ""), "seeds": meta.get("seeds", ""),
               "years": r.years, "universes": r.n_universes, "seed": seed_cell(r.seed), "bf_noise": r.bf_noise,
               "files": r.model.n_files, "events_read": r.model.n_read, "events_in_grid": int(pop.mass_msun.size),
               "events_dropped": int(sum(drops.values())), "dropped_fraction": pop.dropped_fraction,
               "events_swapped": r.model.n_swapped}
        for reason, count in sorted(drops.items()):
            row[f"dropped_{reason}"] = int(count)
        row.update({k: v for k, v in r.summary.items() if k != "gaps"})
        row.update(r.summary.get("gaps", {}))  # with data gaps only: their counts (docs/gaps.md §5)
        rows.append(row)
    frame = pd.DataFrame(rows)
    drop_cols = sorted(c for c in frame.columns if c.startswith("dropped_") and c != "dropped_fraction")
    frame[drop_cols] = frame[drop_cols].fillna(0).astype(np.int64)
    return frame


def p_max_frame(results):
    """Long table of P(max SNR_mem > x) with its binomial standard error, per model, duration and x."""
    import pandas as pd

    table = stats.STATISTICS
    rows = []
    for r in ordered(results):
        for x in table.max_snr_levels:
            key, err_key = table.p_max_keys(x)
            rows.append({"model": r.model.name, "label": r.model.label, "years": r.years, "snr_mem_level": x,
                         "probability": r.summary[key], "standard_error": r.summary[err_key]})
    return pd.DataFrame(rows)


def universes_frame(results):
    """Per-universe values of every (model, duration)."""
    import pandas as pd

    parts = []
    for r in ordered(results):
        keys = list(stats.STATISTICS.per_universe_keys)
        keys += [k for k in r.per_universe if k.startswith(("gap_", "nogap_"))]  # with data gaps only
        part = pd.DataFrame({k: r.per_universe[k] for k in keys})
        part.insert(0, "years", r.years)
        part.insert(0, "model", r.model.name)
        parts.append(part)
    return pd.concat(parts, ignore_index=True)


def to_csv_bytes(frame):
    """A table as CSV bytes: no index, floats as :data:`FLOAT_FORMAT`, ``\\n`` line ends (what the checksums hash)."""
    return frame.to_csv(index=False, float_format=FLOAT_FORMAT, lineterminator="\n").encode()


def seed_cell(seed):
    """A seed as a table cell: an integer when it fits Parquet's int64, else its digits as text (the
    same characters in the CSV either way; numpy seeds go up to 2**128)."""
    return int(seed) if seed < 2 ** 63 else str(seed)


def write_parquet(frame, path):
    """Parquet without pandas' index metadata, so the bytes depend on the data only."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.Table.from_pandas(frame, preserve_index=False).replace_schema_metadata(None)
    pq.write_table(table, path, compression="zstd")


def data_checksum(frames):
    """SHA-256 of the frames' CSV renderings, in the given order (what "identical output" compares).

    A frame already rendered (:func:`to_csv_bytes`, e.g. for its file) may be given as its bytes.
    """
    digest = hashlib.sha256()
    for frame in frames:
        digest.update(frame if isinstance(frame, bytes) else to_csv_bytes(frame))
    return digest.hexdigest()


def _fmt(value):
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "-"
    if math.isinf(value):
        return "N/A"
    if abs(value - round(value)) < 1e-6 or abs(value) >= 10:
        return f"{value:.0f}"
    return f"{value:.1f}"


def _cell(row, key):
    """Median, 2.5 % and 97.5 % quantiles of a statistic in a summary row."""
    return row[f"{key}_median"], row[f"{key}_lo"], row[f"{key}_hi"]


def _population_blocks(frame):
    """Per duration: caption, header and cell rows of the paper-style table, and its N/A notes."""
    columns = stats.STATISTICS.population_columns
    target = stats.STATISTICS.bayes_factor.target
    for years, block in frame.groupby("years", sort=True):
        synthetic = bool(block["synthetic"].all())
        first = block.iloc[0]
        caption = (f"{years}-year forecast, {first['universes']} universes, seed {first['seed']}, "
                   f"log10 B noise: {first['bf_noise']}; median [2.5 %, 97.5 %]"
                   + ("  -- SYNTHETIC presets, not the Barausse et al. catalogues" if synthetic else ""))
        header = ["SN feedback", "delays", "seeds", "model"] + [c.title for c in columns] + ["dropped"]
        body = []
        for _, row in block.iterrows():
            cells = [row["sn_feedback"] or "-", row["delays"] or "-", row["seeds"] or "-", row["label"]]
            for column in columns:
                med, lo, hi = _cell(row, column.key)
                cells.append(f"{_fmt(med)} [{_fmt(lo)}, {_fmt(hi)}]")
            cells.append(f"{100 * row['dropped_fraction']:.1f} %")
            body.append(cells)
        notes = [f"{row['model']}: {100 * row['bf_never_fraction']:.1f} % of universes never reach log10 B > {target:g} "
                 "(counted as N/A)" for _, row in block[block["bf_never_fraction"] > 0].iterrows()]
        yield caption, header, body, notes


def text_table(frame):
    """The paper-style population table as aligned text, one block per duration."""
    lines = []
    for caption, header, body, notes in _population_blocks(frame):
        lines.append(caption)
        widths = [max(len(str(c)) for c in col) for col in zip(header, *body)]
        lines.append("  ".join(h.ljust(w) for h, w in zip(header, widths)))
        lines.append("  ".join("-" * w for w in widths))
        lines.extend("  ".join(str(c).ljust(w) for c, w in zip(cells, widths)) for cells in body)
        lines.extend(f"  {note}" for note in notes)
        lines.append("")
    return "\n".join(lines)


def markdown_population_table(frame):
    """The paper-style population table as Markdown, one table per duration."""
    lines = []
    for caption, header, body, notes in _population_blocks(frame):
        lines += [f"**{caption.replace('  -- ', ' — ')}**", "", "| " + " | ".join(header) + " |",
                  "|" + "---|" * len(header)]
        lines += ["| " + " | ".join(cells) + " |" for cells in body]
        lines += [""] + [f"- {note}" for note in notes] + [""]
    return "\n".join(lines)


def _latex_cell(med, lo, hi):
    if math.isinf(med):
        return "N/A"
    up = "N/A" if math.isinf(hi) else _fmt(hi - med)
    return f"${_fmt(med)}^{{+{up}}}_{{-{_fmt(med - lo)}}}$"


def latex_table(frame):
    """The paper-style population table in LaTeX (booktabs), one table per duration."""
    columns = stats.STATISTICS.population_columns
    out = []
    for years, block in frame.groupby("years", sort=True):
        synthetic = bool(block["synthetic"].all())
        first = block.iloc[0]
        out.append("\\begin{table}")
        out.append("  \\centering")
        caption = (f"{years}-year forecast ({first['universes']} universes, seed {first['seed']}, "
                   f"$\\log_{{10}}\\mathcal{{B}}$ noise: {first['bf_noise']}): median and 2.5/97.5\\,\\% quantiles "
                   "over universes.")
        if synthetic:
            caption += " Synthetic population presets of memforecast, not the Barausse et al.\\ catalogues."
        out.append(f"  \\caption{{{caption}}}")
        out.append("  \\begin{tabular}{lll" + "c" * len(columns) + "}")
        out.append("    \\toprule")
        out.append("    " + " & ".join(["SN feedback", "delays", "seeds"] + [c.latex for c in columns]) + " \\\\")
        out.append("    \\midrule")
        for _, row in block.iterrows():
            names = [row["sn_feedback"] or "--", row["delays"] or "--",
                     row["seeds"] or str(row["model"]).replace("_", "\\_")]
            cells = [_latex_cell(*_cell(row, c.key)) for c in columns]
            out.append("    " + " & ".join(names + cells) + " \\\\")
        out.append("    \\bottomrule")
        out.append("  \\end{tabular}")
        out.append("\\end{table}")
        out.append("")
    return "\n".join(out)



# --- threshold and amplitude-precision tables (paper Tables III and IV) -----------------

#: The paper's Table III (its measured spread): (M, sigma) -> (below, above) (docs/physics.md §9).
PAPER_TABLE_III = {(1e5, 1): (2.47, 3.73), (1e5, 2): (2.02, 4.55), (1e6, 1): (2.36, 3.89), (1e6, 2): (1.87, 4.93),
                   (1e7, 1): (2.02, 4.55), (1e7, 2): (1.42, 6.48)}
#: The paper's Table IV: amplitude precision -> SNR_mem needed (from its unrounded fit).
PAPER_TABLE_IV = {0.25: 8.15, 0.20: 9.99, 0.15: 13.0, 0.10: 18.8, 0.05: 35.4}


def threshold_frame(model):
    """Table III for a dispersion model, with the paper's values beside it."""
    import pandas as pd

    rows = []
    for r in stats.detection_thresholds(model):
        paper_below, paper_above = PAPER_TABLE_III[(r["mass_msun"], r["sigma"])]
        rows.append({"mass_msun": r["mass_msun"], "criterion": f"{r['sigma']} sigma",
                     "probability": r["tail_probability"], "spread_coefficient": r["spread_coefficient"],
                     "no_detection_below": r["below"], "always_detected_above": r["above"],
                     "paper_below": paper_below, "paper_above": paper_above})
    return pd.DataFrame(rows)


def precision_frame():
    """SNR_mem needed for each amplitude precision: the law, the paper's Table IV, their difference."""
    import pandas as pd

    levels = sorted(PAPER_TABLE_IV, reverse=True)
    law = stats.snr_for_precision(levels)
    return pd.DataFrame({"precision": levels, "snr_mem_law": law,
                         "snr_mem_paper_table_iv": [PAPER_TABLE_IV[x] for x in levels],
                         "difference_percent": [100 * (a / PAPER_TABLE_IV[x] - 1) for a, x in zip(law, levels)]})


def rounding_note(frame=None):
    """One sentence on why the law's SNRs differ from the paper's Table IV, with the measured spread."""
    frame = precision_frame() if frame is None else frame
    d = frame["difference_percent"].abs()
    return (f"The law delta_gamma = 2.5 SNR_mem^-1.1 is the paper's rounded fit; its Table IV came from the "
            f"unrounded fit (exponent 1.10 +- 0.03), so the law's SNRs are {d.min():.1f}-{d.max():.1f} % below "
            "the table's.")


def markdown_table(frame, formats=None):
    """A pandas frame as a GitHub Markdown table (``formats``: column -> format spec)."""
    formats = formats or {}
    header = "| " + " | ".join(frame.columns) + " |"
    rule = "|" + "---|" * len(frame.columns)
    body = []
    for _, row in frame.iterrows():
        cells = []
        for col in frame.columns:
            v = row[col]
            cells.append(format(v, formats[col]) if col in formats else (f"{v:.6g}" if isinstance(v, float) else str(v)))
        body.append("| " + " | ".join(cells) + " |")
    return "\n".join([header, rule] + body) + "\n"


THRESHOLD_FORMATS = {"mass_msun": ".0e", "probability": ".4f", "spread_coefficient": ".4f",
                     "no_detection_below": ".2f", "always_detected_above": ".2f", "paper_below": ".2f",
                     "paper_above": ".2f"}
PRECISION_FORMATS = {"precision": ".0%", "snr_mem_law": ".3g", "snr_mem_paper_table_iv": ".3g",
                     "difference_percent": "+.2f"}


def threshold_latex(frame, model):
    """Table III in LaTeX (booktabs)."""
    lines = ["\\begin{table}", "  \\centering",
             f"  \\caption{{SNR$_\\mathrm{{mem}}$ thresholds for $\\log_{{10}}\\mathcal{{B}} > 2$, dispersion model "
             f"`{model}': no detection below (probability $< \\Phi(-z)$), always detected above (failure "
             "probability $< \\Phi(-z)$); the paper's Table III beside.}",
             "  \\begin{tabular}{llcccc}", "    \\toprule",
             "    $M$ [$M_\\odot$] & criterion & below & above & paper below & paper above \\\\", "    \\midrule"]
    for _, r in frame.iterrows():
        exponent = int(round(math.log10(r["mass_msun"])))
        criterion = r["criterion"].replace("sigma", "$\\sigma$")
        lines.append(f"    $10^{{{exponent}}}$ & {criterion} & "
                     f"{r['no_detection_below']:.2f} & {r['always_detected_above']:.2f} & {r['paper_below']:.2f} & "
                     f"{r['paper_above']:.2f} \\\\")
    lines += ["    \\bottomrule", "  \\end{tabular}", "\\end{table}", ""]
    return "\n".join(lines)


def precision_latex(frame):
    """The amplitude-precision table in LaTeX, the paper's Table IV beside."""
    lines = ["\\begin{table}", "  \\centering",
             "  \\caption{SNR$_\\mathrm{mem}$ needed for an amplitude precision $\\delta\\gamma$, from "
             "$\\delta\\gamma = 2.5\\,\\mathrm{SNR}_\\mathrm{mem}^{-1.1}$, and the paper's Table IV (unrounded fit).}",
             "  \\begin{tabular}{cccc}", "    \\toprule",
             "    $\\delta\\gamma$ & law & paper & difference \\\\", "    \\midrule"]
    for _, r in frame.iterrows():
        lines.append(f"    {100 * r['precision']:.0f}\\,\\% & {r['snr_mem_law']:.3g} & {r['snr_mem_paper_table_iv']:.3g} & "
                     f"{r['difference_percent']:+.2f}\\,\\% \\\\")
    lines += ["    \\bottomrule", "  \\end{tabular}", "\\end{table}", ""]
    return "\n".join(lines)


def write_threshold_tables(model, out_dir):
    """thresholds_{model}.md/.tex/.csv and amplitude_precision.md/.tex/.csv in ``out_dir``; return the paths."""
    import os

    os.makedirs(out_dir, exist_ok=True)
    paths = []
    frames = {f"thresholds_{model}": (threshold_frame(model), THRESHOLD_FORMATS,
                                      lambda f: threshold_latex(f, model)),
              "amplitude_precision": (precision_frame(), PRECISION_FORMATS, precision_latex)}
    for stem, (frame, formats, latex) in frames.items():
        for ext, content in (("csv", to_csv_bytes(frame).decode()), ("md", markdown_table(frame, formats)),
                             ("tex", latex(frame))):
            path = os.path.join(out_dir, f"{stem}.{ext}")
            with open(path, "w") as handle:
                handle.write(content)
                if ext == "md" and stem == "amplitude_precision":
                    handle.write("\n" + rounding_note(frame) + "\n")
            paths.append(path)
    return paths

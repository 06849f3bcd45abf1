"""Forecast figures (matplotlib, Agg backend), written as PNG and PDF without timestamps.

* :func:`plot_memory_count_histograms`: per model, the distribution over universes of the
  number of events with ``SNR_mem > 3`` and ``SNR_mem > 5``.
* :func:`plot_p_max_snr_mem`: per duration, ``P(a universe has an event with SNR_mem > x)``
  against x, one curve per model, with binomial error bars.

Synthetic presets carry "(synthetic)" in every legend and title.
"""

from __future__ import annotations

import math
import os

import numpy as np

from .. import stats
from .tables import ordered

#: Metadata that keeps the PDF and PNG bytes free of creation dates.
PDF_METADATA = {"CreationDate": None, "ModDate": None, "Creator": None, "Producer": None}
PNG_METADATA = {"Software": None}


def _pyplot():
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def save(fig, path_stem):
    """Write ``path_stem.png`` and ``path_stem.pdf``; return both paths."""
    plt = _pyplot()
    paths = []
    for ext, meta in (("png", PNG_METADATA), ("pdf", PDF_METADATA)):
        path = f"{path_stem}.{ext}"
        fig.savefig(path, dpi=150 if ext == "png" else None, metadata=meta, bbox_inches="tight")
        paths.append(path)
    plt.close(fig)
    return paths


def plot_memory_count_histograms(results, years, path_stem):
    """Histograms over universes of N(SNR_mem > 3) and N(SNR_mem > 5), one panel per model."""
    plt = _pyplot()
    from matplotlib.ticker import MaxNLocator

    chosen = [r for r in ordered(results) if r.years == years]
    n = len(chosen)
    ncols = min(4, n)
    nrows = math.ceil(n / ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(3.6 * ncols, 2.9 * nrows), squeeze=False)
    for ax, r in zip(axes.flat, chosen):
        top = int(max(r.per_universe["n_snr_mem_gt_3"].max(), 5))
        for key, colour, label in (("n_snr_mem_gt_3", "tab:blue", r"$\rho_\mathrm{mem} > 3$"),
                                   ("n_snr_mem_gt_5", "tab:orange", r"$\rho_\mathrm{mem} > 5$")):
            values = r.per_universe[key]
            width = max(1, math.ceil((values.max() - values.min() + 1) / 60))
            edges = np.arange(values.min() - 0.5, values.max() + width + 0.5, width)
            ax.hist(values, bins=edges, color=colour, alpha=0.55, label=label)
            ax.axvline(np.median(values), color=colour, lw=1.2, ls="--")
        if r.per_universe["n_snr_mem_gt_3"].max() == 0:
            ax.text(0.5, 0.5, "no event with\n" r"$\rho_\mathrm{mem} > 3$" "\nin any universe", transform=ax.transAxes,
                    ha="center", va="center", fontsize=8)
        lo = int(r.per_universe["n_snr_mem_gt_5"].min())
        ax.set_xlim(lo - 0.5 - 0.05 * (top - lo), top + 0.5 + 0.05 * (top - lo))
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))
        ax.set_title(r.model.label, fontsize=9)
        ax.set_xlabel("events per universe")
        ax.set_ylabel("universes")
    for ax in list(axes.flat)[n:]:
        ax.set_visible(False)
    axes.flat[0].legend(fontsize=8)
    universes = chosen[0].n_universes if chosen else 0
    fig.suptitle(f"Events with a loud memory, {years}-year LISA mission ({universes} universes; dashed: median)",
                 fontsize=10)
    fig.tight_layout()
    return save(fig, path_stem)


def plot_p_max_snr_mem(results, path_stem):
    """P(max SNR_mem > x) against x, one panel per duration, one curve per model."""
    plt = _pyplot()
    from matplotlib.ticker import NullFormatter

    durations = sorted({r.years for r in results})
    fig, axes = plt.subplots(1, len(durations), figsize=(5.2 * len(durations), 4.0), squeeze=False, sharey=True)
    levels = np.asarray(stats.MAX_SNR_LEVELS, dtype=float)
    for ax, years in zip(axes.flat, durations):
        for r in ordered(results):
            if r.years != years:
                continue
            p = np.array([r.summary[f"p_max_snr_mem_gt_{x}"] for x in stats.MAX_SNR_LEVELS])
            err = np.array([r.summary[f"p_max_snr_mem_gt_{x}_err"] for x in stats.MAX_SNR_LEVELS])
            ax.errorbar(levels, p, yerr=err, marker="o", ms=3, capsize=2, label=r.model.label)
        ax.set_xscale("log")
        ax.xaxis.set_minor_formatter(NullFormatter())
        ax.set_xticks(levels)
        ax.set_xticklabels([f"{x:g}" for x in levels])
        ax.set_ylim(-0.02, 1.02)
        ax.set_xlabel(r"$x$ (SNR of the memory)")
        ax.set_title(f"{years}-year mission")
        ax.grid(alpha=0.3)
    axes.flat[0].set_ylabel(r"$P(\max \rho_\mathrm{mem} > x)$ over universes")
    handles, labels = axes.flat[0].get_legend_handles_labels()
    fig.legend(handles, labels, fontsize=8, loc="upper left", bbox_to_anchor=(1.0, 0.95), frameon=False)
    fig.tight_layout()
    return save(fig, path_stem)

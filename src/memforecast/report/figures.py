"""Forecast figures (matplotlib, Agg backend), written as PNG and PDF without timestamps.

* :func:`plot_memory_count_histograms`: per model, the distribution over universes of the
  loud-memory counts of ``memforecast.population.stats.STATISTICS.memory`` (``SNR_mem > 3`` and ``> 5``).
* :func:`plot_p_max_snr_mem`: per duration, ``P(a universe has an event with SNR_mem > x)``
  against x, one curve per model, with binomial error bars.

:func:`draw_figures` draws several figures at once, one forked process per figure (Linux),
because matplotlib draws in Python, one core per process.

Synthetic presets carry "(synthetic)" in every legend and title.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from ..population import stats
from ..runtime import executors
from .tables import ordered

#: Colours of the loud-memory counts, in the order of ``STATISTICS.memory``.
COUNT_COLOURS = ("tab:blue", "tab:orange", "tab:green", "tab:red")
#: Metadata that keeps the PDF and PNG bytes free of creation dates.
PDF_METADATA = {"CreationDate": None, "ModDate": None, "Creator": None, "Producer": None}
PNG_METADATA = {"Software": None}
"""Metadata that keeps the PNG bytes free of the software's version (as :data:`PDF_METADATA`)."""


def new_figure(nrows=None, ncols=1, figsize=None, **subplots):
    """A figure on its own Agg canvas, with ``nrows x ncols`` axes (``Figure.subplots``), or none without ``nrows``.

    No pyplot: an interactive session's backend and figure manager are left alone (a notebook shows
    the returned Figure as it shows its own), and the files are drawn by Agg and the PDF backend.

    Returns
    -------
    fig : matplotlib.figure.Figure
    axes : Axes or ndarray of Axes (only with ``nrows``)
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize)
    FigureCanvasAgg(fig)
    if nrows is None:
        return fig
    return fig, fig.subplots(nrows, ncols, **subplots)


def draw_figures(jobs, executor=None):
    """Run figure jobs ``(function, *args)`` (each returns its list of paths) and return all paths, in job order.

    ``executor``: :func:`memforecast.runtime.executors.as_executor` (default: a
    :class:`~memforecast.runtime.executors.ProcessExecutor` on the cores the lookups use, each job
    in a forked process); a figure is the same file whichever process draws it.
    """
    jobs = list(jobs)
    executor = executors.as_executor(executor, default=executors.ProcessExecutor)
    if executor.forks(len(jobs)):
        prepare_drawing()
    return [path for paths in executor.run(jobs) for path in paths]


def start_figures(jobs, executor=None):
    """Start every figure job at once (default: each in a forked process, Linux) and return a function that
    waits for them and returns all their paths in job order; meanwhile this process can write
    other files. Without fork, the jobs run when that function is called
    (:meth:`memforecast.runtime.executors.Executor.start`)."""
    jobs = list(jobs)
    executor = executors.as_executor(executor, default=executors.ProcessExecutor)
    if executor.forks(len(jobs)):
        prepare_drawing()
    started = executor.start(jobs)
    return lambda: [path for paths in started.results() for path in paths]


@functools.lru_cache(maxsize=1)
def prepare_drawing():
    """Do once, here, what each process does before its first figure: import the Agg and PDF
    backends, load the fonts and build the mathtext parser (drawing a small figure with a formula
    into memory). Forked figure processes then inherit it (about 0.4 s each)."""
    import io

    fig = new_figure(figsize=(1, 1))
    fig.text(0.1, 0.5, r"$\rho_\mathrm{mem} > 3$, $10^{2}$")
    for ext in ("png", "pdf"):
        fig.savefig(io.BytesIO(), format=ext, dpi=150 if ext == "png" else None)


def save(fig, path_stem):
    """Write ``path_stem.png`` and ``path_stem.pdf``, cropped to the figure's tight bounding box; return both paths.

    The bounding box (and the 0.1 inch pad that ``bbox_inches="tight"`` adds) is measured once
    on the Agg canvas and given to both formats, instead of one extra draw per format.
    """
    from matplotlib.transforms import Bbox

    bbox = fig.get_tightbbox(fig.canvas.get_renderer())
    bbox = Bbox.from_extents(bbox.x0, bbox.y0, bbox.x1, bbox.y1).padded(0.1)
    paths = []
    for ext, meta in (("png", PNG_METADATA), ("pdf", PDF_METADATA)):
        path = f"{path_stem}.{ext}"
        fig.savefig(path, dpi=150 if ext == "png" else None, metadata=meta, bbox_inches=bbox)
        paths.append(path)
    return paths


def plot_memory_count_histograms(results, years, path_stem):
    """:func:`memory_count_figure`, saved as ``path_stem``.png and .pdf (:func:`save`)."""
    return save(memory_count_figure(results, years), path_stem)


def memory_count_figure(results, years):
    """Histograms over universes of each loud-memory count (N(SNR_mem > 3), N(SNR_mem > 5)), one panel per model.

    The x range runs from the smallest value of the last (highest-threshold) count to the
    largest of the first.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.ticker import MaxNLocator

    counts = stats.STATISTICS.memory
    first, last = counts[0], counts[-1]
    chosen = [r for r in ordered(results) if r.years == years]
    n = len(chosen)
    ncols = min(4, n)
    nrows = math.ceil(n / ncols)
    fig, axes = new_figure(nrows, ncols, figsize=(3.6 * ncols, 2.9 * nrows), squeeze=False)
    for ax, r in zip(axes.flat, chosen):
        top = int(max(r.per_universe[first.key].max(), 5))
        for count, colour in zip(counts, COUNT_COLOURS):
            values = r.per_universe[count.key]
            width = max(1, math.ceil((values.max() - values.min() + 1) / 60))
            edges = np.arange(values.min() - 0.5, values.max() + width + 0.5, width)
            # one filled outline per histogram (not one rectangle per bin): the same picture, far fewer artists
            ax.hist(values, bins=edges, color=colour, alpha=0.55, label=count.latex, histtype="stepfilled")
            ax.axvline(np.median(values), color=colour, lw=1.2, ls="--")
        if r.per_universe[first.key].max() == 0:
            ax.text(0.5, 0.5, f"no event with\n{first.latex}\nin any universe", transform=ax.transAxes,
                    ha="center", va="center", fontsize=8)
        lo = int(r.per_universe[last.key].min())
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
    return fig


def p_max_curve(ax, result, label):
    """Draw a forecast result's P(max SNR_mem > x) at every level x, with its binomial errors."""
    table = stats.STATISTICS
    levels = np.asarray(table.max_snr_levels, dtype=float)
    p, err = (np.array([result.summary[k] for k in keys])
              for keys in zip(*(table.p_max_keys(x) for x in table.max_snr_levels)))
    ax.errorbar(levels, p, yerr=err, marker="o", ms=3, capsize=2, label=label)


def style_p_max_axis(ax, title, fontsize=None):
    """The axes of a P(max SNR_mem > x) panel: log x at the levels, probability y, title."""
    from matplotlib.ticker import NullFormatter

    levels = np.asarray(stats.STATISTICS.max_snr_levels, dtype=float)
    ax.set_xscale("log")
    ax.xaxis.set_minor_formatter(NullFormatter())
    ax.set_xticks(levels)
    ax.set_xticklabels([f"{x:g}" for x in levels])
    ax.set_ylim(-0.02, 1.02)
    ax.set_xlabel(r"$x$ (SNR of the memory)")
    ax.set_title(title, **({} if fontsize is None else {"fontsize": fontsize}))
    ax.grid(alpha=0.3)


def plot_p_max_snr_mem(results, path_stem):
    """:func:`p_max_figure`, saved as ``path_stem``.png and .pdf (:func:`save`)."""
    return save(p_max_figure(results), path_stem)


def p_max_figure(results):
    """P(max SNR_mem > x) against x, one panel per duration, one curve per model.

    Returns
    -------
    matplotlib.figure.Figure
    """
    durations = sorted({r.years for r in results})
    fig, axes = new_figure(1, len(durations), figsize=(5.2 * len(durations), 4.0), squeeze=False, sharey=True)
    for ax, years in zip(axes.flat, durations):
        for r in ordered(results):
            if r.years == years:
                p_max_curve(ax, r, r.model.label)
        style_p_max_axis(ax, f"{years}-year mission")
    axes.flat[0].set_ylabel(r"$P(\max \rho_\mathrm{mem} > x)$ over universes")
    handles, labels = axes.flat[0].get_legend_handles_labels()
    fig.legend(handles, labels, fontsize=8, loc="upper left", bbox_to_anchor=(1.0, 0.95), frameon=False)
    fig.tight_layout()
    return fig


QUANTITY_LABELS = {"snr_mem": r"$\rho_\mathrm{mem}$ (SNR of the memory)",
                   "snr_tot": r"$\rho_\mathrm{tot}$ (SNR of oscillatory + memory)",
                   "p_detect": r"$P(\log_{10}\mathcal{B} > 2)$"}


def plot_waterfall(wmap, quantity, path_stem, title=None):
    """:func:`waterfall_figure`, saved as ``path_stem``.png and .pdf (:func:`save`)."""
    return save(waterfall_figure(wmap, quantity, title), path_stem)


def waterfall_figure(wmap, quantity, title=None):
    """Filled contours of a :class:`memforecast.population.maps.WaterfallMap` quantity, with labelled iso-lines.

    SNRs are drawn on a logarithmic colour scale with decade iso-lines; ``p_detect`` on a
    linear one with iso-lines at 2.5, 16, 50, 84 and 97.5 %.  The SNR_mem = 3 contour
    (log10 B = 2 on average) is drawn in every panel, the reference point is starred, and
    points outside the grid are hatched.
    """
    from matplotlib.colors import LogNorm
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch
    from matplotlib.ticker import LogFormatterMathtext

    values = wmap.quantity(quantity)
    x, y = wmap.mass_msun, wmap.y
    fig, ax = new_figure(1, figsize=(6.6, 4.8))
    ax.set_facecolor("0.85")
    finite = values[np.isfinite(values) & (values > 0)]
    if quantity == "p_detect":
        filled = ax.contourf(x, y, values, levels=np.linspace(0, 1, 21), cmap="magma", extend="neither")
        iso = [0.025, 0.16, 0.5, 0.84, 0.975]
        shade = ["white" if v < 0.5 else "black" for v in iso]
        lines = ax.contour(x, y, values, levels=iso, colors=shade, linewidths=0.7)
        ax.clabel(lines, fmt=lambda v: f"{100 * v:g} %", fontsize=7, colors=shade)
        bar = fig.colorbar(filled, ax=ax, ticks=np.linspace(0, 1, 6))
    else:
        lo = 10 ** math.floor(math.log10(max(finite.min(), 1e-3))) if finite.size else 1e-3
        hi = 10 ** math.ceil(math.log10(finite.max())) if finite.size else 1.0
        levels = np.geomspace(lo, hi, 4 * int(round(math.log10(hi / lo))) + 1)
        clipped = np.clip(values, lo, hi)
        filled = ax.contourf(x, y, clipped, levels=levels, norm=LogNorm(lo, hi), cmap="viridis")
        decades = [v for v in np.geomspace(lo, hi, int(round(math.log10(hi / lo))) + 1)][1:-1]
        if decades:
            lines = ax.contour(x, y, values, levels=decades, colors="white", linewidths=0.7)
            ax.clabel(lines, fmt=lambda v: f"{v:g}", fontsize=7)
        bar = fig.colorbar(filled, ax=ax, format=LogFormatterMathtext())
        bar.set_ticks([v for v in np.geomspace(lo, hi, int(round(math.log10(hi / lo))) + 1)])
    bar.set_label(QUANTITY_LABELS[quantity])
    handles = []
    mem = wmap.snr_mem
    if np.nanmax(mem) > 3 > np.nanmin(mem):
        ax.contour(x, y, mem, levels=[3.0], colors="red", linewidths=1.8, linestyles="--")
        handles.append(Line2D([], [], color="red", ls="--", lw=1.8,
                                  label=r"$\rho_\mathrm{mem} = 3$ ($\langle\log_{10}\mathcal{B}\rangle \approx 2$)"))
    if np.isnan(values).any():
        ax.contourf(x, y, np.isnan(values).astype(float), levels=[0.5, 1.5], colors="none", hatches=["//"])
        handles.append(Patch(facecolor="0.85", hatch="//", label="outside the grid"))
    ref = wmap.fixed
    ref_x = ref["mass_msun"]
    ref_y = ref["q"] if wmap.y_axis == "q" else None
    if ref_y is not None:
        ax.plot([ref_x], [ref_y], marker="*", color="white", mec="black", ms=12, ls="none")
        handles.append(Line2D([], [], marker="*", color="white", mec="black", ms=10, ls="none",
                                  label="paper's reference point"))
    ax.set_xscale("log")
    if wmap.y_axis == "redshift":
        ax.set_yscale("log")
        ax.set_ylabel("redshift $z$")
        ax.set_xlabel(r"source-frame total mass $M$ [$M_\odot$]")
    else:
        ax.set_ylabel(r"mass ratio $q = m_1/m_2$")
        ax.set_xlabel(r"detector-frame total mass $M$ [$M_\odot$]")
    if handles:
        ax.legend(handles=handles, fontsize=7, loc="upper right", framealpha=0.85)
    held = (rf"$d_L = {ref['distance_mpc']:g}$ Mpc, " if wmap.y_axis == "q" else rf"$q = {ref['q']:g}$, ")
    subtitle = (held + rf"$\chi_{{1z}} = {ref['chi1z']:g}$, $\chi_{{2z}} = {ref['chi2z']:g}$, "
                rf"$\iota = {ref['inclination']:.3g}$, $\phi = {ref['phase']:g}$, $\psi = {ref['psi']:g}$, "
                rf"ra $= {ref['ra']:g}$, dec $= {ref['dec']:g}$; {wmap.source}")
    if quantity == "p_detect":
        subtitle += f"; spread: {wmap.bf_noise}"
    ax.set_title((title + "\n" if title else "") + subtitle, fontsize=7.5)
    fig.tight_layout()
    return fig


def plot_noise_study(study, path_stem, title=""):
    """:func:`noise_study_figure`, saved as ``path_stem``.png and .pdf (:func:`save`)."""
    return save(noise_study_figure(study, title), path_stem)


def noise_study_figure(study, title=""):
    """The Bayes-factor noise study (:class:`memforecast.physics.bfnoise.NoiseStudy`), a matplotlib Figure.

    Left: mean Delta log10 L against SNR_mem with its spread (±1 sd band and error bars),
    the fitted ``a SNR_mem^2`` and the Gaussian-noise expectation ``SNR_mem^2 / (2 ln 10)``,
    and the detection level log10 B = 2.  Right: Delta log10 L on memory-free data at
    SNR_mem = 3.03 with the expected Gaussian and the false detections beyond 2.
    """
    ln10 = math.log(10.0)
    fig, (left, right) = new_figure(1, 2, figsize=(10.5, 4.2))
    s = study.snr_mem
    order = np.argsort(s)
    left.fill_between(s[order], (study.mean - study.sd)[order], (study.mean + study.sd)[order], color="tab:blue",
                      alpha=0.2, label=r"$\pm 1$ sd over realisations")
    left.errorbar(s, study.mean, yerr=study.sd, fmt="o", color="tab:blue", ms=4, capsize=3,
                  label=f"mean of {study.n_realisations} realisations")
    fine = np.linspace(0.0, s.max() * 1.05, 200)
    left.plot(fine, study.mean_slope * fine ** 2, color="black",
              label=rf"fit: ${study.mean_slope:.4f}\,\rho_\mathrm{{mem}}^2$, sd $= {study.sd_coefficient:.4f}\,\rho_\mathrm{{mem}}$")
    left.plot(fine, fine ** 2 / (2 * ln10), color="tab:orange", ls="--",
              label=r"Gaussian noise: $\rho_\mathrm{mem}^2 / (2\ln 10) = 0.2171\,\rho_\mathrm{mem}^2$")
    left.axhline(2.0, color="red", lw=0.8, ls=":", label=r"$\log_{10}\mathcal{B} = 2$")
    left.set_xlim(0.0, s.max() * 1.05)
    left.set_xlabel(r"$\rho_\mathrm{mem}$ (SNR of the memory)")
    left.set_ylabel(r"$\Delta\log_{10}\mathcal{L}$ at the injection")
    left.legend(fontsize=7, loc="upper left")
    left.grid(alpha=0.3)
    null = study.null_delta_log10_l
    mu, sd = -study.null_snr_mem ** 2 / (2 * ln10), study.null_snr_mem / ln10
    right.hist(null, bins=80, density=True, color="tab:gray", alpha=0.7, label="memory-free data")
    xs = np.linspace(null.min(), max(null.max(), 2.5), 300)
    right.plot(xs, np.exp(-0.5 * ((xs - mu) / sd) ** 2) / (sd * math.sqrt(2 * math.pi)), color="tab:orange",
               label=rf"Normal($-\rho^2/2\ln10$, $\rho/\ln10$), $\rho = {study.null_snr_mem:.2f}$")
    right.axvline(2.0, color="red", lw=0.8, ls=":")
    right.set_xlabel(r"$\Delta\log_{10}\mathcal{L}$ (no memory in the data)")
    right.set_ylabel("probability density")
    right.set_title(f"false detections: {study.false_detection_rate:.2e} ± {study.false_detection_rate_err:.1e} "
                    f"(closed form {study.false_detection_prediction:.2e})", fontsize=8)
    right.legend(fontsize=7)
    if title:
        fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    return fig


def plot_precision(study, stem, snr_mem_cut):
    """:func:`precision_figure`, saved as ``stem``.png and .pdf at 150 dpi; returns both paths.

    Without dates or software versions in the files (:data:`PDF_METADATA`, :data:`PNG_METADATA`), so that
    the same study gives the same bytes (until 2026-12-17 the PDF carried its creation date).
    """
    fig = precision_figure(study, snr_mem_cut)
    paths = []
    for ext, meta in (("png", PNG_METADATA), ("pdf", PDF_METADATA)):
        paths.append(f"{stem}.{ext}")
        fig.savefig(paths[-1], dpi=150, metadata=meta)
    return paths


def precision_figure(study, snr_mem_cut):
    """The precision study (:func:`memforecast.population.precision.precision_study`): Fisher ``delta_gamma`` against SNR_mem
    with the law, and the distribution of their ratio, for the events with SNR_mem > ``snr_mem_cut``.

    Returns
    -------
    matplotlib.figure.Figure
    """
    t = study.table[study.table["error"] == ""]
    fig, (ax, bx) = new_figure(1, 2, figsize=(10, 4.2), gridspec_kw={"width_ratios": [1.4, 1]})
    ax.loglog(t["snr_mem"], t["delta_gamma"], ".", ms=4, alpha=0.7, label=r"Fisher, marginalised")
    ax.loglog(t["snr_mem"], t["delta_gamma_fixed"], ".", ms=2, color="0.6", label=r"Fisher, others known ($1/\mathrm{SNR_{mem}}$)")
    x = np.geomspace(max(snr_mem_cut, t["snr_mem"].min() * 0.9), t["snr_mem"].max() * 1.1, 100)
    ax.loglog(x, stats.amplitude_precision(x), "r-", label=r"paper: $2.5\,\mathrm{SNR_{mem}}^{-1.1}$")
    for level in stats.PRECISION_LEVELS:
        ax.axhline(level, color="0.8", lw=0.8, ls=":")
    ax.set_xlabel(r"$\mathrm{SNR_{mem}}$")
    ax.set_ylabel(r"$\delta\gamma$")
    ax.legend(fontsize=8)
    ax.set_title(f"{study.model}: {len(t)} events with SNR_mem > {snr_mem_cut:g}", fontsize=9)
    ratio = t["ratio"].to_numpy()
    bx.hist(np.log10(ratio), bins=30, color="C0", alpha=0.8)
    bx.axvline(0.0, color="r")
    bx.axvline(np.log10(np.median(ratio)), color="k", ls="--", label=f"median {np.median(ratio):.2f}")
    bx.set_xlabel(r"$\log_{10}(\delta\gamma_\mathrm{Fisher} / \delta\gamma_\mathrm{law})$")
    bx.set_ylabel("events")
    bx.legend(fontsize=8)
    fig.tight_layout()
    return fig

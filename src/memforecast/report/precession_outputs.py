"""The files of a precession study (:mod:`memforecast.population.precession`): its two tables, its record and its figure.

``precession.csv`` (one row per event computed), ``precession_forecast.csv`` (the aligned and corrected
Table I and Table V), ``precession.json`` (settings, the ratios' quantiles, the threshold's check,
timings) and ``precession.png`` / ``.pdf`` (:func:`precession_figure`), written deterministically
(fixed float format, no dates in the figures).
"""

from __future__ import annotations

import json
import math
import os

import numpy as np

from .figures import new_figure, save
from .tables import to_csv_bytes

#: The files a study writes (what ``runtime.staging.RUN_FILES["precession"]`` allows in its ``--out``).
PRECESSION_FILES = ("precession.csv", "precession_forecast.csv", "precession.json", "precession.png", "precession.pdf")


def _clean(value):
    """A JSON-safe copy: NaN and infinities as None."""
    if isinstance(value, dict):
        return {str(k): _clean(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_clean(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def precession_figure(study):
    """The ratios of a study: their distribution (SNR_mem and SNR_tot), and the SNR_mem ratio against
    ``q``, ``chi_p`` and the larger black hole's tilt.

    Returns
    -------
    matplotlib.figure.Figure
    """
    t = study.events[study.events["error"].fillna("") == ""]
    s = study.summary
    fig, axes = new_figure(2, 2, figsize=(9.5, 7.0))
    (a, b), (c, d) = axes
    ratios = {"SNR_mem": t["ratio_mem"].to_numpy(dtype=float), "SNR_tot": t["ratio_tot"].to_numpy(dtype=float)}
    finite = np.concatenate([v[np.isfinite(v)] for v in ratios.values()] + [np.ones(1)])
    lo, hi = float(finite.min()), float(finite.max())
    bins = np.linspace(lo - 0.01, hi + 0.01, 31) if hi - lo > 1e-9 else np.linspace(lo - 0.05, hi + 0.05, 11)
    for n, (name, values) in enumerate(ratios.items()):
        a.hist(values[np.isfinite(values)], bins=bins, histtype="step", lw=1.5, color=f"C{n}", label=name)
    a.axvline(1.0, color="0.5", lw=0.8, ls=":")
    a.set_xlabel("precessing / flattened")
    a.set_ylabel("events")
    a.legend(fontsize=8)
    a.set_title(f"tilts {s['tilts']}, {s['waveform']}: {len(t)} events (grid SNR_mem > {s['threshold']:g})",
                fontsize=9)
    for ax, column, label in ((b, "q", r"$q = m_1/m_2$"), (c, "chi_p", r"$\chi_p$"),
                              (d, "tilt1_deg", r"tilt of $\chi_1$ to $L$ [deg]")):
        for n, (name, group) in enumerate(t.groupby("population", sort=True)):
            ax.plot(group[column], group["ratio_mem"], ".", ms=3, alpha=0.7, color=f"C{n}", label=name)
        ax.axhline(1.0, color="0.5", lw=0.8, ls=":")
        ax.set_xlabel(label)
        ax.set_ylabel(r"$\mathrm{SNR_{mem}}$ ratio")
    b.legend(fontsize=7)
    fig.tight_layout()
    return fig


def write_precession(study, out_dir):
    """Write :data:`PRECESSION_FILES` into ``out_dir``; return their paths."""
    os.makedirs(out_dir, exist_ok=True)
    paths = []
    for name, frame in (("precession.csv", study.events), ("precession_forecast.csv", study.forecast)):
        path = os.path.join(out_dir, name)
        with open(path, "wb") as handle:
            handle.write(to_csv_bytes(frame))
        paths.append(path)
    path = os.path.join(out_dir, "precession.json")
    with open(path, "w") as handle:
        json.dump(_clean(study.summary), handle, indent=1, sort_keys=True)
        handle.write("\n")
    paths.append(path)
    fig = precession_figure(study)
    paths += save(fig, os.path.join(out_dir, "precession"))
    return paths

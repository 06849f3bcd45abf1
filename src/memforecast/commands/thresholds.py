"""The SNR_mem detection thresholds of a dispersion model (the paper's Table III) and the SNR_mem an amplitude
precision needs (its Table IV): what ``memforecast thresholds`` tabulates (docs/physics.md §9, §10)."""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any
from ..errors import InputError
from ..physics.dispersion import dispersion_model
from ..report import tables

if TYPE_CHECKING:
    import pandas as pd


@dataclass
class Thresholds:
    """The threshold and amplitude-precision tables of one dispersion model, with their files.

    Attributes
    ----------
    bf_noise : str
        The dispersion model of ``log10 B`` (:data:`memforecast.physics.dispersion.DISPERSION_MODELS`).
    table : pandas.DataFrame
        Table III: per mass (``mass_msun``) and criterion, the SNR_mem below which ``log10 B > 2`` happens with
        probability < Phi(-z) and above which it fails with that probability, the paper's values beside
        (:func:`memforecast.report.tables.threshold_frame`).
    precision : pandas.DataFrame
        The SNR_mem needed for each amplitude precision by the law ``delta_gamma = 2.5 SNR_mem^-1.1``, the
        paper's Table IV beside (:func:`memforecast.report.tables.precision_frame`).
    """

    bf_noise: str
    table: pd.DataFrame
    precision: pd.DataFrame

    def note(self) -> str:
        """One sentence on why the law's SNRs differ from the paper's Table IV."""
        return tables.rounding_note(self.precision)

    def to_dict(self) -> dict[str, Any]:
        """The tables as records (what ``memforecast thresholds --json`` prints)."""
        return {"bf_noise": self.bf_noise, "thresholds": self.table.to_dict(orient="records"),
                "amplitude_precision": self.precision.to_dict(orient="records"), "note": self.note()}

    def text(self) -> str:
        """Both tables in Markdown with their titles and the note (what ``memforecast thresholds`` prints)."""
        return "\n".join([
            f"SNR_mem thresholds for log10 B > 2, dispersion model '{self.bf_noise}' (paper's Table III beside)\n",
            tables.markdown_table(self.table, tables.THRESHOLD_FORMATS),
            "SNR_mem needed for an amplitude precision (delta_gamma = 2.5 SNR_mem^-1.1; paper's Table IV beside)\n",
            tables.markdown_table(self.precision, tables.PRECISION_FORMATS), self.note()])

    def write(self, out_dir: str | os.PathLike[str]) -> list[str]:
        """Write ``thresholds_{bf_noise}`` and ``amplitude_precision`` as Markdown, LaTeX and CSV into ``out_dir``;
        return the paths (:func:`memforecast.report.tables.write_threshold_tables`)."""
        return tables.write_threshold_tables(self.bf_noise, out_dir)


def run_thresholds(bf_noise: str = "paper") -> Thresholds:
    """The SNR_mem thresholds of ``log10 B > 2`` for M = 1e5, 1e6, 1e7 Msun, and the SNR_mem of each amplitude
    precision, each beside the paper's table.

    >>> th = mf.run_thresholds("gaussian")
    >>> th.table, th.precision, th.write("thresholds/")

    Parameters
    ----------
    bf_noise : str
        The spread of ``log10 B``: ``"paper"`` (its measured ``k(M) SNR_mem``), ``"gaussian"``
        (``SNR_mem / ln 10``) or another name of :data:`memforecast.physics.dispersion.DISPERSION_MODELS`.

    Returns
    -------
    Thresholds

    Raises
    ------
    memforecast.errors.InputError
        For a name that is not a dispersion model.
    """
    if not isinstance(bf_noise, str):
        raise InputError(f"bf_noise={bf_noise!r}: give the name of a dispersion model, e.g. 'paper' or 'gaussian'",
                         parameter="bf_noise")
    dispersion_model(bf_noise)  # an unknown name: InputError listing the known ones
    return Thresholds(bf_noise, tables.threshold_frame(bf_noise), tables.precision_frame())

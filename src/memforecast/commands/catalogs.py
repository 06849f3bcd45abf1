"""The synthetic population presets' one-year catalogue files: what ``memforecast synth-catalogs`` writes
(catalogs/README.md; regenerating the shipped catalogs/: docs/reproducibility.md)."""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING
from ..errors import InputError, whole_number
from ..physics.params import check_names, check_seed

if TYPE_CHECKING:
    import pandas as pd

    from ..population.catalogs.synthetic import PopulationPreset


@dataclass
class SyntheticCatalogs:
    """A choice of synthetic presets, years and seed, ready to be drawn and written.

    Attributes
    ----------
    presets : tuple of memforecast.population.catalogs.synthetic.PopulationPreset
    years : int
        One-year files per preset.
    seed : int
    """

    presets: tuple[PopulationPreset, ...]
    years: int
    seed: int

    @property
    def table(self) -> pd.DataFrame:
        """One row per preset: its parameters (:class:`~memforecast.population.catalogs.synthetic.PopulationPreset`)."""
        import pandas as pd

        return pd.DataFrame([asdict(p) for p in self.presets])

    def write(self, out_dir: str | os.PathLike[str], recorded_out: str | None = None) -> list[str]:
        """Draw and write ``out_dir/<preset>/`` with ``years`` one-year Parquet files each; return the paths.

        ``recorded_out`` is the directory each file's command records (default ``out_dir``;
        :func:`memforecast.population.catalogs.synthetic.write_preset`).
        """
        from ..population.catalogs.synthetic import write_preset

        return [path for preset in self.presets
                for path in write_preset(preset, out_dir, self.years, self.seed, recorded_out=recorded_out)]

    def text(self, out_dir: str | os.PathLike[str]) -> str:
        """One line per preset, its files and directory (what ``memforecast synth-catalogs`` prints)."""
        return "\n".join(f"{p.name}: {self.years} files in {out_dir}/{p.name}/" for p in self.presets)


def run_synth_catalogs(names: Sequence[str] | None = None, years: int | None = None,
                       seed: int | None = None) -> SyntheticCatalogs:
    """The synthetic presets ``{light,heavy}-{short,delays}-{sn,nosn}`` to draw as one-year catalogue files.

    The defaults regenerate the shipped catalogs/ (:data:`memforecast.population.catalogs.synthetic.DEFAULT_YEARS`
    files per preset, seed :data:`~memforecast.population.catalogs.synthetic.DEFAULT_SEED`).

    >>> cats = mf.run_synth_catalogs(["heavy-short-sn"], years=4)
    >>> cats.table, cats.write("my-catalogs/")

    Parameters
    ----------
    names : sequence of str, optional
        Presets (:data:`memforecast.population.catalogs.synthetic.PRESETS`; default all eight).
    years : int, optional
        One-year files per preset (>= 1).
    seed : int, optional

    Returns
    -------
    SyntheticCatalogs

    Raises
    ------
    memforecast.errors.InputError
        For an unknown preset, a number of years below 1 or a bad seed.
    """
    from ..population.catalogs.synthetic import DEFAULT_SEED, DEFAULT_YEARS, PRESETS

    names = list(PRESETS) if names is None else check_names(names, "names")
    unknown = [n for n in names if n not in PRESETS]
    if unknown:
        raise InputError(f"`names`: no preset {unknown}; presets: {sorted(PRESETS)}", parameter="names")
    years = whole_number(DEFAULT_YEARS if years is None else years, "years", parameter=True)
    seed = check_seed(DEFAULT_SEED if seed is None else seed)
    return SyntheticCatalogs(tuple(PRESETS[n] for n in names), years, seed)

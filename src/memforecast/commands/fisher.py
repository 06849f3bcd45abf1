"""The Fisher matrix of one binary with the memory amplitude ``gamma``, beside the paper's law: what
``memforecast fisher`` computes (docs/fisher.md)."""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from ..physics.waveforms import DEFAULT_MODEL, PAPER_N_CYCLES, refuse_waveform_keyword
from ..population.stats import amplitude_precision

if TYPE_CHECKING:
    import pandas as pd

    from ..physics.fisher import FisherResult
    from ..physics.noise import InstrumentNoise


@dataclass
class Fisher:
    """A Fisher matrix with the law's ``delta_gamma``, its table and its files.

    Attributes
    ----------
    result : memforecast.physics.fisher.FisherResult
        The matrices, errors, correlations and SNRs.
    delta_gamma_law : float
        ``2.5 SNR_mem^-1.1`` (:func:`memforecast.population.stats.amplitude_precision`), the paper's law at this SNR_mem.
    """

    result: FisherResult
    delta_gamma_law: float

    @property
    def table(self) -> pd.DataFrame:
        """One row per free parameter: its value, 1-sigma error and correlation with ``gamma`` (NaN for ``gamma``
        itself and without memory); each parameter in its own unit (docs/fisher.md)."""
        import pandas as pd

        r = self.result
        correlations = r.gamma_correlations()
        return pd.DataFrame({"parameter": list(r.parameters), "value": [r.values[p] for p in r.parameters],
                             "sigma": [r.sigma[p] for p in r.parameters],
                             "gamma_correlation": [correlations.get(p, float("nan")) for p in r.parameters]})

    def to_dict(self) -> dict[str, Any]:
        """:meth:`memforecast.physics.fisher.FisherResult.to_dict` with ``delta_gamma_law`` (what ``memforecast fisher
        --json`` prints)."""
        return {**self.result.to_dict(), "delta_gamma_law": self.delta_gamma_law}

    def text(self) -> str:
        """The SNRs, ``delta_gamma`` and the parameter table (what ``memforecast fisher`` prints)."""
        r = self.result
        lines = [f"SNR_tot {r.snr_tot:.6g}   SNR_mem {r.snr_mem:.6g}   condition number {r.condition_number:.3g}"]
        if r.memory:
            lines.append(f"delta_gamma       {r.delta_gamma:.5g} marginalised, {r.delta_gamma_fixed:.5g} with the "
                         f"others known (1/SNR_mem), law 2.5 SNR_mem^-1.1 = {self.delta_gamma_law:.5g}")
        correlations = r.gamma_correlations()
        lines.append(f"{'parameter':24s}{'value':>14s}{'1-sigma':>12s}" + (f"{'corr(gamma)':>13s}" if correlations else ""))
        for name in r.parameters:
            corr = f"{correlations[name]:13.3f}" if name in correlations else ""
            lines.append(f"{name:24s}{r.values[name]:14.6g}{r.sigma[name]:12.4g}{corr}")
        if r.fixed:
            lines.append(f"fixed: {', '.join(r.fixed)}")
        return "\n".join(lines)

    def write(self, out_dir: str | os.PathLike[str]) -> list[str]:
        """Write ``fisher.json`` (``to_dict``) and ``fisher.csv`` (:attr:`table`) into ``out_dir``; return the
        paths."""
        os.makedirs(out_dir, exist_ok=True)
        stem = os.path.join(out_dir, "fisher")
        with open(stem + ".json", "w") as handle:
            json.dump(self.to_dict(), handle, indent=1, sort_keys=True)
        with open(stem + ".csv", "w") as handle:
            handle.write(self.table.to_csv(index=False, float_format="%.8g", lineterminator="\n"))
        return [stem + ".json", stem + ".csv"]


@refuse_waveform_keyword()
def run_fisher(mass_msun: float, q: float, chi1z: float, chi2z: float, distance_mpc: float, inclination: float,
               phase: float, psi: float, ra: float | None = None, dec: float | None = None,
               ecliptic_longitude: float | None = None, ecliptic_latitude: float | None = None, t_c: float = 0.0, *,
               fix: Sequence[str] = (), memory: bool = True, model: str = DEFAULT_MODEL, modes: str = "all",
               memory_terms: str = "all", mass_frame: str = "detector", n_cycles: float = PAPER_N_CYCLES,
               galactic: bool = False, observation_years: float = 4.0, galactic_convention: str | None = None,
               noise_budget: str | dict | InstrumentNoise | None = None) -> Fisher:
    """Fisher matrix of one binary over its parameters and the memory amplitude ``gamma``: the marginalised
    ``delta_gamma``, the 1-sigma errors and the correlations of ``gamma``, beside the law ``2.5 SNR_mem^-1.1``.

    >>> fm = mf.run_fisher(1e6, 1.5, 0.4, 0.4, 1e4, 1.047, 1.0, 0.0, ra=0.74, dec=0.29, fix=["q"])
    >>> fm.result.delta_gamma, fm.delta_gamma_law, fm.table

    Parameters
    ----------
    mass_msun, q, chi1z, chi2z, distance_mpc, inclination, phase, psi, ra, dec, ecliptic_longitude, ecliptic_latitude, t_c
        The binary, as :func:`memforecast.physics.snr.compute_snr` takes it (give ``ra``, ``dec`` or the ecliptic pair).
    fix : sequence of str
        Parameters held known (names of :data:`memforecast.physics.params.FISHER_PARAMETERS`).
    memory : bool
        With the memory in the model (``gamma`` a parameter); ``False`` for the oscillatory signal alone.
    model, modes, memory_terms, mass_frame, n_cycles
        Waveform options (:func:`memforecast.physics.snr.binary_signal`); the segment is always the paper's
        ``n_cycles`` cycles before the peak (docs/fisher.md).
    galactic, observation_years, galactic_convention, noise_budget
        Noise options (:func:`memforecast.physics.snr.channel_signals`).

    Returns
    -------
    Fisher

    Raises
    ------
    memforecast.errors.InputError
        For bad parameters, a pole of the inclination or sky with that angle free, or a singular or
        ill-conditioned matrix (:func:`memforecast.physics.fisher.fisher_matrix`).
    """
    from ..physics.fisher import fisher_matrix

    result = fisher_matrix(mass_msun, q, chi1z, chi2z, distance_mpc, inclination, phase, psi, ra=ra, dec=dec,
                           ecliptic_longitude=ecliptic_longitude, ecliptic_latitude=ecliptic_latitude, t_c=t_c,
                           fix=fix, memory=memory, galactic=galactic, observation_years=observation_years,
                           galactic_convention=galactic_convention, noise_budget=noise_budget, model=model,
                           modes=modes, memory_terms=memory_terms, mass_frame=mass_frame, n_cycles=n_cycles)
    return Fisher(result, float(amplitude_precision(result.snr_mem)))

"""The noise study of the Bayes-factor approximation for one binary: what ``memforecast bf-noise`` runs
(docs/physics.md §9)."""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import InputError
from ..physics.waveforms import DEFAULT_MODEL, refuse_waveform_keyword
from ..report.figures import noise_study_figure, plot_noise_study
from ..runtime.progress import as_progress

if TYPE_CHECKING:
    import pandas as pd
    from matplotlib.figure import Figure

    from ..physics.bfnoise import NoiseStudy
    from ..physics.noise import InstrumentNoise
    from ..runtime.executors import Executor


@dataclass
class NoiseStudyResult:
    """A noise study with its table, figure and files.

    Attributes
    ----------
    study : memforecast.physics.bfnoise.NoiseStudy
    title : str
        What the figure's title says of the binary and the run.
    """

    study: NoiseStudy
    title: str

    @property
    def table(self) -> pd.DataFrame:
        """Mean and spread of Delta log10 L per distance (``bf_noise.csv``)."""
        import pandas as pd

        s = self.study
        return pd.DataFrame({"distance_mpc": s.distances_mpc, "snr_mem": s.snr_mem, "mean": s.mean, "sd": s.sd})

    def to_dict(self) -> dict[str, Any]:
        """The fitted slopes, the memory-free data and the false-detection rate (``bf_noise.json``)."""
        return self.study.to_dict()

    def plot(self) -> Figure:
        """The study's two panels: a matplotlib Figure."""
        return noise_study_figure(self.study, self.title)

    def write(self, out_dir: str | os.PathLike[str]) -> list[str]:
        """Write ``bf_noise.png``, ``.pdf``, ``.csv`` and ``.json`` into ``out_dir``; return the paths."""
        os.makedirs(out_dir, exist_ok=True)
        stem = os.path.join(out_dir, "bf_noise")
        paths = plot_noise_study(self.study, stem, self.title)
        with open(stem + ".csv", "w") as handle:
            handle.write(self.table.to_csv(index=False, float_format="%.8g", lineterminator="\n"))
        with open(stem + ".json", "w") as handle:
            json.dump(self.to_dict(), handle, indent=1, sort_keys=True)
        return paths + [stem + ".csv", stem + ".json"]


@refuse_waveform_keyword()
def run_noise_study(mass_msun: float, q: float, chi1z: float, chi2z: float, distance_mpc: float, inclination: float,
                    phase: float, psi: float, ra: float | None = None, dec: float | None = None,
                    ecliptic_longitude: float | None = None, ecliptic_latitude: float | None = None, t_c: float = 0.0,
                    realisations: int = 5000, seed: int = 0, distances_mpc: Sequence[float] | None = None,
                    model: str = DEFAULT_MODEL, modes: str = "all", memory_terms: str = "all",
                    mass_frame: str = "detector", n_cycles: float = 10.0, f_start_hz: float | None = None,
                    galactic: bool = False, observation_years: float = 4.0, galactic_convention: str | None = None,
                    noise_budget: str | dict | InstrumentNoise | None = None,
                    progress: Callable[[int], Any] | None = None, executor: Executor | None = None) -> NoiseStudyResult:
    """How well ``log10 B ~ SNR_mem^2 / (2 ln 10)`` describes the memory's Bayes factor in noise, for one binary.

    ``realisations`` Gaussian noise realisations at each distance of a series give the mean and spread of
    Delta log10 L against SNR_mem, the memory-free data's false detections, and their fits
    (:func:`memforecast.physics.bfnoise.run_noise_study`; docs/physics.md §9).

    Parameters
    ----------
    mass_msun, q, chi1z, chi2z, distance_mpc, inclination, phase, psi, ra, dec, ecliptic_longitude, ecliptic_latitude, t_c
        The binary, as :func:`memforecast.physics.snr.compute_snr` takes it.
    realisations : int
        Noise realisations per distance (>= 10).
    seed : int
    distances_mpc : sequence of float, optional
        The distance series [Mpc] (default: the distances of SNR_mem in
        :data:`memforecast.physics.bfnoise.DEFAULT_SNR_MEM_SERIES`).
    model, modes, memory_terms, mass_frame, n_cycles, f_start_hz
        Waveform options (:func:`memforecast.physics.snr.binary_signal`).
    galactic, observation_years, galactic_convention, noise_budget
        Noise options (:func:`memforecast.physics.snr.channel_signals`).
    progress : bool or tqdm-like, optional
        (docs/usage.md, "Progress") in distances. The old ``progress(n)`` warns.
    executor : object with a ``.map``, optional
        Where the distances' realisations are computed (:func:`memforecast.physics.bfnoise.run_noise_study`).

    Returns
    -------
    NoiseStudyResult
    """
    from ..physics.bfnoise import run_noise_study as noise_study
    from ..physics.params import binary_keywords, check_count, check_seed, numbers
    from ..physics.snr import binary_signal, channel_signals, check_options

    # every argument checked before the waveform is made
    check_options(model=model, modes=modes, memory_terms=memory_terms, mass_frame=mass_frame, n_cycles=n_cycles,
                  f_start_hz=f_start_hz, observation_years=observation_years, galactic_convention=galactic_convention)
    binary_keywords(mass_msun, dict(q=q, chi1z=chi1z, chi2z=chi2z, distance_mpc=distance_mpc, inclination=inclination,
                                    phase=phase, psi=psi, ra=ra, dec=dec, ecliptic_longitude=ecliptic_longitude,
                                    ecliptic_latitude=ecliptic_latitude, t_c=t_c), mass_frame)
    realisations, seed = check_count(realisations, "realisations"), check_seed(seed)
    if distances_mpc is not None:
        distances = numbers(distances_mpc, "distances_mpc")
        if distances.ndim != 1 or not np.all(np.isfinite(distances) & (distances > 0)):
            raise InputError(f"`distances_mpc` must be a list of finite distances > 0 Mpc, got {distances_mpc!r}",
                             parameter="distances_mpc")
    binary, signal, _ = binary_signal(mass_msun, q, chi1z, chi2z, distance_mpc, inclination, phase, psi, ra=ra,
                                      dec=dec, ecliptic_longitude=ecliptic_longitude,
                                      ecliptic_latitude=ecliptic_latitude, t_c=t_c, model=model, modes=modes,
                                      memory_terms=memory_terms, mass_frame=mass_frame, n_cycles=n_cycles,
                                      f_start_hz=f_start_hz)
    channels = channel_signals(signal, binary, galactic, observation_years, galactic_convention=galactic_convention,
                               noise_budget=noise_budget)
    with as_progress(progress, desc="bf-noise", unit="distance", legacy="n",
                     where="memforecast.run_noise_study") as bar:
        study = noise_study(channels, binary.distance_mpc, realisations, seed, distances_mpc=distances_mpc,
                            progress=bar, executor=executor)
    title = (f"{model}, M = {binary.mass_msun:.3g} Msun, q = {q:g}, chi = ({chi1z:g}, {chi2z:g}), "
             f"iota = {inclination:.3g}; {realisations} realisations per distance, seed {seed}")
    return NoiseStudyResult(study, title)

"""Noise study of the Bayes-factor approximation (paper Sec. III C; docs/physics.md §9).

For one binary, Gaussian noise realisations coloured by the PSD are drawn independently
per TDI channel and frequency bin (Re and Im each ``Normal(0, S / (4 df))``, so that
``Var <n|h> = <h|h>``), added to the injected signal, and the log-likelihood ratio of
the models with and without memory is evaluated at the injection:

    Delta ln L = ln L(h_o + h_mem) - ln L(h_o) = <d - h_o | h_mem> - <h_mem | h_mem> / 2,

with ``ln L(h) = -<d - h | d - h> / 2`` (the identity is exact).  For data with memory,
``d = h_o + h_mem + n`` and ``Delta ln L = <n|h_mem> + SNR_mem^2 / 2``, so
``Delta log10 L ~ Normal(SNR_mem^2 / (2 ln 10), SNR_mem / ln 10)``; for memory-free data,
``d = h_o + n``, the mean is ``-SNR_mem^2 / (2 ln 10)`` and the false-detection rate
``P(Delta log10 L > 2) = Phi((-SNR_mem^2 / (2 ln 10) - 2) ln 10 / SNR_mem)``, largest
(1.2e-3) at ``SNR_mem = 2 sqrt(ln 10) = 3.03``.

Over a series of distances the study fits ``mean = a SNR_mem^2`` and ``sd = b SNR_mem``
(weighted least squares through the origin); Gaussian noise gives ``a = 1 / (2 ln 10)`` and
``b = 1 / ln 10``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.special import ndtr

from ..constants import LN10
from .snr import inner_product
from ..errors import InputError
from ..runtime.progress import as_progress

#: SNR_mem values of the default distance series.
DEFAULT_SNR_MEM_SERIES = (1.0, 1.5, 2.0, 3.0, 4.0, 5.0, 6.0, 8.0, 10.0)
#: SNR_mem of the memory-free data: where the false-detection rate is largest.
NULL_SNR_MEM = 2.0 * math.sqrt(LN10)
#: Realisations drawn at once (bounds memory: 3 channels x F bins x 2 x 8 bytes each).
REALISATION_CHUNK = 64


def noise_realisations(rng, psd, weights_hz, n):
    """``n`` Gaussian noise spectra, shape (n, 3, F): Re, Im ~ Normal(0, S / (4 df)) per channel and bin."""
    sigma = np.sqrt(psd / (4.0 * weights_hz))
    draws = rng.standard_normal((n, 2) + psd.shape)
    return (draws[:, 0] + 1j * draws[:, 1]) * sigma


def delta_log10_likelihood(residual, memory, psd, weights_hz):
    """``log10 L(h_o + h_mem) - log10 L(h_o)`` for data residuals ``d - h_o`` (module docstring)."""
    return (inner_product(residual, memory, psd, weights_hz)
            - 0.5 * inner_product(memory, memory, psd, weights_hz)) / LN10


def false_detection_prediction(snr_mem, target=2.0):
    """Closed-form ``P(Delta log10 L > target)`` on memory-free Gaussian data."""
    return float(ndtr((-snr_mem ** 2 / (2.0 * LN10) - target) * LN10 / snr_mem))


def fit_through_origin(x, y, sigma):
    """Slope of ``y = c x`` by weighted least squares, and its standard error."""
    w = 1.0 / np.asarray(sigma) ** 2
    slope = float(np.sum(w * x * y) / np.sum(w * x * x))
    return slope, float(1.0 / math.sqrt(np.sum(w * x * x)))


@dataclass
class NoiseStudy:
    """Result of :func:`run_noise_study`.

    Attributes
    ----------
    distances_mpc, snr_mem : ndarray, shape (D,)
    delta_log10_l : ndarray, shape (D, R)
        With memory injected.
    null_distance_mpc, null_snr_mem : float
    null_delta_log10_l : ndarray, shape (R,)
        Memory-free data at ``null_snr_mem``.
    mean, sd : ndarray, shape (D,)
    mean_slope, mean_slope_err, sd_coefficient, sd_coefficient_err : float
    false_detection_rate, false_detection_rate_err, false_detection_prediction : float
    snr_tot_reference : float
        SNR_tot at the binary's own distance.
    """

    distances_mpc: np.ndarray
    snr_mem: np.ndarray
    delta_log10_l: np.ndarray
    null_distance_mpc: float
    null_snr_mem: float
    null_delta_log10_l: np.ndarray
    mean: np.ndarray
    sd: np.ndarray
    mean_slope: float
    mean_slope_err: float
    sd_coefficient: float
    sd_coefficient_err: float
    false_detection_rate: float
    false_detection_rate_err: float
    false_detection_prediction: float
    snr_tot_reference: float
    seed: int

    @property
    def n_realisations(self):
        return self.delta_log10_l.shape[1]

    def to_dict(self):
        """The JSON summary (``mean_slope``, ``sd_coefficient``, false-detection rate and its prediction)."""
        return {"mean_slope": self.mean_slope, "mean_slope_err": self.mean_slope_err,
                "mean_slope_expected": 1.0 / (2.0 * LN10), "sd_coefficient": self.sd_coefficient,
                "sd_coefficient_err": self.sd_coefficient_err, "sd_coefficient_expected": 1.0 / LN10,
                "false_detection_rate": self.false_detection_rate,
                "false_detection_rate_err": self.false_detection_rate_err,
                "false_detection_prediction": self.false_detection_prediction,
                "null_snr_mem": self.null_snr_mem, "null_mean": float(np.mean(self.null_delta_log10_l)),
                "null_mean_expected": -self.null_snr_mem ** 2 / (2.0 * LN10),
                "realizations": self.n_realisations, "seed": self.seed,
                "distances_mpc": self.distances_mpc.tolist(), "snr_mem": self.snr_mem.tolist(),
                "mean": self.mean.tolist(), "sd": self.sd.tolist(), "snr_tot_reference": self.snr_tot_reference}


def _memory_projection(channels):
    """Weights ``a`` (2, 3, F) with ``<n|h_mem> = sum(draws * a)`` for noise ``n = (x + i y) sigma`` built from
    standard normals ``draws = (x, y)`` as in :func:`noise_realisations`: ``a = 4 w sigma (Re, Im) h_mem / S``."""
    sigma = np.sqrt(channels.psd / (4.0 * channels.weights_hz))
    scaled = 4.0 * channels.weights_hz * sigma / channels.psd * channels.memory
    return np.stack([scaled.real, scaled.imag])


def _study_at(rng, projection, snr_ref, shape, scale, n_realisations, with_memory):
    """Delta log10 L of ``n_realisations`` noise draws, signals scaled by ``scale`` (= d_ref / d).

    The likelihood ratio is linear in the noise: with ``X = <n|h_mem>`` at the reference
    distance, ``Delta ln L = scale X + scale^2 SNR_ref^2 / 2`` with memory injected and
    ``scale X - scale^2 SNR_ref^2 / 2`` without (module docstring).  So each realisation
    costs one projection of its normals (drawn exactly as :func:`noise_realisations` does),
    not a new residual and two inner products.
    """
    flat = projection.ravel()
    out = np.empty(n_realisations)
    for start in range(0, n_realisations, REALISATION_CHUNK):
        n = min(REALISATION_CHUNK, n_realisations - start)
        draws = rng.standard_normal((n, 2) + shape)
        out[start:start + n] = draws.reshape(n, -1) @ flat
    half_power = 0.5 * (scale * snr_ref) ** 2
    return (scale * out + (half_power if with_memory else -half_power)) / LN10


#: Fewest noise realisations per distance the study takes (it fits a mean and a spread).
MIN_REALISATIONS = 10


def run_noise_study(channels, distance_mpc, n_realisations=5000, seed=0, snr_mem_series=DEFAULT_SNR_MEM_SERIES,
                    distances_mpc=None, progress=None, executor=None):
    """Monte Carlo of Delta log10 L over noise realisations and a series of distances.

    Parameters
    ----------
    channels : memforecast.physics.snr.ChannelSignals
        The binary's spectra at ``distance_mpc``.
    distance_mpc : float
        Distance the spectra were computed at [Mpc].
    n_realisations : int
        Noise realisations per distance.
    seed : int
    snr_mem_series : sequence of float
        SNR_mem values whose distances form the series (ignored with ``distances_mpc``).
    distances_mpc : sequence of float, optional
        Explicit distance series [Mpc].
    progress : bool or tqdm-like, optional
        (docs/usage.md, "Progress") ``update(1)`` after each distance. The old ``progress(n)`` warns.
    executor : object with a ``.map``, optional
        Where the distances' realisations are computed (default: threads of this process,
        :class:`memforecast.runtime.executors.ThreadExecutor`); the numbers do not depend on it.

    Returns
    -------
    NoiseStudy
    """
    if n_realisations < MIN_REALISATIONS:
        raise InputError(f"n_realisations={n_realisations}: give at least {MIN_REALISATIONS} noise realisations per "
                         "distance (the study fits a mean and a spread)")
    snr_ref = math.sqrt(float(inner_product(channels.memory, channels.memory, channels.psd, channels.weights_hz)))
    if not snr_ref > 0:
        raise InputError("the binary has no memory signal in the band (SNR_mem = 0)")
    if distances_mpc is None:
        distances = np.array([distance_mpc * snr_ref / s for s in snr_mem_series])
    else:
        distances = np.asarray(distances_mpc, dtype=float)
        if np.any(distances <= 0):
            raise InputError(f"distances must be > 0 Mpc, got {distances.tolist()}")
    tot = channels.oscillatory + channels.memory
    snr_tot = math.sqrt(float(inner_product(tot, tot, channels.psd, channels.weights_hz)))
    streams = np.random.SeedSequence(int(seed)).spawn(len(distances) + 1)
    projection = _memory_projection(channels)
    null_distance = distance_mpc * snr_ref / NULL_SNR_MEM
    # each distance (and the null) has its own stream, so they can run anywhere, in any order
    jobs = [(_study_at, np.random.default_rng(streams[i]), projection, snr_ref, channels.psd.shape,
             distance_mpc / distances[i], n_realisations, True) for i in range(len(distances))]
    jobs.append((_study_at, np.random.default_rng(streams[-1]), projection, snr_ref, channels.psd.shape,
                 distance_mpc / null_distance, n_realisations, False))

    def arrived(number, _):
        if number < len(distances):
            bar.update(1)

    # numpy's normal generator and the projection release the GIL, so the default is threads;
    # BLAS is held to one thread per projection (its own threads would only spin beside ours;
    # each output is one dot product either way, so the numbers do not change)
    from ..runtime.executors import ThreadExecutor, as_executor
    from ..runtime.threads import get_threads, limited_blas_threads

    executor = as_executor(executor, default=lambda: ThreadExecutor(max(1, min(get_threads(), len(distances))),
                                                                    name="memforecast-bf-noise"))
    with limited_blas_threads(1, required=False), \
            as_progress(progress, total=len(distances), desc="bf-noise", unit="distance", legacy="n",
                        where="memforecast.physics.bfnoise.run_noise_study") as bar:
        *rows, null = executor.run(jobs, on_result=arrived)
    samples = np.array(rows).reshape(len(distances), n_realisations)
    snr_mem = snr_ref * distance_mpc / distances
    mean, sd = samples.mean(axis=1), samples.std(axis=1, ddof=1)
    slope, slope_err = fit_through_origin(snr_mem ** 2, mean, sd / math.sqrt(n_realisations))
    coefficient, coefficient_err = fit_through_origin(snr_mem, sd, sd / math.sqrt(2.0 * (n_realisations - 1)))
    rate = float(np.mean(null > 2.0))
    predicted = false_detection_prediction(NULL_SNR_MEM)
    return NoiseStudy(distances_mpc=distances, snr_mem=snr_mem, delta_log10_l=samples, null_distance_mpc=null_distance,
                      null_snr_mem=NULL_SNR_MEM, null_delta_log10_l=null, mean=mean, sd=sd, mean_slope=slope,
                      mean_slope_err=slope_err, sd_coefficient=coefficient, sd_coefficient_err=coefficient_err,
                      false_detection_rate=rate,
                      false_detection_rate_err=math.sqrt(predicted * (1 - predicted) / n_realisations),
                      false_detection_prediction=predicted, snr_tot_reference=snr_tot, seed=int(seed))

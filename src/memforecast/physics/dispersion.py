"""Dispersion models of ``log10 B``: how the Bayes factor of one event scatters about its mean.

Every model has the same mean, ``<log10 B> = SNR_mem^2 / (2 ln 10)`` (Gaussian noise and a
peaked likelihood; the paper's fit is ``0.2172 SNR_mem^2``, arXiv:2601.23230 Sec. IV), and a
Normal scatter of standard deviation :meth:`DispersionModel.sd` about it.  A model is one small
class that says only what its ``sd(snr_mem, mass_msun)`` is (and, for a model fitted over a mass
range, which masses it holds outside that range); drawing ``log10 B``, the detection probability
``P(log10 B > 2)`` of the maps and the SNR_mem thresholds of the paper's Table III are written
once, in :class:`DispersionModel`, in terms of that ``sd`` alone.

``mean`` (:class:`MeanOnly`)
    ``sd = 0``: every event has the mean ``log10 B``;
``gaussian`` (:class:`GaussianNoise`)
    ``sd = SNR_mem / ln 10``, the spread of ``Delta log10 L`` in Gaussian noise;
``paper`` (:class:`PaperSpread`)
    ``sd = k(M) SNR_mem`` with the paper's measured ``k`` = 0.2747, 0.3323, 0.5495 at
    detector-frame M = 1e5, 1e6, 1e7 Msun (the values that reproduce its Table III), linear in
    ``log10 M`` between and held constant outside (those events are reported as held).

:func:`dispersion_model` looks a model up by name in :data:`DISPERSION_MODELS`.
"""

from __future__ import annotations

import math

import numpy as np

from ..constants import LN10
from ..errors import InputError


def log10_bayes_factor(snr_mem):
    """Mean log10 Bayes factor for memory, ``SNR_mem^2 / (2 ln 10)`` (paper Sec. III C)."""
    return np.asarray(snr_mem) ** 2 / (2.0 * LN10)

#: log10 B an event (or a cumulative sum of events) must exceed to claim memory.
BAYES_FACTOR_TARGET = 2.0


class DispersionModel:
    """A Normal scatter of ``log10 B`` about ``SNR_mem^2 / (2 ln 10)`` of standard deviation :meth:`sd`.

    Subclasses set :attr:`name` and implement :meth:`sd`; a model fitted over a mass range
    also overrides :meth:`held`.  A model whose ``sd`` is zero by construction sets
    :attr:`scatter` to False: it draws no random numbers, and its detection probability is a
    step at ``<log10 B> = target``.
    """

    #: Name in :data:`DISPERSION_MODELS` (the ``--bf-noise`` value).
    name = ""
    #: The spread in one line, for captions.
    formula = ""
    #: False when ``sd`` is identically zero.
    scatter = True

    def sd(self, snr_mem, mass_msun):
        """Standard deviation of ``log10 B`` of events of memory SNR ``snr_mem`` and detector-frame mass [Msun]."""
        raise NotImplementedError

    def held(self, mass_msun):
        """Mask of the masses whose spread was held at the edge of the model's range (none by default)."""
        return np.zeros(np.shape(mass_msun), dtype=bool)

    def draw(self, snr_mem, mass_msun, rng):
        """One ``log10 B`` per event: the mean plus ``sd`` times a standard Normal draw from ``rng``.

        Returns
        -------
        log10_b : ndarray
        held : ndarray of bool
            Events whose spread was held (see :meth:`held`).
        """
        snr_mem = np.asarray(snr_mem, dtype=float)
        mean = log10_bayes_factor(snr_mem)
        held = self.held(np.broadcast_to(mass_msun, snr_mem.shape))
        if not self.scatter:
            return mean, held
        return mean + self.sd(snr_mem, mass_msun) * rng.standard_normal(mean.shape), held

    def detection_probability(self, snr_mem, mass_msun, target=BAYES_FACTOR_TARGET):
        """``P(log10 B > target) = Phi((<log10 B> - target) / sd)``; a step at the mean where ``sd = 0``."""
        from scipy.special import ndtr

        mean = log10_bayes_factor(np.asarray(snr_mem, dtype=float))
        sd = self.sd(snr_mem, mass_msun)
        with np.errstate(divide="ignore", invalid="ignore"):
            p = ndtr((mean - target) / sd)
        return np.where(sd > 0, p, (mean > target).astype(float))

    def snr_at_detection_probability(self, probability, mass_msun, target=BAYES_FACTOR_TARGET):
        """SNR_mem at which :meth:`detection_probability` equals ``probability`` at one mass.

        With ``sd`` growing at most linearly in SNR_mem, ``(<log10 B> - target) / sd`` increases
        with SNR_mem and the root is unique (found by Brent's method).  Without scatter every
        probability is reached at the step, ``SNR_mem = sqrt(2 ln 10 target)``.
        """
        from scipy.optimize import brentq

        if not self.scatter:
            return math.sqrt(2.0 * LN10 * target)
        if not 0.0 < probability < 1.0:
            raise InputError(f"probability must lie in (0, 1), got {probability!r}")
        return float(brentq(lambda s: float(self.detection_probability(s, mass_msun, target)) - probability,
                            1e-6, 1e3, xtol=1e-12, rtol=1e-12))


class MeanOnly(DispersionModel):
    """No scatter: ``log10 B = SNR_mem^2 / (2 ln 10)`` for every event."""

    name = "mean"
    formula = "sd = 0"
    scatter = False

    def sd(self, snr_mem, mass_msun):
        return np.zeros_like(np.asarray(snr_mem, dtype=float))


class GaussianNoise(DispersionModel):
    """``sd = SNR_mem / ln 10``: the spread of ``Delta log10 L`` at the injection in Gaussian noise."""

    name = "gaussian"
    formula = "sd = SNR_mem / ln 10"

    def sd(self, snr_mem, mass_msun):
        return np.asarray(snr_mem, dtype=float) / LN10


class PaperSpread(DispersionModel):
    """``sd = k(M) SNR_mem`` with the paper's measured ``k(M)`` (reproducing its Table III).

    ``k`` is interpolated linearly in ``log10 M`` between :attr:`mass_msun` and held at the end
    values outside them.
    """

    name = "paper"
    formula = "sd = k(M) SNR_mem (the paper's Table III spread)"
    #: Detector-frame masses [Msun] of the paper's measured spread coefficients.
    mass_msun = (1e5, 1e6, 1e7)
    #: The coefficients ``k`` of ``sd(log10 B) = k SNR_mem`` at those masses.
    coefficient = (0.2747, 0.3323, 0.5495)

    def spread_coefficient(self, mass_msun):
        """``k(M)`` at detector-frame masses [Msun]."""
        return np.interp(np.log10(np.asarray(mass_msun, dtype=float)), np.log10(self.mass_msun), self.coefficient)

    def held(self, mass_msun):
        log_m, nodes = np.log10(np.asarray(mass_msun, dtype=float)), np.log10(self.mass_msun)
        return (log_m < nodes[0]) | (log_m > nodes[-1])

    def sd(self, snr_mem, mass_msun):
        snr_mem = np.asarray(snr_mem, dtype=float)
        return self.spread_coefficient(np.broadcast_to(mass_msun, snr_mem.shape)) * snr_mem


#: The dispersion models by name, in the order the CLI lists them.
DISPERSION_MODELS = {model.name: model for model in (MeanOnly(), GaussianNoise(), PaperSpread())}


def dispersion_model(name):
    """The :class:`DispersionModel` called ``name`` (a model object is returned as it is).

    Raises
    ------
    memforecast.errors.InputError
        For an unknown name, listing the known ones.
    """
    if isinstance(name, DispersionModel):
        return name
    try:
        return DISPERSION_MODELS[name]
    except (KeyError, TypeError):
        raise InputError(f"unknown Bayes-factor noise model {name!r}; choose one of "
                         f"{', '.join(DISPERSION_MODELS)}") from None

"""The Fisher matrix from its derivatives, its inverse and its free parameters.

``F_ij = <d_i h | d_j h>`` (``_gram()``, with the inner product of
:func:`memforecast.physics.snr.inner_product`), normalised to ``F_ij / sqrt(F_ii F_jj)`` and
inverted into the covariance and correlation matrices, a degenerate matrix refused with the
combination it leaves unconstrained (:func:`invert_fisher`; Vallisneri 2008,
arXiv:gr-qc/0703086, Sec. II; docs/fisher.md).  The parameters' values at a binary and the
ones left free by ``fix``: :func:`parameter_values`, :func:`free_parameters`.  Re-exported by
:mod:`memforecast.physics.fisher`.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import InputError
from .fourier import inner_product
from .params import FISHER_PARAMETERS as PARAMETERS

#: Largest accepted condition number of the normalised Fisher matrix ``F_ij / sqrt(F_ii F_jj)``.
MAX_CONDITION = 1e10


def degenerate_direction(normalised, parameters):
    """The least-constrained combination of the normalised matrix, as text (e.g. ``0.71 phase + 0.71 psi``)."""
    eigenvalues, eigenvectors = np.linalg.eigh(normalised)
    vector = eigenvectors[:, 0]
    vector = vector * np.sign(vector[np.argmax(np.abs(vector))])
    order = np.argsort(-np.abs(vector))
    terms = [f"{vector[i]:+.2f} {parameters[i]}" for i in order if abs(vector[i]) >= 0.2]
    return " ".join(terms).lstrip("+")


def invert_fisher(fisher, parameters, max_condition=MAX_CONDITION):
    """Covariance ``F^-1``, correlation matrix and condition number, refusing a degenerate matrix.

    The matrix is normalised to ``N_ij = F_ij / sqrt(F_ii F_jj)`` before the inversion, so that
    the condition number measures degeneracy rather than the parameters' units.

    Raises
    ------
    memforecast.errors.InputError
        When a parameter carries no information or ``cond(N) > max_condition``, naming the
        degenerate direction.
    """
    diagonal = np.diag(fisher).copy()
    empty = [p for p, d in zip(parameters, diagonal) if not d > 0]
    if empty:
        raise InputError(f"the signal does not depend on {', '.join(empty)} here (zero Fisher information); "
                         f"fix {'it' if len(empty) == 1 else 'them'} (`fix={' '.join(empty)}`)", parameter="fix")
    root = np.sqrt(diagonal)
    normalised = fisher / np.outer(root, root)
    eigenvalues = np.linalg.eigvalsh(normalised)
    condition = float(eigenvalues[-1] / eigenvalues[0]) if eigenvalues[0] > 0 else math.inf
    if not condition <= max_condition:
        direction = degenerate_direction(normalised, parameters)
        raise InputError(f"the Fisher matrix is singular or ill-conditioned (condition number {condition:.3g} > "
                         f"{max_condition:.3g}): the combination {direction} is unconstrained, so these parameters "
                         f"are degenerate here (e.g. phase and psi for a face-on binary); fix one of them with `fix`", parameter="fix")
    inverse = np.linalg.inv(normalised)
    inverse = 0.5 * (inverse + inverse.T)
    covariance = inverse / np.outer(root, root)
    sd = np.sqrt(np.diag(inverse))
    correlation = inverse / np.outer(sd, sd)
    return covariance, correlation, condition


def parameter_values(binary):
    """Every parameter of :data:`PARAMETERS` at a binary (``time_shift = 0``, ``gamma = 1``)."""
    return {"ln_mass": math.log(binary.mass_msun), "q": binary.q, "chi1z": binary.chi1z, "chi2z": binary.chi2z,
            "ln_distance": math.log(binary.distance_mpc), "cos_inclination": math.cos(binary.inclination),
            "phase": binary.phase, "psi": binary.psi, "ecliptic_longitude": binary.ecliptic_longitude,
            "sin_ecliptic_latitude": math.sin(binary.ecliptic_latitude), "time_shift": 0.0, "gamma": 1.0}


def free_parameters(fix=(), memory=True):
    """The parameters left free by ``fix`` (and without ``gamma`` when there is no memory)."""
    unknown = [p for p in fix if p not in PARAMETERS]
    if unknown:
        raise InputError(f"cannot fix {', '.join(unknown)}: not a Fisher parameter; choose from {', '.join(PARAMETERS)}")
    free = tuple(p for p in PARAMETERS if p not in fix and (memory or p != "gamma"))
    if not free:
        raise InputError("every parameter is fixed: leave at least one free")
    return free


def _gram(derivatives, channels):
    """``F_ij = <d_i h | d_j h>`` of a stack of derivatives, symmetrised."""
    fisher = inner_product(derivatives[:, None], derivatives[None, :], channels.psd, channels.weights_hz)
    return 0.5 * (fisher + fisher.T)

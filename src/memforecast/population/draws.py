"""The random draws of universes: their streams, the files of each universe and the extrinsic parameters
(docs/physics.md §11; the rules in :mod:`memforecast.population.universes`' docstring).

Random streams: ``SeedSequence(seed, spawn_key=(crc32(model name), T))`` (:func:`model_seed_sequence`,
:data:`STREAM_RULE`).  Extrinsic parameters: sky isotropic in ecliptic coordinates (``lambda`` uniform,
``sin beta`` uniform), ``cos iota`` uniform in [-1, 1], ``psi`` uniform in [0, pi), ``phi_ref`` uniform in
[0, 2 pi), ``t_c`` uniform over the T years (:func:`draw_extrinsic`, and a slice of it bit for bit,
:func:`draw_extrinsic_slice`).
"""

from __future__ import annotations

import math
import zlib

import numpy as np

from ..constants import YEAR_S
from ..errors import InputError
from ..physics.params import check_seed


def model_seed_sequence(seed, name, years):
    """Root random stream of one (model, duration) forecast: the model's name is an input (:data:`STREAM_RULE`)."""
    return np.random.SeedSequence(check_seed(seed), spawn_key=stream_key(name, years))


#: How a forecast's random streams are keyed, in words (forecast.json ``random_streams``, README).
STREAM_RULE = ("numpy.random.SeedSequence(seed, spawn_key=(crc32(model name), T)): each model's draws depend on "
               "its name (the directory name), T and the seed only; renaming a model changes its draws, adding or "
               "removing another model does not")


def stream_key(name, years):
    """The ``spawn_key`` of a (model, duration) stream: ``(crc32(name), T)``; the name is an input."""
    return (zlib.crc32(name.encode()), int(years))


def draw_file_sets(rng, n_files, years, universes):
    """For each universe, ``years`` distinct file indices out of ``n_files``.

    Returns
    -------
    ndarray of int, shape (universes, years)
        Each row a uniformly random ordered choice without replacement.
    """
    if years > n_files:
        raise InputError(f"a {years}-year universe needs {years} distinct 1-year files; the model has only "
                         f"{n_files}: add files or forecast fewer years")
    if years < 1:
        raise InputError(f"years must be >= 1, got {years}")
    keys = rng.random((universes, n_files))
    return np.argsort(keys, axis=1, kind="stable")[:, :years]


def draw_extrinsic(rng, n, years):
    """Extrinsic parameters of ``n`` draws (the module docstring gives their distributions).

    Returns
    -------
    dict of ndarray
        ``ecliptic_longitude, ecliptic_latitude, inclination, psi, phase`` [rad], ``t_c`` [s].
    """
    return _extrinsic_from_uniforms(rng.random((6, n)), years)


def draw_extrinsic_slice(seed, n, start, stop, years):
    """Draws ``start .. stop - 1`` of ``draw_extrinsic(default_rng(seed), n, years)``, bit for bit.

    The other draws are skipped, not made: ``PCG64.advance`` jumps over them (each uniform
    double takes one 64-bit output).

    Parameters
    ----------
    seed : numpy.random.SeedSequence
    n, start, stop, years : int

    Returns
    -------
    dict of ndarray
        As :func:`draw_extrinsic`, of length ``stop - start``.
    """
    bits = np.random.PCG64(seed)
    rng = np.random.Generator(bits)
    m = stop - start
    u = np.empty((6, m))
    bits.advance(start)
    for k in range(6):
        u[k] = rng.random(m)
        bits.advance(n - m)
    return _extrinsic_from_uniforms(u, years)


def _extrinsic_from_uniforms(u, years):
    """The extrinsic parameters of :func:`draw_extrinsic` from six rows of uniforms in [0, 1)."""
    return dict(ecliptic_longitude=2.0 * math.pi * u[0], ecliptic_latitude=np.arcsin(2.0 * u[1] - 1.0),
                inclination=np.arccos(2.0 * u[2] - 1.0), psi=math.pi * u[3], phase=2.0 * math.pi * u[4],
                t_c=years * YEAR_S * u[5])

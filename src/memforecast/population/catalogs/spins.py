"""Spin vectors from a catalogue's columns, and their consistency (docs/precession.md §2; docs/usage.md).

The forecast flattens each spin to ``chi_z`` (:func:`~memforecast.population.catalogs.events.aligned_spins`);
a file that says more about a spin's direction keeps it here, for the precession study
(:mod:`memforecast.population.precession`, ``tilts="catalogue"``):

======================================  ===============================================================
columns                                 the spin of black hole ``k``
======================================  ===============================================================
``chi{k}x chi{k}y chi{k}z``             the vector as given (in the ``L0`` frame: ``z`` along the
                                        orbital angular momentum ``L``)
``a{k} thS{k} phS{k}``                  magnitude, polar angle to ``L``, azimuth around it:
                                        ``a (sin thS cos phS, sin thS sin phS, cos thS)``
``a{k} thS{k}`` (no azimuth; the LDC /  the in-plane magnitude ``a sin thS``, its azimuth unknown: the
Barausse ``.dat`` files)                study draws it uniform in [0, 2 pi) from a seeded stream of its
                                        own (:func:`memforecast.population.tilts.tilt_stream`), the
                                        stated assumption of docs/precession.md §2
``chi{k}z`` only                        ``(0, 0, chi_z)``: nothing is known in the plane
======================================  ===============================================================

``thL`` and ``phL`` (the direction of ``L`` on the sky, in the LDC files) are known column names but
never read: the universes draw each event's orientation afresh, so a file's own is not used.

Where a file gives a spin twice, the two must agree to :data:`SPIN_AGREEMENT` (a value printed
rounded): ``a{k}`` and the norm of ``chi{k}x, y, z``; ``chi{k}z`` and ``a{k} cos thS{k}``.  A file where
they do not is refused (:func:`check_spin_consistency`), naming the file, the columns, how many
events disagree and the first one's line.
"""

from __future__ import annotations

import numpy as np

from ...errors import CatalogueError

#: Largest difference between two spellings of one spin (``a`` against ``|chi|``, ``chi_z`` against
#: ``a cos thS``) a file may have: values printed to three decimals.
SPIN_AGREEMENT = 1e-3


def _where(bad, lines):
    row = int(np.flatnonzero(bad)[0])
    return row, (f"line {int(lines[row])}" if lines is not None else f"row {row} (0-based)")


def check_spin_consistency(raw, path="", lines=None):
    """Refuse a file whose two spellings of a spin disagree (module docstring).

    Raises
    ------
    CatalogueError
        Naming the file, the columns, the count of events that disagree and the first one.
    """
    describe = getattr(raw, "describe", lambda name: f"column {name!r}")
    for k in ("1", "2"):
        pairs = []
        vector = all(f"chi{k}{c}" in raw for c in "xyz")
        if vector and f"a{k}" in raw:
            norm = np.sqrt(sum(np.asarray(raw[f"chi{k}{c}"], dtype=float) ** 2 for c in "xyz"))
            pairs.append((f"a{k}", np.asarray(raw[f"a{k}"], dtype=float), f"the norm of chi{k}x, chi{k}y, chi{k}z", norm))
        if f"chi{k}z" in raw and f"a{k}" in raw and f"thS{k}" in raw:
            projected = np.asarray(raw[f"a{k}"], dtype=float) * np.cos(np.asarray(raw[f"thS{k}"], dtype=float))
            pairs.append((f"chi{k}z", np.asarray(raw[f"chi{k}z"], dtype=float), f"a{k} cos thS{k}", projected))
        for name, given, other, value in pairs:
            with np.errstate(invalid="ignore"):
                bad = np.isfinite(given) & np.isfinite(value) & (np.abs(given - value) > SPIN_AGREEMENT)
            if bad.any():
                row, at = _where(bad, lines)
                raise CatalogueError(
                    f"{path}: {describe(name)} and {other} disagree for {int(np.count_nonzero(bad))} of {given.size} "
                    f"events (the first at {at}: {given[row]:.6g} against {value[row]:.6g}, beyond "
                    f"{SPIN_AGREEMENT:g}); one of the columns is not what its name says: fix it, or rename it away "
                    "with a column map", parameter="columns")


def in_plane_spins(raw):
    """Each spin's in-plane magnitude and azimuth from the columns a file has, or None for a file of z spins.

    Returns
    -------
    dict or None
        ``perp1, perp2`` (``>= 0``), ``azimuth1, azimuth2`` [rad] (NaN where the file gives none),
        ``magnitude1, magnitude2``; None when neither spin has anything in the plane (z spins only).
    """
    out, known = {}, False
    for k in ("1", "2"):
        if all(f"chi{k}{c}" in raw for c in "xyz"):
            x, y, z = (np.asarray(raw[f"chi{k}{c}"], dtype=float) for c in "xyz")
            perp, azimuth, magnitude = np.hypot(x, y), np.arctan2(y, x), np.sqrt(x * x + y * y + z * z)
        elif f"a{k}" in raw and f"thS{k}" in raw:
            a, theta = np.asarray(raw[f"a{k}"], dtype=float), np.asarray(raw[f"thS{k}"], dtype=float)
            perp, magnitude = np.abs(a) * np.sin(theta), np.abs(a)
            phi = raw.get(f"phS{k}")
            azimuth = np.full(a.shape, np.nan) if phi is None else np.asarray(phi, dtype=float)
        else:  # chi{k}z only: nothing in the plane
            z = np.asarray(raw[f"chi{k}z"], dtype=float)
            out.update({f"perp{k}": np.zeros(z.shape), f"azimuth{k}": np.zeros(z.shape), f"magnitude{k}": np.abs(z)})
            continue
        known = True
        out.update({f"perp{k}": perp, f"azimuth{k}": azimuth, f"magnitude{k}": magnitude})
    return out if known else None


def spin_vectors(chi_z, spins, k, azimuth_fill):
    """The vectors ``(n, 3)`` of black hole ``k`` from its z spins and :func:`in_plane_spins`, the missing azimuths
    taken from ``azimuth_fill`` [rad] (an array: the study's seeded stream)."""
    chi_z = np.asarray(chi_z, dtype=float)
    out = np.zeros(chi_z.shape + (3,))
    out[:, 2] = chi_z
    if spins is None:
        return out
    azimuth = np.where(np.isnan(spins[f"azimuth{k}"]), azimuth_fill, spins[f"azimuth{k}"])
    out[:, 0], out[:, 1] = spins[f"perp{k}"] * np.cos(azimuth), spins[f"perp{k}"] * np.sin(azimuth)
    return out

"""Validation of one file's events (:func:`~memforecast.population.catalogs.events.validate_events`), per event, never silently.

=============================  =========================================================
fault                          action
=============================  =========================================================
missing column                 :class:`CatalogueError` naming the column and the file
a used value is not a number   :class:`CatalogueError` naming file, line and column
NaN / inf in a used column     dropped, counted as ``non_finite``
``m1 <= 0`` or ``m2 <= 0``     dropped, counted as ``non_positive_mass``
``z <= 0``                     dropped, counted as ``non_positive_redshift``
spin magnitude > 1             dropped, counted as ``spin_above_1``
``m1 < m2``                    masses and spins swapped, counted as ``swapped``
a spin given twice disagrees   :class:`CatalogueError` naming file, columns, first line
=============================  =========================================================

With ``strict=True`` every fault except the swap raises :class:`CatalogueError` instead,
naming the first faulty event's line number (text) or table row (Parquet), every check it
fails, and how many events fail each.  The unit checks of
:func:`~memforecast.population.catalogs.units.check_units` run first.
"""

from __future__ import annotations

import numpy as np

from memforecast.errors import CatalogueError
from memforecast.physics.params import in_range

from .columns import EVENT_COLUMNS, MASS_FRAMES
from .spins import check_spin_consistency, in_plane_spins
from .units import check_units

#: Reasons an event is dropped by :func:`~memforecast.population.catalogs.events.validate_events`, in the order they are checked.
DROP_REASONS = ("non_finite", "non_positive_mass", "non_positive_redshift", "spin_above_1")


def aligned_spins(raw, path=""):
    """The z spin components and spin magnitudes from whichever spin columns a file has.

    Returns
    -------
    chi1z, chi2z, mag1, mag2 : ndarray
        Aligned spins and the magnitudes checked against 1 (``|chi_z|`` when only z is given,
        ``a`` for ``a, thS`` columns, the vector norm for vector spins).
    """
    out = []
    for k in ("1", "2"):
        if f"chi{k}x" in raw and f"chi{k}y" in raw and f"chi{k}z" in raw:
            z = raw[f"chi{k}z"]
            mag = np.sqrt(raw[f"chi{k}x"] ** 2 + raw[f"chi{k}y"] ** 2 + z ** 2)
        elif f"chi{k}z" in raw:
            z = raw[f"chi{k}z"]
            mag = np.abs(z)
        elif f"a{k}" in raw and f"thS{k}" in raw:
            a = raw[f"a{k}"]
            z = a * np.cos(raw[f"thS{k}"])
            mag = np.abs(a)
        else:
            raise CatalogueError(
                f"{path}: no spin columns for black hole {k}: need chi{k}z, or a{k} and thS{k} "
                f"(chi = a cos thS), or chi{k}x chi{k}y chi{k}z; the file has {sorted(raw)}")
        out.append((np.asarray(z, dtype=float), np.asarray(mag, dtype=float)))
    return out[0][0], out[1][0], out[0][1], out[1][1]


def validate_events(raw, path="", strict=False, lines=None, frame="source", units=None):
    """Check one file's events; drop and count the bad ones, swap ``m1 < m2``.

    The ranges are those of :data:`memforecast.physics.params.PARAMETER_RANGES` (component masses,
    redshift, spin magnitudes), the same that every other check of a binary uses.

    Parameters
    ----------
    raw : dict of ndarray
        Columns as read (``z``, ``m1``, ``m2`` and spin columns, see :func:`aligned_spins`).
    path : str
        For messages.
    strict : bool
        Raise :class:`CatalogueError` instead of dropping faulty events, naming the first faulty
        event of the file (its line, every check it fails) and how many fail each check.
    lines : ndarray of int, optional
        The file line of each event (text files), named by strict mode; without it the
        message names the 0-based table row.
    frame : {"source", "detector"}
        Frame of ``m1``, ``m2``; detector-frame masses are divided by ``1 + z``.
    units : dict, optional
        The column map's unit entries, for :func:`check_units`, which runs first.

    Returns
    -------
    columns : dict of ndarray
        ``z, m1, m2, chi1z, chi2z`` of the kept events, source-frame ``m1 >= m2``; and ``spins``
        (:func:`~memforecast.population.catalogs.spins.in_plane_spins` of the kept events) when the file says
        more than the z spins.
    dropped : dict
        ``{reason: count}``, only reasons that occurred.
    swapped : int
    """
    missing = [name for name in EVENT_COLUMNS if name not in raw]
    if missing:
        raise CatalogueError(f"{path}: missing column(s) {missing}; the file has {sorted(raw)} "
                             "(need z, source-frame m1 m2 [Msun] and spins)")
    if frame not in MASS_FRAMES:
        raise CatalogueError(f"{path}: mass frame {frame!r} is neither 'source' nor 'detector'")
    raw = check_units(raw, path, units, lines)
    check_spin_consistency(raw, path, lines)
    plane = in_plane_spins(raw)
    z, m1, m2 = (np.asarray(raw[n], dtype=float) for n in EVENT_COLUMNS)
    chi1, chi2, mag1, mag2 = aligned_spins(raw, path)
    with np.errstate(invalid="ignore"):
        tests = {
            "non_finite": ~(np.isfinite(z) & np.isfinite(m1) & np.isfinite(m2) & np.isfinite(chi1)
                            & np.isfinite(chi2) & np.isfinite(mag1) & np.isfinite(mag2)),
            "non_positive_mass": ~(in_range("component_mass", m1) & in_range("component_mass", m2)),
            "non_positive_redshift": ~in_range("redshift", z),
            "spin_above_1": ~(in_range("spin_magnitude", mag1) & in_range("spin_magnitude", mag2)),
        }
    del mag1, mag2  # only the tests read the magnitudes: a file's columns are not held twice over
    keep = np.ones(z.size, dtype=bool)
    dropped = {}
    for reason in DROP_REASONS:
        bad = tests[reason] & keep
        count = int(np.count_nonzero(bad))
        if count:
            dropped[reason] = count
            keep &= ~bad
    if strict and dropped:
        row = int(np.flatnonzero(~keep)[0])  # the first faulty event of the file, whichever check it fails
        where = f"line {int(lines[row])}" if lines is not None else f"row {row} (0-based)"
        failed = [reason for reason in DROP_REASONS if tests[reason][row]]
        failed = failed[:1] if failed[0] == "non_finite" else failed  # a NaN fails the range checks too
        values = {n: float(v[row]) for n, v in (("z", z), ("m1", m1), ("m2", m2), ("chi1z", chi1), ("chi2z", chi2))}
        counts = ", ".join(f"{reason} {count}" for reason, count in dropped.items())
        raise CatalogueError(f"{path}: {where} fails the check{'s' if len(failed) > 1 else ''} "
                             f"{', '.join(map(repr, failed))} ({values}); it is the first of "
                             f"{int(np.count_nonzero(~keep))} faulty events ({counts}); fix the file or read it "
                             "without `strict` to drop and count them", parameter="strict")
    z, m1, m2, chi1, chi2 = (a[keep] for a in (z, m1, m2, chi1, chi2))
    if frame == "detector":
        m1, m2 = m1 / (1.0 + z), m2 / (1.0 + z)
    swap = m1 < m2
    swapped = int(np.count_nonzero(swap))
    if swapped:  # (the arrays are the kept events' own copies: nothing swapped, nothing to copy again)
        m1, m2 = np.where(swap, m2, m1), np.where(swap, m1, m2)
        chi1, chi2 = np.where(swap, chi2, chi1), np.where(swap, chi1, chi2)
    kept = dict(z=z, m1=m1, m2=m2, chi1z=chi1, chi2z=chi2)
    if plane is not None:  # directions for the precession study (catalogs/spins.py), swapped with their holes
        plane = {key: value[keep] for key, value in plane.items()}
        kept["spins"] = {key: np.where(swap, plane[key[:-1] + ("2" if key.endswith("1") else "1")], value)
                         for key, value in plane.items()}
    return kept, dropped, swapped


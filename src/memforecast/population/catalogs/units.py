"""Unit checks of a file's columns: :func:`~memforecast.population.catalogs.units.check_units` refuses values that look like another unit.

Spin angles in degrees, log10 masses and luminosity distances given as redshifts are refused, with
the file, the column, the first offending value and the fix, unless the column map declares the unit
(:data:`~memforecast.population.catalogs.columns.UNIT_OPTIONS`), which converts them; nothing is
rescaled without being asked (docs/usage.md, "Population forecasts").
"""

from __future__ import annotations

import numpy as np

from memforecast.errors import CatalogueError, InputError

from .columns import AZIMUTH_COLUMNS, RawColumns

#: Plausibility limits of the unit checks (:func:`~memforecast.population.catalogs.units.check_units`): polar angles in [0, pi], azimuths in
#: [-pi, 2 pi] (both conventions), each with this slack for values printed rounded (3.1416).
ANGLE_SLACK = 1e-3
#: A file whose every positive mass is below this [Msun] holds log10 masses, not solar masses: an MBH binary
#: of the forecast has a total mass >= 1e4 Msun (the grid's range), and log10 masses are ~1-11.
LOG10_MASS_LIMIT = 20.0
#: No MBH binary merges beyond this redshift (the first seeds form at z ~ 20-30); larger values are distances.
REDSHIFT_LIMIT = 100.0


def _first_bad(values, bad, lines):
    """Words naming the bad values of a column: how many, the first one's file line (text) or table row, its value."""
    row = int(np.flatnonzero(bad)[0])
    at = f"line {int(lines[row])}" if lines is not None else f"row {row} (0-based)"
    return f"{int(np.count_nonzero(bad))} of {values.size} values (the first at {at}: {values[row]:g})"


#: The angle columns :func:`~memforecast.population.catalogs.units.check_units` checks: (columns, lowest, highest [rad], what they are).
_ANGLE_RANGES = ((("thS1", "thS2"), 0.0, np.pi, "a spin polar angle (from the orbital angular momentum)"),
                 (AZIMUTH_COLUMNS, -np.pi, 2 * np.pi, "a spin azimuth"))


def check_units(raw, path="", units=None, lines=None):
    """Refuse values in an unexpected unit, or convert those whose unit the column map declares.

    Each check looks at a whole column of one file; nothing is rescaled without being asked.

    ==============  ======================================  =============================================
    column          refused when (finite values)            named as; what the column map can say
    ==============  ======================================  =============================================
    ``thS1 thS2``   one outside [0, pi]                     degrees if all are in [0, 180]:
                                                            ``angles=deg`` converts them
    ``phS1 phS2``   one outside [-pi, 2 pi] (either         degrees if all are in [-180, 360]:
                    convention, [0, 2 pi] or [-pi, pi])     ``angles=deg`` converts them
    ``m1 m2``       every positive mass below               log10(m / Msun): ``masses=log10`` converts;
                    :data:`LOG10_MASS_LIMIT` (20 Msun)      ``masses=msun`` keeps them as they are
    ``z``           one above :data:`REDSHIFT_LIMIT`        luminosity distances: ``redshift=Mpc`` or
                    (100)                                   ``Gpc`` converts them (Planck15);
                                                            ``redshift=z`` keeps them as they are
    ==============  ======================================  =============================================

    Angles have :data:`ANGLE_SLACK` of slack (a rounded pi, 3.1416).  NaN, infinite and non-positive
    values are left to :func:`~memforecast.population.catalogs.events.validate_events`, which drops and counts them.

    Parameters
    ----------
    raw : dict of ndarray
        Columns as read (a :class:`RawColumns` names the file's own columns in messages).
    path : str
        For messages.
    units : dict, optional
        The column map's unit entries (:func:`~memforecast.population.catalogs.columns.unit_options`); a key not given is checked.
    lines : ndarray of int, optional
        The file line of each event (text files), for messages.

    Returns
    -------
    RawColumns
        The columns with the declared conversions applied (``raw`` itself is not changed).

    Raises
    ------
    CatalogueError
        Naming the file, the column, how many values fail and the first, the likely unit and the fix.
    """
    units = dict(units or {})
    out = RawColumns(raw, labels=getattr(raw, "labels", None))
    for name, values in out.items():
        out[name] = np.asarray(values, dtype=float)
    with np.errstate(invalid="ignore", over="ignore"):
        _check_angles(out, path, units.get("angles", "rad") == "deg", lines)
        _check_masses(out, path, units.get("masses"), lines)
        _check_redshifts(out, path, units.get("redshift"), lines)
    return out


def _check_angles(out, path, degrees, lines):
    for names, low, high, what in _ANGLE_RANGES:
        for name in (n for n in names if n in out):
            given = out[name]
            values = np.deg2rad(given) if degrees else given
            bad = np.isfinite(values) & ((values < low - ANGLE_SLACK) | (values > high + ANGLE_SLACK))
            out[name] = values
            if not bad.any():
                continue
            lo, hi = (np.rad2deg(low), np.rad2deg(high)) if degrees else (low, high)
            unit = "deg (angles=deg)" if degrees else "rad"
            message = (f"{path}: {out.describe(name)} is {what}, in [{lo:.4g}, {hi:.4g}] {unit}, but "
                       f"{_first_bad(given, bad, lines)} are outside it")
            if degrees:
                raise CatalogueError(f"{message}; fix the column")
            as_degrees = np.isfinite(given) & ((given < np.rad2deg(low) - ANGLE_SLACK)
                                               | (given > np.rad2deg(high) + ANGLE_SLACK))
            raise CatalogueError(f"{message}; " + ("they look like degrees: add angles=deg to `columns` to convert "
                                                   "them (e.g. `columns=angles=deg`)" if not as_degrees.any() else
                                                   "neither radians nor degrees: fix the column"),
                                 parameter="columns")


def _check_masses(out, path, unit, lines):
    names = [n for n in ("m1", "m2") if n in out]
    if unit == "log10":
        for name in names:
            bad = np.isfinite(out[name]) & (out[name] >= LOG10_MASS_LIMIT)
            if bad.any():
                raise CatalogueError(f"{path}: {out.describe(name)} holds log10(m / Msun) (masses=log10), but "
                                     f"{_first_bad(out[name], bad, lines)} are {LOG10_MASS_LIMIT:g} or more "
                                     f"(10^{LOG10_MASS_LIMIT:g} Msun); remove masses=log10 if the column is in Msun")
            out[name] = 10.0 ** out[name]
        return
    if unit == "msun" or not names:
        return
    # the largest finite positive mass, column by column (no copy of the columns)
    largest = max((float(np.max(out[n], where=np.isfinite(out[n]) & (out[n] > 0), initial=-np.inf)) for n in names))
    if largest > 0 and largest < LOG10_MASS_LIMIT:
        columns = " and ".join(out.describe(n) for n in names)
        raise CatalogueError(f"{path}: every mass in {columns} is below {LOG10_MASS_LIMIT:g} Msun (the largest "
                             f"{largest:g}): they look like log10(m / Msun), as no MBH binary is that light; "
                             "add masses=log10 to `columns` to convert them, or masses=msun if they are solar masses",
                             parameter="columns")


def _check_redshifts(out, path, unit, lines):
    if "z" not in out or unit == "z":
        return
    z = out["z"]
    if unit in ("Mpc", "Gpc"):
        from memforecast.physics.params import redshift_from_distance

        distance = z * (1e3 if unit == "Gpc" else 1.0)
        usable = np.isfinite(distance) & (distance > 0)  # others stay as they are: dropped and counted later
        converted = z.copy()
        if usable.any():
            try:
                converted[usable] = redshift_from_distance(distance[usable])
            except InputError as error:
                raise CatalogueError(f"{path}: {out.describe('z')} as luminosity distances in {unit} "
                                     f"(redshift={unit}): {error}") from None
        out["z"] = converted
        z = converted
    bad = np.isfinite(z) & (z > REDSHIFT_LIMIT)
    if bad.any():
        if unit in ("Mpc", "Gpc"):
            raise CatalogueError(f"{path}: {out.describe('z')} as luminosity distances in {unit} gives {_first_bad(z, bad, lines)} "
                                 f"above redshift {REDSHIFT_LIMIT:g}; check the distance unit")
        raise CatalogueError(f"{path}: {out.describe('z')} is the redshift, but {_first_bad(z, bad, lines)} are above "
                             f"{REDSHIFT_LIMIT:g}, where no MBH binary merges: they look like luminosity distances; "
                             "add redshift=Mpc (or redshift=Gpc) to `columns` to convert them with Planck15, or "
                             "redshift=z if they are redshifts", parameter="columns")


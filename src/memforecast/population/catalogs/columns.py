"""Column maps and the columns a catalogue file gives (docs/design.md §2.18).

A column map (:func:`parse_column_map`, ``--columns``) gives column indices, renames header columns
(``z=Redshift,m1=M1``) and may declare the masses detector-frame (``frame=detector``:
``m = m_det / (1 + z)``, for the ``Redshifted...`` mass columns of public LISA MBHB releases) and the
units of :data:`UNIT_OPTIONS` (``angles=deg``, ``masses=log10``, ``redshift=Mpc``, checked and
converted by :mod:`~memforecast.population.catalogs.units`).  :func:`column_sources` and
:func:`used_columns` resolve a file's own column names (or indices) with it, for every format.

Spins may be given as ``chi1z`` / ``chi2z``, as ``a1 a2 thS1 thS2`` (magnitude and polar
angle [rad], ``chi_z = a cos thS``; azimuths ``phS1 phS2`` where the file has them), or as vectors
``chi1x chi1y chi1z`` (flattened to z for the forecast, paper Sec. V; the vector's norm is checked).  The
precession study keeps their directions (:mod:`~memforecast.population.catalogs.spins`); a spin given
twice must agree with itself.
"""

from __future__ import annotations

from memforecast.errors import CatalogueError

#: Column names a catalogue (or a column map) can give: redshift, component masses, spins.
EVENT_COLUMNS = ("z", "m1", "m2")
SPIN_COLUMNS = ("chi1x", "chi1y", "chi1z", "chi2x", "chi2y", "chi2z", "a1", "a2", "thS1", "thS2")
#: Spin azimuths around L: read, when a file has them, to check their unit and for the precession study's spin
#: vectors (:mod:`~memforecast.population.catalogs.spins`; the forecast flattens spins to z).
AZIMUTH_COLUMNS = ("phS1", "phS2")
#: The direction of L on the sky (LDC files): known names (a column map may name them), never read: the universes
#: draw every event's orientation afresh, so a file's own is not used (and not checked).
ORIENTATION_COLUMNS = ("thL", "phL")
KNOWN_COLUMNS = EVENT_COLUMNS + SPIN_COLUMNS + AZIMUTH_COLUMNS + ORIENTATION_COLUMNS
#: Frames the component masses of a file can be in (the column map's ``frame=`` entry).
MASS_FRAMES = ("source", "detector")
#: Units a column map can declare (``angles=deg``, ``masses=log10``, ``redshift=Mpc``), the first the default.
#: ``angles``: of thS1 thS2 (and phS1 phS2); ``masses``: of m1 m2 (``log10`` for log10(m / Msun));
#: ``redshift``: what the z column holds (``Mpc``, ``Gpc``: luminosity distances, converted with Planck15).
UNIT_OPTIONS = {"angles": ("rad", "deg"), "masses": ("msun", "log10"), "redshift": ("z", "Mpc", "Gpc")}
"""Each unit option of a catalogue and the values it takes (the comment above)."""
#: Column-map entries that are options, not columns.
OPTION_KEYS = ("frame", "table") + tuple(UNIT_OPTIONS)


def parse_column_map(text):
    """Parse a column map: ``"z=0,m1=1,m2=2"`` -> ``{"z": 0, "m1": 1, "m2": 2}``.

    Values are column indices (0-based) or header names (``z=Redshift,m1=M1``); the entry
    ``frame=detector`` (or ``frame=source``, the default) says which frame the masses are in,
    ``table=PATH`` chooses the table of an HDF5 file, and the unit entries of
    :data:`UNIT_OPTIONS` say what the values are: ``angles=deg`` (spin angles in degrees,
    converted to radians), ``masses=log10`` (log10 of the mass in Msun, converted) or
    ``masses=msun`` (solar masses, however small: skips the log10 check), ``redshift=Mpc`` or
    ``Gpc`` (the z column holds luminosity distances, converted with Planck15) or ``redshift=z``
    (redshifts, however large: skips the distance check).  See :func:`~memforecast.population.catalogs.units.check_units`.

    Raises
    ------
    CatalogueError
        For an entry that is not ``NAME=VALUE``, a name that is not a catalogue column or an option, or an
        option's value that is not one of its choices.
    """
    mapping = {}
    for item in filter(None, (part.strip() for part in text.split(","))):
        if "=" not in item:
            raise CatalogueError(f"column map entry {item!r} is not NAME=INDEX or NAME=HEADER_NAME "
                                 "(e.g. 'z=0,m1=1,m2=2,a1=3,...' or 'z=Redshift,frame=detector')")
        name, value = (s.strip() for s in item.split("=", 1))
        if not value:
            raise CatalogueError(f"column map entry {item!r}: nothing after '='; give a column index or a header "
                                 f"name (e.g. {name or 'z'}=0 or {name or 'z'}=Redshift), or drop the entry")
        if name in mapping:
            raise CatalogueError(f"column map entry {item!r}: {name!r} is given twice "
                                 f"({name}={mapping[name]!r} before); keep one")
        if name == "frame":
            if value not in MASS_FRAMES:
                raise CatalogueError(f"column map entry frame={value!r}: the masses' frame is 'source' or 'detector'")
            mapping[name] = value
            continue
        if name == "table":
            mapping[name] = value
            continue
        if name in UNIT_OPTIONS:
            allowed = {v.lower(): v for v in UNIT_OPTIONS[name]}
            if value.lower() not in allowed:
                raise CatalogueError(f"column map entry {item!r}: {name} is one of {', '.join(UNIT_OPTIONS[name])}")
            mapping[name] = allowed[value.lower()]
            continue
        if name not in KNOWN_COLUMNS:
            raise CatalogueError(f"column map entry {item!r}: {name!r} is not a catalogue column; "
                                 f"use {', '.join(KNOWN_COLUMNS)}, or the options {', '.join(OPTION_KEYS)}")
        mapping[name] = int(value) if value.lstrip("-").isdigit() else value
    return mapping


def mass_frame(columns):
    """The frame of the masses a column map declares (``"source"`` without one)."""
    return (columns or {}).get("frame", "source")


def is_number(token):
    """True if the text ``token`` reads as a float."""
    try:
        float(token)
    except ValueError:
        return False
    return True


def unit_options(columns):
    """The unit entries of a column map (:data:`UNIT_OPTIONS`): ``{"angles": "deg", ...}``, only those given."""
    return {key: value for key, value in (columns or {}).items() if key in UNIT_OPTIONS}


def column_sources(header, n_fields, columns, path):
    """Where each known column is: ``{name: (field index, label)}``.

    Header names that are known columns come first; the column map then adds or overrides
    (by index, or by a header name).

    Parameters
    ----------
    header : list of str or None
        The file's column names (``None``: a headerless file, columns by index only).
    n_fields : int or None
        Columns in the file (``None``: unknown, an empty headerless file).
    columns : dict, optional
        Column map (:func:`parse_column_map`); its options are passed over.
    path : str
        For messages.

    Raises
    ------
    CatalogueError
        A header name given twice, a map entry naming no column of the file or an index beyond it.
    """
    sources = {}
    if header is not None:
        by_index = {n for n, v in (columns or {}).items() if isinstance(v, int)}
        wanted = ({n for n in KNOWN_COLUMNS if n not in (columns or {})}
                  | {v for n, v in (columns or {}).items() if isinstance(v, str) and n not in OPTION_KEYS})
        for name in sorted(wanted - by_index):
            where = [i + 1 for i, h in enumerate(header) if h == name]
            if len(where) > 1:
                raise CatalogueError(f"{path}: the header names {name!r} {len(where)} times (columns "
                                     f"{', '.join(map(str, where))}); rename the duplicate, or choose one by its "
                                     f"0-based index (e.g. `columns={name}={where[0] - 1}`)", parameter="columns")
        for i, name in enumerate(header):
            if name in KNOWN_COLUMNS and name not in sources:
                sources[name] = (i, name)
    for name, source in (columns or {}).items():
        if name in OPTION_KEYS:
            continue
        if name not in KNOWN_COLUMNS:
            raise CatalogueError(f"{path}: column map names {name!r}, not a catalogue column "
                                 f"({', '.join(KNOWN_COLUMNS)})")
        if isinstance(source, int):
            if n_fields is not None and not -n_fields <= source < n_fields:
                raise CatalogueError(f"{path}: column map puts {name!r} at index {source}, the file has "
                                     f"{n_fields} columns")
            index = source % n_fields if n_fields else source
            sources[name] = (index, header[index] if header is not None else f"index {index}")
        elif header is None:
            raise CatalogueError(f"{path}: headerless file, column map value {source!r} for {name!r} must be "
                                 "an index")
        elif source in header:
            sources[name] = (header.index(source), source)
        else:
            raise CatalogueError(f"{path}: column map names {source!r} for {name!r}, the header has {list(header)}")
    return sources


def used_columns(sources, path, available):
    """The columns the forecast needs, from those a file has: z, m1, m2 and one spin set per hole.

    Parameters
    ----------
    sources : dict
        :func:`column_sources` of the file.
    path : str
        For messages.
    available : list of str or str
        What the file has, for messages.

    Returns
    -------
    list of str
        ``z, m1, m2``, the spin columns of each hole (vector, ``chi_z``, or ``a, thS``, in this order of
        preference), the other spin columns the file has (checked against them) and the azimuths the
        file has.
    """
    missing = [name for name in EVENT_COLUMNS if name not in sources]
    if missing:
        raise CatalogueError(f"{path}: missing column(s) {missing}; the file has {available} "
                             "(need z, source-frame m1 m2 [Msun] and spins; rename columns with a column map, "
                             "e.g. `columns=z=Redshift,m1=Mass1,m2=Mass2`)", parameter="columns")
    used = list(EVENT_COLUMNS)
    for k in ("1", "2"):
        for choice in ((f"chi{k}x", f"chi{k}y", f"chi{k}z"), (f"chi{k}z",), (f"a{k}", f"thS{k}")):
            if all(name in sources for name in choice):
                used += choice
                break
        else:
            raise CatalogueError(
                f"{path}: no spin columns for black hole {k}: need chi{k}z, or a{k} and thS{k} "
                f"(chi = a cos thS), or chi{k}x chi{k}y chi{k}z; the file has {available}")
    used += [name for name in SPIN_COLUMNS if name in sources and name not in used]
    return used + [name for name in AZIMUTH_COLUMNS if name in sources]


class RawColumns(dict):
    """Columns as read from one file, ``{name: float array}``, with ``labels``: the file's name (or index) of each."""

    def __init__(self, *args, labels=None, **kwargs):
        super().__init__(*args, **kwargs)
        self.labels = dict(labels or {})

    def describe(self, name):
        """``column 'thS1'``, or ``column 'Theta1' (used as thS1)`` for a renamed or indexed column."""
        label = self.labels.get(name, name)
        return f"column {label!r}" + ("" if label == name else f" (used as {name})")


def select_columns(table, columns=None, path=""):
    """The used columns of a table of named columns, renamed by a column map: for a reader of one's own format.

    Parameters
    ----------
    table : dict of array_like
        The file's columns by their own names.
    columns : dict, optional
        Column map (:func:`parse_column_map`): renames (``z=Redshift``) and indices into ``table``'s order.
    path : str
        For messages.

    Returns
    -------
    RawColumns
        ``z``, ``m1``, ``m2`` and one spin set per hole (:func:`used_columns`), labelled with the file's names.
    """
    names = list(table)
    sources = column_sources(names, len(names), columns, path)
    used = used_columns(sources, path, names)
    labels = {name: sources[name][1] for name in used}
    return RawColumns({name: table[label] for name, label in labels.items()}, labels=labels)

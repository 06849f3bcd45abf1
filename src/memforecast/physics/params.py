"""The binary parameter record (the paper's Table I), validation and cosmology.

Conventions (LISA Rosetta Stone; docs/conventions.md §2): detector-frame total mass
``mass_msun``, mass ratio ``q = m1/m2 >= 1``, aligned spins ``chi1z, chi2z``,
luminosity distance ``distance_mpc``, inclination ``iota``, reference phase
``phi_ref`` (observer at azimuth ``pi/2 - phi_ref``), polarization ``psi``,
sky position in ecliptic ``(lambda, beta)`` or equatorial ``(ra, dec)``
coordinates [rad], merger time ``t_c`` [s].  Redshifts come from ``d_L`` with
astropy's Planck15 cosmology.
"""

from __future__ import annotations

import functools
import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, replace
from types import MappingProxyType
from typing import Any

import numpy as np

from ..errors import InputError, whole_number
from ..runtime.resources import cache_dir

#: The paper's reference binary (arXiv:2601.23230, Table I and Sec. IV): detector-frame total mass
#: [Msun], mass ratio, aligned spins, luminosity distance [Mpc], inclination, reference phase and
#: polarization [rad], ICRS right ascension and declination [rad], merger time [s].  The one source
#: of these numbers: the CLI defaults, the maps, the report and the tests read them from here.
REFERENCE_BINARY = MappingProxyType(dict(mass_msun=1e6, q=1.5, chi1z=0.4, chi2z=0.4, distance_mpc=1e4,
                                         inclination=math.pi / 3, phase=1.0, psi=0.0, ra=0.74, dec=0.29,
                                         t_c=0.0))


@dataclass(frozen=True)
class Binary:
    """One aligned-spin massive-black-hole binary, detector frame.

    Attributes
    ----------
    mass_msun : float
        Detector-frame total mass [Msun].
    q : float
        Mass ratio ``m1/m2 >= 1``.
    chi1z, chi2z : float
        Aligned dimensionless spins of the heavier and lighter hole.
    distance_mpc : float
        Luminosity distance [Mpc].
    inclination, phase, psi : float
        ``iota``, ``phi_ref``, polarization angle [rad].
    ecliptic_longitude, ecliptic_latitude : float
        Sky position [rad] (barycentric mean ecliptic).
    t_c : float
        Merger time [s] (sets the constellation's orientation).
    """

    mass_msun: float
    q: float
    chi1z: float
    chi2z: float
    distance_mpc: float
    inclination: float = math.pi / 3.0
    phase: float = 0.0
    psi: float = 0.0
    ecliptic_longitude: float = 0.0
    ecliptic_latitude: float = 0.0
    t_c: float = 0.0

    def __post_init__(self) -> None:
        validate_binary(self)

    @classmethod
    def from_equatorial(cls, ra: float, dec: float, **kwargs: float) -> Binary:
        """Build from ICRS ``ra, dec`` [rad] (converted with astropy)."""
        from .response import equatorial_to_ecliptic

        lam, beta = equatorial_to_ecliptic(ra, dec)
        return cls(ecliptic_longitude=float(lam), ecliptic_latitude=float(beta), **kwargs)

    def with_(self, **changes: float) -> Binary:
        """A copy with some parameters changed (validated again)."""
        return replace(self, **changes)


#: A :class:`Binary`'s fields, in order: the keywords of one binary in ``compute_snr`` and ``snr_from_grid``
#: (with ``ra, dec`` in place of the ecliptic pair, if so given).
BINARY_FIELDS = ("mass_msun", "q", "chi1z", "chi2z", "distance_mpc", "inclination", "phase", "psi",
                 "ecliptic_longitude", "ecliptic_latitude", "t_c")
#: The keywords that follow the first (``mass_msun`` or a :class:`Binary`) in ``compute_snr`` and ``snr_from_grid``.
BINARY_KEYWORDS = ("q", "chi1z", "chi2z", "distance_mpc", "inclination", "phase", "psi", "ra", "dec",
                   "ecliptic_longitude", "ecliptic_latitude", "t_c")


def binary_keywords(first: object, given: Mapping[str, Any], mass_frame: str = "detector",
                    many: bool = False) -> dict[str, Any]:
    """One binary's keywords, from a :class:`Binary` or from its parameters as given.

    Parameters
    ----------
    first : Binary, float or array_like
        A :class:`Binary` (detector frame), or the total mass; with ``many``, also a sequence of Binaries.
    given : mapping
        The other keywords as passed (:data:`BINARY_KEYWORDS`; None: not given).
    mass_frame : {"detector", "source"}
        As passed; a Binary's mass is detector-frame.
    many : bool
        Accept a sequence of Binaries (their fields as arrays).

    Returns
    -------
    dict
        ``mass_msun`` and every keyword of :data:`BINARY_KEYWORDS`, ``t_c`` 0.0 when not given; from a
        Binary its fields with ``ra = dec = None``, the same numbers as its parameters would give.

    Raises
    ------
    InputError
        For a Binary with another parameter or ``mass_frame="source"``, for a parameter missing, or for one that
        is not a number (without ``many``: one number) in its range (:func:`check_parameters`), naming it.
    """
    binaries = None
    if isinstance(first, Binary):
        binaries = [first]
    elif many and isinstance(first, (list, tuple)) and first and all(isinstance(b, Binary) for b in first):
        binaries = list(first)
    if binaries is None:
        missing = [name for name in BINARY_KEYWORDS[:7] if given.get(name) is None]
        if first is None or missing:
            names = ", ".join(f"`{name}`" for name in ["mass_msun"] * (first is None) + missing)
            raise InputError(f"the binary needs {names}: give every parameter, or a Binary as the first argument",
                             parameter=tuple(["mass_msun"] * (first is None) + missing))
        values: dict[str, Any] = {"mass_msun": first, **{name: given.get(name) for name in BINARY_KEYWORDS},
                                  "t_c": 0.0 if given.get("t_c") is None else given["t_c"]}
        # numbers in their ranges before anything is computed (one number each for one binary)
        check_parameters({name: value for name, value in values.items() if value is not None}, scalar=not many)
        return values
    extra = [name for name in BINARY_KEYWORDS if given.get(name) is not None]
    if extra:
        raise InputError(f"a Binary holds every parameter of the binary: drop {', '.join(f'`{n}`' for n in extra)} "
                         "(or give the parameters without a Binary; Binary.with_() changes some)", parameter=tuple(extra))
    if mass_frame != "detector":
        raise InputError(f"a Binary's mass is detector-frame: drop `mass_frame={mass_frame!r}` (or give the "
                         "parameters without a Binary)", parameter="mass_frame")
    if len(binaries) == 1 and isinstance(first, Binary):
        values = {name: getattr(first, name) for name in BINARY_FIELDS}
    else:
        values = {name: np.array([getattr(b, name) for b in binaries]) for name in BINARY_FIELDS}
    return {**values, "ra": None, "dec": None}


#: The allowed range of each parameter of a binary, ``name: (low, high, low_inclusive, high_inclusive,
#: what it must be)``: the one definition that the CLI, compute_snr, the waveform backends, the grid
#: lookups and the catalogue validation all check against (spins ``|chi| <= 1``, closed).
PARAMETER_RANGES = {
    "mass_msun": (0.0, math.inf, False, False, "must be > 0 (total mass in Msun)"),
    "component_mass": (0.0, math.inf, False, False, "must be > 0 (component mass in Msun)"),
    "q": (1.0, math.inf, True, False, "must be >= 1 (q = m1/m2, m1 the heavier; swap the masses)"),
    "chi1z": (-1.0, 1.0, True, True, "must lie in [-1, 1]"),
    "chi2z": (-1.0, 1.0, True, True, "must lie in [-1, 1]"),
    "spin_magnitude": (0.0, 1.0, True, True, "must lie in [0, 1]"),
    "distance_mpc": (0.0, math.inf, False, False, "must be > 0 Mpc"),
    "redshift": (0.0, math.inf, False, False, "must be > 0"),
    "inclination": (0.0, math.pi, True, True, "must lie in [0, pi] rad"),
    "ecliptic_latitude": (-math.pi / 2, math.pi / 2, True, True, "must lie in [-pi/2, pi/2] rad"),
    "dec": (-math.pi / 2, math.pi / 2, True, True, "must lie in [-pi/2, pi/2] rad"),
}
#: Parameters of a :class:`Binary` that only need to be finite.
FINITE_PARAMETERS = ("phase", "psi", "ecliptic_longitude", "ra", "t_c")


#: Seeds are whole numbers 0 <= seed < SEED_LIMIT. numpy's ``SeedSequence`` takes any non-negative
#: integer; 2**128 is its entropy pool (four 32-bit words), so a larger seed adds no randomness.
SEED_LIMIT = 2 ** 128


def check_seed(seed, flag="seed"):
    """``seed`` as an ``int``, or :class:`InputError` when it is not a whole number in [0, 2**128).

    ``flag`` names it: a Python parameter (``"seed"``: the error's ``parameter``) or a command-line flag.
    """
    which = flag if flag.isidentifier() else None
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
        raise InputError(f"{flag} {seed!r}: a seed is a whole number, 0 <= seed < 2**128", parameter=which)
    seed = int(seed)
    if not 0 <= seed < SEED_LIMIT:
        raise InputError(f"{flag} {seed}: a seed is a whole number, 0 <= seed < 2**128 (what numpy's SeedSequence "
                         "mixes in); give e.g. 0", parameter=which)
    return seed


# --- the checks of a public function's arguments, one per kind (docs/usage.md §errors) ---------------------

def check_number(value, name, *, minimum=None, above=None, maximum=None, optional=False):
    """``value`` as a finite ``float``, or :class:`InputError` naming the parameter ``name`` (in backticks).

    Refused: a string (``"4"``), a bool, a sequence or array (one number is asked for), NaN and inf, and a value
    below ``minimum``, not above ``above`` or above ``maximum``. ``optional``: None passes (returned as None).
    """
    if value is None and optional:
        return None
    if isinstance(value, (str, bytes, bool, np.bool_)) or not isinstance(value, (int, float, np.integer,
                                                                                  np.floating)):
        raise InputError(f"`{name}` must be a number, got {value!r}", parameter=name)
    number = float(value)
    if not math.isfinite(number):
        raise InputError(f"`{name}={number!r}` is not a finite number", parameter=name)
    bounds = [(minimum, number >= minimum if minimum is not None else True, ">="),
              (above, number > above if above is not None else True, ">"),
              (maximum, number <= maximum if maximum is not None else True, "<=")]
    for bound, ok, relation in bounds:
        if not ok:
            raise InputError(f"`{name}={number:g}` must be {relation} {bound:g}", parameter=name)
    return number


def check_spin_vector(value, name):
    """A spin as the vector ``(x, y, z)`` of three finite floats with ``|chi| <= 1``, or :class:`InputError` naming ``name``.

    One number is the z component (along the orbital angular momentum), as the aligned spins are given:
    ``0.4`` is ``(0.0, 0.0, 0.4)``.  The frame is the L0 frame at the reference frequency
    (docs/conventions.md §11).

    Returns
    -------
    tuple of float
        ``(x, y, z)``.
    """
    if isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, (bool, np.bool_)):
        components = (0.0, 0.0, check_number(value, name))
    else:
        if isinstance(value, (str, bytes, Mapping)) or not isinstance(value, (list, tuple, np.ndarray)):
            raise InputError(f"`{name}` must be a spin vector (x, y, z) or one number (its z component), got "
                             f"{_brief(value)}", parameter=name)
        if len(value) != 3 or (isinstance(value, np.ndarray) and value.ndim != 1):
            raise InputError(f"`{name}` must hold three components (x, y, z), got {len(value)}: {_brief(value)}",
                             parameter=name)
        components = []
        for axis, v in zip("xyz", value):
            try:
                components.append(check_number(v, name))
            except InputError:
                raise InputError(f"`{name}` must hold three finite numbers (x, y, z); its {axis} component is "
                                 f"{_brief(v)}", parameter=name) from None
        components = tuple(components)
    magnitude = math.sqrt(sum(c * c for c in components))
    if magnitude > 1.0:
        raise InputError(f"`{name}={components}` has |chi| = {magnitude:.6g} > 1; a black hole's dimensionless spin "
                         "has a magnitude of at most 1", parameter=name)
    return components


def check_count(value, name):
    """``value`` as an ``int`` >= 1 (:func:`memforecast.errors.whole_number`), or :class:`InputError` naming the
    parameter ``name``: ``"500"``, ``500.5``, NaN, inf and ``[[500]]`` are refused, never converted."""
    try:
        return whole_number(value, name, parameter=True)
    except OverflowError:  # int(inf)
        raise InputError(f"`{name}` must be a whole number >= 1, got {value!r}", parameter=name) from None


def check_name(value, name, *, path=False, optional=False):
    """``value`` as given when it is a name (a ``str``; with ``path``, also an ``os.PathLike``), or
    :class:`InputError` naming the parameter ``name``: a dict, a number or a list where a name belongs."""
    if value is None and optional:
        return None
    if isinstance(value, str) or (path and isinstance(value, os.PathLike)):
        return value
    what = "a name or a path" if path else "a name (a str)"
    raise InputError(f"`{name}` must be {what}, got {type(value).__name__} {value!r}", parameter=name)


def check_names(values, name, optional=True):
    """``values`` as a list of names (:func:`check_name`), or :class:`InputError` naming ``name``: a str (which
    would be read letter by letter), a dict or a list holding anything but names is refused."""
    if values is None and optional:
        return None
    if isinstance(values, (str, bytes, Mapping)) or not isinstance(values, (list, tuple)):
        raise InputError(f"`{name}` must be a list of names, got {type(values).__name__} {values!r}", parameter=name)
    for value in values:
        if not isinstance(value, str):
            raise InputError(f"`{name}` must be a list of names, got {type(value).__name__} {value!r} in it",
                             parameter=name)
    return list(values)


def numbers(value, name, scalar=False):
    """``value`` as a float array (0-d for a number), or :class:`InputError` naming ``name``: a string, a dict,
    a ragged list of lists or (with ``scalar``) any array where one number belongs."""
    if isinstance(value, (str, bytes, Mapping)):
        raise InputError(f"`{name}` must be a number, got {value!r}", parameter=name)
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"`{name}` must be a number or an array of numbers, got {_brief(value)}",
                         parameter=name) from None
    if scalar and array.ndim:
        raise InputError(f"`{name}` must be one number (one binary), got an array of shape {array.shape}; "
                         "for many binaries, use snr_from_grid", parameter=name)
    return array


def _brief(value):
    """``repr(value)``, cut at 60 characters."""
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def in_range(name, value):
    """Elementwise: is ``value`` within the allowed range of parameter ``name`` (:data:`PARAMETER_RANGES`)?

    NaN is never in range.
    """
    low, high, low_closed, high_closed, _ = PARAMETER_RANGES[name]
    value = np.asarray(value, dtype=float)
    with np.errstate(invalid="ignore"):
        above = value >= low if low_closed else value > low
        below = value <= high if high_closed else value < high
    return above & below


def closed_bounds(name):
    """``(low, high)`` with ``low <= x <= high`` exactly when ``x`` is finite and allowed for ``name``.

    The range of :data:`PARAMETER_RANGES` with its open ends moved in by one float (``> 0``
    becomes ``>= 5e-324``), or the finite floats for :data:`FINITE_PARAMETERS`: one pair of
    comparisons that compiled code can apply (NaN fails both).
    """
    biggest = float(np.finfo(float).max)
    if name not in PARAMETER_RANGES:
        return -biggest, biggest
    low, high, low_closed, high_closed, _ = PARAMETER_RANGES[name]
    low = low if low_closed else float(np.nextafter(low, math.inf))
    high = high if high_closed else float(np.nextafter(high, -math.inf))
    return max(low, -biggest), min(high, biggest)


def check_parameters(values, flags=None, scalar=False):
    """Raise :class:`~memforecast.errors.InputError` for the first value out of its range.

    Parameters
    ----------
    values : dict
        ``{name: value}`` (scalars or arrays); names from :data:`PARAMETER_RANGES` are range-checked,
        those of :data:`FINITE_PARAMETERS` only checked to be finite.
    flags : dict, optional
        ``{name: command-line flag}``: messages then name the flag (``--chi1 1.5 must lie in [-1, 1]``)
        instead of the keyword (``chi1z=1.5 must lie in [-1, 1]``, with the error's ``parameter`` the keyword).
    scalar : bool
        Each value must be one number (a binary's parameter in ``compute_snr``), not an array.

    A string (``"1e6"``), a dict or a ragged list of lists is refused as well (:func:`numbers`).
    """
    flags = flags or {}
    for name, value in values.items():
        which = None if name in flags else name
        array = numbers(value, flags.get(name, name), scalar)
        label = f"{flags[name]} {_show(value, '{:g}')}" if name in flags else f"{name}={_show(value, '{!r}')}"
        finite = np.isfinite(array)
        if not np.all(finite):
            raise InputError(f"{label} is not a finite number{_first_bad(array, finite)}", parameter=which)
        if name in PARAMETER_RANGES:
            inside = in_range(name, array)
            if not np.all(inside):
                fix = PARAMETER_RANGES[name][-1]
                raise InputError(f"{label} {fix}"
                                 + ("" if array.ndim == 0 else f" for every value{_first_bad(array, inside)}"),
                                 parameter=which)


def _first_bad(array, good):
    """`` (first bad value: element i = v)`` for an array, nothing for a scalar."""
    if array.ndim == 0:
        return ""
    index = tuple(int(i) for i in np.unravel_index(int(np.argmin(good)), array.shape))
    where = index[0] if len(index) == 1 else index
    return f" (first bad value: element {where} = {float(array[index])!r})"


def _show(value, form):
    """A scalar as ``form`` shows a float; an array by its size."""
    array = np.asarray(value)
    if array.ndim == 0:
        return form.format(float(array))
    return f"array of {array.size}"


def validate_binary(b):
    """Check every parameter of a :class:`Binary` (:func:`check_parameters`); raise with the value and the fix."""
    check_parameters({name: getattr(b, name) for name in
                      ("mass_msun", "q", "chi1z", "chi2z", "distance_mpc", "inclination", "ecliptic_latitude",
                       "phase", "psi", "ecliptic_longitude", "t_c")})


@functools.lru_cache(maxsize=1)
def _cosmology():
    from astropy.cosmology import Planck15

    return Planck15


def redshift_from_distance(distance_mpc):
    """Redshift of a luminosity distance [Mpc] in astropy's Planck15 cosmology."""
    import astropy.units as u
    from astropy.cosmology import z_at_value

    d = np.asarray(distance_mpc, dtype=float)
    if np.any(~np.isfinite(d)) or np.any(d <= 0):
        raise InputError(f"distance_mpc must be finite and > 0, got {distance_mpc!r}")
    cosmology = _cosmology()
    if d.ndim == 0:
        return float(z_at_value(cosmology.luminosity_distance, float(d) * u.Mpc, zmax=1200).value)
    # Arrays: invert a dense monotone table (faster than one root-find per value).
    z_table = np.geomspace(1e-6, 1200.0, 4000)
    d_table = cosmology.luminosity_distance(z_table).to_value(u.Mpc)
    if d.max() > d_table[-1] or d.min() < d_table[0]:
        raise InputError(f"distance_mpc outside [{d_table[0]:.3g}, {d_table[-1]:.3g}] Mpc")
    return np.exp(np.interp(np.log(d), np.log(d_table), np.log(z_table)))


def distance_from_redshift(z):
    """Luminosity distance [Mpc] of redshift ``z`` (astropy Planck15)."""
    import astropy.units as u

    return _cosmology().luminosity_distance(np.asarray(z, dtype=float)).to_value(u.Mpc)


#: Every parameter of the Fisher matrix (:mod:`memforecast.physics.fisher`), in its order.  Kept here,
#: with the other parameter definitions, so that the CLI can offer them without importing
#: the waveform and response code.
FISHER_PARAMETERS = ("ln_mass", "q", "chi1z", "chi2z", "ln_distance", "cos_inclination", "phase", "psi",
                     "ecliptic_longitude", "sin_ecliptic_latitude", "time_shift", "gamma")


#: Redshift range and nodes of :func:`distance_from_redshift_table` (uniform in ln(1 + z)).
DISTANCE_TABLE_Z_MAX = 100.0
DISTANCE_TABLE_NODES = 4097
"""Number of nodes of the table, uniform in ln(1 + z) up to :data:`DISTANCE_TABLE_Z_MAX`."""


def _distance_table_nodes():
    """The spline's nodes, uniform in ln(1 + z) on [0, ln(1 + DISTANCE_TABLE_Z_MAX)]."""
    return np.linspace(0.0, math.log1p(DISTANCE_TABLE_Z_MAX), DISTANCE_TABLE_NODES)


def _cached_table(name, shape, compute, use_cache=True):
    """A float64 table kept in ``resources.cache_dir()/tables/NAME.npy``, computed (and stored) when the file is
    missing, unreadable or malformed; a cache that cannot be written is left out."""
    path = os.path.join(cache_dir(), "tables", f"{name}.npy")
    if use_cache:
        try:
            table = np.load(path, allow_pickle=False)
            if table.shape == shape and table.dtype == np.float64 and np.all(np.isfinite(table)):
                return table
        except (OSError, ValueError):
            pass
    table = np.ascontiguousarray(compute(), dtype=np.float64)
    if use_cache:
        try:
            os.makedirs(os.path.dirname(path), exist_ok=True)
            partial = f"{path[:-len('.npy')]}.{os.getpid()}.part.npy"  # written whole, then renamed
            np.save(partial, table, allow_pickle=False)
            os.replace(partial, path)
        except OSError:
            pass
    return table


def _table_name(kind, *packages):
    """The cache file's name: the table, the versions of ``packages`` and the instruction set
    (numpy's SIMD level and BLAS kernels: another CPU computes other last bits, and the same
    machine must read back its own; docs/reproducibility.md §2)."""
    from importlib.metadata import version

    from ..runtime.provenance import instruction_set_key

    made_by = "_".join(f"{p}-{version(p)}" for p in packages)
    return f"{kind}_Planck15_{made_by}_{instruction_set_key()}_z{DISTANCE_TABLE_Z_MAX:g}_n{DISTANCE_TABLE_NODES}"


def comoving_distance_nodes(use_cache=True):
    """astropy's Planck15 comoving distance [Mpc] at the nodes of :func:`distance_from_redshift_table`.

    astropy integrates each redshift on its own (0.1 s for the nodes, and 0.7 s to import
    astropy.cosmology), so the values are kept in ``resources.cache_dir()/tables``, in a file
    named after the astropy version that computed them; a later run reads the same numbers
    back (tested bit for bit) instead of importing astropy.
    """
    def compute():
        import astropy.units as u

        return _cosmology().comoving_distance(np.expm1(_distance_table_nodes())).to_value(u.Mpc)

    return _cached_table(_table_name("comoving_distance", "astropy"), (DISTANCE_TABLE_NODES,), compute, use_cache)


def comoving_distance_spline(use_cache=True):
    """Coefficients ``c[k, i]`` (shape (4, nodes - 1)) of scipy's ``CubicSpline`` through
    :func:`comoving_distance_nodes` in ``x = ln(1 + z)``: on ``[x_i, x_{i+1}]``,
    ``D_C = c[3] + c[2] s + c[1] s^2 + c[0] s^3`` with ``s = x - x_i``.

    Cached like the nodes (the file is named after the astropy and scipy versions), so that a
    forecast needs neither package to import; :func:`distance_from_redshift_table` evaluates it
    with the same operations as scipy's ``PPoly`` (tested bit for bit).
    """
    def compute():
        from scipy.interpolate import CubicSpline

        return CubicSpline(_distance_table_nodes(), comoving_distance_nodes(use_cache)).c

    return _cached_table(_table_name("comoving_distance_spline", "astropy", "scipy"), (4, DISTANCE_TABLE_NODES - 1),
                         compute, use_cache)


@functools.lru_cache(maxsize=1)
def _spline():
    return _distance_table_nodes(), comoving_distance_spline()


def _comoving_distance_table(x):
    """The spline of :func:`comoving_distance_spline` at ``x = ln(1 + z)`` in [0, x_max], as scipy's PPoly sums it."""
    nodes, c = _spline()
    i = np.clip(np.searchsorted(nodes, x, side="right") - 1, 0, nodes.size - 2)
    s = x - nodes[i]
    s2 = s * s
    return ((c[3, i] + c[2, i] * s) + c[1, i] * s2) + c[0, i] * (s2 * s)


def distance_from_redshift_table(z):
    """Luminosity distance [Mpc] of many redshifts: astropy's Planck15, through a dense table.

    ``d_L = (1 + z) D_C(z)`` with the comoving distance ``D_C`` a cubic spline in ``ln(1 + z)``
    through :data:`DISTANCE_TABLE_NODES` values of astropy's ``comoving_distance`` on
    ``0 <= z <=`` :data:`DISTANCE_TABLE_Z_MAX` (larger z go to astropy directly).  The spline's
    own error is below 1e-9 relative; it differs from :func:`distance_from_redshift` by up to
    6e-8 relative, which is the error of astropy's adaptive quadrature at some redshifts
    (tolerance 1.5e-8) that the spline smooths over.  About 200 times faster than astropy for
    arrays (used for population catalogues).
    """
    z = np.asarray(z, dtype=float)
    if np.any(~np.isfinite(z)) or np.any(z < 0):
        raise InputError(f"redshifts must be finite and >= 0, got {np.min(z)!r}..{np.max(z)!r}")
    flat = z.ravel()
    d = (1.0 + flat) * _comoving_distance_table(np.log1p(flat))
    far = flat > DISTANCE_TABLE_Z_MAX
    if np.any(far):
        d[far] = distance_from_redshift(flat[far])
    return d.reshape(z.shape)


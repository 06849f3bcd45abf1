"""SNRs of single binaries from a grid: what ``memforecast snr --grid`` computes (docs/grid.md §7)."""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING, Any

from ..errors import InputError, OutsideGridError  # noqa: F401 (OutsideGridError: re-exported)
from ..physics.noise import DEFAULT_GALACTIC_CONVENTION, instrument_noise
from ..physics.waveforms import DEFAULT_MODEL, refuse_waveform_keyword
from .grids import check_grid_spec, load_grid
from ..grid.interp import galactic_convention, instrument_record
from ..physics.dispersion import log10_bayes_factor
from ..physics.params import binary_keywords, check_parameters, redshift_from_distance
from ..physics.response import equatorial_to_ecliptic

if TYPE_CHECKING:
    import numpy as np
    from numpy.typing import ArrayLike

    from ..grid.interp import SNRGrid
    from ..physics.noise import InstrumentNoise
    from ..physics.params import Binary

#: The physics options a grid fixes when it is built, with the direct computation's defaults
#: (:func:`memforecast.physics.snr.compute_snr`); ``memforecast snr`` takes each as ``--name-with-dashes``.
PHYSICS_DEFAULTS = {"waveform": DEFAULT_MODEL, "modes": "all", "memory_terms": "all", "tdi": "2.0", "galactic": False,
                    "years": 4.0, "galactic_convention": DEFAULT_GALACTIC_CONVENTION, "n_cycles": 10.0, "f_start": None,
                    "noise_budget": None, "acc_amplitude": None, "oms_amplitude": None, "acc_scale": None,
                    "oms_scale": None, "noise_psd": None}
#: The instrument-noise options among them (keyword of :func:`memforecast.physics.noise.instrument_noise`).
NOISE_OPTIONS = {"noise_budget": "budget", "acc_amplitude": "acc_amplitude", "oms_amplitude": "oms_amplitude",
                 "acc_scale": "acc_scale", "oms_scale": "oms_scale", "noise_psd": "psd_file"}


@dataclass(frozen=True)
class GridSNR:
    """SNRs of a binary looked up in a grid (floats), or of several (arrays of their broadcast shape).

    Attributes
    ----------
    snr_tot, snr_mem : float or ndarray
    snr_osc : float or ndarray
        The oscillatory-only SNR (:meth:`memforecast.grid.SNRGrid.evaluate_osc`).
    log10_bayes_factor : float or ndarray
        Mean log10 Bayes factor of the memory (:func:`memforecast.physics.dispersion.log10_bayes_factor`).
    mass_msun : float or ndarray
        Detector-frame total mass [Msun] that was looked up.
    redshift : float or ndarray
        ``z(d_L)`` in Planck15.
    grid, grid_checksum, model : str
        The grid file, its data checksum and its waveform model.
    """

    snr_tot: float | np.ndarray
    snr_mem: float | np.ndarray
    snr_osc: float | np.ndarray
    log10_bayes_factor: float | np.ndarray
    mass_msun: float | np.ndarray
    redshift: float | np.ndarray
    grid: str | None
    grid_checksum: str
    model: str

    def to_dict(self) -> dict[str, Any]:
        """The fields as a dict (what ``memforecast snr --grid --json`` prints)."""
        return asdict(self)


def instrument_from_options(options: Mapping[str, Any]) -> InstrumentNoise:
    """The :class:`memforecast.physics.noise.InstrumentNoise` of the noise options (:data:`NOISE_OPTIONS`) in ``options``."""
    return instrument_noise(**{keyword: options.get(name) for name, keyword in NOISE_OPTIONS.items()},
                            tdi=str(options.get("tdi") or "2.0"))


def grid_contradictions(meta: Mapping[str, Any], given: Mapping[str, Any],
                        labels: Mapping[str, str] | None = None) -> list[str]:
    """The physics options asked for that a grid's metadata contradicts.

    Parameters
    ----------
    meta : dict
        The grid's metadata (``SNRGrid.meta``).
    given : mapping
        Option name (:data:`PHYSICS_DEFAULTS`) to the value asked for; a missing name or None was not asked for.
    labels : mapping, optional
        How to name each option in the lines (the command line gives its flags); default the name itself.

    Returns
    -------
    list of str
        One ``"<option> VALUE, but the grid has ..."`` line per contradicting option (empty when none).
    """
    labels = {name: (labels or {}).get(name, name) for name in PHYSICS_DEFAULTS}
    given = {name: given.get(name) for name in PHYSICS_DEFAULTS}
    waveform, noise = meta["waveform"], meta["noise"]
    convention = galactic_convention(meta)  # a file without the field: the one-channel projection it was built with
    n_cycles = meta.get("build", {}).get("config", {}).get("n_cycles")
    has = {"waveform": (waveform["model"], "model"), "modes": (waveform["modes"], "modes"),
           "memory_terms": (waveform["memory_terms"], "memory terms"), "tdi": (str(noise["tdi"]), "TDI"),
           "galactic": (bool(noise["galactic"]), None), "n_cycles": (n_cycles, "a segment of n_cycles")}
    found = []
    noise_given = [name for name in PHYSICS_DEFAULTS if name in NOISE_OPTIONS and given[name] is not None]
    if noise_given:
        found.extend(_noise_contradiction(meta, given, [labels[n] for n in noise_given]))
    for name in PHYSICS_DEFAULTS:
        value, label = given[name], labels[name]
        if value is None or name in NOISE_OPTIONS:
            continue
        if name == "f_start":
            found.append(f"{label} {value:g}, but the grid's segment is the {n_cycles:g}-cycle one (no longer inspiral)")
        elif name == "years":
            if not noise["galactic"]:
                found.append(f"{label} {value:g} sets the Galactic confusion noise, but the grid has none (galactic=False)")
            elif float(value) != float(noise["observation_years"]):
                found.append(f"{label} {value:g}, but the grid's confusion noise is for {noise['observation_years']:g} years")
        elif name == "galactic_convention":
            if not noise["galactic"]:
                found.append(f"{label} {value} sets the Galactic confusion noise, but the grid has none "
                             "(galactic=False)")
            elif value != convention:
                found.append(f"{label} {value}, but the grid's confusion noise is in the {convention} "
                             "convention" + (" (a grid file without the field: built before it was recorded)"
                                             if "galactic_convention" not in noise else ""))
        elif name == "tdi" and str(value) != has["tdi"][0]:
            found.append(f"{label} {value}, but the grid has TDI {has['tdi'][0]}")
        elif name == "n_cycles" and (n_cycles is None or float(value) != float(n_cycles)):
            found.append(f"{label} {value:g}, but the grid has {has['n_cycles'][1]} = {n_cycles}")
        elif name == "galactic" and value != has["galactic"][0]:
            found.append(f"{label}, but the grid has no Galactic confusion noise (galactic=False)")
        elif name in ("waveform", "modes", "memory_terms") and value != has[name][0]:
            found.append(f"{label} {value}, but the grid has {has[name][1]} {has[name][0]}")
    return found


def _noise_contradiction(meta, given, labels):
    """``[line]`` if the instrument noise asked for differs from the grid's (empty if the same)."""
    asked = instrument_from_options(given)
    record = instrument_record(meta)  # a file without the record: the SciRD budget it was built with
    if record.get("budget") == "table" or asked.tabulated:
        same = asked.tabulated and record.get("psd_sha256") == asked.psd_sha256
    else:
        has = (record["acc_amplitude"] * record["acc_scale"], record["oms_amplitude"] * record["oms_scale"])
        same = all(math.isclose(a, b, rel_tol=1e-12) for a, b in zip(asked.amplitudes, has))
    if same:
        return []
    old = "" if "instrument" in meta["noise"] else " (a grid file without the record: built before budgets existed)"
    return [f"{' '.join(labels)} gives {asked.describe()}, but the grid's instrument noise is "
            f"{meta['noise'].get('model', record.get('budget'))}{old}"]


@refuse_waveform_keyword("a grid fixes its waveform model (memforecast grids list shows it); compute_snr(..., "
                         "model=...) computes another directly")
def snr_from_grid(grid: SNRGrid | str, mass_msun: ArrayLike | Binary | Sequence[Binary],
                  q: ArrayLike | None = None, chi1z: ArrayLike | None = None, chi2z: ArrayLike | None = None,
                  distance_mpc: ArrayLike | None = None, inclination: ArrayLike | None = None,
                  phase: ArrayLike | None = None, psi: ArrayLike | None = None, ra: ArrayLike | None = None,
                  dec: ArrayLike | None = None, ecliptic_longitude: ArrayLike | None = None,
                  ecliptic_latitude: ArrayLike | None = None, t_c: ArrayLike | None = None,
                  mass_frame: str = "detector") -> GridSNR:
    """SNR_tot, SNR_mem, SNR_osc and the mean log10 Bayes factor of a binary, looked up in a grid.

    The same binary as :func:`memforecast.physics.snr.compute_snr` takes, with the grid's waveform and noise
    (:func:`grid_contradictions` says which options a grid fixes); several binaries as arrays that broadcast
    together, or as a sequence of :class:`~memforecast.physics.params.Binary`.

    Parameters
    ----------
    grid : memforecast.grid.SNRGrid or str
        A loaded grid, or what :func:`memforecast.commands.load_grid` takes (a name or a path).
    mass_msun : float, array_like, Binary or sequence of Binary
        Total mass [Msun] (detector-frame unless ``mass_frame="source"``), or the binary (binaries) as
        :class:`~memforecast.physics.params.Binary` (detector frame), and then no other parameter of the binary.
    q, chi1z, chi2z : float or array_like
        Mass ratio ``m1 / m2 >= 1`` and the aligned spins (needed without a Binary).
    distance_mpc : float or array_like
        Luminosity distance [Mpc] (needed without a Binary).
    inclination, phase, psi : float or array_like
        Inclination, reference phase and polarization angle [rad] (docs/conventions.md §5-§6; needed without
        a Binary).
    ra, dec : float or array_like, optional
        ICRS sky position [rad] (converted to ecliptic coordinates with astropy).
    ecliptic_longitude, ecliptic_latitude : float or array_like, optional
        Or the sky position in ecliptic coordinates [rad].
    t_c : float or array_like, optional
        Merger time [s]; default 0.
    mass_frame : {"detector", "source"}
        ``"source"``: the mass is redshifted by ``1 + z(d_L)`` (Planck15; for an array of distances through
        :func:`memforecast.physics.params.redshift_from_distance`'s table).

    Returns
    -------
    GridSNR
        Floats for one binary; arrays of the broadcast shape for several.

    Raises
    ------
    OutsideGridError
        For a binary outside the grid's axes (naming the axis): nothing is extrapolated.
    InputError
        For a parameter outside its range or missing, arrays that do not broadcast together (naming them and
        their lengths, as :meth:`memforecast.grid.SNRGrid.snr`), an incomplete or double sky position, or
        ``waveform=`` (the grid fixes the model).
    """
    import numpy as np

    from ..grid.interp import GridRangeWarning, SNRGrid, broadcast_shape

    if not isinstance(mass_frame, str) or mass_frame not in ("detector", "source"):
        raise InputError(f"`mass_frame={mass_frame!r}` must be 'detector' or 'source'", parameter="mass_frame")
    check_grid_spec(grid, "grid")
    given = dict(q=q, chi1z=chi1z, chi2z=chi2z, distance_mpc=distance_mpc, inclination=inclination, phase=phase,
                 psi=psi, ra=ra, dec=dec, ecliptic_longitude=ecliptic_longitude,
                 ecliptic_latitude=ecliptic_latitude, t_c=t_c)
    b = binary_keywords(mass_msun, given, mass_frame, many=True)
    if not isinstance(grid, SNRGrid):
        grid = load_grid(grid)
    ra, dec, lon, lat = b["ra"], b["dec"], b["ecliptic_longitude"], b["ecliptic_latitude"]
    if (ra is None) == (lon is None) or (ra is None) != (dec is None) or (lon is None) != (lat is None):
        raise InputError("give the sky position as ra and dec, or as ecliptic_longitude and ecliptic_latitude")
    names = ("mass_msun", "q", "chi1z", "chi2z", "distance_mpc", "inclination", "phase", "psi",
             *(("ra", "dec") if ra is not None else ("ecliptic_longitude", "ecliptic_latitude")), "t_c")
    shape = broadcast_shape("snr_from_grid", names, [np.asarray(b[name], dtype=float) for name in names])
    values = {name: b[name] for name in names[:8] + ("t_c",)}
    check_parameters(values)
    if ra is not None:
        check_parameters({"ra": ra, "dec": dec})
        lon, lat = equatorial_to_ecliptic(*np.broadcast_arrays(ra, dec))
    else:
        check_parameters({"ecliptic_longitude": lon, "ecliptic_latitude": lat})
    distance_mpc = b["distance_mpc"]
    redshift = redshift_from_distance(distance_mpc)
    mass = b["mass_msun"] * (1 + redshift) if mass_frame == "source" else b["mass_msun"]
    intrinsic = [np.broadcast_to(np.asarray(v, dtype=float), shape) for v in (mass, b["q"], b["chi1z"], b["chi2z"])]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", GridRangeWarning)  # counted just below, and refused
        prepared = grid.prepare(intrinsic[0], intrinsic[1], intrinsic[2], intrinsic[3])
    if prepared.n_outside:
        axis = ", ".join(prepared.outside_by_axis())
        first = int(np.flatnonzero(prepared.status)[0])
        m, q_, c1, c2 = (float(v.ravel()[first]) for v in intrinsic)
        binary = f"detector-frame M={m:.4g} Msun, q={q_:g}, chi1={c1:g}, chi2={c2:g}"
        if prepared.status.size > 1:
            binary = f"{prepared.n_outside} of {prepared.status.size}; the first, {binary}"
        raise OutsideGridError(binary, axis, grid.describe())
    event = np.arange(prepared.status.size).reshape(shape)
    draws = (prepared, event, distance_mpc, b["inclination"], b["phase"], b["psi"], np.asarray(lon, dtype=float),
             np.asarray(lat, dtype=float), b["t_c"])
    tot, mem = grid.evaluate(*draws)
    osc = grid.evaluate_osc(*draws)
    if shape == ():
        snr_tot, snr_mem = float(tot), float(mem)
        return GridSNR(snr_tot, snr_mem, float(osc), float(log10_bayes_factor(snr_mem)), float(mass), redshift,
                       grid.path, grid.checksum, grid.meta["waveform"]["model"])
    return GridSNR(tot, mem, osc, np.asarray(log10_bayes_factor(mem), dtype=float), np.broadcast_to(mass, shape).copy(),
                   np.broadcast_to(redshift, shape).copy(), grid.path, grid.checksum, grid.meta["waveform"]["model"])

"""Grid lookups: load a grid, interpolate the intrinsic part, contract the angles.

``load_grid_file(path=None)`` returns a :class:`SNRGrid` (names go through
:func:`memforecast.load_grid`, the one resolver).  ``SNRGrid.snr(...)``
takes arrays of binaries and returns ``(snr_tot, snr_mem)``.  Forecasts use
the two-stage path: :meth:`SNRGrid.prepare` interpolates each catalogue
event's Gram matrices once (per-mode log powers cubically in log10 M; everything
in ln q and in -ln(1 - chi) for the spins; see ``kernels.prepare_events``),
:meth:`SNRGrid.evaluate` then contracts them with any number of extrinsic
draws (distance exactly, angles exactly, sky through the tabulated
factorisation).  Nothing here needs a waveform package or lisaorbits.

Points outside the grid give NaN; they are counted per axis and a warning
says how many.  Nothing is extrapolated.
"""

from __future__ import annotations

import functools
import logging
import math
import os
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..physics import strain
from ..errors import GridRangeWarning, InputError, MemforecastWarning  # noqa: F401 (re-exported)
from ..physics.noise import DEFAULT_INSTRUMENT, LEGACY_GALACTIC_CONVENTION
from ..physics.params import check_parameters, closed_bounds
from ..runtime.resources import default_grid_path
from . import kernels, threads
from .jit import TILE
from .layout import GroupLayout
from .schema import GridFileError, read_grid
from ..constants import MSUN_S
from ..physics.response import equatorial_to_ecliptic

logger = logging.getLogger(__name__)

AXES = ("mass", "q", "chi1z", "chi2z")
"""The grid's intrinsic axes, in the order of its tables: detector-frame total mass, q, chi1z, chi2z."""


@dataclass
class PreparedEvents:
    """Intrinsic part of a set of events, ready for :meth:`SNRGrid.evaluate`.

    Attributes
    ----------
    gram_ae, gram_t : float32 ndarray, shape (n, D (D + 1)), or None
        Gram matrices at 1 Mpc, packed upper triangles (:func:`memforecast.grid.layout.pack_hermitian`
        order; NaN outside the grid): about 4.8 KB per event for the default grid. None where only the
        status is kept (:meth:`SNRGrid.snr` counting the events outside).
    status : ndarray of int8
        0 inside; 1 + index into :data:`AXES` of the first axis out of range.
    """

    gram_ae: np.ndarray | None
    gram_t: np.ndarray | None
    status: np.ndarray

    @property
    def n_outside(self) -> int:
        return int(np.count_nonzero(self.status))

    def outside_by_axis(self) -> dict[str, int]:
        """``{axis: count}`` of events outside the grid."""
        return {AXES[i]: int(np.count_nonzero(self.status == i + 1)) for i in range(4)
                if np.any(self.status == i + 1)}


def _harmonic_tables(modes, n_iota=2049):
    """``P_j(iota)`` and ``X_j(iota)`` of :mod:`memforecast.grid.tables` on a fine iota grid."""
    iota = np.linspace(0.0, math.pi, n_iota)
    p = np.empty((len(modes), n_iota))
    x = np.empty((len(modes), n_iota))
    for j, (l, m) in enumerate(modes):
        if m == 0:
            p[j] = [strain.memory_coefficient(i) for i in iota]
            x[j] = 0.0
            continue
        a_pos = np.real(strain.spin_weighted_harmonic(-2, l, m, iota, 0.0))
        a_neg = np.real(strain.spin_weighted_harmonic(-2, l, -m, iota, 0.0))
        p[j] = 0.5 * ((-1) ** l * a_neg + a_pos)
        x[j] = 0.5 * ((-1) ** l * a_neg - a_pos)
    return iota, p, x


def galactic_convention(meta):
    """What a grid's Galactic fit was read as a term of (:data:`memforecast.physics.noise.GALACTIC_CONVENTIONS`).

    Parameters
    ----------
    meta : dict
        The grid's metadata.

    Returns
    -------
    str or None
        ``meta["noise"]["galactic_convention"]``; None for a grid without the foreground.  A
        file with the foreground but without the field was written before the convention was
        recorded, with the one-channel projection: it is read as
        :data:`memforecast.physics.noise.LEGACY_GALACTIC_CONVENTION` (``"one-channel"``).
    """
    noise = meta["noise"]
    if not noise.get("galactic"):
        return None
    return noise.get("galactic_convention", LEGACY_GALACTIC_CONVENTION)


def instrument_record(meta):
    """A grid's instrument noise as recorded (:meth:`memforecast.physics.noise.InstrumentNoise.to_dict`).

    Parameters
    ----------
    meta : dict
        The grid's metadata.

    Returns
    -------
    dict
        ``meta["noise"]["instrument"]``: budget name, amplitudes and scales, source (a table's
        path, SHA-256 and TDI generation).  A file without the field was written before the budget
        was recorded, with the SciRD budget: it reads as that
        (:data:`memforecast.physics.noise.DEFAULT_INSTRUMENT`).
    """
    return dict(meta["noise"].get("instrument") or DEFAULT_INSTRUMENT.to_dict())


def mass_ratio_coordinate(q):
    """The interpolation coordinate of the q axis, ``ln q`` (NaN for q < 1).

    The even-m modes and the memory are even functions of ``ln q`` (symmetric under
    q -> 1/q), which the cubic of their log powers follows through q = 1; the odd modes
    grow linearly in ``ln q`` there (as ``delta = (q - 1)/(q + 1)``), which the linear
    interpolation of theirs follows, where ``-ln(eta)`` (quadratic in ``ln q`` at q = 1) made it a
    square root. Measured on 600 whole-range points of the 2026-12-17 grid (docs/grid.md §6).
    """
    q = np.asarray(q, dtype=float)
    return np.ascontiguousarray(np.log(np.where(q >= 1.0, q, np.nan)))


def spin_coordinate(chi):
    """The interpolation coordinate of the spin axes, ``u = -ln(1 - chi)`` (NaN for chi >= 1)."""
    chi = np.asarray(chi, dtype=float)
    return np.ascontiguousarray(-np.log1p(-np.where(chi < 1.0, chi, np.nan)))


def _linear_cells(axis, x):
    """Cell indices and fractions of values ``x`` on an increasing axis (all inside it)."""
    i = np.clip(np.searchsorted(axis, x, side="right") - 1, 0, axis.size - 2)
    return i, (x - axis[i]) / (axis[i + 1] - axis[i])


def cubic_norm_modes(modes):
    """Which modes' log powers are interpolated cubically along every axis (int8, 1 = cubic).

    The memory (m = 0) and the even-m modes: their powers never vanish, and their logs are
    smooth in all four coordinates.  The odd-m modes vanish at q = 1 with equal spins (their
    amplitude goes as ``delta = (q - 1)/(q + 1)`` and the spin difference), where the log
    has no smooth extension and a cubic would overshoot; they stay multilinear along
    (ln q, u1, u2), cubic only in mass (docs/grid.md §6).
    """
    return np.array([1 if m % 2 == 0 else 0 for _, m in modes], dtype=np.int8)


def _group_tables(group_layout, sky_offset, rank, n_channels):
    """:class:`kernels.GroupTables` of a channel group whose sky coefficients start at ``sky_offset``."""
    return kernels.GroupTables(group_layout.slot_mode.astype(np.int64), group_layout.slot_rank.astype(np.int64),
                               int(sky_offset), int(rank), int(n_channels), int(group_layout.memory_slots.start))


def normalising_modes_of(meta, modes):
    """The mode whose power normalises each mode's entries in a grid file (``meta["normalised_by"]``).

    Files written before 2026-12-17 have no such key: they normalise every mode by its own power.
    """
    stored = meta.get("normalised_by")
    if stored is None:
        return np.arange(len(modes), dtype=np.int64)
    return np.asarray(stored, dtype=np.int64)


def _packed_mode_pairs(group_layout, normalised_by):
    """Pair (a, b) of normalising modes of each entry of a packed matrix (real parts, then imaginary parts).

    Entry ``k`` is multiplied back by ``sqrt(N_a N_b)`` (docs/grid.md §5).
    """
    rows, cols = np.triu_indices(group_layout.size)
    modes = normalised_by[group_layout.slot_mode]
    pairs = np.stack([modes[rows], modes[cols]], axis=1)
    return np.ascontiguousarray(np.concatenate([pairs, pairs]), dtype=np.int64)


#: Floats per sky-table row in the lookup tables: the flattened coefficients, zero-padded (a
#: multiple of the transpose tile, :data:`memforecast.grid.jit.TILE`, which the lookup needs).
SKY_ROW_ALIGN = 32
assert SKY_ROW_ALIGN % TILE == 0


class SNRGrid:
    """A loaded SNR grid.

    Parameters
    ----------
    columns, aux, meta
        As returned by :func:`memforecast.grid.schema.read_grid`.
    path : str, optional
    """

    def __init__(self, columns: Mapping[str, Any], aux: Mapping[str, Any], meta: dict[str, Any],
                 path: str | None = None) -> None:
        self.meta = meta
        self.path = path
        self.checksum = meta["data_checksum"]
        axes = meta["axes"]
        self.log10_mass = np.asarray(axes["log10_mass"]["values"], dtype=float)
        self.q = np.asarray(axes["q"]["values"], dtype=float)
        self.chi1z = np.asarray(axes["chi1z"]["values"], dtype=float)
        self.chi2z = np.asarray(axes["chi2z"]["values"], dtype=float)
        shape = (self.q.size, self.chi1z.size, self.chi2z.size, self.log10_mass.size)
        n = int(np.prod(shape))
        if columns["log_norm"].shape[0] != n:
            raise GridFileError(f"grid {path!r} has {columns['log_norm'].shape[0]} rows, its axes need {n}")
        self.log_norm = columns["log_norm"].reshape(shape + (-1,))
        self.gram_ae = columns["gram_ae"].reshape(shape + (-1,))
        self.gram_t = columns["gram_t"].reshape(shape + (-1,))
        self.layouts = {g: GroupLayout(tuple(tuple(m) for m in v["modes"]), tuple(v["ranks"]))
                        for g, v in meta["layout"].items()}
        modes = self.layouts["AE"].modes
        self.mode_m = np.array([m for _, m in modes], dtype=np.float64)
        self.iota_axis, self.harm_p, self.harm_x = _harmonic_tables(modes)
        # one sky table, flattened to (lon, lat, [A/E channel x pattern x rank, T pattern x rank]),
        # so that one bilinear lookup per draw serves all three channels
        parts_re, parts_im = [], []
        for g in ("AE", "T"):
            re, im = aux[f"sky_{g}_re"], aux[f"sky_{g}_im"]
            parts_re.append(re.reshape(re.shape[:2] + (-1,)))
            parts_im.append(im.reshape(im.shape[:2] + (-1,)))
        self.sky_ranks = (int(aux["sky_AE_re"].shape[-1]), int(aux["sky_T_re"].shape[-1]))
        # rows padded with zeros to a multiple of SKY_ROW_ALIGN, so that the lookup's loop along a
        # row runs as whole vectors (a 30-float row is shorter than one unrolled vector step)
        n_sky = sum(p.shape[2] for p in parts_re)
        pad = ((0, 0), (0, 0), (0, -n_sky % SKY_ROW_ALIGN))
        self.sky = (np.ascontiguousarray(np.pad(np.concatenate(parts_re, axis=2), pad), dtype=np.float32),
                    np.ascontiguousarray(np.pad(np.concatenate(parts_im, axis=2), pad), dtype=np.float32))
        lon, lat = aux["sky_lon"], aux["sky_lat"]
        self.dlon = float(lon[1] - lon[0])
        self.lat0 = float(lat[0])
        self.dlat = float(lat[1] - lat[0])
        self.rotation_times = np.ascontiguousarray(aux["rotation_times_s"], dtype=np.float64)
        self.rotations = np.ascontiguousarray(aux["rotations"], dtype=np.float64)
        self.period = float(aux["period_s"][0])
        # each node's analysed segment [t_start, t_end] in M about the (2,2) peak; None in grids built before 2026-12-17
        bounds = aux.get("segment_bounds_m")
        self.segment_bounds_m = None if bounds is None else np.asarray(bounds, dtype=np.float64)
        # interpolation coordinates of the axes (log10 M, ln q, -ln(1 - chi1), -ln(1 - chi2))
        by = normalising_modes_of(meta, modes)
        self.intrinsic_tables = kernels.IntrinsicTables(
            self.log10_mass, mass_ratio_coordinate(self.q), spin_coordinate(self.chi1z),
            spin_coordinate(self.chi2z), self.gram_ae, self.gram_t, self.log_norm,
            _packed_mode_pairs(self.layouts["AE"], by), _packed_mode_pairs(self.layouts["T"], by),
            cubic_norm_modes(modes))
        rank_ae, rank_t = self.sky_ranks
        self.extrinsic_tables = kernels.ExtrinsicTables(
            self.mode_m, self.iota_axis, self.harm_p, self.harm_x, *self.sky,
            np.ascontiguousarray(np.concatenate(self.sky, axis=2)), self.dlon, self.lat0, self.dlat,
            self.rotation_times, self.rotations, self.period,
            _group_tables(self.layouts["AE"], sky_offset=0, rank=rank_ae, n_channels=2),
            _group_tables(self.layouts["T"], sky_offset=4 * rank_ae, rank=rank_t, n_channels=1))
        # the memory's harmonics zeroed: its coefficients are exact zeros, SNR_tot is SNR_osc (docs/grid.md §7)
        osc_p, osc_x = self.harm_p.copy(), self.harm_x.copy()
        osc_p[self.mode_m == 0.0], osc_x[self.mode_m == 0.0] = 0.0, 0.0
        self.oscillatory_tables = self.extrinsic_tables._replace(harm_p=osc_p, harm_x=osc_x)

    @property
    def galactic_convention(self) -> str | None:
        """The grid's Galactic convention (:func:`galactic_convention`), None without the foreground."""
        return galactic_convention(self.meta)

    # -- ranges ------------------------------------------------------------
    @property
    def mass_range_msun(self) -> tuple[float, float]:
        return float(10 ** self.log10_mass[0]), float(10 ** self.log10_mass[-1])

    def describe(self) -> str:
        """One line: model, modes, noise and ranges."""
        w, n = self.meta["waveform"], self.meta["noise"]
        lo, hi = self.mass_range_msun
        galactic = f"galactic={n['galactic']}" + (f" ({self.galactic_convention}, {n['observation_years']:g} yr)"
                                                  if n["galactic"] else "")
        instrument = instrument_record(self.meta)
        if instrument != DEFAULT_INSTRUMENT.to_dict():  # the SciRD default: the line of before budgets existed
            galactic += f" noise={n.get('model', instrument['budget'])}"
        return (f"{w['model']} {w['version']} modes={w['modes']} memory={w['memory_terms']} TDI {n['tdi']} "
                f"{galactic} M=[{lo:.3g}, {hi:.3g}] Msun q=[{self.q[0]:g}, {self.q[-1]:g}] "
                f"chi=[{self.chi1z[0]:g}, {self.chi1z[-1]:g}] checksum {self.checksum[:12]}")

    def segment_bounds_s(self, mass_msun: ArrayLike, q: ArrayLike, chi1z: ArrayLike,
                         chi2z: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """Start and end of each event's analysed segment about its merger (the (2,2) peak) [s].

        The grid stores them per (q, chi1z, chi2z) node in units of M (the first and last
        sample of the 10-cycle segment, ``compute_node``); they are interpolated multilinearly in
        the coordinates of the axes (ln q, u1, u2) and scaled by the detector-frame mass,
        ``t [s] = t [M] * M * G Msun / c^3``.  Events outside the grid get NaN.

        Returns
        -------
        t_start, t_end : ndarray
            Negative and positive: the segment is ``[t_c + t_start, t_c + t_end]``.

        Raises
        ------
        GridFileError
            For a grid file built before the segment bounds were stored.
        """
        if self.segment_bounds_m is None:
            raise GridFileError(f"grid {self.path!r} was built before grids stored their segments' bounds "
                                "(2026-12-17); rebuild it (memforecast build-grid, or grids build NAME)")
        coordinates = self._coordinates(mass_msun, q, chi1z, chi2z)
        log_mass, log_q, u1, u2 = coordinates
        status = self._status(coordinates)
        tables = self.intrinsic_tables
        out = np.full((log_mass.size, 2), np.nan)
        inside = np.nonzero(status == 0)[0]
        cells = [_linear_cells(axis, x[inside]) for axis, x in ((tables.ax_q, log_q), (tables.ax_c1, u1),
                                                               (tables.ax_c2, u2))]
        value = np.zeros((inside.size, 2))
        for corner in range(8):
            index, weight = [], np.ones(inside.size)
            for k, (i, f) in enumerate(cells):
                step = (corner >> k) & 1
                index.append(i + step)
                weight = weight * (f if step else 1.0 - f)
            value += weight[:, None] * self.segment_bounds_m[tuple(index)]
        out[inside] = value * ((10.0 ** log_mass[inside]) * MSUN_S)[:, None]
        shape = np.broadcast(*(np.asarray(a) for a in (mass_msun, q, chi1z, chi2z))).shape
        return out[:, 0].reshape(shape), out[:, 1].reshape(shape)

    # -- stage 1 -----------------------------------------------------------
    def _coordinates(self, mass_msun, q, chi1z, chi2z):
        """Flat interpolation coordinates (log10 M, ln q, -ln(1 - chi1), -ln(1 - chi2)) of broadcast inputs."""
        mass, q, chi1z, chi2z = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in (mass_msun, q, chi1z, chi2z)))
        with np.errstate(divide="ignore", invalid="ignore"):
            return (np.ascontiguousarray(np.log10(mass.ravel())), mass_ratio_coordinate(q.ravel()),
                    spin_coordinate(chi1z.ravel()), spin_coordinate(chi2z.ravel()))

    def locate(self, mass_msun: ArrayLike, q: ArrayLike, chi1z: ArrayLike, chi2z: ArrayLike) -> np.ndarray:
        """Where events lie, without interpolating: int8 status as in :class:`PreparedEvents` (0 inside)."""
        return self._status(self._coordinates(mass_msun, q, chi1z, chi2z))

    def _status(self, coordinates):
        """:meth:`locate` of events given by their interpolation coordinates (:meth:`_coordinates`)."""
        status = np.empty(coordinates[0].size, dtype=np.int8)
        threads.run_split(kernels.grid_status, status.size, self.intrinsic_tables, *coordinates, status)
        return status

    def prepare(self, mass_msun: ArrayLike, q: ArrayLike, chi1z: ArrayLike, chi2z: ArrayLike,
                warn: bool = True) -> PreparedEvents:
        """Interpolate the intrinsic part of each event once (on all lookup threads).

        Parameters
        ----------
        mass_msun, q, chi1z, chi2z : array_like
            Detector-frame total mass [Msun], mass ratio >= 1, aligned spins.
        warn : bool
            Warn (:class:`GridRangeWarning`) when events are outside the grid.

        Returns
        -------
        PreparedEvents
        """
        log_mass, log_q, u1, u2 = self._coordinates(mass_msun, q, chi1z, chi2z)
        n = log_mass.size
        status = np.empty(n, dtype=np.int8)
        gram_ae = np.empty((n, self.gram_ae.shape[-1]), dtype=np.float32)
        gram_t = np.empty((n, self.gram_t.shape[-1]), dtype=np.float32)
        # in grid-cell order (kernels.cell_order): neighbours share stencil rows in cache; each thread takes
        # a contiguous run of cells, and each event's row of the outputs is its own (the same bits in any order)
        order = kernels.cell_order(self.intrinsic_tables, log_mass, log_q, u1, u2)
        threads.run_split(kernels.prepare_events, n, self.intrinsic_tables, log_mass, log_q, u1, u2, order, gram_ae,
                          gram_t, status)
        prepared = PreparedEvents(gram_ae, gram_t, status)
        if warn and prepared.n_outside:
            self._warn_outside(prepared.n_outside, n, prepared.outside_by_axis())
        return prepared

    def _warn_outside(self, n_outside, n, by_axis):
        counts = ", ".join(f"{k}: {v}" for k, v in by_axis.items())
        warnings.warn(f"{n_outside} of {n} points lie outside the grid and got NaN ({counts}); "
                      f"grid covers M=[{self.mass_range_msun[0]:.3g}, {self.mass_range_msun[1]:.3g}] Msun, "
                      f"q=[{self.q[0]:g}, {self.q[-1]:g}], chi1z, chi2z=[{self.chi1z[0]:g}, {self.chi1z[-1]:g}]",
                      GridRangeWarning, stacklevel=3)

    # -- stage 2 -----------------------------------------------------------
    def evaluate(self, prepared: PreparedEvents, event: ArrayLike, distance_mpc: ArrayLike, inclination: ArrayLike,
                 phase: ArrayLike, psi: ArrayLike, ecliptic_longitude: ArrayLike, ecliptic_latitude: ArrayLike,
                 t_c: ArrayLike = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """SNR_tot and SNR_mem of extrinsic draws of prepared events.

        Parameters
        ----------
        prepared : PreparedEvents
        event : array_like of int
            Index of each draw's event in ``prepared``.
        distance_mpc, inclination, phase, psi, ecliptic_longitude, ecliptic_latitude, t_c : array_like
            Per draw [Mpc, rad, rad, rad, rad, rad, s].

        Returns
        -------
        snr_tot, snr_mem : ndarray

        Raises
        ------
        InputError
            For a distance <= 0, an inclination outside [0, pi], a latitude outside
            [-pi/2, pi/2], any non-finite value, or an event index outside ``prepared``.
        """
        return self._evaluate(self.extrinsic_tables, prepared, event, distance_mpc, inclination, phase, psi,
                              ecliptic_longitude, ecliptic_latitude, t_c)

    def evaluate_osc(self, prepared: PreparedEvents, event: ArrayLike, distance_mpc: ArrayLike,
                     inclination: ArrayLike, phase: ArrayLike, psi: ArrayLike, ecliptic_longitude: ArrayLike,
                     ecliptic_latitude: ArrayLike, t_c: ArrayLike = 0.0) -> np.ndarray:
        """SNR_osc, the oscillatory-only SNR, of draws of prepared events (arguments and errors as :meth:`evaluate`).

        The form over the oscillatory slots alone (docs/grid.md §7): :meth:`evaluate`'s kernel with the memory's
        coefficients exact zeros (``oscillatory_tables``), in a pass of its own over the draws asked for (a forecast:
        those with SNR_mem > 3), so that :meth:`evaluate`'s numbers are untouched.
        """
        return self._evaluate(self.oscillatory_tables, prepared, event, distance_mpc, inclination, phase, psi,
                              ecliptic_longitude, ecliptic_latitude, t_c)[0]

    def _evaluate(self, tables, prepared, event, distance_mpc, inclination, phase, psi, ecliptic_longitude,
                  ecliptic_latitude, t_c):
        """:meth:`evaluate` with the extrinsic tables ``tables`` (:meth:`evaluate_osc`: the oscillatory ones)."""
        event = np.asarray(event, dtype=np.int64)
        values = [np.asarray(a, dtype=float) for a in
                  (distance_mpc, inclination, phase, psi, ecliptic_longitude, ecliptic_latitude, t_c)]
        shape = broadcast_shape("SNRGrid.evaluate", ("event",) + _DRAW_INPUTS, [event] + values)
        event = _kernel_array(event, shape)
        d, iota, phi, psi_, lon, lat, tc = (_kernel_array(a, shape) for a in values)
        if event.size and (event.min() < 0 or event.max() >= prepared.status.size):
            raise InputError(f"event indices must lie in [0, {prepared.status.size}), got {event.min()}..{event.max()}")
        out_tot = np.empty(d.size)
        out_mem = np.empty(d.size)
        # the kernel takes the draws grouped by event: in the order of a counting sort if they are
        # not sorted (it gathers each block's angles and writes each result back in place)
        grouped = event.size < 2 or bool(np.all(event[1:] >= event[:-1]))
        order = None if grouped else kernels.draw_order(event, prepared.status.size)
        blocks = kernels.draw_blocks(event, kernels.DRAW_BLOCK, order)
        invalid = sum(threads.run_split(kernels.evaluate_draws, blocks.size - 1, tables,
                                        prepared.gram_ae, prepared.gram_t, blocks, order, event, d, iota, phi, psi_,
                                        lon, lat, tc, _DRAW_BOUNDS, out_tot, out_mem))
        if invalid:
            # the kernel counted the draws with an input outside its range (or NaN) as it read them
            # (a NaN would otherwise come out as a NaN SNR, unannounced); check_parameters names the first
            check_parameters(dict(zip(_DRAW_INPUTS, (d, iota, phi, psi_, lon, lat, tc))))
            raise InputError(f"{invalid} draws have an input outside its range")  # pragma: no cover
        return out_tot.reshape(shape), out_mem.reshape(shape)

    # -- one shot ----------------------------------------------------------
    def snr(self, mass_msun: ArrayLike, q: ArrayLike, chi1z: ArrayLike, chi2z: ArrayLike, distance_mpc: ArrayLike,
            inclination: ArrayLike, phase: ArrayLike, psi: ArrayLike, ra: ArrayLike, dec: ArrayLike,
            t_c: ArrayLike = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """SNR_tot and SNR_mem of binaries (arrays broadcast together; ICRS ra, dec [rad]).

        Both stages in one kernel pass (``kernels.snr_events``), on all lookup threads: the same
        numbers as :meth:`prepare` then :meth:`evaluate` with one draw per event. Events outside
        the grid give NaN (and a :class:`GridRangeWarning`).

        Raises
        ------
        InputError
            For arrays that do not broadcast together (naming them and their lengths), a mass,
            q or spin that is not a finite number, or a draw's input out of its range (as
            :meth:`evaluate`).
        """
        return self._snr(self.extrinsic_tables, mass_msun, q, chi1z, chi2z, distance_mpc, inclination, phase, psi,
                         ra, dec, t_c)

    def snr_osc(self, mass_msun: ArrayLike, q: ArrayLike, chi1z: ArrayLike, chi2z: ArrayLike,
                distance_mpc: ArrayLike, inclination: ArrayLike, phase: ArrayLike, psi: ArrayLike, ra: ArrayLike,
                dec: ArrayLike, t_c: ArrayLike = 0.0) -> np.ndarray:
        """SNR_osc of binaries (arguments, errors, NaN outside as :meth:`snr`; how: :meth:`evaluate_osc`)."""
        return self._snr(self.oscillatory_tables, mass_msun, q, chi1z, chi2z, distance_mpc, inclination, phase, psi,
                         ra, dec, t_c)[0]

    def _snr(self, tables, mass_msun, q, chi1z, chi2z, distance_mpc, inclination, phase, psi, ra, dec, t_c):
        """:meth:`snr` with the extrinsic tables ``tables`` (:meth:`snr_osc`: the oscillatory ones)."""
        arrays = [np.asarray(a, dtype=float) for a in
                  (mass_msun, q, chi1z, chi2z, distance_mpc, inclination, phase, psi, ra, dec, t_c)]
        shape = broadcast_shape("SNRGrid.snr", _SNR_INPUTS, arrays)
        if not all(np.isfinite(a).all() for a in arrays[:4]):
            # a NaN mass, q or spin is no binary, not one outside the grid: named, not a NaN SNR
            check_parameters(dict(zip(_SNR_INPUTS[:4], arrays[:4])))
        coordinates = self._coordinates(*(np.broadcast_to(a, shape) for a in arrays[:4]))
        lon, lat = equatorial_to_ecliptic(*(np.broadcast_to(a, shape).ravel() for a in arrays[8:10]))
        d, iota, phi, psi_, tc = (_kernel_array(a, shape) for a in (*arrays[4:8], arrays[10]))
        lon, lat = (_kernel_array(np.asarray(a, dtype=float).reshape(shape), shape) for a in (lon, lat))
        n = d.size
        # the binaries in grid-cell order (kernels.cell_order), so that neighbours share stencil rows in cache;
        # every draw's arithmetic is its own (column by column), so the results are the same bits in any order
        order = kernels.cell_order(self.intrinsic_tables, *coordinates)
        ordered = [a[order] for a in (*coordinates, d, iota, phi, psi_, lon, lat, tc)]
        status = np.empty(n, dtype=np.int8)
        tot = np.empty(n)
        mem = np.empty(n)
        invalid = sum(threads.run_split(kernels.snr_events, n, self.intrinsic_tables, tables, *ordered,
                                        _DRAW_BOUNDS, status, tot, mem))
        status[order], tot[order], mem[order] = status.copy(), tot.copy(), mem.copy()
        if invalid:
            check_parameters(dict(zip(_DRAW_INPUTS, (d, iota, phi, psi_, lon, lat, tc))))
            raise InputError(f"{invalid} binaries have an input outside its range")  # pragma: no cover
        outside = PreparedEvents(None, None, status)
        if outside.n_outside:
            self._warn_outside(outside.n_outside, n, outside.outside_by_axis())
        return tot.reshape(shape), mem.reshape(shape)


#: Arguments of :meth:`SNRGrid.snr`, in its order.
_SNR_INPUTS = ("mass_msun", "q", "chi1z", "chi2z", "distance_mpc", "inclination", "phase", "psi", "ra", "dec", "t_c")


def broadcast_shape(method: str, names: Sequence[str], arrays: Sequence[np.ndarray]) -> tuple[int, ...]:
    """The shape ``arrays`` broadcast to; :class:`InputError` naming the arguments and their lengths if they do not."""
    try:
        return np.broadcast_shapes(*(a.shape for a in arrays))
    except ValueError:
        shapes: dict[tuple[int, ...], list[str]] = {}
        for name, a in zip(names, arrays):
            if a.ndim:
                shapes.setdefault(a.shape, []).append(name)
        listed = "; ".join(f"{', '.join(group)}: {'length ' + str(s[0]) if len(s) == 1 else 'shape ' + str(s)}"
                           for s, group in shapes.items())
        raise InputError(f"{method}: the arrays have different lengths ({listed}); give every argument the same "
                         f"length, or a scalar", parameter=tuple(n for g in shapes.values() for n in g)) from None


#: The kernel's inputs per draw, in its order, and their allowed closed intervals (params.closed_bounds).
_DRAW_INPUTS = ("distance_mpc", "inclination", "phase", "psi", "ecliptic_longitude", "ecliptic_latitude", "t_c")
_DRAW_BOUNDS = np.array([closed_bounds(name) for name in _DRAW_INPUTS])


def _kernel_array(values, shape):
    """``values`` broadcast to ``shape`` as the kernels take it: flat, C-contiguous and writeable.

    A view when ``values`` already is such an array (the usual case: a forecast's draws), so
    that large inputs are not copied; otherwise (broadcast scalars, strided or read-only
    arrays) an own copy. The kernels only read it.
    """
    if values.shape == shape and values.flags.c_contiguous and values.flags.writeable:
        return values.reshape(-1)
    return np.array(np.broadcast_to(values, shape), order="C").reshape(-1)


@functools.lru_cache(maxsize=4)
def _load_cached(path, mtime):
    columns, aux, meta = read_grid(path)
    return SNRGrid(columns, aux, meta, path)


def load_grid_file(path: str | os.PathLike[str] | None = None) -> SNRGrid:
    """Load (and verify) a grid *file*; ``None`` or ``"default"`` is the shipped default grid.

    Names and everything else a caller may give go through the one resolver,
    :func:`memforecast.load_grid` (:func:`memforecast.grid.registry.resolve_grid`), which calls this.
    """
    if path in (None, "default"):
        path = default_grid_path()
        if not os.path.isfile(path):
            raise GridFileError(
                f"the default grid is missing at {path}; it comes with the package and the repository "
                "(grids/default.parquet; grids/README.md gives the command that rebuilds it); "
                "give another grid file, or set $MEMFORECAST_GRID")
    path = os.path.abspath(path)
    if not os.path.isfile(path):
        raise GridFileError(f"no grid file at {path!r}; give the path of an existing grid file "
                            "(a registered name loads with memforecast.load_grid(NAME))")
    return _load_cached(path, os.path.getmtime(path))


def load_grid(path: str | os.PathLike[str] | None = None) -> SNRGrid:
    """Deprecated: :func:`load_grid_file` (a file), or :func:`memforecast.load_grid` (a name, a path or a grid)."""
    import warnings

    warnings.warn("memforecast.grid.interp.load_grid(path) is memforecast.grid.interp.load_grid_file(path); "
                  "memforecast.load_grid(spec) takes a name, a path or a grid (the old name goes in memforecast 0.3)",
                  DeprecationWarning, stacklevel=2)
    return load_grid_file(path)

"""The instrument noise of a computation: named analytic budgets, explicit amplitudes, tabulated PSD files.

The amplitudes ``3e-15`` and ``15e-12`` of the SciRD PSDs (:mod:`memforecast.physics.noise`,
docs/physics.md §6) are the SciRD requirement (LDC's ``SciRDv1``), the default.
:data:`NOISE_BUDGETS` holds the other named budgets with the same frequency shapes and their
sources; :func:`instrument_noise` also takes explicit amplitudes, scalings of either term, or a
tabulated PSD file per channel (:func:`load_psd_table`); :class:`InstrumentNoise` is the resolved
choice that every PSD function accepts as ``noise_budget`` (:func:`as_instrument_noise`;
docs/noise.md).  Re-exported by :mod:`memforecast.physics.noise`.
"""

from __future__ import annotations

import csv
import math
import os
from dataclasses import dataclass, field

import numpy as np

from ..constants import LISA_ARM_LENGTH_M, SCIRD_ACC_ASD, SCIRD_OMS_ASD, SPEED_OF_LIGHT
from ..errors import InputError
from ..runtime.provenance import file_checksum
from .response import CHANNELS, arm_phase, check_channel, check_tdi, common_tdi_factor


@dataclass(frozen=True)
class NoiseBudget:
    """A named analytic instrument-noise budget: the two single-link amplitudes of the LDC shapes.

    Attributes
    ----------
    label : str
        How outputs write it.
    acc_asd : float
        Test-mass acceleration noise amplitude ``A_acc`` [m s^-2 Hz^-1/2].
    oms_asd : float
        Optical-metrology-system noise amplitude ``A_oms`` [m Hz^-1/2].
    source : str
        Where the levels come from (file and line).
    """

    label: str
    acc_asd: float
    oms_asd: float
    source: str


_LAT = "lisaanalysistools src/lisatools/detector.py (commit 5cadad2a)"
_LDC = "LDC lisa-data-challenge AnalyticNoise dicts psd_a_a / psd_oms_d"
#: The named budgets (docs/noise.md).  All share the shapes of
#: :func:`memforecast.physics.noise.single_link_noises`,
#: ``S_acc = A_acc^2 (1 + (0.4 mHz/f)^2)(1 + (f/8 mHz)^4)``, ``S_oms = A_oms^2 (1 + (2 mHz/f)^4)``
#: (LDC ``AnalyticNoise``; lisaanalysistools detector.py l.655, 664).  No level here is invented:
#: each is the code value of its source.
NOISE_BUDGETS = {
    "scirdv1": NoiseBudget("SciRD", SCIRD_ACC_ASD, SCIRD_OMS_ASD,
                           f"the SciRD requirement (ESA-L3-EST-SCI-RS-001); {_LAT} l.696 scirdv1; {_LDC} 'SciRDv1'"),
    "proposal": NoiseBudget("Proposal", 3.0e-15, 10.0e-12, f"{_LAT} l.697 proposal; {_LDC} 'Proposal'"),
    "mrdv1": NoiseBudget("MRDv1", 2.4e-15, 10.0e-12,
                         f"the Mission Requirements Document v1 levels: {_LAT} l.698 mrdv1; {_LDC} 'MRDv1'"),
    "mrd_mfr": NoiseBudget("MRD_MFR", 2.7e-15, 13.5e-12, f"{_LDC} 'MRD_MFR'"),
    "sangria": NoiseBudget("sangria", 2.4e-15, 7.9e-12,
                           f"the LDC Sangria challenge's levels: {_LAT} l.699 sangria; {_LDC} 'sangria'"),
}
"""The named noise budgets (the comment above), by name."""
#: The budget of new computations and grids, and of grid files that record none (the SciRD requirement).
DEFAULT_NOISE_BUDGET = "scirdv1"
#: The columns of a tabulated PSD file (:func:`load_psd_table`).
PSD_TABLE_COLUMNS = ("f_hz", "A", "E", "T")


def check_noise_budget(name):
    """The key of :data:`NOISE_BUDGETS` that ``name`` spells (case-insensitive), else :class:`InputError`."""
    key = str(name).lower()
    if key not in NOISE_BUDGETS:
        raise InputError(f"unknown noise budget {name!r}; use one of {', '.join(NOISE_BUDGETS)} (docs/noise.md), "
                         "explicit amplitudes, or a tabulated PSD file")
    return key


def _positive(value, what):
    try:
        out = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{what} must be a number > 0, got {value!r}") from None
    if not (math.isfinite(out) and out > 0):
        raise InputError(f"{what} must be a finite number > 0, got {value!r}")
    return out


def load_psd_table(path):
    """Read a tabulated PSD file: ``f_hz`` and the one-sided PSDs of A, E, T.

    Format (docs/noise.md): CSV; lines starting with ``#`` are comments; the first other line is
    the header ``f_hz,A,E,T`` (these four columns, any order); then one row per frequency,
    ``f_hz`` in Hz, strictly increasing and > 0, each PSD in fractional frequency [1/Hz] for the
    TDI generation of the computation, > 0 (leave out the zeros of the TDI factor, multiples of
    c / 2L ~ 0.06 Hz and, for TDI 2.0, of c / 4L ~ 0.03 Hz).  At least two rows.

    Returns
    -------
    f_hz : ndarray, shape (F,)
    psd : ndarray, shape (3, F)
        A, E, T.

    Raises
    ------
    InputError
        Naming the file, line and column of the first bad value and the fix.
    """
    try:
        handle = open(path, newline="")
    except OSError as error:
        raise InputError(f"noise PSD file {path}: {error.strerror or error}; give an existing CSV file "
                         "(columns f_hz,A,E,T, docs/noise.md)") from None
    rows, header, header_line = [], None, None
    with handle:
        for number, record in enumerate(csv.reader(handle), start=1):
            if not record or not "".join(record).strip() or record[0].lstrip().startswith("#"):
                continue
            cells = [c.strip() for c in record]
            if header is None:
                header, header_line = cells, number
                if sorted(header) != sorted(PSD_TABLE_COLUMNS):
                    raise InputError(f"noise PSD file {path} line {number}: header {','.join(header)!r}; "
                                     f"the columns must be {','.join(PSD_TABLE_COLUMNS)} (docs/noise.md)")
                continue
            if len(cells) != len(header):
                raise InputError(f"noise PSD file {path} line {number}: {len(cells)} values, the header has "
                                 f"{len(header)} ({','.join(header)})")
            values = []
            for name, cell in zip(header, cells):
                try:
                    value = float(cell)
                except ValueError:
                    value = math.nan
                if not (math.isfinite(value) and value > 0):
                    raise InputError(f"noise PSD file {path} line {number} column {name}: {cell!r} is not a finite "
                                     "number > 0" + (" (a TDI PSD vanishes at the zeros of the TDI factor: leave "
                                                     "those frequencies out)" if name != "f_hz" else ""))
                values.append(value)
            rows.append((number, dict(zip(header, values))))
    if header is None or len(rows) < 2:
        raise InputError(f"noise PSD file {path}: needs the header {','.join(PSD_TABLE_COLUMNS)} and at least two rows")
    f = np.array([r["f_hz"] for _, r in rows])
    step = np.nonzero(np.diff(f) <= 0)[0]
    if step.size:
        number = rows[step[0] + 1][0]
        raise InputError(f"noise PSD file {path} line {number} column f_hz: {float(f[step[0] + 1])!r} does not exceed the "
                         f"previous row's {float(f[step[0]])!r}; sort the rows by frequency, without repeats")
    psd = np.array([[r[c] for _, r in rows] for c in CHANNELS])
    return f, psd


@dataclass(frozen=True)
class InstrumentNoise:
    """The instrument noise of a computation: an analytic budget (with scalings) or a table.

    Build it with :func:`instrument_noise`.  Analytic: ``A_acc = acc_scale * acc_amplitude`` and
    ``A_oms = oms_scale * oms_amplitude`` in the shapes of
    :func:`~memforecast.physics.noise.single_link_noises` (each PSD term
    is linear in its squared amplitude).  Tabulated: the channels' PSDs of ``psd_file`` (SHA-256
    ``psd_sha256``, for TDI ``psd_tdi``), interpolated log-log in frequency, never extrapolated.

    Attributes
    ----------
    budget : str
        A key of :data:`NOISE_BUDGETS` (the analytic budget the amplitudes start from), or ``"table"``.
    acc_amplitude, oms_amplitude : float or None
        Amplitudes before scaling [m s^-2 Hz^-1/2, m Hz^-1/2] (None for a table).
    acc_scale, oms_scale : float
        Factors on the amplitudes (so the PSD terms scale as their squares).
    psd_file, psd_sha256, psd_tdi : str or None
        The table (absolute path), its SHA-256 and the TDI generation its PSDs are for.
    """

    budget: str = DEFAULT_NOISE_BUDGET
    acc_amplitude: float = SCIRD_ACC_ASD
    oms_amplitude: float = SCIRD_OMS_ASD
    acc_scale: float = 1.0
    oms_scale: float = 1.0
    psd_file: str = None
    psd_sha256: str = None
    psd_tdi: str = None
    table: tuple = field(default=None, repr=False, compare=False, hash=False)

    @property
    def tabulated(self):
        return self.budget == "table"

    @property
    def is_named(self):
        """Whether an analytic noise is exactly its named budget (amplitudes as listed, no scaling)."""
        if self.tabulated:
            return False
        base = NOISE_BUDGETS[self.budget]
        return (self.acc_amplitude, self.oms_amplitude, self.acc_scale, self.oms_scale) == (
            base.acc_asd, base.oms_asd, 1.0, 1.0)

    @property
    def is_default(self):
        """The SciRD requirement exactly (what grids without a recorded budget were built with)."""
        return self.budget == DEFAULT_NOISE_BUDGET and self.is_named

    @property
    def amplitudes(self):
        """Effective ``(A_acc, A_oms)`` (scalings applied); None for a table."""
        if self.tabulated:
            return None
        return self.acc_scale * self.acc_amplitude, self.oms_scale * self.oms_amplitude

    def describe(self):
        """One line (the grid metadata's ``noise.model``; for SciRD the line grids always carried)."""
        if self.tabulated:
            return f"tabulated PSD {os.path.basename(self.psd_file)} (TDI {self.psd_tdi}, sha256 {self.psd_sha256[:12]})"
        acc, oms = self.amplitudes
        base = NOISE_BUDGETS[self.budget]
        name = base.label if self.is_named else f"custom ({base.label} {self._changes()})"
        return f"{name} analytic (OMS {oms * 1e12:.6g} pm/rtHz, acceleration {acc * 1e15:.6g} fm/s^2/rtHz)"

    def _changes(self):
        base = NOISE_BUDGETS[self.budget]
        parts = []
        for term, amplitude, scale, listed in (("acc", self.acc_amplitude, self.acc_scale, base.acc_asd),
                                               ("OMS", self.oms_amplitude, self.oms_scale, base.oms_asd)):
            if amplitude != listed:
                parts.append(f"{term} amplitude {amplitude:g}")
            if scale != 1.0:
                parts.append(f"{term} x {scale:g}")
        return ", ".join(parts)

    @property
    def source(self):
        if self.tabulated:
            return f"tabulated PSD file {self.psd_file}"
        base = NOISE_BUDGETS[self.budget]
        return base.source if self.is_named else f"{self._changes()} on {base.label}: {base.source}"

    def to_dict(self):
        """Plain JSON (grid metadata ``noise.instrument``, forecast outputs); :func:`as_instrument_noise` reads it back."""
        if self.tabulated:
            return {"budget": "table", "psd_file": self.psd_file, "psd_sha256": self.psd_sha256,
                    "psd_tdi": self.psd_tdi, "source": self.source}
        return {"budget": self.budget, "acc_amplitude": self.acc_amplitude, "oms_amplitude": self.oms_amplitude,
                "acc_scale": self.acc_scale, "oms_scale": self.oms_scale, "source": self.source}

    def reduced_psd(self, f_hz, channel, arm_length_m=LISA_ARM_LENGTH_M):
        """:func:`memforecast.physics.noise.reduced_psd` of this noise."""
        check_channel(channel)
        f = _check_frequency(f_hz)
        if self.tabulated:
            return self._tabulated_reduced(f, channel, arm_length_m)
        s_pm, s_op = self.single_link_noises(f)
        x = arm_phase(f, arm_length_m)
        if channel in ("A", "E"):
            return 2.0 * (2.0 * s_pm * (3.0 + 2.0 * np.cos(x) + np.cos(2.0 * x)) + s_op * (2.0 + np.cos(x)))
        half = np.sin(0.5 * x) ** 2
        return 8.0 * half * (4.0 * s_pm * half + s_op)

    def single_link_noises(self, f_hz):
        """:func:`memforecast.physics.noise.single_link_noises` of this (analytic) noise."""
        if self.tabulated:
            raise InputError(f"the tabulated PSD {self.psd_file} has no single-link terms; use an analytic budget")
        f = _check_frequency(f_hz)
        acc, oms = self.amplitudes
        s_acc = acc**2 * (1.0 + (0.4e-3 / f) ** 2) * (1.0 + (f / 8.0e-3) ** 4)
        s_oms = oms**2 * (1.0 + (2.0e-3 / f) ** 4)
        s_pm = s_acc / (2.0 * np.pi * f * SPEED_OF_LIGHT) ** 2
        s_op = s_oms * (2.0 * np.pi * f / SPEED_OF_LIGHT) ** 2
        return s_pm, s_op

    def _tabulated_reduced(self, f, channel, arm_length_m):
        table_f, table_psd = self.table
        lo, hi = float(np.min(f)), float(np.max(f))
        if lo < table_f[0] or hi > table_f[-1]:
            raise InputError(f"noise PSD file {self.psd_file} covers [{table_f[0]:g}, {table_f[-1]:g}] Hz, but the "
                             f"computation needs [{lo:g}, {hi:g}] Hz: give a table covering the band (nothing is "
                             "extrapolated), or narrow the band (f_min_hz, f_max_hz)")
        with np.errstate(divide="ignore", invalid="ignore"):
            reduced = table_psd[CHANNELS.index(channel)] / common_tdi_factor(table_f, self.psd_tdi, arm_length_m)
        bad = np.nonzero(~np.isfinite(reduced))[0]
        if bad.size:
            raise InputError(f"noise PSD file {self.psd_file}: f_hz = {float(table_f[bad[0]])!r} is a zero of the TDI "
                             f"{self.psd_tdi} factor, where a PSD is undefined; leave that row out")
        return np.exp(np.interp(np.log(f), np.log(table_f), np.log(reduced)))


def instrument_noise(budget=None, acc_amplitude=None, oms_amplitude=None, acc_scale=None, oms_scale=None,
                     psd_file=None, tdi="2.0", psd_sha256=None):
    """Resolve a choice of instrument noise into an :class:`InstrumentNoise`.

    Parameters
    ----------
    budget : str, optional
        A name of :data:`NOISE_BUDGETS` (case-insensitive; default :data:`DEFAULT_NOISE_BUDGET`).
    acc_amplitude, oms_amplitude : float, optional
        Replace the budget's amplitude(s) [m s^-2 Hz^-1/2, m Hz^-1/2].
    acc_scale, oms_scale : float, optional
        Multiply the amplitude(s) (default 1: a PSD term scales as the square).
    psd_file : str, optional
        A tabulated PSD file (:func:`load_psd_table`) instead of an analytic budget: excludes
        every other option.
    tdi : {"2.0", "1.5"}
        The generation the table's PSDs are for (only with ``psd_file``).
    psd_sha256 : str, optional
        The table's expected SHA-256 (a grid's record): a file that changed is refused.

    Returns
    -------
    InstrumentNoise
    """
    if psd_file is not None:
        given = [n for n, v in (("a noise budget", budget), ("acc_amplitude", acc_amplitude),
                                ("oms_amplitude", oms_amplitude), ("acc_scale", acc_scale),
                                ("oms_scale", oms_scale)) if v is not None]
        if given:
            raise InputError(f"a tabulated PSD file ({psd_file}) is the whole instrument noise: drop {given[0]}")
        path = os.path.abspath(os.fspath(psd_file))
        table = load_psd_table(path)
        sha = file_checksum(path)
        if psd_sha256 is not None and sha != psd_sha256:
            raise InputError(f"noise PSD file {path} has SHA-256 {sha[:12]}..., not the {psd_sha256[:12]}... it was "
                             "recorded with: the file changed; restore it, or rebuild with the new file")
        return InstrumentNoise(budget="table", acc_amplitude=None, oms_amplitude=None, psd_file=path,
                               psd_sha256=sha, psd_tdi=check_tdi(str(tdi)), table=table)
    name = check_noise_budget(DEFAULT_NOISE_BUDGET if budget is None else budget)
    base = NOISE_BUDGETS[name]
    return InstrumentNoise(
        budget=name,
        acc_amplitude=base.acc_asd if acc_amplitude is None else _positive(acc_amplitude, "the acceleration amplitude"),
        oms_amplitude=base.oms_asd if oms_amplitude is None else _positive(oms_amplitude, "the OMS amplitude"),
        acc_scale=1.0 if acc_scale is None else _positive(acc_scale, "the acceleration scale"),
        oms_scale=1.0 if oms_scale is None else _positive(oms_scale, "the OMS scale"))


#: The default instrument noise (SciRD), shared.
DEFAULT_INSTRUMENT = instrument_noise()


def as_instrument_noise(spec=None, tdi="2.0"):
    """An :class:`InstrumentNoise` from None (the default), a budget name, a dict (:meth:`InstrumentNoise.to_dict`,
    or :func:`instrument_noise`'s keywords) or an :class:`InstrumentNoise`."""
    if spec is None:
        return DEFAULT_INSTRUMENT
    if isinstance(spec, InstrumentNoise):
        return spec
    if isinstance(spec, str):
        return instrument_noise(budget=spec)
    if isinstance(spec, dict):
        data = {k: v for k, v in spec.items() if k != "source"}
        if data.get("budget") == "table":
            data.pop("budget")
        if "psd_file" in data:
            data.setdefault("tdi", data.pop("psd_tdi", tdi))
        unknown = sorted(set(data) - {"budget", "acc_amplitude", "oms_amplitude", "acc_scale", "oms_scale",
                                      "psd_file", "tdi", "psd_sha256"})
        if unknown:
            raise InputError(f"unknown instrument-noise key(s) {unknown}; see memforecast.physics.noise.instrument_noise")
        return instrument_noise(**data)
    raise InputError(f"noise_budget must be a budget name, a dict or an InstrumentNoise, got {spec!r}")


def _check_frequency(f_hz):
    f = np.asarray(f_hz, dtype=float)
    if np.any(~np.isfinite(f)) or np.any(f <= 0):
        bad = f[~(np.isfinite(f) & (f > 0))].ravel()[0]
        raise InputError(f"noise PSD needs finite frequencies > 0 Hz, got {bad!r}")
    return f


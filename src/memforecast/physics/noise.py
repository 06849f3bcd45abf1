"""LISA instrumental noise: analytic PSDs of TDI A, E, T (SciRD and other named budgets) or a table.

All PSDs are one-sided, in fractional-frequency units [1/Hz], as seen by the
TDI channels built in :mod:`memforecast.physics.response`.  The formulas are those of
the LISA Science Requirements Document (SciRD, ESA-L3-EST-MIS-RS-001) in the
TDI form of Babak, Hewitson & Petiteau (2021), arXiv:2108.01167, with
``x = 2 pi f L / c`` (docs/physics.md §6)::

    Sa   = (3e-15)^2 (1 + (0.4e-3/f)^2)(1 + (f/8e-3)^4)    Spm = Sa / (2 pi f c)^2
    Soms = (15e-12)^2 (1 + (2e-3/f)^4)                     Sop = Soms (2 pi f / c)^2
    S_A = S_E = 8 sin^2 x [2 Spm (3 + 2 cos x + cos 2x) + Sop (2 + cos x)]
    S_T = 32 sin^2 x sin^2(x/2) [4 Spm sin^2(x/2) + Sop]        (TDI 1.5)
    TDI 2.0: times 4 sin^2(2x)

Common factors.  Both ``4 sin^2 x = |1 - D^2|^2`` (TDI 1.5) and the extra
``4 sin^2 2x = |1 - D^4|^2`` (TDI 2.0) multiply the signal and the noise of
every channel alike, and both vanish inside the band (0.030, 0.060, 0.090 Hz).
Inner products therefore use :func:`reduced_psd`, the PSD divided by
:func:`common_tdi_factor`, together with the reduced transfer functions of
:mod:`memforecast.physics.response`: the factor is cancelled analytically, never
divided.

Noise budgets.  The amplitudes ``3e-15`` and ``15e-12`` above are the SciRD requirement
(LDC's ``SciRDv1``), the default.  :data:`NOISE_BUDGETS` holds the other named budgets with the
same frequency shapes and their sources; :func:`instrument_noise` also takes explicit
amplitudes, scalings of either term, or a tabulated PSD file per channel
(:func:`load_psd_table`); :class:`InstrumentNoise` is the resolved choice that every PSD
function accepts as ``noise_budget`` (docs/noise.md).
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
from .response import (
    CHANNELS,
    TDI_GENERATIONS,
    arm_phase,
    check_channel,
    check_tdi,
    common_tdi_factor,
    sky_averaged_response,
)

__all__ = [
    "CHANNELS", "TDI_GENERATIONS", "check_channel", "check_tdi", "common_tdi_factor",
    "single_link_noises", "arm_phase", "reduced_psd", "psd", "galactic_strain_psd", "galactic_psd",
    "GALACTIC_CONVENTIONS", "DEFAULT_GALACTIC_CONVENTION", "LEGACY_GALACTIC_CONVENTION",
    "check_galactic_convention", "galactic_channel_factor",
    "NoiseBudget", "NOISE_BUDGETS", "DEFAULT_NOISE_BUDGET", "InstrumentNoise", "instrument_noise",
    "as_instrument_noise", "check_noise_budget", "load_psd_table", "PSD_TABLE_COLUMNS", "DEFAULT_INSTRUMENT",
]

#: What the Galactic fit :func:`galactic_strain_psd` is a term of, and so how it enters a channel
#: (docs/galactic.md): ``{name: (factor k, the sensitivity S_n the fit is read as a term of)}``.
#: A term ``S_gal`` of a sky-averaged sensitivity ``S_n = S_alpha / (k R_alpha)`` enters channel
#: ``alpha`` as ``k R_alpha S_gal`` (the same factor as the instrumental noise), ``R_alpha`` the
#: channel's sky- and polarisation-averaged response (:func:`memforecast.physics.response.sky_averaged_response`).
#:
#: ``"tn-6link"``: the LISA technical note (LISA-LCST-SGS-TN-001, arXiv:2108.01167) adds its fit
#: (Eq. 85-86) to its 6-link sky-averaged sensitivity (Eq. 42-43; its SciRD form, Eq. 114, carries
#: 10/3): ``S_n = S_A / (2 R_A)``, so ``k = 2`` and ``P_gal,A = 7.2 x^2 sin^2 x S_gal`` (TDI 1.5, low f).
#: ``"one-channel"``: the fit read as a term of the one-channel (20/3) sensitivity ``S_A / R_A``:
#: ``k = 1``, ``3.6 x^2 sin^2 x S_gal``; what memforecast used before (grid files without a
#: ``galactic_convention`` were built with it).
GALACTIC_CONVENTIONS = {
    "tn-6link": (2.0, "the TN's 6-link sensitivity S_n = S_A / (2 R_A) (10/3 normalisation)"),
    "one-channel": (1.0, "a one-channel sensitivity S_n = S_A / R_A (20/3 normalisation)"),
}
#: The convention of new computations and grids.
DEFAULT_GALACTIC_CONVENTION = "tn-6link"
#: The convention of grid files written before the convention was recorded (they were built with it).
LEGACY_GALACTIC_CONVENTION = "one-channel"


def check_galactic_convention(convention):
    """Return ``convention`` if it is one of :data:`GALACTIC_CONVENTIONS`, else raise :class:`InputError`."""
    if convention not in GALACTIC_CONVENTIONS:
        raise InputError(f"unknown Galactic convention {convention!r}; use one of "
                         f"{', '.join(map(repr, GALACTIC_CONVENTIONS))} (docs/galactic.md)")
    return convention


def galactic_channel_factor(convention=DEFAULT_GALACTIC_CONVENTION):
    """The factor ``k`` of a convention: the Galactic PSD of channel alpha is ``k R_alpha S_gal``.

    Parameters
    ----------
    convention : {"tn-6link", "one-channel"}
        See :data:`GALACTIC_CONVENTIONS`.

    Returns
    -------
    float
        2 for ``"tn-6link"`` (the fit is a term of ``S_n = S_alpha / (2 R_alpha)``), 1 for
        ``"one-channel"`` (a term of ``S_alpha / R_alpha``).
    """
    return GALACTIC_CONVENTIONS[check_galactic_convention(convention)][0]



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
#: The named budgets (docs/noise.md).  All share the shapes of :func:`single_link_noises`,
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
    ``A_oms = oms_scale * oms_amplitude`` in the shapes of :func:`single_link_noises` (each PSD term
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
        """:func:`reduced_psd` of this noise."""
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
        """:func:`single_link_noises` of this (analytic) noise."""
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


def single_link_noises(f_hz, noise_budget=None):
    """Test-mass and optical-metrology noise of one link (SciRD model by default).

    Parameters
    ----------
    f_hz : array_like
        Frequency [Hz], > 0.
    noise_budget : str, dict or InstrumentNoise, optional
        An analytic instrument noise (:func:`as_instrument_noise`); default SciRD.

    Returns
    -------
    s_pm, s_op : ndarray
        Acceleration noise ``Spm = Sa / (2 pi f c)^2`` and OMS noise
        ``Sop = Soms (2 pi f / c)^2`` in fractional frequency [1/Hz]
        (SciRD allocations by default, docs/physics.md §6).
    """
    return as_instrument_noise(noise_budget).single_link_noises(f_hz)


def reduced_psd(f_hz, channel, arm_length_m=LISA_ARM_LENGTH_M, noise_budget=None):
    """Instrumental PSD of a channel divided by :func:`common_tdi_factor`.

    The same for TDI 1.5 and 2.0.  Never zero in the band, so it is safe as
    the weight of an inner product.

    Parameters
    ----------
    f_hz : array_like
        Frequency [Hz].
    channel : {"A", "E", "T"}
    arm_length_m : float
        Arm length [m].
    noise_budget : str, dict or InstrumentNoise, optional
        The instrument noise (:func:`as_instrument_noise`; default SciRD).

    Returns
    -------
    ndarray
        ``S_channel / common_tdi_factor`` [1/Hz].
    """
    return as_instrument_noise(noise_budget).reduced_psd(f_hz, channel, arm_length_m)


def psd(f_hz, channel, tdi="2.0", galactic=False, observation_years=4.0, arm_length_m=LISA_ARM_LENGTH_M,
        galactic_convention=DEFAULT_GALACTIC_CONVENTION, noise_budget=None):
    """One-sided noise PSD of a TDI channel (SciRD model by default), fractional frequency.

    Parameters
    ----------
    f_hz : array_like
        Frequency [Hz], > 0.
    channel : {"A", "E", "T"}
        TDI channel (A and E have the same PSD).
    tdi : {"2.0", "1.5"}
        TDI generation; 2.0 (the paper's) multiplies the 1.5 PSD by ``4 sin^2 2x``.
    galactic : bool
        Add the Galactic confusion foreground (:func:`galactic_psd`).
    observation_years : float
        Observation time entering the confusion-noise fit (only with ``galactic``).
    arm_length_m : float
        Arm length [m].
    galactic_convention : {"tn-6link", "one-channel"}
        What the fit is a term of (:data:`GALACTIC_CONVENTIONS`; only with ``galactic``).
    noise_budget : str, dict or InstrumentNoise, optional
        The instrument noise (:func:`as_instrument_noise`; default SciRD).

    Returns
    -------
    ndarray
        PSD [1/Hz] (module docstring formulas).
    """
    total = reduced_psd(f_hz, channel, arm_length_m, noise_budget)
    if galactic:
        total = total + galactic_psd(f_hz, channel, observation_years, arm_length_m, reduced=True,
                                     convention=galactic_convention)
    return total * common_tdi_factor(f_hz, tdi, arm_length_m)


def galactic_strain_psd(f_hz, observation_years=4.0):
    """The Galactic confusion-noise fit of the LISA technical note, a term of its sensitivity [1/Hz].

    LISA-LCST-SGS-TN-001 (Babak, Hewitson & Petiteau 2021, arXiv:2108.01167), Eq. 85-86,
    as a function of the observation time ``T`` (docs/galactic.md, docs/physics.md §7)::

        S_gal = 0.5 * 1.14e-44 f^(-7/3) exp(-(f/f1)^1.8) (1 + tanh((fk - f)/0.31e-3))
        log10 f1 = -0.25 log10 T - 2.70,   log10 fk = -0.27 log10 T - 2.47

    (A = 1.14e-44, alpha = 1.8, f2 = 0.31 mHz, a1 = -0.25, b1 = -2.70, ak = -0.27, bk = -2.47;
    not a row of Karnesis et al. 2021, Table 1).

    Parameters
    ----------
    f_hz : array_like
        Frequency [Hz].
    observation_years : float
        Observation time ``T`` [yr], > 0.

    Returns
    -------
    ndarray
        ``S_gal`` [1/Hz], in the units of a sky-averaged strain sensitivity.

    Notes
    -----
    The fit is a term of a sky-averaged sensitivity ``S_n``, not by itself a channel's PSD:
    which ``S_n`` fixes how it enters a channel (:data:`GALACTIC_CONVENTIONS`,
    :func:`galactic_psd`).  The TN adds it, as it is, to its 6-link (10/3) sensitivity
    ``S_n = S_A / (2 R_A)`` (pycbc ``pycbc/psd/analytical_space.py``, 39db77cb, l.1141, 1260,
    1483, 1625, which follows the TN equation by equation), so that a physical isotropic
    background of total strain PSD ``2 S_gal`` gives the same channel PSD.
    """
    f = _check_frequency(f_hz)
    if not observation_years > 0:
        raise InputError(f"observation_years must be > 0, got {observation_years!r}")
    log_t = np.log10(observation_years)
    f1 = 10.0 ** (-0.25 * log_t - 2.70)
    fk = 10.0 ** (-0.27 * log_t - 2.47)
    return 0.5 * 1.14e-44 * f ** (-7.0 / 3.0) * np.exp(-((f / f1) ** 1.8)) * (1.0 + np.tanh((fk - f) / 0.31e-3))


def galactic_psd(f_hz, channel, observation_years=4.0, arm_length_m=LISA_ARM_LENGTH_M, reduced=False, tdi="2.0",
                 convention=DEFAULT_GALACTIC_CONVENTION):
    """Galactic confusion noise in a TDI channel [1/Hz]: ``k R_alpha(f) S_gal(f)``.

    ``S_gal`` is the TN fit (:func:`galactic_strain_psd`), a term of a sky-averaged
    sensitivity ``S_n = S_alpha / (k R_alpha)``; added to ``S_n``, it enters channel ``alpha``
    with the factor of the instrumental noise, ``S_alpha / S_n = k R_alpha``
    (:data:`GALACTIC_CONVENTIONS`; :func:`galactic_channel_factor` is the one source of ``k``):

    - ``"tn-6link"`` (default), ``k = 2``: the TN's 6-link sensitivity (TN Eq. 42-43, 85-86);
      TDI 1.5 A and E at low frequency ``2 * 1.5 * 16 x^2 sin^2 x * 3/20 = 7.2 x^2 sin^2 x``;
    - ``"one-channel"``, ``k = 1``: a one-channel (20/3) sensitivity, ``3.6 x^2 sin^2 x``.

    ``R_alpha = <(|T_alpha,+|^2 + |T_alpha,x|^2) / 2>_sky``
    (:func:`memforecast.physics.response.sky_averaged_response`) is how an isotropic, unpolarised
    background of total strain PSD ``S_h`` appears in the channel: this projection is checked
    against a simulated background (lisagwresponse's ``StochasticBackground`` and pytdi on the
    same static orbits, :func:`memforecast.physics.validation.stochastic_projection_check`,
    ``scripts/validate_galactic.py``); the convention says that ``S_h = k S_gal``.  For T the
    response is suppressed as ``x^6``, so its foreground is negligible.  TDI 2.0 multiplies
    signal and noise alike by ``4 sin^2 2x``.  See docs/galactic.md.

    Parameters
    ----------
    f_hz : array_like
        Frequency [Hz].
    channel : {"A", "E", "T"}
    observation_years : float
        Observation time of the fit [yr].
    arm_length_m : float
        Arm length [m].
    reduced : bool
        Return it divided by :func:`common_tdi_factor` (to add to
        :func:`reduced_psd`); otherwise for the generation ``tdi``.
    tdi : {"2.0", "1.5"}
    convention : {"tn-6link", "one-channel"}
        What the fit is a term of (:data:`GALACTIC_CONVENTIONS`).

    Returns
    -------
    ndarray
        PSD [1/Hz].
    """
    check_channel(channel)
    factor = galactic_channel_factor(convention)
    response = sky_averaged_response(f_hz, channel, arm_length_m=arm_length_m, reduced=True)
    out = factor * galactic_strain_psd(f_hz, observation_years) * response
    if not reduced:
        out = out * common_tdi_factor(f_hz, tdi, arm_length_m)
    return out

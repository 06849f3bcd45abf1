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

The other instrument noises (named budgets, explicit amplitudes or scalings, tabulated PSD
files, resolved into an :class:`InstrumentNoise`: the ``noise_budget`` every PSD function here
accepts) are :mod:`memforecast.physics.instrument` (docs/noise.md); the Galactic confusion noise
that :func:`psd` adds is :mod:`memforecast.physics.galactic` (docs/physics.md §7).  Both are
re-exported here (``__all__``), so ``noise.instrument_noise``, ``noise.galactic_psd`` and the rest
keep their names.
"""

from __future__ import annotations

from ..constants import LISA_ARM_LENGTH_M
from .galactic import (
    DEFAULT_GALACTIC_CONVENTION,
    GALACTIC_CONVENTIONS,
    LEGACY_GALACTIC_CONVENTION,
    check_galactic_convention,
    galactic_channel_factor,
    galactic_psd,
    galactic_strain_psd,
)
from .instrument import (
    DEFAULT_INSTRUMENT,
    DEFAULT_NOISE_BUDGET,
    NOISE_BUDGETS,
    PSD_TABLE_COLUMNS,
    InstrumentNoise,
    NoiseBudget,
    as_instrument_noise,
    check_noise_budget,
    instrument_noise,
    load_psd_table,
)
from .response import (
    CHANNELS,
    TDI_GENERATIONS,
    arm_phase,
    check_channel,
    check_tdi,
    common_tdi_factor,
)

#: Defined here, in :mod:`~memforecast.physics.instrument`, :mod:`~memforecast.physics.galactic` and
#: :mod:`~memforecast.physics.response`; every name is importable from here.
__all__ = [
    "CHANNELS", "TDI_GENERATIONS", "check_channel", "check_tdi", "common_tdi_factor",
    "single_link_noises", "arm_phase", "reduced_psd", "psd", "galactic_strain_psd", "galactic_psd",
    "GALACTIC_CONVENTIONS", "DEFAULT_GALACTIC_CONVENTION", "LEGACY_GALACTIC_CONVENTION",
    "check_galactic_convention", "galactic_channel_factor",
    "NoiseBudget", "NOISE_BUDGETS", "DEFAULT_NOISE_BUDGET", "InstrumentNoise", "instrument_noise",
    "as_instrument_noise", "check_noise_budget", "load_psd_table", "PSD_TABLE_COLUMNS", "DEFAULT_INSTRUMENT",
]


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
